//! The step times of a flight replayed at a fixed rate, as `motiond replay` and `motiond
//! tune` step the engine ([`crate::replay::Replayer`]): one step every `h = 1/rate` from the
//! first sample's time to the last's, the input held between samples: the latest sample at
//! or before the step's time ([`StepTimes`]). A 60 Hz flight at 500 Hz gives each sample to
//! 8 or 9 consecutive steps.

use super::FlightSample;

/// The steps of a replay: `(t, i)` for `t = t₀ + k·h` up to the last sample's time (1e-9 s
/// slack), `i` the index of the latest sample at or before `t` (1e-12 s slack).
#[derive(Debug, Clone)]
pub struct StepTimes<'a> {
    flight: &'a [FlightSample],
    h: f64,
    t0: f64,
    t_end: f64,
    k: u64,
    i: usize,
}

impl<'a> StepTimes<'a> {
    /// The steps of `flight` at the step `h_s`.
    pub fn new(flight: &'a [FlightSample], h_s: f64) -> StepTimes<'a> {
        let t0 = flight.first().map_or(0.0, |s| s.t_s);
        let t_end = flight.last().map_or(f64::NEG_INFINITY, |s| s.t_s);
        StepTimes {
            flight,
            h: h_s,
            t0,
            t_end,
            k: 0,
            i: 0,
        }
    }

    /// How many steps there are in all.
    pub fn count(flight: &[FlightSample], h_s: f64) -> usize {
        StepTimes::new(flight, h_s).map(|_| ()).count()
    }
}

impl Iterator for StepTimes<'_> {
    type Item = (f64, usize);

    fn next(&mut self) -> Option<(f64, usize)> {
        let t = self.t0 + self.k as f64 * self.h;
        if self.flight.is_empty() || t > self.t_end + 1e-9 {
            return None;
        }
        while self.i + 1 < self.flight.len() && self.flight[self.i + 1].t_s <= t + 1e-12 {
            self.i += 1;
        }
        self.k += 1;
        Some((t, self.i))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use motiond_core::AircraftState;

    fn sample(t_s: f64) -> FlightSample {
        FlightSample {
            t_s,
            phase: String::new(),
            state: AircraftState::level(),
        }
    }

    #[test]
    fn a_60_hz_flight_at_500_hz_holds_each_sample_for_8_or_9_steps() {
        let flight: Vec<FlightSample> = (0..61).map(|k| sample(k as f64 / 60.0)).collect();
        let steps: Vec<(f64, usize)> = StepTimes::new(&flight, 1.0 / 500.0).collect();
        // 1 s at 500 Hz: 500 steps + the first.
        assert_eq!(steps.len(), 501);
        assert_eq!(StepTimes::count(&flight, 1.0 / 500.0), 501);
        assert_eq!(steps[0], (0.0, 0));
        assert_eq!(steps[500].1, 60);
        let mut held = vec![0usize; 61];
        for &(t, i) in &steps {
            held[i] += 1;
            assert!(flight[i].t_s <= t + 1e-12);
            assert!(i + 1 == flight.len() || flight[i + 1].t_s > t + 1e-12);
        }
        assert!(held[..60].iter().all(|&n| n == 8 || n == 9), "{held:?}");
        assert!(StepTimes::new(&[], 0.002).next().is_none());
    }
}

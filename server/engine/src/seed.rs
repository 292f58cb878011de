//! Where the base is before the first command (issue 14 item 1): the limiter is seeded from
//! the driver's measured lengths, with the velocity estimated from successive feedback
//! packets, never from an assumed park pose.
//!
//! The engine sends nothing until [`FeedbackSeed::observe`] has a seed: at least
//! [`SEED_MIN_SAMPLES`] distinct, finite, in-range feedback packets whose arrival times span
//! at least [`SEED_MIN_SPAN_NS`], the newest fresh. The velocity is the least-squares slope
//! of each leg's length over the packets' arrival times in the last [`SEED_WINDOW_NS`] (a
//! line fit, not a two-point difference: the noise of one packet and the jitter of one
//! arrival time are averaged out); the position is that line at the tick's own time, so a
//! leg still moving (the driver following the last command of a daemon that died) is
//! seeded where it is *and* at the speed it has — seeding a moving leg at rest would itself
//! be a step. The same happens whenever feedback comes back after a loss.
//!
//! Pure: fixed-size ring, no allocation, no clock (times are the caller's `now_ns` and the
//! packets' arrival times).

use crate::messages::FeedbackInput;

/// Feedback packets needed for a seed.
pub const SEED_MIN_SAMPLES: usize = 3;
/// Their arrival times span at least this much, ns (6 ms: four packets of a 500 Hz driver).
pub const SEED_MIN_SPAN_NS: u64 = 6_000_000;
/// Packets older than this before the newest are left out of the fit, ns (or older than
/// [`SEED_MIN_SAMPLES`] + 1 engine ticks on a slow engine, which sees one packet a tick).
pub const SEED_WINDOW_NS: u64 = 40_000_000;
/// Packets kept for the fit.
const RING: usize = 16;

/// A seed: where each leg is now and how fast it moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Seed {
    /// Measured lengths extrapolated to the tick's time, m.
    pub lengths_m: [f64; 6],
    /// Least-squares velocity of each leg, m/s.
    pub velocities_mps: [f64; 6],
    /// Packets used.
    pub samples: usize,
}

/// The estimator: the recent valid feedback packets.
#[derive(Debug, Clone, Copy)]
pub struct FeedbackSeed {
    ring: [(u64, [f64; 6]); RING],
    len: usize,
    next: usize,
    last_count: u64,
    range_m: (f64, f64),
    window_ns: u64,
}

impl FeedbackSeed {
    /// An empty estimator accepting measured lengths inside `range_m`, for an engine
    /// ticking every `tick_ns`.
    pub fn new(range_m: (f64, f64), tick_ns: u64) -> FeedbackSeed {
        FeedbackSeed {
            ring: [(0, [0.0; 6]); RING],
            len: 0,
            next: 0,
            last_count: 0,
            range_m,
            window_ns: SEED_WINDOW_NS.max(tick_ns.saturating_mul(SEED_MIN_SAMPLES as u64 + 1)),
        }
    }

    /// Forget every packet (after a seed, or when feedback was lost).
    pub fn clear(&mut self) {
        self.len = 0;
    }

    /// Take the newest feedback (if it is a new packet) and return a seed once the packets
    /// suffice; `timeout_ns` is the feedback timeout (the newest packet must be younger).
    /// An invalid packet (non-finite or outside the range) empties the estimator: the seed
    /// only ever comes from an unbroken run of valid packets.
    pub fn observe(
        &mut self,
        fb: Option<&FeedbackInput>,
        now_ns: u64,
        timeout_ns: u64,
    ) -> Option<Seed> {
        let fb = fb?;
        if fb.count != self.last_count {
            self.last_count = fb.count;
            let (lo, hi) = self.range_m;
            if fb
                .lengths_m
                .iter()
                .all(|l| l.is_finite() && (lo..=hi).contains(l))
            {
                self.ring[self.next] = (fb.arrival_ns, fb.lengths_m);
                self.next = (self.next + 1) % RING;
                self.len = (self.len + 1).min(RING);
            } else {
                self.clear();
            }
        }
        if now_ns.saturating_sub(fb.arrival_ns) > timeout_ns {
            return None;
        }
        self.fit(now_ns)
    }

    /// Take note of the newest feedback's count without keeping the packet or fitting: for
    /// an engine that is live, whose seed would not be read. Exact: the engine empties the
    /// estimator ([`FeedbackSeed::clear`]) whenever it stops being live, before the next
    /// [`FeedbackSeed::observe`] reads it, so the packets it would have kept meanwhile are
    /// never used; only the count carries over (a packet already seen is not taken again).
    pub fn note(&mut self, fb: Option<&FeedbackInput>) {
        if let Some(fb) = fb {
            self.last_count = fb.count;
        }
    }

    /// The packets of the window, newest first.
    fn recent(&self) -> impl Iterator<Item = &(u64, [f64; 6])> {
        let newest = (self.next + RING - 1) % RING;
        let t_newest = self.ring[newest].0;
        let window = self.window_ns;
        (0..self.len)
            .map(move |k| &self.ring[(newest + RING - k) % RING])
            .take_while(move |(t, _)| t_newest.saturating_sub(*t) <= window)
    }

    /// The least-squares line of each leg over the window, evaluated at `now_ns`.
    fn fit(&self, now_ns: u64) -> Option<Seed> {
        if self.len < SEED_MIN_SAMPLES {
            return None;
        }
        let newest = self.ring[(self.next + RING - 1) % RING].0;
        // Times relative to the newest packet, s (small numbers: no loss of precision).
        let rel = |t: u64| -((newest.saturating_sub(t)) as f64) / 1e9;
        let (mut n, mut st, mut oldest) = (0usize, 0.0, 0.0f64);
        for (t, _) in self.recent() {
            n += 1;
            st += rel(*t);
            oldest = oldest.min(rel(*t));
        }
        if n < SEED_MIN_SAMPLES || -oldest < SEED_MIN_SPAN_NS as f64 / 1e9 {
            return None;
        }
        let t_mean = st / n as f64;
        let mut stt = 0.0;
        let mut stl = [0.0; 6];
        let mut mean = [0.0; 6];
        for (t, l) in self.recent() {
            let dt = rel(*t) - t_mean;
            stt += dt * dt;
            for i in 0..6 {
                stl[i] += dt * l[i];
                mean[i] += l[i] / n as f64;
            }
        }
        // The span check above makes stt > 0.
        let velocities_mps: [f64; 6] = std::array::from_fn(|i| stl[i] / stt);
        let t_now = now_ns.saturating_sub(newest) as f64 / 1e9;
        let lengths_m = std::array::from_fn(|i| mean[i] + velocities_mps[i] * (t_now - t_mean));
        let ok = velocities_mps
            .iter()
            .chain(lengths_m.iter())
            .all(|x: &f64| x.is_finite());
        ok.then_some(Seed {
            lengths_m,
            velocities_mps,
            samples: n,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const RANGE: (f64, f64) = (2.6, 4.2);
    const TIMEOUT: u64 = 200_000_000;

    fn packet(count: u64, t_ns: u64, l: f64) -> FeedbackInput {
        FeedbackInput {
            lengths_m: [l; 6],
            fault_bits: 0,
            arrival_ns: t_ns,
            count,
        }
    }

    #[test]
    fn no_seed_before_enough_packets_over_enough_time() {
        let mut s = FeedbackSeed::new(RANGE, 2_000_000);
        assert_eq!(s.observe(None, 0, TIMEOUT), None);
        for k in 0..3u64 {
            let fb = packet(k + 1, 1_000_000_000 + k * 2_000_000, 3.0);
            assert_eq!(s.observe(Some(&fb), fb.arrival_ns, TIMEOUT), None, "{k}");
        }
        let fb = packet(4, 1_006_000_000, 3.0);
        let seed = s.observe(Some(&fb), fb.arrival_ns, TIMEOUT).unwrap();
        assert_eq!(seed.samples, 4);
        assert!(seed.velocities_mps.iter().all(|v| v.abs() < 1e-9));
        // The same packet again is not a new sample; stale, there is no seed.
        assert_eq!(
            s.observe(Some(&fb), fb.arrival_ns + TIMEOUT + 1, TIMEOUT),
            None
        );
    }

    #[test]
    fn an_invalid_packet_starts_the_run_again() {
        let mut s = FeedbackSeed::new(RANGE, 2_000_000);
        for k in 0..4u64 {
            let l = if k == 2 { f64::NAN } else { 3.0 };
            let fb = packet(k + 1, 1_000_000_000 + k * 2_000_000, l);
            assert_eq!(s.observe(Some(&fb), fb.arrival_ns, TIMEOUT), None);
        }
        let fb = packet(9, 1_009_000_000, 9.0);
        assert_eq!(s.observe(Some(&fb), fb.arrival_ns, TIMEOUT), None);
    }

    #[test]
    fn a_slow_engine_seeds_from_one_packet_a_tick() {
        // 30 Hz: the engine sees one packet every 33 ms.
        let mut s = FeedbackSeed::new(RANGE, 33_333_333);
        let seeds: Vec<bool> = (0..3u64)
            .map(|k| {
                let fb = packet(k + 1, 1_000_000_000 + k * 33_333_333, 3.0);
                s.observe(Some(&fb), fb.arrival_ns, TIMEOUT).is_some()
            })
            .collect();
        assert_eq!(seeds, [false, false, true]);
    }

    proptest! {
        /// A leg moving at constant speed with bounded noise on its lengths and jitter on
        /// the arrival times is seeded near its true position and speed.
        #[test]
        fn a_moving_leg_is_seeded_where_it_is_at_its_speed(
            v in -0.61f64..0.61,
            l0 in 2.8f64..3.9,
            noise in proptest::collection::vec(-1e-4f64..1e-4, 20),
            jitter in proptest::collection::vec(0u64..200_000, 20),
        ) {
            let mut s = FeedbackSeed::new(RANGE, 2_000_000);
            let mut seed = None;
            let mut k = 0;
            let mut now = 0;
            while seed.is_none() {
                let t = 1_000_000_000 + k as u64 * 2_000_000;
                // The packet was measured at t, read a little later.
                let fb = packet(k as u64 + 1, t + jitter[k], l0 + v * (t as f64 / 1e9 - 1.0) + noise[k]);
                now = t + 2_000_000;
                seed = s.observe(Some(&fb), now, TIMEOUT);
                k += 1;
                prop_assert!(k < 20);
            }
            let seed = seed.unwrap();
            let truth = l0 + v * (now as f64 / 1e9 - 1.0);
            // 0.1 mm noise and 0.2 ms jitter over a 6 ms span.
            prop_assert!((seed.velocities_mps[0] - v).abs() < 0.06, "{:?} vs {v}", seed);
            prop_assert!((seed.lengths_m[0] - truth).abs() < 5e-4, "{:?} vs {truth}", seed);
        }
    }
}

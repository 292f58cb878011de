//! The following-error threshold of each leg, velocity-aware (issue 14 item 14).
//!
//! A servo tracking a ramp lags it by `v · T_lag` (the velocity error constant of a type-1
//! loop, plus the transport delay): the simulated base's servo (5 Hz, ζ 0.7, 1/32 s delay)
//! has `2ζ/ω_n + delay ≈ 0.076 s`, 46 mm at 0.61 m/s, and 53 mm was measured with the
//! acceleration transients — above a fixed 50 mm threshold, so a stream that saturates the
//! limiter faulted a healthy base. The threshold is therefore
//!
//! ```text
//! e_max,i = following_error_m + following_lag_s · |v|_i,
//! ```
//!
//! `|v|_i` the leg's *commanded* speed, held as it falls with the time constant
//! `following_lag_s` (the servo's error decays after a stop at about that rate, so a hard
//! stop does not leave the lag above a threshold that already shrank).
//!
//! Why this and not a comparison with a servo-delayed command: the delayed command needs a
//! model of the driver's servo (order, bandwidth, damping, delay) that the daemon does not
//! know for real hardware and that is wrong the moment the servo saturates; the velocity
//! bound needs one number, measurable on any base (the lag at a known speed), and a leg that
//! stops following still faults: frozen while its command moves at `v`, its error grows at
//! `v` and passes `e_max` within `(e_max − v·T_lag)/v` plus `following_error_ms`; frozen at
//! rest, the threshold is the plain `following_error_m`.

/// The per-leg thresholds, updated each tick from the commanded velocities.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FollowingBound {
    base_m: f64,
    lag_s: f64,
    /// Per-tick decay factor of the held speed, `exp(−dt/lag)` (0 for no lag).
    decay: f64,
    held_mps: [f64; 6],
}

impl FollowingBound {
    /// `base_m` = `safety.following_error_m`, `lag_s` = `safety.following_lag_s`, on a step
    /// of `dt_s`.
    pub fn new(base_m: f64, lag_s: f64, dt_s: f64) -> FollowingBound {
        let decay = if lag_s > 0.0 && dt_s > 0.0 {
            (-dt_s / lag_s).exp()
        } else {
            0.0
        };
        FollowingBound {
            base_m,
            lag_s: lag_s.max(0.0),
            decay: if decay.is_finite() { decay } else { 0.0 },
            held_mps: [0.0; 6],
        }
    }

    /// Take the velocities of the command the driver follows; the thresholds, m.
    pub fn update(&mut self, velocities_mps: &[f64; 6]) -> [f64; 6] {
        for (held, v) in self.held_mps.iter_mut().zip(velocities_mps.iter()) {
            let v = if v.is_finite() { v.abs() } else { 0.0 };
            *held = v.max(*held * self.decay);
        }
        self.thresholds()
    }

    /// The thresholds now, m.
    pub fn thresholds(&self) -> [f64; 6] {
        self.held_mps.map(|v| self.base_m + self.lag_s * v)
    }

    /// Forget the held speeds (the base at rest).
    pub fn reset(&mut self) {
        self.held_mps = [0.0; 6];
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_threshold_grows_with_the_speed_and_falls_with_the_lag_time_constant() {
        let mut b = FollowingBound::new(0.05, 0.1, 0.002);
        assert_eq!(b.thresholds(), [0.05; 6]);
        let t = b.update(&[0.61, -0.61, 0.0, 0.3, f64::NAN, 0.0]);
        assert!((t[0] - 0.111).abs() < 1e-12);
        assert!((t[1] - 0.111).abs() < 1e-12);
        assert_eq!(t[2], 0.05);
        assert!((t[3] - 0.08).abs() < 1e-12);
        assert_eq!(t[4], 0.05);
        // A hard stop: after one lag time constant the held part is down to 1/e.
        let mut t = t;
        for _ in 0..50 {
            t = b.update(&[0.0; 6]);
        }
        assert!((t[0] - (0.05 + 0.061 / std::f64::consts::E)).abs() < 1e-9);
        let fixed = FollowingBound::new(0.05, 0.0, 0.002).update(&[0.61; 6]);
        assert_eq!(fixed, [0.05; 6]);
    }
}

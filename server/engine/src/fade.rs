//! The cue fade: the gain in `[0, 1]` of the washout's cue.
//!
//! It fades in when the base becomes engaged and when host packets return after a loss (or
//! a host event), and fades out when the host-loss watchdog fires (no valid packet for
//! `timeout`) or a host event is detected, so the base drifts smoothly to neutral instead of
//! freezing on the last cue. Where the engine applies it (`crate::engine`, `Engine::washout`):
//! a fade-in scales the washout's input around level flight (begun in the hold mode, its
//! pose around neutral); a fade-out is the engine's coast to neutral, which sets the ramp
//! ([`CueFade::set_ramp`]). Fading in, the ramp variable moves linearly at `1/fade_ticks` per
//! tick and the gain is its minimum-jerk image, so the gain starts and stops with zero slope.

use crate::supervisor::min_jerk;

/// The fade state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CueFade {
    ramp: f64,
    step: f64,
}

impl CueFade {
    /// A fade at zero that takes `fade_ticks` ticks (≥ 1) each way.
    pub fn new(fade_ticks: u64) -> CueFade {
        CueFade {
            ramp: 0.0,
            step: 1.0 / fade_ticks.max(1) as f64,
        }
    }

    /// One tick: move towards 1 when `up`, towards 0 otherwise; returns the gain.
    pub fn step(&mut self, up: bool) -> f64 {
        self.ramp = if up {
            (self.ramp + self.step).min(1.0)
        } else {
            (self.ramp - self.step).max(0.0)
        };
        self.gain()
    }

    /// The current gain.
    pub fn gain(&self) -> f64 {
        min_jerk(self.ramp)
    }

    /// Whether the gain is exactly zero (the cue has no effect).
    pub fn is_zero(&self) -> bool {
        self.ramp == 0.0
    }

    /// Back to zero at once (only while the cue is not in use).
    pub fn reset(&mut self) {
        self.ramp = 0.0;
    }

    /// The ramp variable (the gain is its minimum-jerk image).
    pub fn ramp(&self) -> f64 {
        self.ramp
    }

    /// The ramp variable set from outside, clamped into `[0, 1]`: a fade-out whose length
    /// the engine sets (`crate::engine`, the coast to neutral).
    pub fn set_ramp(&mut self, ramp: f64) {
        self.ramp = ramp.clamp(0.0, 1.0);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn fades_in_and_out_over_the_set_ticks() {
        let mut f = CueFade::new(100);
        assert_eq!(f.gain(), 0.0);
        let mut prev = 0.0;
        for k in 1..=100 {
            let g = f.step(true);
            assert!(g >= prev);
            // No step: the biggest per-tick change of the min-jerk image is 1.875/100.
            assert!(g - prev <= 1.875 / 100.0 + 1e-12, "tick {k}");
            prev = g;
        }
        assert!((prev - 1.0).abs() < 1e-12);
        assert_eq!(f.step(true), 1.0);
        for _ in 0..50 {
            f.step(false);
        }
        assert!((f.gain() - 0.5).abs() < 1e-9);
        for _ in 0..50 {
            f.step(false);
        }
        assert!(f.is_zero());
    }
}

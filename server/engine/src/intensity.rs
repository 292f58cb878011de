//! The master intensity (issue 12 item 4): one factor in `[0, 1]` on the whole motion,
//! `ctl intensity 0.6`, settable while engaged and blended over [`BLEND_S`].
//!
//! Where it acts: on the aircraft's cue input, before the washout — the specific force's
//! deviation from the 1 g level-flight state `(0, 0, −g)`, the body rates and the rate
//! derivatives are scaled; the attitude (monitoring, trim) is not. So every limit the washout
//! holds (Table I, the tilt-rate limit, the feasibility stage's leg envelope) still holds
//! at any intensity, and the washout stays linear in its input where no limit acts: the felt
//! cue scales with it. Scaling the pose around neutral after the washout (as the host-loss
//! fade does) would scale the tilt, whose rate the tilt-rate limit bounds only before the
//! scaling, and would mix the felt 1 g into the cue (a scaled tilt is not a scaled specific
//! force).
//!
//! The blend: from the value at the command to the target along the minimum-jerk profile
//! `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵` (zero slope and curvature at both ends), so the blend itself
//! adds no step in the input's value, rate or acceleration; a new target during a blend
//! starts a new blend from the current value. Pure, ticks instead of a clock.

use motiond_core::AircraftState;

use crate::supervisor::min_jerk;

/// Duration of an intensity blend, s.
pub const BLEND_S: f64 = 1.0;

/// Why an intensity is refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("intensity {0} is outside [0, 1]")]
pub struct BadIntensity(pub f64);

/// The master intensity and its blend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Intensity {
    from: f64,
    target: f64,
    current: f64,
    done_ticks: u64,
    blend_ticks: u64,
}

impl Intensity {
    /// Full intensity, blends of `blend_ticks` (≥ 1).
    pub fn new(blend_ticks: u64) -> Intensity {
        Intensity {
            from: 1.0,
            target: 1.0,
            current: 1.0,
            done_ticks: 0,
            blend_ticks: blend_ticks.max(1),
        }
    }

    /// Blend to `target` (finite, within `[0, 1]`) from the current value.
    pub fn set(&mut self, target: f64) -> Result<(), BadIntensity> {
        if !(target.is_finite() && (0.0..=1.0).contains(&target)) {
            return Err(BadIntensity(target));
        }
        self.from = self.current;
        self.target = target;
        self.done_ticks = 0;
        Ok(())
    }

    /// One tick of the blend; the current value.
    pub fn step(&mut self) -> f64 {
        if self.current != self.target {
            self.done_ticks = (self.done_ticks + 1).min(self.blend_ticks);
            let s = min_jerk(self.done_ticks as f64 / self.blend_ticks as f64);
            self.current = if self.done_ticks >= self.blend_ticks {
                self.target
            } else {
                self.from + (self.target - self.from) * s
            };
        }
        self.current
    }

    /// The value in use.
    pub fn current(&self) -> f64 {
        self.current
    }

    /// The value blended to.
    pub fn target(&self) -> f64 {
        self.target
    }

    /// `s` scaled around the 1 g level-flight state: `f → f₀ + k (f − f₀)` with
    /// `f₀ = (0, 0, −g)`, `ω → k ω`, `ω̇ → k ω̇`; the attitude unchanged.
    pub fn apply(&self, s: &AircraftState) -> AircraftState {
        scale_about_level(s, self.current)
    }
}

/// `s` scaled by `k` around the 1 g level-flight state (see [`Intensity::apply`]); `s` itself,
/// bit for bit, at `k = 1`. The intensity's scaling, and the cue fade's on a fade-in from a
/// washout at rest (`crate::engine`).
pub fn scale_about_level(s: &AircraftState, k: f64) -> AircraftState {
    if k == 1.0 {
        return *s;
    }
    let level = AircraftState::level().specific_force_mps2;
    let mut out = *s;
    out.specific_force_mps2 = level + (s.specific_force_mps2 - level) * k;
    out.rates_radps = s.rates_radps * k;
    out.rate_derivs_radps2 = s.rate_derivs_radps2.map(|d| d * k);
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use motiond_core::G;

    #[test]
    fn blends_over_the_set_ticks_without_a_step() {
        let mut k = Intensity::new(500);
        assert_eq!(k.step(), 1.0);
        k.set(0.6).unwrap();
        assert_eq!((k.target(), k.current()), (0.6, 1.0));
        let mut prev = 1.0;
        let mut max_step = 0.0f64;
        for _ in 0..499 {
            let v = k.step();
            assert!(v <= prev && v > 0.6);
            max_step = max_step.max(prev - v);
            prev = v;
        }
        // Peak slope of the minimum-jerk blend: 1.875 · 0.4 / 500 per tick.
        assert!(max_step <= 1.875 * 0.4 / 500.0 + 1e-12, "{max_step}");
        assert_eq!(k.step(), 0.6);
        assert_eq!(k.step(), 0.6);
        // Halfway: the value at the middle of the profile.
        k.set(0.0).unwrap();
        for _ in 0..250 {
            k.step();
        }
        assert!((k.current() - 0.3).abs() < 1e-9, "{}", k.current());
        // A new target mid-blend starts from the current value (no jump).
        k.set(1.0).unwrap();
        let before = k.current();
        assert!((k.step() - before).abs() < 1e-5);
    }

    #[test]
    fn refuses_values_outside_the_unit_range() {
        let mut k = Intensity::new(10);
        for bad in [-0.01, 1.01, f64::NAN, f64::INFINITY] {
            assert!(k.set(bad).is_err(), "{bad}");
        }
        assert_eq!(k.target(), 1.0);
        assert!(k.set(0.0).is_ok() && k.set(1.0).is_ok());
    }

    #[test]
    fn scales_the_input_around_level_flight() {
        let mut k = Intensity::new(1);
        let mut s = AircraftState::level();
        s.specific_force_mps2.x = 2.0;
        s.specific_force_mps2.z = -G - 3.0;
        s.rates_radps.y = 0.1;
        let mut att = s.rates_radps;
        att.x = 0.2;
        att.z = 0.3;
        s.attitude_rad = Some(att);
        assert_eq!(k.apply(&s), s);
        k.set(0.5).unwrap();
        k.step();
        let out = k.apply(&s);
        assert!((out.specific_force_mps2.x - 1.0).abs() < 1e-12);
        assert!((out.specific_force_mps2.z - (-G - 1.5)).abs() < 1e-12);
        assert!((out.rates_radps.y - 0.05).abs() < 1e-12);
        assert_eq!(out.attitude_rad, s.attitude_rad);
        k.set(0.0).unwrap();
        k.step();
        assert_eq!(
            k.apply(&s).specific_force_mps2,
            AircraftState::level().specific_force_mps2
        );
    }
}

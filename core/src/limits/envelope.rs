//! The actuator envelope: what one commanded step of one leg may do.
//!
//! Not in the seed, which limits each degree of freedom (Table I) and leaves the legs to the
//! hardware. This is the one definition of the leg limits, shared by the washout's final
//! feasibility stage ([`crate::washout::feasibility`]) and the daemon's output limiter, so the
//! pipeline's output always satisfies the limiter's own envelope on the same step:
//!
//! - the length stays inside `[lo, hi]` (the stroke `[l_min, l_max]` shrunk by a margin);
//! - the velocity `v = Δl/dt` stays inside `±v_max` (Table I: 0.61 m/s);
//! - the acceleration `Δv/dt` stays inside `±a_max` (Table I: 0.6 g);
//! - braking-aware: after the step the leg can still stop before a bound with `a_max`,
//!   `l' + v'²/(2 a_max) ≤ hi` (and the mirror image at `lo`).
//!
//! With `l' = l + v'·dt` all four are one window on the next velocity `v'`, returned by
//! [`LegEnvelope::velocity_window`]. The window is never empty while the state satisfies the
//! braking condition: `v' = v − a_max·dt` (towards rest) always lies inside it.

/// The limits of one leg at the pipeline's fixed step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LegEnvelope {
    /// Lowest allowed length, m (`l_min + margin`).
    pub lo_m: f64,
    /// Highest allowed length, m (`l_max − margin`).
    pub hi_m: f64,
    /// Velocity limit, m/s (> 0).
    pub velocity_limit_mps: f64,
    /// Acceleration limit, m/s² (> 0).
    pub accel_limit_mps2: f64,
    /// Fixed step, s (> 0).
    pub dt_s: f64,
}

/// Default margin inside the stroke, m (the daemon's `safety.length_margin_m` default).
pub const DEFAULT_LENGTH_MARGIN_M: f64 = 0.01;

/// Slack allowed on the acceleration and velocity checks of [`LegEnvelope::admits`], for the
/// rounding of `(l' − l)/dt` (relative).
const CHECK_SLACK: f64 = 1e-9;

impl LegEnvelope {
    /// Whether the envelope is usable: finite, positive limits, a non-empty range.
    pub fn is_valid(&self) -> bool {
        [
            self.lo_m,
            self.hi_m,
            self.velocity_limit_mps,
            self.accel_limit_mps2,
            self.dt_s,
        ]
        .iter()
        .all(|v| v.is_finite())
            && self.hi_m > self.lo_m
            && self.velocity_limit_mps > 0.0
            && self.accel_limit_mps2 > 0.0
            && self.dt_s > 0.0
    }

    /// The window `[v_lo, v_hi]` of next velocities allowed from the state `(l, v)`. Empty
    /// (`v_lo > v_hi`) only for a state that already violates the braking condition.
    #[inline]
    pub fn velocity_window(&self, l: f64, v: f64) -> (f64, f64) {
        self.velocity_window_clear_of(l, v, f64::INFINITY)
    }

    /// A distance to a bound (m) from which the braking speed allows at least the velocity
    /// limit: `stopping_speed(d) ≥ velocity_limit` for every `d ≥` it, as computed, since
    /// every operation of [`stopping_speed`] is correctly rounded and so non-decreasing in
    /// `d` (for a positive acceleration and step); the value is checked, not assumed
    /// (infinite, i.e. never used, when the check fails). Farther than this from a bound,
    /// `min(…, v_max, stopping_speed)` is `min(…, v_max)` bit for bit: the square root can
    /// be skipped ([`LegEnvelope::velocity_window_clear_of`]).
    pub fn free_distance(&self) -> f64 {
        let (a, dt, vmax) = (self.accel_limit_mps2, self.dt_s, self.velocity_limit_mps);
        // The exact distance `v·dt + v²/(2a)`, with room for rounding.
        let d = (vmax * dt + vmax * vmax / (2.0 * a)) * (1.0 + 1e-9);
        if a > 0.0 && dt > 0.0 && d.is_finite() && stopping_speed(d, a, dt) >= vmax {
            d
        } else {
            f64::INFINITY
        }
    }

    /// The braking speed towards a bound `distance_m` away, or `v_max` when the distance is
    /// at least `free_m` ([`LegEnvelope::free_distance`]; exact wherever it is used under a
    /// `min(v_max)`).
    #[inline]
    pub fn braking_speed(&self, distance_m: f64, free_m: f64) -> f64 {
        if distance_m >= free_m {
            self.velocity_limit_mps
        } else {
            stopping_speed(distance_m, self.accel_limit_mps2, self.dt_s)
        }
    }

    /// [`LegEnvelope::velocity_window`] given `free_m` of [`LegEnvelope::free_distance`]
    /// (or infinity), bit for bit the same window.
    #[inline]
    pub fn velocity_window_clear_of(&self, l: f64, v: f64, free_m: f64) -> (f64, f64) {
        let (a, dt, vmax) = (self.accel_limit_mps2, self.dt_s, self.velocity_limit_mps);
        let up = self.braking_speed(self.hi_m - l, free_m);
        let down = self.braking_speed(l - self.lo_m, free_m);
        let lo = (v - a * dt).max(-vmax).max(-down);
        let hi = (v + a * dt).min(vmax).min(up);
        (lo, hi)
    }

    /// The part of [`velocity_window`](Self::velocity_window) that the position `l` sets
    /// (velocity limit and braking distance to either end), without the acceleration
    /// window around the current velocity.
    #[inline]
    pub fn position_window(&self, l: f64) -> (f64, f64) {
        let (a, dt, vmax) = (self.accel_limit_mps2, self.dt_s, self.velocity_limit_mps);
        let up = stopping_speed(self.hi_m - l, a, dt);
        let down = stopping_speed(l - self.lo_m, a, dt);
        (-(vmax.min(down)), vmax.min(up))
    }

    /// Whether the step from `(l, v)` to the length `l_next` stays inside the envelope
    /// (with a relative slack of 1e-9 for rounding).
    #[inline]
    pub fn admits(&self, l: f64, v: f64, l_next: f64) -> bool {
        self.admits_clear_of(l, v, l_next, f64::INFINITY)
    }

    /// [`LegEnvelope::admits`] given `free_m` of [`LegEnvelope::free_distance`] (or
    /// infinity), the same answer.
    #[inline]
    pub fn admits_clear_of(&self, l: f64, v: f64, l_next: f64, free_m: f64) -> bool {
        let (lo, hi) = self.velocity_window_clear_of(l, v, free_m);
        let v_next = (l_next - l) / self.dt_s;
        let slack = CHECK_SLACK * (1.0 + v.abs() + v_next.abs());
        v_next.is_finite()
            && v_next >= lo - slack
            && v_next <= hi + slack
            && l_next >= self.lo_m - CHECK_SLACK
            && l_next <= self.hi_m + CHECK_SLACK
    }
}

/// Highest speed towards a bound `distance_m` away from which one step of `dt_s` at that
/// speed followed by full braking at `accel_mps2` still stops at or before the bound: the
/// positive root of `v·dt + v²/(2a) = d`. Zero for `d ≤ 0`.
#[inline]
pub fn stopping_speed(distance_m: f64, accel_mps2: f64, dt_s: f64) -> f64 {
    if distance_m > 0.0 {
        accel_mps2 * (-dt_s + (dt_s * dt_s + 2.0 * distance_m / accel_mps2).sqrt())
    } else {
        0.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn env() -> LegEnvelope {
        LegEnvelope {
            lo_m: 2.6262,
            hi_m: 4.1302,
            velocity_limit_mps: 0.61,
            accel_limit_mps2: 0.6 * crate::G,
            dt_s: 0.002,
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(64))]
        /// The braking speed skipped beyond the free distance changes no bit of the window
        /// or of the admission, anywhere in (and around) the stroke, at any speed and rate.
        #[test]
        fn the_free_distance_changes_no_bit(
            states in proptest::collection::vec(
                (2.5f64..4.3, -1.0f64..1.0, 2.5f64..4.3), 1..200,
            ),
            rate_hz in proptest::prop_oneof![
                proptest::strategy::Just(30.0f64),
                proptest::strategy::Just(500.0),
                proptest::strategy::Just(2000.0),
            ],
        ) {
            let e = LegEnvelope { dt_s: 1.0 / rate_hz, ..env() };
            let free = e.free_distance();
            // v·dt + v²/(2a) for 0.61 m/s at 0.6 g: 31.6 mm plus 0.3 … 20 mm.
            proptest::prop_assert!(free > 0.0316 && free < 0.053, "{}", free);
            for (l, v, l_next) in states {
                let (a, b) = (e.velocity_window_clear_of(l, v, free), e.velocity_window(l, v));
                proptest::prop_assert_eq!(a.0.to_bits(), b.0.to_bits());
                proptest::prop_assert_eq!(a.1.to_bits(), b.1.to_bits());
                proptest::prop_assert_eq!(
                    e.admits_clear_of(l, v, l_next, free),
                    e.admits(l, v, l_next)
                );
            }
        }
    }

    #[test]
    fn the_window_holds_rest_and_excludes_a_velocity_step() {
        let e = env();
        let (lo, hi) = e.velocity_window(3.3, 0.0);
        assert!(lo < 0.0 && hi > 0.0);
        assert!((hi - e.accel_limit_mps2 * e.dt_s).abs() < 1e-12);
        assert!(e.admits(3.3, 0.0, 3.3));
        assert!(!e.admits(3.3, 0.0, 3.3 + 0.61 * e.dt_s));
    }

    #[test]
    fn full_braking_is_always_inside_the_window_near_a_bound() {
        let e = env();
        // Moving up at the limit from where it can just stop.
        let v = 0.61;
        let l = e.hi_m - v * v / (2.0 * e.accel_limit_mps2) - 1e-9;
        let (lo, hi) = e.velocity_window(l, v);
        let brake = v - e.accel_limit_mps2 * e.dt_s;
        assert!(lo <= brake && brake <= hi, "[{lo}, {hi}] {brake}");
        // Braking all the way down never leaves the stroke.
        let (mut l, mut v) = (l, v);
        for _ in 0..200 {
            let (_, hi) = e.velocity_window(l, v);
            let v_new = hi.min(v);
            assert!(e.admits(l, v, l + v_new * e.dt_s));
            l += v_new * e.dt_s;
            v = v_new;
        }
        assert!(l <= e.hi_m);
        assert!(v.abs() < 1e-9);
    }

    #[test]
    fn stopping_speed_is_zero_at_and_past_the_bound() {
        assert_eq!(stopping_speed(0.0, 5.0, 0.002), 0.0);
        assert_eq!(stopping_speed(-1.0, 5.0, 0.002), 0.0);
        let v = stopping_speed(0.1, 5.0, 0.002);
        assert!((v * 0.002 + v * v / 10.0 - 0.1).abs() < 1e-12);
    }
}

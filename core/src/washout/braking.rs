//! Figure 4 block "braking" of the translational channels (seed, washout section and
//! Appendix A), with the integration of the translational commands.
//!
//! # The seed's law
//! Per axis, for the positive side (the negative side mirrors it):
//! - acceleration commands beyond the limit `ẍ_l` are limited to it;
//! - position–velocity boundary `ẋ_l = √(2 ẍ_l (x_l − x_d))`, capped at `V_ℓ`
//!   (`min(computed, V_ℓ)`, seed-notes.md, correction 9: Table V's 0.3048 m/s);
//! - when the commanded velocity exceeds the boundary, `ẍ_b = ẍ_d − C_1 (ẋ_d − ẋ_l)`; at the
//!   position limit (`x_d = x_l`, `ẋ_l = 0`) this is `ẍ_b = ẍ_d − C_1 ẋ_d`.
//!
//! # Decisions (seed-notes.md, open choices)
//! - **`x_LF, y_LF, z_LF`**: divisors of the predicted limits. The seed's (soft) braking law
//!   works against `x_l = x_l,pred / x_LF` (2.5, 2.5, 3.0 in Table V); a prediction already
//!   on the far side of neutral is used unscaled (never looser than the prediction). The
//!   margin between `x_l` and the prediction absorbs the soft law's overshoot (about
//!   `ẋ_d / C`, 15 cm at V_ℓ and C = 2/s), the optimism of a prediction that watches only the
//!   longest and the shortest leg with the other five degrees of freedom held, and servo
//!   overshoot. `LF = 1` brakes at the prediction itself. The only safe reading of a "scale
//!   factor on position limits" ≥ 1 is a margin.
//! - **Exact braking form** (positive side; the negative side mirrors it):
//!   1. `v_l = min(√(2 ẍ_l · max(x_l − x_d, 0)), V_ℓ)`;
//!   2. beyond the limit (`x_d ≥ x_l`, moving out): `ẍ_b = min(ẍ_d, 0) − C ẋ_d`, i.e. the
//!      outward acceleration is dropped and the velocity nulled ("null both the acceleration
//!      and the velocity"); else if `ẋ_d > v_l`: `ẍ_b = ẍ_d − C (ẋ_d − v_l)` (the seed);
//!   3. `ẍ_b` limited to `±ẍ_l`;
//!   4. a hard, discrete-time guarantee against the **raw** prediction `x_p`: the velocity
//!      after the step is held in `[v_min, v_max]`, `v_max = −ẍ_l h + √(ẍ_l² h² + 2 ẍ_l
//!      (x_p − x_d))`, the largest velocity from which a semi-implicit Euler step still
//!      leaves the state under the full-deceleration boundary (`v'² + 2 ẍ_l h v' ≤
//!      2 ẍ_l (x_p − x_d)`), so the position never passes the prediction; also inside `±ẍ_l`
//!      of the current velocity and inside the hardware velocity limit `±V_hw` (Table I,
//!      0.61 m/s). These windows always intersect while the state is under the boundary and
//!      `ẍ_l h ≤ V_hw` (true for Table V from 30 Hz up). They do not when a rotation shrinks
//!      the prediction inside the current stopping distance (e.g. yaw towards 32°); then the
//!      acceleration limit wins (full braking towards the boundary) and the step is flagged
//!      `infeasible`: the prediction is a means, not a limit, and the pipeline's feasibility
//!      stage (`washout::feasibility`) keeps the legs inside their envelope exactly.
//! - The acceleration limit is `min(ẍ_l of Table V, Table I)`: Table V's z̈_l = 0.8 g
//!   exceeds Table I's 0.6 g, and the hardware limit wins.
//!
//! # Smooth braking (departure, opt-in; off in every preset)
//! The seed's soft law keeps all of `ẍ_d` while braking, so the velocity settles at
//! `ẋ_l + ẍ_d / C` above the boundary: a large demand (a take-off's tilt error, ≈ 2.4 m/s²
//! with C = 2/s) runs into the hardware velocity limit (the acceleration drops to 0 in a
//! step) and reaches the limit fast, where step 2 drops the outward demand at once (a step
//! of `−ẍ_d`: a felt jolt the wrong way). Two parameters make it continuous:
//! - `brake_band_mps = b > 0`: above the boundary the outward part of the demand fades out
//!   over a velocity band, `ẍ_b = ẍ_d⁻ + s·ẍ_d⁺ − C (ẋ_d − v_l)`, `s = max(0, 1 − (ẋ_d −
//!   v_l)/b)` (the positive side; mirrored). The law is continuous in the velocity and the
//!   velocity stays within `b` of the boundary. At the limit, where step 2 drops the rest,
//!   the step left is `s·ẍ_d⁺` instead of `ẍ_d`: `ẍ_d C b / (ẍ_d + C b)` once the velocity
//!   has settled in the band (0.1 m/s² for 2.4 m/s², C = 2/s, b = 0.05 m/s), 0.36 m/s² for a
//!   constant 3 m/s² push that reaches the limit before it settles (test), against 1.3 m/s²
//!   with the seed's law.
//! - `brake_boundary_accel_mps2 = a_b > 0`: the boundary `v_l = √(2 a_b (x_l − x_d))` with
//!   `min(a_b, ẍ_l)` in place of `ẍ_l`, so it bends down early and the approach decelerates
//!   at about `a_b` instead of braking at the last millimetres (with `ẍ_l` = 0.6 g the
//!   boundary leaves `V_ℓ` = 0.3 m/s only 8 mm before the limit).
//!
//! Both at 0 give the seed's law bit for bit. Steps 3 and 4 (the acceleration clamp and the
//! hard guarantee against the raw prediction) are unchanged, so the limits hold the same way.
//!
//! # Integration
//! Semi-implicit (symplectic) Euler at the fixed step `h`: `ẋ += h ẍ_b; x += h ẋ`. Stable for
//! `C h ≤ 0.5` and `ω h ≤ 0.5` of the washout (checked by `WashoutParams::validate_for_rate`).

/// One translational axis: the desired position and velocity.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AxisState {
    /// `x_d`, m.
    pub position: f64,
    /// `ẋ_d`, m/s.
    pub velocity: f64,
}

/// Braking parameters of one axis.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BrakeAxis {
    /// `ẍ_l`, m/s² (already the minimum of Table V and Table I).
    pub accel_limit: f64,
    /// `C`, 1/s.
    pub gain: f64,
    /// `V_ℓ`, the cap of the computed boundary velocity, m/s.
    pub boundary_velocity_cap: f64,
    /// Hardware velocity limit, m/s (Table I).
    pub hard_velocity_limit: f64,
    /// `x_LF`: the predicted limits are divided by it.
    pub limit_factor: f64,
    /// Smooth braking's velocity band `b`, m/s (0: the seed's law; see the module docs).
    pub band: f64,
    /// Smooth braking's boundary deceleration `a_b`, m/s² (0: the acceleration limit, the
    /// seed).
    pub boundary_accel: f64,
}

/// Distances from a limit beyond which a braking speed's square root cannot bind
/// ([`BrakeAxis::free_distances`]): there it is skipped, bit for bit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FreeDistances {
    /// From the soft limit: the boundary velocity is its cap `V_ℓ`.
    pub boundary_m: f64,
    /// From the raw prediction: the hard guarantee's velocity is at least the hardware limit.
    pub hard_m: f64,
}

impl BrakeAxis {
    /// The boundary's deceleration: `a_b` of smooth braking (at most `ẍ_l`), else `ẍ_l`.
    #[inline]
    fn boundary_decel(&self) -> f64 {
        if self.boundary_accel > 0.0 {
            self.boundary_accel.min(self.accel_limit)
        } else {
            self.accel_limit
        }
    }

    /// The distances of [`FreeDistances`] at the step `h`. Every operation of the boundary
    /// velocity and of `stoppable_velocity` is correctly rounded and so non-decreasing in
    /// the distance; each distance is checked to give at least its cap as computed
    /// (infinite, i.e. never used, when the check fails). Farther than it, `min(√…, cap)`
    /// is the cap bit for bit.
    pub fn free_distances(&self, h: f64) -> FreeDistances {
        let (a_b, cap) = (self.boundary_decel(), self.boundary_velocity_cap);
        let d = cap * cap / (2.0 * a_b) * (1.0 + 1e-9);
        let boundary_m = if d.is_finite() && (2.0 * a_b * d).sqrt() >= cap {
            d
        } else {
            f64::INFINITY
        };
        let (a_l, v_hw) = (self.accel_limit, self.hard_velocity_limit);
        let d = (v_hw * h + v_hw * v_hw / (2.0 * a_l)) * (1.0 + 1e-9);
        let hard_m = if d.is_finite() && stoppable_velocity(d, a_l, h) >= v_hw {
            d
        } else {
            f64::INFINITY
        };
        FreeDistances { boundary_m, hard_m }
    }
}

/// What braking did on one axis.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct AxisStep {
    /// The acceleration command after braking, `ẍ_b`, m/s².
    pub accel: f64,
    /// The (soft) limits the seed's law used, `[negative, positive]` = prediction / LF, m.
    pub limits: [f64; 2],
    /// Braking was active (seed boundary or limit exceeded, or the hard guarantee acted).
    pub braking: bool,
    /// The windows did not intersect; the acceleration and velocity limits were kept and
    /// the prediction may be passed.
    pub infeasible: bool,
}

/// The scaled limit on one side: `raw/LF`, but never looser than `raw`.
#[inline]
fn scaled(raw: f64, lf: f64, positive_side: bool) -> f64 {
    if positive_side {
        raw.min(raw / lf)
    } else {
        raw.max(raw / lf)
    }
}

/// Smooth braking: the demand `accel_d` with its outward part (sign of `outward`) faded over
/// the band `b` by how far the velocity is past the boundary (`excess ≥ 0`); unchanged when
/// `b = 0` (the seed) or when the demand points inward.
#[inline]
fn faded(accel_d: f64, outward: f64, excess: f64, b: f64) -> f64 {
    if b > 0.0 && accel_d * outward > 0.0 {
        accel_d * (1.0 - excess / b).max(0.0)
    } else {
        accel_d
    }
}

/// Largest velocity after one step from which the base can still stop within `gap ≥ 0`.
/// Never negative: at a gap of zero (or one below the rounding of `a²h²`) the root is `a·h`
/// only to its rounding, and `−a·h + √(a²h²)` came out at ±3e-17 m/s. A negative `v_max`
/// with a positive `v_min` (both gaps zero: the prediction at the position on both sides)
/// crossed the hard guarantee's bounds and made its clamp panic (property test
/// `from_rest_without_demand_nothing_is_braked_whatever_the_limits`).
#[inline]
fn stoppable_velocity(gap: f64, a: f64, h: f64) -> f64 {
    (-a * h + (a * a * h * h + 2.0 * a * gap.max(0.0)).sqrt()).max(0.0)
}

impl AxisState {
    /// Brake the unbraked command `accel_d` against the predicted limits `raw = [neg, pos]`
    /// (Appendix A at the current pose) and integrate one step of `h`.
    #[inline]
    pub fn brake_and_step(
        &mut self,
        accel_d: f64,
        raw: [f64; 2],
        p: &BrakeAxis,
        h: f64,
    ) -> AxisStep {
        self.brake_and_step_clear_of(accel_d, raw, p, &p.free_distances(h), h)
    }

    /// [`AxisState::brake_and_step`] given `free` of [`BrakeAxis::free_distances`] at `h`
    /// (computed once per pipeline): the same numbers bit for bit, without the square roots
    /// that cannot bind.
    #[inline]
    pub fn brake_and_step_clear_of(
        &mut self,
        accel_d: f64,
        raw: [f64; 2],
        p: &BrakeAxis,
        free: &FreeDistances,
        h: f64,
    ) -> AxisStep {
        let (x, v, a_l) = (self.position, self.velocity, p.accel_limit);
        let pos = scaled(raw[1], p.limit_factor, true);
        let neg = scaled(raw[0], p.limit_factor, false);
        // Seed: position–velocity boundary ẋ_l = √(2 ẍ_l (x_l − x_d)), capped at V_ℓ (smooth
        // braking: a gentler deceleration a_b in place of ẍ_l). Only read moving towards its
        // side (it is ≥ 0, so a velocity ≤ 0 never exceeds it): ±∞ otherwise.
        let a_b = p.boundary_decel();
        let boundary = |gap: f64| {
            if gap >= free.boundary_m {
                p.boundary_velocity_cap
            } else {
                (2.0 * a_b * gap.max(0.0))
                    .sqrt()
                    .min(p.boundary_velocity_cap)
            }
        };
        let v_lp = if v > 0.0 {
            boundary(pos - x)
        } else {
            f64::INFINITY
        };
        let v_ln = if v < 0.0 {
            -boundary(x - neg)
        } else {
            f64::NEG_INFINITY
        };
        let mut a = accel_d;
        let mut braking = false;
        if x >= pos && v > 0.0 {
            // Seed, at the limit: ẍ_b = ẍ_d − C ẋ_d, without the outward part of ẍ_d.
            a = accel_d.min(0.0) - p.gain * v;
            braking = true;
        } else if x <= neg && v < 0.0 {
            a = accel_d.max(0.0) - p.gain * v;
            braking = true;
        } else if v > v_lp {
            // Seed: ẍ_b = ẍ_d − C (ẋ_d − ẋ_l) (smooth braking: the outward demand faded).
            a = faded(accel_d, 1.0, v - v_lp, p.band) - p.gain * (v - v_lp);
            braking = true;
        } else if v < v_ln {
            a = faded(accel_d, -1.0, v_ln - v, p.band) - p.gain * (v - v_ln);
            braking = true;
        }
        // Seed: acceleration commands limited to ±ẍ_l.
        a = a.clamp(-a_l, a_l);
        let wanted = v + h * a;
        // Hard guarantee against the raw prediction; acceleration and velocity windows.
        // Farther than `free.hard_m` from the prediction its velocity is at least the
        // hardware limit, which then binds alone (±∞ in its place: the same `min`).
        let v_max = if raw[1] - x >= free.hard_m {
            f64::INFINITY
        } else {
            stoppable_velocity(raw[1] - x, a_l, h)
        };
        let v_min = if x - raw[0] >= free.hard_m {
            f64::NEG_INFINITY
        } else {
            -stoppable_velocity(x - raw[0], a_l, h)
        };
        let hi = (v + h * a_l).min(v_max).min(p.hard_velocity_limit);
        let lo = (v - h * a_l).max(v_min).max(-p.hard_velocity_limit);
        let (v_new, infeasible) = if lo <= hi {
            (wanted.clamp(lo, hi), false)
        } else {
            let v_max = stoppable_velocity(raw[1] - x, a_l, h);
            let v_min = -stoppable_velocity(x - raw[0], a_l, h);
            // The prediction moved inside the stopping distance (e.g. a rotation shrank it).
            // The acceleration limit wins: the strongest braking towards the boundary that
            // the acceleration and velocity limits allow. The prediction may be passed; the
            // feasibility stage (`washout::feasibility`) holds the real limits.
            let towards = wanted.clamp(v_min, v_max);
            let v = towards
                .clamp(v - h * a_l, v + h * a_l)
                .clamp(-p.hard_velocity_limit, p.hard_velocity_limit);
            (v, true)
        };
        if v_new != wanted {
            braking = true;
        }
        self.velocity = v_new;
        self.position = if infeasible {
            x + h * v_new
        } else {
            (x + h * v_new).clamp(raw[0].min(x), raw[1].max(x))
        };
        AxisStep {
            accel: (v_new - v) / h,
            limits: [neg, pos],
            braking,
            infeasible,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The rates the properties run at.
    fn rates() -> impl proptest::strategy::Strategy<Value = f64> {
        proptest::prop_oneof![
            proptest::strategy::Just(30.0f64),
            proptest::strategy::Just(500.0),
            proptest::strategy::Just(2000.0),
        ]
    }

    /// [`axis`] with the seed's law, or with smooth braking on.
    fn law(smooth: bool) -> BrakeAxis {
        BrakeAxis {
            band: if smooth { 0.05 } else { 0.0 },
            boundary_accel: if smooth { 1.5 } else { 0.0 },
            ..axis()
        }
    }

    proptest::proptest! {
        #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]
        /// Skipping the square roots farther than the free distances changes no bit of the
        /// step, anywhere around the limits, at any speed, demand and rate, seed's law or
        /// smooth braking.
        #[test]
        fn the_skipped_square_roots_change_no_bit(
            x in -1.5f64..1.5,
            v in -0.7f64..0.7,
            accel_d in -8.0f64..8.0,
            raw_neg in -1.3f64..0.2,
            raw_pos in -0.2f64..1.3,
            smooth in proptest::bool::ANY,
            rate_hz in rates(),
        ) {
            let p = law(smooth);
            let h = 1.0 / rate_hz;
            let free = p.free_distances(h);
            proptest::prop_assert!(free.boundary_m.is_finite() && free.hard_m.is_finite());
            let none = FreeDistances {
                boundary_m: f64::INFINITY,
                hard_m: f64::INFINITY,
            };
            let state = AxisState { position: x, velocity: v };
            let (mut a, mut b) = (state, state);
            let sa = a.brake_and_step_clear_of(accel_d, [raw_neg, raw_pos], &p, &free, h);
            let sb = b.brake_and_step_clear_of(accel_d, [raw_neg, raw_pos], &p, &none, h);
            proptest::prop_assert_eq!(sa.accel.to_bits(), sb.accel.to_bits());
            proptest::prop_assert_eq!(sa.limits.map(f64::to_bits), sb.limits.map(f64::to_bits));
            proptest::prop_assert_eq!((sa.braking, sa.infeasible), (sb.braking, sb.infeasible));
            proptest::prop_assert_eq!(a.position.to_bits(), b.position.to_bits());
            proptest::prop_assert_eq!(a.velocity.to_bits(), b.velocity.to_bits());
        }

        /// From rest with no demand the block commands nothing, whatever the limits (on
        /// either side of the position, crossed, or zero), at any rate, seed's law or smooth
        /// braking: the pipeline's hold mode relies on it to skip the prediction.
        #[test]
        fn from_rest_without_demand_nothing_is_braked_whatever_the_limits(
            raw_neg in -1.5f64..1.5,
            raw_pos in -1.5f64..1.5,
            smooth in proptest::bool::ANY,
            rate_hz in rates(),
        ) {
            let p = law(smooth);
            let h = 1.0 / rate_hz;
            for raw in [[raw_neg, raw_pos], [0.0, 0.0], [raw_neg, raw_neg], [raw_pos, raw_pos]] {
                let mut s = AxisState::default();
                let st = s.brake_and_step(0.0, raw, &p, h);
                proptest::prop_assert_eq!(st.accel.to_bits(), 0.0f64.to_bits());
                proptest::prop_assert!(!st.braking && !st.infeasible);
                proptest::prop_assert_eq!(s.position.to_bits(), 0.0f64.to_bits());
                proptest::prop_assert_eq!(s.velocity.to_bits(), 0.0f64.to_bits());
            }
        }
    }

    fn axis() -> BrakeAxis {
        BrakeAxis {
            accel_limit: 5.884,
            gain: 2.0,
            boundary_velocity_cap: 0.3048,
            hard_velocity_limit: 0.61,
            limit_factor: 2.5,
            band: 0.0,
            boundary_accel: 0.0,
        }
    }

    #[test]
    fn a_constant_push_is_braked_past_the_scaled_limit_and_stopped_before_the_prediction() {
        let p = axis();
        let mut s = AxisState::default();
        let h = 1.0 / 500.0;
        let raw = [-1.2, 1.25];
        let mut max_v = 0.0f64;
        for _ in 0..(20 * 500) {
            let st = s.brake_and_step(3.0, raw, &p, h);
            assert!(st.accel.abs() <= p.accel_limit + 1e-9);
            assert!(!st.infeasible);
            assert!(s.position <= raw[1]);
            max_v = max_v.max(s.velocity.abs());
        }
        assert!(max_v <= 0.61 + 1e-12);
        // Scaled limit 0.5 m; overshoot ≈ 0.61 m/s / C = 0.3 m.
        assert!(s.position > 0.5 && s.position < 0.85, "{}", s.position);
        assert!(s.velocity.abs() < 1e-6);
    }

    /// The largest one-step change of the braked acceleration after the first step, and the
    /// limits held, for a constant outward push of `accel_d`.
    fn push(p: &BrakeAxis, accel_d: f64) -> f64 {
        let mut s = AxisState::default();
        let h = 1.0 / 500.0;
        let raw = [-1.2, 1.25];
        let mut last: Option<f64> = None;
        let mut jump = 0.0f64;
        for _ in 0..(20 * 500) {
            let st = s.brake_and_step(accel_d, raw, p, h);
            assert!(st.accel.abs() <= p.accel_limit + 1e-9);
            assert!(s.position <= raw[1] && s.velocity.abs() <= 0.61 + 1e-12);
            if let Some(a) = last {
                jump = jump.max((st.accel - a).abs());
            }
            last = Some(st.accel);
        }
        assert!(s.velocity.abs() < 1e-6, "{}", s.velocity);
        jump
    }

    #[test]
    fn smooth_braking_reaches_the_limit_without_a_step() {
        // The seed's law: the velocity runs into the hardware limit (a step to 0) and the
        // outward demand is cut at the limit in one step (−ẍ_d − C·ẋ).
        let seed = push(&axis(), 3.0);
        assert!(seed > 1.0, "{seed}");
        // Smooth: the band fades the demand as the velocity passes the boundary, and the
        // gentle boundary brakes early. The start of the push (from rest, a step of the
        // demand itself) is the one step left.
        let smooth = BrakeAxis {
            band: 0.05,
            boundary_accel: 0.5,
            ..axis()
        };
        let mut s = AxisState::default();
        let first = s.brake_and_step(3.0, [-1.2, 1.25], &smooth, 0.002).accel;
        assert!((first - 3.0).abs() < 1e-12, "{first}");
        let later = push(&smooth, 3.0);
        // What is left is the faded demand dropped at the limit (s·ẍ_d, module docs).
        assert!(later < 0.4 && later < seed / 3.0, "{later} (seed {seed})");
    }

    #[test]
    fn smooth_braking_off_is_the_seeds_law() {
        // band 0 and a_b 0, or a_b at or above the acceleration limit: the same bits.
        let seed = axis();
        let same = BrakeAxis {
            boundary_accel: 9.0,
            ..axis()
        };
        let (mut a, mut b) = (AxisState::default(), AxisState::default());
        for k in 0..5000 {
            let demand = 4.0 * (k as f64 * 0.003).sin();
            let sa = a.brake_and_step(demand, [-1.2, 1.25], &seed, 0.002);
            let sb = b.brake_and_step(demand, [-1.2, 1.25], &same, 0.002);
            assert_eq!(sa, sb);
            assert_eq!(a, b);
        }
        assert_eq!(faded(2.0, 1.0, 0.3, 0.0).to_bits(), 2.0f64.to_bits());
        assert_eq!(faded(-2.0, 1.0, 0.3, 0.1), -2.0);
        assert_eq!(faded(2.0, 1.0, 0.05, 0.1), 1.0);
        assert_eq!(faded(-2.0, -1.0, 0.2, 0.1), 0.0);
    }

    #[test]
    fn a_prediction_shrinking_onto_the_base_is_not_passed() {
        let p = axis();
        let mut s = AxisState {
            position: 0.45,
            velocity: 0.3,
        };
        let h = 1.0 / 500.0;
        // The prediction shrinks to 0.5 m (scaled 0.2 m, behind the base).
        for _ in 0..500 {
            let st = s.brake_and_step(1.0, [-1.2, 0.5], &p, h);
            assert!(st.accel.abs() <= p.accel_limit + 1e-9);
            assert!(!st.infeasible);
            assert!(s.position <= 0.5, "{}", s.position);
        }
        assert!(s.velocity.abs() < 1e-9);
    }
}

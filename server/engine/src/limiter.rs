//! The actuator command limiter: the last stage before a command leaves the daemon, applied
//! in every state.
//!
//! Per leg, independently, each tick of fixed length `dt`:
//!
//! - the commanded length stays inside `[lo, hi]` (the stroke `[l_min, l_max]` shrunk by the
//!   configured margin);
//! - the commanded velocity `v = Δl/dt` stays inside `±velocity_limit` (seed Table I: 0.61 m/s);
//! - the commanded acceleration `Δv/dt` stays inside `±accel_limit` (seed Table I: 0.6 g), so no
//!   step change of length or velocity is possible;
//! - braking-aware: the new state `(l, v)` can always stop before a bound with the acceleration
//!   limit, `l + v·dt + v²/(2a) ≤ hi` (and the mirror image at `lo`). That invariant holds for
//!   the initial state (at rest inside the range) and, as shown in [`limit_leg`], one full
//!   deceleration step always keeps it, so the feasible velocity window is never empty.
//! - a non-finite target is replaced by "stop here" (decelerate to rest).
//!
//! Tracking: the desired velocity is the target's own velocity (differenced, feed-forward) plus
//! a closing term on the remaining error no larger than the speed from which the error can
//! still be stopped out, so a target that respects the limits is reproduced and a step in the
//! target is closed smoothly without overshoot. A leg in step with its target (within
//! [`IN_STEP_M`] of the last one) whose next target lies inside the window is given that
//! target bit for bit: the command the driver gets is the pipeline's own, and the step costs
//! one division instead of the law's square root and three.
//!
//! Pure: no clock, no allocation; `Copy` state.

/// Limits of one actuator channel; `dt_s` is the pipeline's fixed step. The one definition is
/// core's leg envelope, which the washout's feasibility stage holds too: on the same step the
/// pipeline's output is already inside this limiter's window.
pub use motiond_core::limits::LegEnvelope as LimiterParams;

/// The commanded state of one leg.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LegState {
    /// Commanded length, m.
    pub position_m: f64,
    /// Commanded velocity (difference of the last two commands over `dt`), m/s.
    pub velocity_mps: f64,
}

/// What the limiter did to one leg this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LegReport {
    /// The output differs from the target (by more than 1 µm).
    pub limited: bool,
    /// The target was not finite and was replaced by "stop".
    pub non_finite_target: bool,
    /// The state was outside the invariant (only possible for a state built by hand) and the
    /// fallback (full deceleration, then a clamp into the range) was used.
    pub fallback: bool,
}

pub use motiond_core::limits::stopping_speed;

/// How close to the last target a leg must be for a reachable target to be passed on
/// unchanged ([`limit_leg`]): 1 nm, far below any actuator's resolution and well above the
/// rounding of a length near 4 m (≈ 1e-15 m).
pub const IN_STEP_M: f64 = 1e-9;

/// One tick of one leg: the new commanded state for `target_m` given the previous state and
/// the previous target (`prev_target_m`, for the feed-forward velocity).
///
/// Invariant argument (upper bound; the lower one is its mirror image): let
/// `l + v²/(2a) ≤ hi` hold with `v ≥ 0`. The candidate `v' = max(v − a·dt, 0)` lies in the
/// acceleration window and the velocity limit, and `l' = l + v'·dt` satisfies
/// `l' + v'²/(2a) = l + v²/(2a) − a·dt²/2 ≤ hi` (or `l' = l` when `v' = 0`), so the window
/// `[max(v − a dt, −v_max, −v_stop,lo), min(v + a dt, v_max, v_stop,hi)]` is never empty.
pub fn limit_leg(
    p: &LimiterParams,
    state: LegState,
    target_m: f64,
    prev_target_m: f64,
) -> (LegState, LegReport) {
    limit_leg_clear_of(p, free_distance(p), state, target_m, prev_target_m)
}

/// The distance from a bound beyond which its braking speed cannot bind
/// ([`LimiterParams::free_distance`]: there the square root is skipped, bit for bit).
fn free_distance(p: &LimiterParams) -> f64 {
    p.free_distance()
}

/// [`limit_leg`] given `free_m` of [`free_distance`] (computed once per step of six legs).
#[inline]
fn limit_leg_clear_of(
    p: &LimiterParams,
    free_m: f64,
    state: LegState,
    target_m: f64,
    prev_target_m: f64,
) -> (LegState, LegReport) {
    let window = window(p, free_m, state);
    // In step: the leg is where the last target was (to `IN_STEP_M`) and this target is
    // reachable inside the window and the range. Then the target itself is the command, bit
    // for bit: what the tracking law gives up to its rounding (`l + v·dt`) and a closing
    // speed of at most `IN_STEP_M / dt` (0.5 µm/s at 500 Hz), and the new state is checked
    // against the same window as the law's. A NaN fails every comparison and takes the law.
    let l = state.position_m;
    if (prev_target_m - l).abs() <= IN_STEP_M && (p.lo_m..=p.hi_m).contains(&target_m) {
        let v_target = (target_m - l) / p.dt_s;
        if v_target >= window.0 && v_target <= window.1 {
            let state = LegState {
                position_m: target_m,
                velocity_mps: v_target,
            };
            return (state, LegReport::default());
        }
    }
    track(p, window, state, target_m, prev_target_m)
}

/// The feasible velocity window `[lo, hi]` of the next step from `state`: the acceleration
/// window around its velocity, the velocity limit and the braking speed towards each bound
/// (beyond `free_m` from a bound its braking speed is at least `vmax`, `free_distance`).
#[inline]
fn window(p: &LimiterParams, free_m: f64, state: LegState) -> (f64, f64) {
    let (l, v) = (state.position_m, state.velocity_mps);
    let (a, dt, vmax) = (p.accel_limit_mps2, p.dt_s, p.velocity_limit_mps);
    let up_max = p.braking_speed(p.hi_m - l, free_m);
    let down_max = p.braking_speed(l - p.lo_m, free_m);
    let window_lo = (v - a * dt).max(-vmax).max(-down_max);
    let window_hi = (v + a * dt).min(vmax).min(up_max);
    (window_lo, window_hi)
}

/// The tracking law inside `window` (see the module docs and [`limit_leg`]); out of line:
/// in step, a reachable target passes without it.
#[inline(never)]
fn track(
    p: &LimiterParams,
    (window_lo, window_hi): (f64, f64),
    state: LegState,
    target_m: f64,
    prev_target_m: f64,
) -> (LegState, LegReport) {
    let mut report = LegReport::default();
    let (l, v) = (state.position_m, state.velocity_mps);
    let (a, dt, vmax) = (p.accel_limit_mps2, p.dt_s, p.velocity_limit_mps);
    let desired = if target_m.is_finite() {
        // target − l = (target − prev_target) + (prev_target − l): the target's own motion
        // this tick (feed-forward) plus the error left from the last tick (closed no faster
        // than it can still be stopped out).
        let (feed_forward, error) = if prev_target_m.is_finite() {
            (
                ((target_m - prev_target_m) / dt).clamp(-vmax, vmax),
                prev_target_m - l,
            )
        } else {
            (0.0, target_m - l)
        };
        let closing = stopping_speed(error.abs(), a, dt).min(error.abs() / dt);
        feed_forward + closing.copysign(error)
    } else {
        report.non_finite_target = true;
        0.0
    };

    let v_new = if window_lo <= window_hi {
        desired.clamp(window_lo, window_hi)
    } else {
        report.fallback = true;
        0.0f64.clamp(v - a * dt, v + a * dt)
    };
    let mut l_new = l + v_new * dt;
    if !(p.lo_m..=p.hi_m).contains(&l_new) {
        report.fallback = true;
        l_new = l_new.clamp(p.lo_m, p.hi_m);
    }
    if !l_new.is_finite() {
        // Only reachable from a non-finite state; hold the range's middle rather than emit it.
        report.fallback = true;
        l_new = 0.5 * (p.lo_m + p.hi_m);
    }
    let v_out = (l_new - l) / dt;
    let v_out = if v_out.is_finite() { v_out } else { 0.0 };
    report.limited = target_m.is_finite() && (l_new - target_m).abs() > 1e-6;
    (
        LegState {
            position_m: l_new,
            velocity_mps: v_out,
        },
        report,
    )
}

/// What the limiter did to the six legs this tick.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct LimiterReport {
    /// Legs whose output differs from their target.
    pub limited_legs: u8,
    /// Some target was not finite.
    pub non_finite_target: bool,
    /// The fallback was used on some leg (a defect if it ever shows up in a real run).
    pub fallback: bool,
}

/// The six-leg limiter with its state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limiter {
    params: LimiterParams,
    /// `params.free_distance()`, computed once (the step of one tick's).
    free_m: f64,
    legs: [LegState; 6],
    prev_target: [f64; 6],
}

impl Limiter {
    /// A limiter at rest at `lengths_m` (each clamped into the range; non-finite → middle).
    pub fn new(params: LimiterParams, lengths_m: [f64; 6]) -> Limiter {
        let mut limiter = Limiter {
            free_m: free_distance(&params),
            params,
            legs: [LegState::default(); 6],
            prev_target: [f64::NAN; 6],
        };
        limiter.reset_at_rest(lengths_m);
        limiter
    }

    /// Put every leg at rest at `lengths_m` (clamped into the range). Only for start-up: a
    /// reset while the base moves is a step.
    pub fn reset_at_rest(&mut self, lengths_m: [f64; 6]) {
        let p = self.params;
        for (leg, &l) in self.legs.iter_mut().zip(lengths_m.iter()) {
            let l = if l.is_finite() {
                l.clamp(p.lo_m, p.hi_m)
            } else {
                0.5 * (p.lo_m + p.hi_m)
            };
            *leg = LegState {
                position_m: l,
                velocity_mps: 0.0,
            };
        }
        self.prev_target = self.positions();
    }

    /// Seed every leg with a measured length and velocity (issue 14 item 1: the first
    /// command follows on from where the base is and how it moves). Each length is clamped
    /// into the range and each velocity into the feasible window of [`limit_leg`] (the
    /// velocity limit and the braking envelope towards both bounds), so the limiter's
    /// invariant holds from the first step on; a non-finite value becomes the middle of the
    /// range at rest.
    pub fn seed(&mut self, lengths_m: [f64; 6], velocities_mps: [f64; 6]) {
        let p = self.params;
        for ((leg, &l), &v) in self
            .legs
            .iter_mut()
            .zip(lengths_m.iter())
            .zip(velocities_mps.iter())
        {
            let (l, v) = if l.is_finite() && v.is_finite() {
                (l.clamp(p.lo_m, p.hi_m), v)
            } else {
                (0.5 * (p.lo_m + p.hi_m), 0.0)
            };
            let up = stopping_speed(p.hi_m - l, p.accel_limit_mps2, p.dt_s);
            let down = stopping_speed(l - p.lo_m, p.accel_limit_mps2, p.dt_s);
            let v = v
                .min(up)
                .max(-down)
                .clamp(-p.velocity_limit_mps, p.velocity_limit_mps);
            *leg = LegState {
                position_m: l,
                velocity_mps: v,
            };
        }
        self.prev_target = self.positions();
    }

    /// The parameters.
    pub fn params(&self) -> &LimiterParams {
        &self.params
    }

    /// Last commanded lengths, m.
    pub fn positions(&self) -> [f64; 6] {
        self.legs.map(|l| l.position_m)
    }

    /// Last commanded velocities, m/s.
    pub fn velocities(&self) -> [f64; 6] {
        self.legs.map(|l| l.velocity_mps)
    }

    /// Whether every leg is at rest (|v| below 1 µm/s).
    pub fn at_rest(&self) -> bool {
        self.legs.iter().all(|l| l.velocity_mps.abs() < 1e-6)
    }

    /// One tick: the limited commands for `targets_m`.
    pub fn step(&mut self, targets_m: &[f64; 6]) -> ([f64; 6], LimiterReport) {
        self.step_over(targets_m, 1)
    }

    /// One step over `ticks` grid ticks (≥ 1): after a stall whose oldest ticks were skipped,
    /// the step spans the elapsed grid time `ticks · dt`, so that on the time axis the
    /// commands carry (sequence = grid tick) the velocity `Δl / (ticks·dt)` and the
    /// acceleration `Δv / (ticks·dt)` stay inside the limits — one tick's worth of motion
    /// followed by the full velocity again would be a step of ≈ v/dt (≈ 300 m/s² seen).
    /// The braking envelope is computed with the longer step, which only makes it stricter.
    pub fn step_over(&mut self, targets_m: &[f64; 6], ticks: u64) -> ([f64; 6], LimiterReport) {
        let params = LimiterParams {
            dt_s: self.params.dt_s * ticks.max(1) as f64,
            ..self.params
        };
        // One tick's step is `self.params`' own (`dt · 1.0`): its distance is cached.
        let free_m = if ticks <= 1 {
            self.free_m
        } else {
            free_distance(&params)
        };
        let mut report = LimiterReport::default();
        for ((leg_state, prev), &target) in self
            .legs
            .iter_mut()
            .zip(self.prev_target.iter_mut())
            .zip(targets_m.iter())
        {
            let (state, leg) = limit_leg_clear_of(&params, free_m, *leg_state, target, *prev);
            *leg_state = state;
            *prev = target;
            report.limited_legs += u8::from(leg.limited);
            report.non_finite_target |= leg.non_finite_target;
            report.fallback |= leg.fallback;
        }
        (self.positions(), report)
    }

    /// One tick towards standstill where the legs are (a safe stop).
    pub fn step_stop(&mut self) -> ([f64; 6], LimiterReport) {
        self.step(&[f64::NAN; 6])
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    const P: LimiterParams = LimiterParams {
        lo_m: 2.6262,
        hi_m: 4.1302,
        velocity_limit_mps: 0.61,
        accel_limit_mps2: 5.88399,
        dt_s: 0.002,
    };
    /// Float slack for the limit checks (the differencing of positions near 4 m).
    const EPS: f64 = 1e-9;

    fn check_step(p: &LimiterParams, before: LegState, after: LegState) {
        let v = (after.position_m - before.position_m) / p.dt_s;
        let a = (v - before.velocity_mps) / p.dt_s;
        assert!(after.position_m.is_finite());
        assert!(after.position_m >= p.lo_m - EPS && after.position_m <= p.hi_m + EPS);
        assert!(v.abs() <= p.velocity_limit_mps + 1e-6, "v {v}");
        assert!(a.abs() <= p.accel_limit_mps2 * (1.0 + 1e-6) + 1e-3, "a {a}");
    }

    #[test]
    fn a_step_over_skipped_ticks_keeps_the_limits_on_the_grid_time_axis() {
        // A leg moving down at the velocity limit; 140 ticks are skipped (a 0.28 s stall),
        // then the target goes on moving at the same speed.
        let mut lim = Limiter::new(P, [3.8; 6]);
        let v = -0.61;
        let mut t = 3.8;
        for _ in 0..200 {
            t += v * P.dt_s;
            lim.step(&[t; 6]);
        }
        let before = LegState {
            position_m: lim.positions()[0],
            velocity_mps: lim.velocities()[0],
        };
        assert!((before.velocity_mps - v).abs() < 1e-9);
        t += v * P.dt_s * 141.0;
        let (out, _) = lim.step_over(&[t; 6], 141);
        let gap = LegState {
            position_m: out[0],
            velocity_mps: lim.velocities()[0],
        };
        let long = LimiterParams {
            dt_s: P.dt_s * 141.0,
            ..P
        };
        check_step(&long, before, gap);
        assert!((gap.velocity_mps - v).abs() < 1e-6, "{gap:?}");
        t += v * P.dt_s;
        let (out, _) = lim.step(&[t; 6]);
        let after = LegState {
            position_m: out[0],
            velocity_mps: lim.velocities()[0],
        };
        check_step(&P, gap, after);
    }

    #[test]
    fn transparent_for_a_slow_smooth_target() {
        let mut lim = Limiter::new(P, [3.3; 6]);
        for k in 0..2000 {
            let t = k as f64 * P.dt_s;
            // 5 cm, 0.5 Hz, starting at rest: peak velocity 0.157 m/s, peak acceleration
            // 0.49 m/s², both well inside the limits.
            let target = 3.3 + 0.05 * (1.0 - (std::f64::consts::PI * t).cos());
            let (out, rep) = lim.step(&[target; 6]);
            assert!(
                (out[0] - target).abs() < 1e-9,
                "tick {k}: {} vs {target}",
                out[0]
            );
            assert_eq!(rep.limited_legs, 0);
        }
    }

    #[test]
    fn a_reachable_target_is_commanded_bit_for_bit_once_in_step() {
        // The slow sinusoid of the test above, after a 2 cm step the law closes first.
        let mut lim = Limiter::new(P, [3.28; 6]);
        let mut exact_from = None;
        for k in 0..3000 {
            let t = k as f64 * P.dt_s;
            let target = 3.3 + 0.05 * (1.0 - (std::f64::consts::PI * t).cos());
            let (out, _) = lim.step(&[target; 6]);
            match exact_from {
                None if out[0].to_bits() == target.to_bits() => exact_from = Some(k),
                None => {}
                Some(_) => assert_eq!(out[0].to_bits(), target.to_bits(), "tick {k}"),
            }
        }
        // 2 cm at the law's closing speed: about 0.25 s; every command after it is the target.
        let from = exact_from.expect("never in step");
        assert!((50..=400).contains(&from), "in step from tick {from}");
    }

    #[test]
    fn a_step_is_closed_within_the_limits_without_overshoot() {
        let mut lim = Limiter::new(P, [3.0; 6]);
        let mut prev = LegState {
            position_m: 3.0,
            velocity_mps: 0.0,
        };
        let mut max_v: f64 = 0.0;
        let mut settled_at = None;
        for k in 0..3000 {
            let (out, _) = lim.step(&[3.5; 6]);
            let now = LegState {
                position_m: out[0],
                velocity_mps: lim.velocities()[0],
            };
            check_step(&P, prev, now);
            assert!(out[0] <= 3.5 + 1e-9, "overshoot {}", out[0]);
            max_v = max_v.max(now.velocity_mps);
            if settled_at.is_none() && (out[0] - 3.5).abs() < 1e-9 {
                settled_at = Some(k);
            }
            prev = now;
        }
        // 0.5 m at 0.61 m/s plus ramps of 0.104 s each way: ≈ 0.92 s = 460 ticks.
        let settled = settled_at.expect("never settled");
        assert!((440..=520).contains(&settled), "settled at tick {settled}");
        assert!((max_v - 0.61).abs() < 1e-9, "max v {max_v}");
        assert!(lim.at_rest());
    }

    #[test]
    fn a_target_beyond_the_range_is_approached_and_held_at_the_bound() {
        let mut lim = Limiter::new(P, [3.9; 6]);
        let mut prev = LegState {
            position_m: 3.9,
            velocity_mps: 0.0,
        };
        for _ in 0..2000 {
            let (out, _) = lim.step(&[9.0; 6]);
            let now = LegState {
                position_m: out[0],
                velocity_mps: lim.velocities()[0],
            };
            check_step(&P, prev, now);
            prev = now;
        }
        assert!(
            (prev.position_m - P.hi_m).abs() < 1e-6,
            "{}",
            prev.position_m
        );
        assert!(prev.velocity_mps.abs() < 1e-6);
    }

    #[test]
    fn moving_at_full_speed_towards_a_bound_still_stops_before_it() {
        // Full speed upwards, 0.05 m below the braking distance boundary, target far beyond.
        let mut lim = Limiter::new(P, [3.0; 6]);
        for _ in 0..400 {
            lim.step(&[4.0; 6]);
        }
        assert!((lim.velocities()[0] - 0.61).abs() < 1e-9);
        for _ in 0..2000 {
            let (out, _) = lim.step(&[99.0; 6]);
            assert!(out[0] <= P.hi_m + EPS);
        }
    }

    #[test]
    fn non_finite_targets_stop_the_leg_smoothly() {
        let mut lim = Limiter::new(P, [3.0; 6]);
        for _ in 0..200 {
            lim.step(&[3.5; 6]);
        }
        let v0 = lim.velocities()[0];
        assert!(v0 > 0.5);
        let (out, rep) = lim.step(&[f64::NAN, f64::INFINITY, 3.5, 3.5, 3.5, 3.5]);
        assert!(rep.non_finite_target);
        assert!(out.iter().all(|l| l.is_finite()));
        // One tick later the velocity dropped by exactly a·dt.
        assert!((lim.velocities()[0] - (v0 - P.accel_limit_mps2 * P.dt_s)).abs() < 1e-9);
        let mut ticks = 0;
        while !lim.velocities()[..2].iter().all(|v| v.abs() < 1e-9) {
            lim.step(&[f64::NAN, f64::NAN, 3.5, 3.5, 3.5, 3.5]);
            ticks += 1;
            assert!(ticks < 100, "not stopped");
        }
        // 0.61 m/s at 5.884 m/s² stops in 0.104 s = 52 ticks.
        assert!((45..=55).contains(&ticks), "{ticks}");
    }

    #[test]
    fn initial_lengths_outside_the_range_are_clamped() {
        let lim = Limiter::new(P, [0.0, 9.0, f64::NAN, 3.0, 3.0, 3.0]);
        let l = lim.positions();
        assert_eq!(l[0], P.lo_m);
        assert_eq!(l[1], P.hi_m);
        assert!((l[2] - 0.5 * (P.lo_m + P.hi_m)).abs() < 1e-12);
    }

    #[test]
    fn a_seeded_moving_leg_goes_on_at_its_speed_and_stops_inside_the_limits() {
        let mut lim = Limiter::new(P, [3.0; 6]);
        // Moving down at 0.5 m/s; one leg seeded at 9 m/s towards the top (clamped).
        lim.seed(
            [3.5, 3.5, 3.5, 3.5, 3.5, 4.12],
            [-0.5, -0.5, -0.5, -0.5, -0.5, 9.0],
        );
        let v = lim.velocities();
        assert_eq!(v[0], -0.5);
        assert!(v[5] >= 0.0 && v[5] <= stopping_speed(P.hi_m - 4.12, P.accel_limit_mps2, P.dt_s));
        let mut prev = LegState {
            position_m: 3.5,
            velocity_mps: -0.5,
        };
        // The first step continues the motion (no step to rest): a·dt at most.
        let mut ticks = 0;
        while !lim.at_rest() {
            let (out, rep) = lim.step_stop();
            assert!(!rep.fallback);
            let now = LegState {
                position_m: out[0],
                velocity_mps: lim.velocities()[0],
            };
            check_step(&P, prev, now);
            prev = now;
            ticks += 1;
            assert!(ticks < 100);
        }
        // 0.5 m/s at 5.884 m/s² stops in 0.085 s over 21 mm.
        assert!((prev.position_m - (3.5 - 0.25 / (2.0 * P.accel_limit_mps2))).abs() < 2e-3);
    }

    #[test]
    fn stopping_speed_solves_its_quadratic() {
        let v = stopping_speed(0.1, 5.0, 0.002);
        assert!((v * 0.002 + v * v / 10.0 - 0.1).abs() < 1e-12);
        assert_eq!(stopping_speed(-1.0, 5.0, 0.002), 0.0);
    }

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(64))]
        /// Skipping the braking speed of a bound farther than `free_distance` changes no
        /// bit of the result, anywhere in (and around) the range, at any speed and rate.
        #[test]
        fn the_skipped_braking_speed_changes_no_bit(
            legs in proptest::collection::vec(
                (2.5f64..4.3, -1.0f64..1.0, 2.0f64..5.0, 2.0f64..5.0), 1..200,
            ),
            rate_hz in prop_oneof![Just(30.0f64), Just(500.0), Just(2000.0)],
        ) {
            let p = LimiterParams { dt_s: 1.0 / rate_hz, ..P };
            let free = free_distance(&p);
            prop_assert!(free > 0.0316 && free < 0.034 + P.velocity_limit_mps / 30.0, "{free}");
            for (l, v, t, prev) in legs {
                let s = LegState { position_m: l, velocity_mps: v };
                let (a, ra) = limit_leg_clear_of(&p, free, s, t, prev);
                let (b, rb) = limit_leg_clear_of(&p, f64::INFINITY, s, t, prev);
                prop_assert_eq!(a.position_m.to_bits(), b.position_m.to_bits());
                prop_assert_eq!(a.velocity_mps.to_bits(), b.velocity_mps.to_bits());
                prop_assert_eq!(ra, rb);
            }
        }

        /// In step, the target passed on is what the tracking law gives, to its rounding:
        /// the pass-through changes no command by more than 1e-12 m, and only where the law
        /// would not have limited it.
        #[test]
        fn the_pass_through_is_the_tracking_law_to_its_rounding(
            l in 2.6262f64..4.1302,
            v in -0.61f64..0.61,
            dl in -0.0015f64..0.0015,
            rate_hz in prop_oneof![Just(30.0f64), Just(500.0), Just(2000.0)],
        ) {
            let p = LimiterParams { dt_s: 1.0 / rate_hz, ..P };
            let s = LegState { position_m: l, velocity_mps: v };
            let target = l + dl * 500.0 / rate_hz;
            let (got, report) = limit_leg(&p, s, target, l);
            let (law, law_report) = track(&p, window(&p, f64::INFINITY, s), s, target, l);
            prop_assert!((got.position_m - law.position_m).abs() <= 1e-12);
            prop_assert!((got.velocity_mps - law.velocity_mps).abs() <= 1e-12 * rate_hz);
            prop_assert_eq!(report, law_report);
            if got.position_m.to_bits() == target.to_bits() {
                prop_assert!(!law_report.limited);
            }
        }

        /// From rest anywhere in the range, any target sequence (finite, wild or non-finite)
        /// gives commands inside the range whose differenced velocity and acceleration are
        /// inside the limits, and the fallback is never needed.
        #[test]
        fn every_command_is_inside_the_limits(
            start in 2.6262f64..4.1302,
            targets in proptest::collection::vec(
                prop_oneof![
                    8 => 2.0f64..5.0,
                    1 => Just(f64::NAN),
                    1 => prop_oneof![Just(f64::INFINITY), Just(-1e300), Just(1e300)],
                ],
                1..400,
            ),
            hold in 1usize..50,
            rate_hz in prop_oneof![Just(30.0f64), Just(500.0), Just(2000.0)],
        ) {
            let p = LimiterParams { dt_s: 1.0 / rate_hz, ..P };
            let mut lim = Limiter::new(p, [start; 6]);
            let mut prev = LegState { position_m: start, velocity_mps: 0.0 };
            for (k, t) in targets.iter().enumerate() {
                for _ in 0..(1 + (k % hold)) {
                    let (out, rep) = lim.step(&[*t; 6]);
                    prop_assert!(!rep.fallback);
                    let now = LegState { position_m: out[0], velocity_mps: lim.velocities()[0] };
                    let v = (now.position_m - prev.position_m) / p.dt_s;
                    let a = (v - prev.velocity_mps) / p.dt_s;
                    prop_assert!(now.position_m.is_finite());
                    prop_assert!(now.position_m >= p.lo_m && now.position_m <= p.hi_m);
                    prop_assert!(v.abs() <= p.velocity_limit_mps + 1e-6);
                    prop_assert!(a.abs() <= p.accel_limit_mps2 * (1.0 + 1e-6) + 1e-3);
                    prev = now;
                }
            }
        }
    }
}

//! The final feasibility stage: the commanded pose of every step satisfies the limits by
//! construction, before any daemon limiter sees it.
//!
//! Not a block of the seed's Figure 4. The seed protects the base with braking against
//! Appendix A's predicted limits, which watch two legs and one axis at a time; a rotation that
//! shrinks the reach inside the stopping distance, or a third leg reaching its end first, then
//! leaves the output to the hardware. Here the limits themselves are checked on the candidate
//! pose of each step, exactly:
//!
//! - every leg inside its [`LegEnvelope`] (stroke with margin, velocity, acceleration,
//!   braking-aware), the same envelope as the daemon's output limiter;
//! - the translational velocities `Δ(x, y, z)/h` and accelerations `Δ²(x, y, z)/h²` inside
//!   Table I;
//! - the angles `ψ, θ, φ` inside Table I's ranges.
//!
//! # Design: scale the whole step, keep its direction
//! When the candidate `p_c` fails, the stage does not clip legs one by one (that bends the
//! motion into a direction no cue asked for). It moves along the straight line in pose space
//! from a feasible reference `p_r` towards the candidate and takes the largest fraction
//! `s ∈ [0, 1)` that passes every check (bisection, 24 steps):
//!
//! - `p_r` is the *coasting* pose `p₁ + k·(p₁ − p₂)` (the last two commanded poses; `k = 1`
//!   keeps the velocity, no acceleration); where coasting itself would cross a braking
//!   boundary, the largest `k < 1` that passes (bisection), i.e. the whole motion decelerated
//!   along its own direction;
//! - only if no such `k` exists (counted as `fallback`) each leg takes the velocity of its
//!   window nearest to the candidate's (as the daemon's limiter does), and the pose is
//!   solved from those lengths (Newton–Raphson). Where the legs' accelerations then add up
//!   in the pose past Table I's translational limits, each leg's velocity is drawn back
//!   towards the one of its window nearest its own until the pose passes, else the least
//!   excess is kept (`Feasibility::braked_legs`).
//!   Each sampled `k` is also tried projected onto the legs' windows: a leg riding its
//!   bound leaves every coasting pose off its window by the curvature of eq. (A1), ≈ 1e-9 m
//!   (the cause of every fallback step of the default and `table-v` on the flights in
//!   `data/` and `data/validation/` then). A second cause: a leg on its bound with a small
//!   velocity into it (0.4–1 mm/s), extrapolated over a long planned stop (a roll rate's,
//!   1 s), passes the stroke by more than `STOP_SLACK_M` at every coasting factor (seen:
//!   364 steps on the F-16 split-S with a set tuned without that flight; 4 steps of the
//!   default on the F-16 turns, 1 on the C182 turns). In the last pass the first step of
//!   the planned stop is then also projected onto windows narrowed so that each leg's part
//!   of the plan ends inside the stroke (`Windows::Stoppable`); that removed
//!   every fallback step of the default and `table-v` on the 20 flights of `data/` and
//!   `data/validation/` (80 replays, trimmed and not), and changed no other step.
//!
//! Why this over limiting the rotation upstream: it covers every cause at once (rotation,
//! translation, a third leg, lead compensation), it is exact for the envelope the daemon
//! enforces, and it costs nothing when no limit acts (one check of the candidate, whose
//! lengths the pipeline computes anyway). When it acts the washout's states are moved to the
//! pose actually commanded (anti-windup), so the next step continues from there.

use crate::geometry::Geometry;
use crate::kinematics::{lengths, solve, NewtonOptions};
use crate::limits::envelope::LegEnvelope;
use crate::limits::standard::{Range, StandardLimits};
use crate::pose::Pose;

use super::projection;

/// Bisection steps (resolution 2⁻²⁴ of the step).
const BISECTION_STEPS: usize = 24;
/// Below this fraction of the step kept by the scaled step, the stage tries the projection
/// onto the legs' full windows instead.
const STUCK_SCALE: f64 = 0.25;
/// Slack on the stroke for the planned stop's end point, m: the plan is linear in the legs
/// and eq. (A1) is not, so without it a leg riding its bound would fail the plan on the
/// curvature of every step. The step itself is held to the stroke exactly by the leg
/// envelope.
const STOP_SLACK_M: f64 = 1e-4;
/// A leg slower than this, m/s, is at rest for the coasting-factor window (rounding).
const LEG_AT_REST_MPS: f64 = 1e-7;
/// Relative slack on the translational acceleration check, for rounding.
const ACCEL_SLACK: f64 = 1e-9;

/// The limits the stage holds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeasibilityLimits {
    /// The leg envelope (the daemon limiter's).
    pub legs: LegEnvelope,
    /// Translational velocity magnitude limits `[x, y, z]`, m/s (Table I).
    pub translational_velocity_mps: [f64; 3],
    /// Translational acceleration magnitude limits `[x, y, z]`, m/s² (Table I).
    pub translational_accel_mps2: [f64; 3],
    /// Angle ranges `[ψ, θ, φ]`, rad (Table I).
    pub angle_ranges: [Range; 3],
    /// Angular acceleration magnitude limits `[ψ̈, θ̈, φ̈]`, rad/s² (Table I), used only to
    /// plan the stop of [`Feasibility::stoppable`].
    pub angle_accel_radps2: [f64; 3],
    /// The fraction of each deceleration limit a planned stop may use (0, 1]: the stage keeps
    /// every commanded state able to stop along its own direction at this fraction of the
    /// limits, so that where it acts it brakes at most that hard (a felt cue, not a jolt).
    pub stop_decel_fraction: f64,
}

/// Default [`FeasibilityLimits::stop_decel_fraction`]: a planned stop at a quarter of Table I's
/// 0.6 g (≈ 1.5 m/s²).
pub const DEFAULT_STOP_DECEL_FRACTION: f64 = 0.25;

impl FeasibilityLimits {
    /// Table I's limits and a leg envelope on `geometry`'s stroke shrunk by `margin_m`, at
    /// the step `dt_s`.
    pub fn table_i(geometry: &Geometry, margin_m: f64, dt_s: f64) -> FeasibilityLimits {
        let s = StandardLimits::table_i();
        FeasibilityLimits::from_standard(geometry, &s, margin_m, dt_s)
    }

    /// From a set of standard limits: the legs take the translational velocity and
    /// acceleration limits of `x` (Table I gives the same for the three axes and the legs).
    pub fn from_standard(
        geometry: &Geometry,
        s: &StandardLimits,
        margin_m: f64,
        dt_s: f64,
    ) -> FeasibilityLimits {
        FeasibilityLimits {
            legs: LegEnvelope {
                lo_m: geometry.l_min() + margin_m,
                hi_m: geometry.l_max() - margin_m,
                velocity_limit_mps: s.velocity[0],
                accel_limit_mps2: s.acceleration[0],
                dt_s,
            },
            translational_velocity_mps: [s.velocity[0], s.velocity[1], s.velocity[2]],
            translational_accel_mps2: [s.acceleration[0], s.acceleration[1], s.acceleration[2]],
            angle_ranges: [s.position[3], s.position[4], s.position[5]],
            angle_accel_radps2: [s.acceleration[3], s.acceleration[4], s.acceleration[5]],
            stop_decel_fraction: DEFAULT_STOP_DECEL_FRACTION,
        }
    }
}

/// What the stage did on one step.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeasibleStep {
    /// The commanded pose.
    pub pose: Pose,
    /// Its six lengths, m.
    pub lengths_m: [f64; 6],
    /// The fraction of the step from the reference to the candidate that was kept (1 when
    /// the candidate passed).
    pub scale: f64,
    /// The candidate failed a check and was replaced.
    pub acted: bool,
    /// No decelerated coasting pose passed; the legs were set one by one (a defect if it
    /// ever shows up).
    pub fallback: bool,
}

/// The stage with its history (the last two commanded poses and lengths).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feasibility {
    limits: FeasibilityLimits,
    /// `[p₁, p₂]`: the last and the one before.
    poses: [Pose; 2],
    /// Lengths of `p₁` and `p₂`, m.
    lengths: [[f64; 6]; 2],
    /// Leg velocities of the last step, `(l₁ − l₂)/dt`, m/s (kept with `lengths`).
    leg_v: [f64; 6],
    /// `limits.legs.free_distance()`, computed once (see [`LegEnvelope::free_distance`]).
    free_m: f64,
}

/// Which windows of the next lengths [`Feasibility::project`] projects onto.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Windows {
    /// The stroke and the braking distance.
    Position,
    /// The full velocity windows, acceleration included.
    Velocity,
    /// The velocity windows narrowed so that each leg's planned stop ends in the stroke.
    Stoppable,
}

impl Feasibility {
    /// A stage at rest at `pose`.
    pub fn new(geometry: &Geometry, limits: FeasibilityLimits, pose: Pose) -> Feasibility {
        let l = lengths(geometry, &pose);
        let mut stage = Feasibility {
            free_m: limits.legs.free_distance(),
            limits,
            poses: [pose; 2],
            lengths: [l; 2],
            leg_v: [0.0; 6],
        };
        stage.update_leg_velocities();
        stage
    }

    /// `leg_v` of the current `lengths` and step.
    fn update_leg_velocities(&mut self) {
        let dt = self.limits.legs.dt_s;
        let [l1, l2] = &self.lengths;
        self.leg_v = std::array::from_fn(|i| (l1[i] - l2[i]) / dt);
    }

    /// At rest at `pose`.
    pub fn reset(&mut self, geometry: &Geometry, pose: Pose) {
        *self = Feasibility::new(geometry, self.limits, pose);
    }

    /// The history set to the commanded poses `last` and `before` (the one before it), as if
    /// the stage had passed them: for a stage that takes over a motion commanded elsewhere.
    pub fn set_history(&mut self, geometry: &Geometry, last: Pose, before: Pose) {
        self.poses = [last, before];
        self.lengths = [lengths(geometry, &last), lengths(geometry, &before)];
        self.update_leg_velocities();
    }

    /// The limits.
    pub fn limits(&self) -> &FeasibilityLimits {
        &self.limits
    }

    /// Replace the limits (the history is kept).
    pub fn set_limits(&mut self, limits: FeasibilityLimits) {
        self.free_m = limits.legs.free_distance();
        self.limits = limits;
        self.update_leg_velocities();
    }

    /// The last commanded pose.
    pub fn last_pose(&self) -> Pose {
        self.poses[0]
    }

    /// The last two commanded poses `[p₁, p₂]`.
    pub fn last_two(&self) -> [Pose; 2] {
        self.poses
    }

    /// Leg velocities of the last step, m/s.
    pub fn leg_velocities(&self) -> [f64; 6] {
        self.leg_v
    }

    /// Whether `pose` with lengths `l` passes every check from the current history,
    /// including [`Feasibility::stoppable`].
    pub fn admits(&self, pose: &Pose, l: &[f64; 6]) -> bool {
        let e = &self.limits.legs;
        let l1 = &self.lengths[0];
        pose.is_finite()
            && (0..6).all(|i| e.admits_clear_of(l1[i], self.leg_v[i], l[i], self.free_m))
            && self.admits_pose(pose)
            && self.stoppable(pose, l)
    }

    /// The planned stop from `pose` (reached from the last commanded pose in one step, with
    /// lengths `l`): the velocity `v₀` of the step decreasing linearly to zero along its own
    /// direction over the time `T` that keeps every leg's, every translational and every
    /// angular deceleration inside `stop_decel_fraction` of its limit. The pose where it stops,
    /// `pose + v₀·(h + T/2)` (one more step at `v₀`, as [`LegEnvelope::velocity_window`]
    /// assumes, then the ramp), must have its legs inside the stroke and its angles inside
    /// their ranges.
    ///
    /// This is what keeps the stage out of the case where braking is infeasible: a state that
    /// passes can always be followed by the first step of its own stop (the coasting pose
    /// `p₁ + k·(p₁ − p₂)`, `k = 1 − h/T`), which passes again (its stop point moves back by
    /// `D·h²/2`), so the stage never has to set legs one by one.
    pub fn stoppable(&self, pose: &Pose, l: &[f64; 6]) -> bool {
        let lim = &self.limits;
        let e = &lim.legs;
        let h = e.dt_s;
        let (p, p1) = (pose.to_array(), self.poses[0].to_array());
        let l1 = &self.lengths[0];
        let v: [f64; 6] = std::array::from_fn(|i| (p[i] - p1[i]) / h);
        // The fastest leg's speed: `max |Δlᵢ| / h` is `max |Δlᵢ / h|` bit for bit (division
        // by the same positive `h` is correctly rounded, so non-decreasing).
        let dl_max = (0..6).fold(0.0f64, |m, i| m.max((l[i] - l1[i]).abs()));
        let t_stop = self.stop_time(dl_max / h, &v);
        if t_stop.is_nan() {
            return false;
        }
        if t_stop == 0.0 {
            return true;
        }
        let reach = h + 0.5 * t_stop;
        // Legs along their own velocities (the leg envelope's model of a stop, with a gentler
        // deceleration), angles along theirs.
        let legs_stop = (0..6).all(|i| {
            let end = l[i] + (l[i] - l1[i]) * reach / h;
            (e.lo_m - STOP_SLACK_M..=e.hi_m + STOP_SLACK_M).contains(&end)
        });
        legs_stop && (0..3).all(|k| lim.angle_ranges[k].contains(p[3 + k] + v[3 + k] * reach))
    }

    /// The coasting factor of the first step of the planned stop from the last commanded
    /// state ([`Feasibility::stoppable`]): `1 − h/T`.
    fn stop_factor(&self) -> f64 {
        let h = self.limits.legs.dt_s;
        let [p1, p2] = [self.poses[0].to_array(), self.poses[1].to_array()];
        let leg_speed = self.leg_v.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let t_stop = self.stop_time(leg_speed, &std::array::from_fn(|i| (p1[i] - p2[i]) / h));
        if t_stop > h {
            1.0 - h / t_stop
        } else {
            0.0
        }
    }

    /// The time `T` of a linear stop from the fastest leg's speed `leg_speed` and the pose
    /// velocity `pose_v` with every deceleration inside `stop_decel_fraction` of its limit.
    fn stop_time(&self, leg_speed: f64, pose_v: &[f64; 6]) -> f64 {
        let lim = &self.limits;
        let f = lim.stop_decel_fraction;
        // One leg limit for all six: the fastest leg's time is the largest (the division is
        // non-decreasing in the speed).
        let mut t = 0.0f64.max(leg_speed / (f * lim.legs.accel_limit_mps2));
        for k in 0..3 {
            t = t.max(pose_v[k].abs() / (f * lim.translational_accel_mps2[k]));
            t = t.max(pose_v[3 + k].abs() / (f * lim.angle_accel_radps2[k]));
        }
        t
    }

    /// The checks in pose space alone: translational accelerations and angle ranges.
    fn admits_pose(&self, pose: &Pose) -> bool {
        let lim = &self.limits;
        let e = &lim.legs;
        let [p1, p2] = &self.poses;
        let h2 = e.dt_s * e.dt_s;
        let now = [pose.x, pose.y, pose.z];
        let last = [p1.x, p1.y, p1.z];
        let before = [p2.x, p2.y, p2.z];
        let accel_ok = (0..3).all(|k| {
            let a = (now[k] - 2.0 * last[k] + before[k]) / h2;
            let v = (now[k] - last[k]) / e.dt_s;
            a.abs() <= lim.translational_accel_mps2[k] * (1.0 + ACCEL_SLACK)
                && v.abs() <= lim.translational_velocity_mps[k] * (1.0 + ACCEL_SLACK)
        });
        let angles = [pose.psi, pose.theta, pose.phi];
        let angles_ok = (0..3).all(|k| lim.angle_ranges[k].contains(angles[k]));
        pose.is_finite() && accel_ok && angles_ok
    }

    /// One step: the candidate pose (and its lengths, eq. A1) → the commanded pose.
    pub fn step(
        &mut self,
        geometry: &Geometry,
        candidate: &Pose,
        candidate_lengths: &[f64; 6],
    ) -> FeasibleStep {
        let out = if self.admits(candidate, candidate_lengths) {
            FeasibleStep {
                pose: *candidate,
                lengths_m: *candidate_lengths,
                scale: 1.0,
                acted: false,
                fallback: false,
            }
        } else {
            self.replace_gently(geometry, candidate, candidate_lengths)
        };
        self.poses = [out.pose, self.poses[0]];
        self.lengths = [out.lengths_m, self.lengths[0]];
        self.update_leg_velocities();
        out
    }

    /// [`Feasibility::replace`] with the translational acceleration limits cut to the planned
    /// stop's fraction, so that where the stage acts it changes the felt specific force no
    /// harder than it plans to stop (≈ 0.15 g, a cue rather than a 0.6 g jolt). With the full
    /// limits only if that finds no step the full limits admit.
    fn replace_gently(
        &self,
        geometry: &Geometry,
        candidate: &Pose,
        candidate_lengths: &[f64; 6],
    ) -> FeasibleStep {
        let f = self.limits.stop_decel_fraction;
        if f < 1.0 {
            // Only the translational accelerations (what the pilot feels as specific force);
            // the legs keep their full acceleration for a rotation's onset. The planned stop
            // of this pass (`stoppable`) then decelerates at f² of Table I, not f: a stricter
            // plan than the full pass keeps, deliberately. Cutting only the step's limit (the
            // plan at f) was measured on `motiond-2`: the gentle pass fails less, but the
            // states it keeps must be braked harder later; steps whose felt specific force
            // changes by more than 0.5 m/s²: C172 turbulence y 28 → 165 (largest 1.7 → 4.1
            // m/s²), F-16 z 62 → 309, split-S x 1372 → 1760 (correlations within 0.03). A
            // middle pass at half the step limit before the full one was no better either
            // (C172 y 28 → 77, split-S z largest 2.6 → 3.0 m/s², split-S x largest 4.7 → 2.4).
            let mut gentle = *self;
            let lim = &mut gentle.limits;
            lim.translational_accel_mps2 = lim.translational_accel_mps2.map(|a| a * f);
            let out = gentle.replace(geometry, candidate, candidate_lengths, false);
            if !out.fallback && self.admits(&out.pose, &out.lengths_m) {
                return out;
            }
        }
        self.replace(geometry, candidate, candidate_lengths, true)
    }

    /// The step that replaces a failing candidate (see the module). `last`: this pass's step
    /// is the one commanded, whatever it is (the full limits' pass), so where the legs are
    /// braked one by one their pose is held inside Table I (`braked_legs`);
    /// the gentle pass keeps the candidate-nearest braking and is discarded there.
    fn replace(
        &self,
        geometry: &Geometry,
        candidate: &Pose,
        candidate_lengths: &[f64; 6],
        last: bool,
    ) -> FeasibleStep {
        // First the nearest pose inside the angle ranges and the legs' windows: where it
        // passes, that is the step (the motion the limits still allow is kept).
        let target = if candidate.is_finite() {
            self.project(geometry, candidate, Windows::Position)
        } else {
            None
        };
        if let Some((p, l)) = target {
            if self.admits(&p, &l) {
                return FeasibleStep {
                    pose: p,
                    lengths_m: l,
                    scale: 1.0,
                    acted: true,
                    fallback: false,
                };
            }
        }
        let target = target.unwrap_or((*candidate, *candidate_lengths));
        let [p1, p2] = [self.poses[0].to_array(), self.poses[1].to_array()];
        let coast = |k: f64| Pose::from_array(std::array::from_fn(|i| p1[i] + k * (p1[i] - p2[i])));
        let passes = |p: &Pose| {
            let l = lengths(geometry, p);
            self.admits(p, &l).then_some(l)
        };
        // The reference: coasting, else the first step of the planned stop (which passes by
        // construction), else the least deceleration factor k that passes.
        let k_stop = self.stop_factor();
        let reference = passes(&coast(1.0))
            .map(|l| (coast(1.0), l))
            .or_else(|| passes(&coast(k_stop)).map(|l| (coast(k_stop), l)))
            .or_else(|| {
                // Its legs off their windows by the curvature of eq. (A1) along the line.
                self.project(geometry, &coast(k_stop), Windows::Velocity)
                    .filter(|(p, l)| self.admits(p, l))
            })
            .or_else(|| {
                // A leg riding its bound leaves every coasting pose off its window by the
                // curvature of eq. (A1) (≈ 1e-9 m): each sample is also tried projected.
                let (kl, kh) = self.coast_factor_window();
                (0..=8)
                    .map(|j| kh - (kh - kl) * j as f64 / 8.0)
                    .find_map(|k| {
                        passes(&coast(k)).map(|l| (coast(k), l)).or_else(|| {
                            self.project(geometry, &coast(k), Windows::Velocity)
                                .filter(|(p, l)| self.admits(p, l))
                        })
                    })
            })
            .or_else(|| {
                // A leg riding its bound with a little velocity into it (mm/s) carries that
                // velocity through a long planned stop (a roll rate's) past the stroke: the
                // first step of the stop projected onto windows that leave every leg room
                // for its part of the plan. Only in the last pass: the gentle pass's
                // failures go to the full limits as before, so no step changes that was
                // not braked leg by leg.
                last.then(|| self.project(geometry, &coast(k_stop), Windows::Stoppable))
                    .flatten()
                    .filter(|(p, l)| self.admits(p, l))
            });
        // A step that departs from legs braked one by one is counted as the fallback, whatever
        // the bisection then keeps of the candidate.
        let braked = reference.is_none();
        let (reference, ref_lengths) = match reference {
            Some(r) => r,
            None => {
                // The legs need different decelerations: each leg takes a velocity of its
                // window (exact for the envelope; see `braked_legs` for which), the pose
                // solved from those lengths.
                let b = self.braked_legs(geometry, candidate, candidate_lengths, last);
                if !self.admits_pose(&b.pose) {
                    return b;
                }
                (b.pose, b.lengths_m)
            }
        };
        if !candidate.is_finite() {
            return FeasibleStep {
                pose: reference,
                lengths_m: ref_lengths,
                scale: 0.0,
                acted: true,
                fallback: braked,
            };
        }
        let (r, c) = (reference.to_array(), target.0.to_array());
        let along = |s: f64| Pose::from_array(std::array::from_fn(|i| r[i] + s * (c[i] - r[i])));
        // `along(0)` passes; bisection for the largest fraction that does.
        let (mut lo, mut hi) = (0.0, 1.0);
        let mut best = (reference, ref_lengths);
        for _ in 0..BISECTION_STEPS {
            let mid = 0.5 * (lo + hi);
            let p = along(mid);
            match passes(&p) {
                Some(l) => {
                    lo = mid;
                    best = (p, l);
                }
                None => hi = mid,
            }
        }
        if lo < STUCK_SCALE {
            // Most of the step lost: the nearest pose inside every leg's full window, if it
            // passes, keeps more of the motion than the step slowed along its direction.
            if let Some((p, l)) = self.project(geometry, candidate, Windows::Velocity) {
                if self.admits(&p, &l) {
                    return FeasibleStep {
                        pose: p,
                        lengths_m: l,
                        scale: lo,
                        acted: true,
                        fallback: false,
                    };
                }
            }
        }
        FeasibleStep {
            pose: best.0,
            lengths_m: best.1,
            scale: lo,
            acted: true,
            fallback: braked,
        }
    }

    /// The candidate with its angles clamped into their ranges, then projected onto the legs'
    /// windows of the next length ([`projection::project`]), as `windows` says which:
    ///
    /// - [`Windows::Position`]: what the stroke and the braking distance allow
    ///   ([`LegEnvelope::position_window`]). The acceleration window is left to the scaled
    ///   step that follows: a step too abrupt is slowed along its own direction, only a step
    ///   into a bound changes direction.
    /// - [`Windows::Velocity`]: the full windows, acceleration included
    ///   ([`LegEnvelope::velocity_window`]).
    /// - [`Windows::Stoppable`]: those, each narrowed to the velocities whose planned stop
    ///   ([`Feasibility::stoppable`]: one more step, then a linear ramp over `T`) ends inside
    ///   the stroke: `l₁ + v·(2h + T/2)` within `[lo, hi]`. `T` is the stop time of the
    ///   clamped candidate's own step, which the projection changes by a leg's few mm/s at
    ///   most; [`Feasibility::admits`] checks the result again.
    fn project(
        &self,
        geometry: &Geometry,
        candidate: &Pose,
        windows: Windows,
    ) -> Option<(Pose, [f64; 6])> {
        let lim = &self.limits;
        let e = &lim.legs;
        let h = e.dt_s;
        let mut c = *candidate;
        c.psi = lim.angle_ranges[0].clamp(c.psi);
        c.theta = lim.angle_ranges[1].clamp(c.theta);
        c.phi = lim.angle_ranges[2].clamp(c.phi);
        let lc = lengths(geometry, &c);
        let [l1, l2] = &self.lengths;
        // The planned stop's travel per unit of leg velocity, for `Stoppable`.
        let travel = if windows == Windows::Stoppable {
            let (p, p0) = (c.to_array(), self.poses[0].to_array());
            let v: [f64; 6] = std::array::from_fn(|i| (p[i] - p0[i]) / h);
            let dl_max = (0..6).fold(0.0f64, |m, i| m.max((lc[i] - l1[i]).abs()));
            let t_stop = self.stop_time(dl_max / h, &v);
            if !t_stop.is_finite() {
                return None;
            }
            Some(2.0 * h + 0.5 * t_stop)
        } else {
            None
        };
        let mut w = [(0.0, 0.0); 6];
        for i in 0..6 {
            let (mut lo, mut hi) = match windows {
                Windows::Position => e.position_window(l1[i]),
                Windows::Velocity | Windows::Stoppable => {
                    e.velocity_window(l1[i], (l1[i] - l2[i]) / h)
                }
            };
            if let Some(travel) = travel {
                // Half the plan's slack, so the check that follows passes with room to spare.
                lo = lo.max((e.lo_m - 0.5 * STOP_SLACK_M - l1[i]) / travel);
                hi = hi.min((e.hi_m + 0.5 * STOP_SLACK_M - l1[i]) / travel);
            }
            if lo > hi {
                return None;
            }
            w[i] = ((l1[i] + lo * h).max(e.lo_m), (l1[i] + hi * h).min(e.hi_m));
        }
        projection::project(geometry, &c, &lc, &w)
    }

    /// The window `[k_lo, k_hi] ⊂ [0, 1]` of coasting factors `k` (pose `p₁ + k·(p₁ − p₂)`)
    /// that the limits allow to first order: each leg's velocity `≈ k·v_i` inside its
    /// window, each translational acceleration `(k − 1)·ẋ/h` inside Table I, each angle
    /// inside its range. Empty windows collapse to `k_hi`.
    fn coast_factor_window(&self) -> (f64, f64) {
        let lim = &self.limits;
        let e = &lim.legs;
        let dt = e.dt_s;
        let (mut kl, mut kh) = (0.0f64, 1.0f64);
        // Keep k with k·v inside [lo, hi], for v ≠ 0.
        let mut bound = |v: f64, lo: f64, hi: f64| {
            if v > 0.0 {
                kl = kl.max(lo / v);
                kh = kh.min(hi / v);
            } else if v < 0.0 {
                kl = kl.max(hi / v);
                kh = kh.min(lo / v);
            }
        };
        let [l1, l2] = &self.lengths;
        for i in 0..6 {
            let v = (l1[i] - l2[i]) / dt;
            if v.abs() < LEG_AT_REST_MPS {
                // A leg at rest (on its bound, to rounding) bounds no coasting factor: a
                // velocity of −1e-9 m/s against a window [0, …] would close the window at 0.
                continue;
            }
            let (lo, hi) = e.velocity_window(l1[i], v);
            bound(v, lo, hi);
        }
        let [p1, p2] = [self.poses[0].to_array(), self.poses[1].to_array()];
        for k in 0..3 {
            // (k − 1)·v/dt inside ±A  ⇔  k·v inside [v − A·dt, v + A·dt].
            let v = (p1[k] - p2[k]) / dt;
            let a = lim.translational_accel_mps2[k] * dt;
            bound(v, v - a, v + a);
            let vmax = lim.translational_velocity_mps[k];
            bound(v, -vmax, vmax);
            // Angle: a₁ + k·(a₁ − a₂) inside the range.
            let r = lim.angle_ranges[k];
            let d = p1[3 + k] - p2[3 + k];
            bound(d, r.neg - p1[3 + k], r.pos - p1[3 + k]);
        }
        let kh = kh.clamp(0.0, 1.0);
        (kl.clamp(0.0, kh), kh)
    }

    /// Each leg at the velocity of its window nearest to the candidate's (as the daemon's
    /// limiter does); the pose solved from the lengths (flagged `fallback`; the lengths are
    /// exact for the envelope, the pose to the inverse transform's tolerance).
    ///
    /// In the step's last pass (`towards_coasting`), where that pose passes Table I's
    /// translational limits or the angle ranges no more (each leg at its window's edge, the
    /// legs' accelerations add up in the pose: −11.3 m/s² against 5.88 in the unit test),
    /// each leg's velocity is drawn from there towards the one of its window nearest its own
    /// (coasting: the least acceleration of each leg, so of the pose), `own + s·(edge − own)`
    /// for s = 7/8, 6/8, … 0, and the first pose that passes is taken. Coasting alone (s = 0
    /// at once) was tried and dropped: the legs then run on where the candidate turns (on the
    /// F-16 flight with `table-v`, untrimmed, the fallback went from 2 steps to 304).
    fn braked_legs(
        &self,
        geometry: &Geometry,
        candidate: &Pose,
        candidate_lengths: &[f64; 6],
        towards_coasting: bool,
    ) -> FeasibleStep {
        let first = self.braked_legs_towards(geometry, candidate, candidate_lengths, 1.0);
        if !towards_coasting || self.admits_pose(&first.pose) {
            return first;
        }
        let angle_excess = self.angle_excess(&first.pose);
        let mut least = (self.accel_ratio(&first.pose), first);
        for k in 1..=8 {
            let s = 1.0 - f64::from(k) / 8.0;
            let b = self.braked_legs_towards(geometry, candidate, candidate_lengths, s);
            if self.admits_pose(&b.pose) {
                return b;
            }
            let r = self.accel_ratio(&b.pose);
            if r < least.0 && self.angle_excess(&b.pose) <= angle_excess {
                least = (r, b);
            }
        }
        // No blend passes (the legs' windows and Table I leave no common step: the legs, the
        // hardware's own envelope, win): of those no further past an angle range than the
        // candidate-nearest one, the one past Table I's acceleration the least.
        least.1
    }

    /// How far `pose` is past its Table I angle ranges, rad (the largest of the three; NaN
    /// counts as infinite).
    fn angle_excess(&self, pose: &Pose) -> f64 {
        let a = [pose.psi, pose.theta, pose.phi];
        (0..3).fold(0.0, |m: f64, k| {
            let r = self.limits.angle_ranges[k];
            let e = (r.neg - a[k]).max(a[k] - r.pos);
            if e.is_nan() {
                f64::INFINITY
            } else {
                m.max(e)
            }
        })
    }

    /// The largest translational acceleration of `pose` after the last two commanded poses,
    /// as a fraction of Table I's on its axis (NaN counts as infinite).
    fn accel_ratio(&self, pose: &Pose) -> f64 {
        let lim = &self.limits;
        let h2 = lim.legs.dt_s * lim.legs.dt_s;
        let [p1, p2] = &self.poses;
        let a = [
            pose.x - 2.0 * p1.x + p2.x,
            pose.y - 2.0 * p1.y + p2.y,
            pose.z - 2.0 * p1.z + p2.z,
        ];
        (0..3).fold(0.0, |m: f64, k| {
            let r = (a[k] / h2).abs() / lim.translational_accel_mps2[k];
            if r.is_nan() {
                f64::INFINITY
            } else {
                m.max(r)
            }
        })
    }

    /// [`Feasibility::braked_legs`] with each leg's velocity `s` of the way from the one of
    /// its window nearest its own (`s = 0`) to the one nearest the candidate's (`s = 1`).
    fn braked_legs_towards(
        &self,
        geometry: &Geometry,
        candidate: &Pose,
        candidate_lengths: &[f64; 6],
        s: f64,
    ) -> FeasibleStep {
        let e = &self.limits.legs;
        let [l1, l2] = &self.lengths;
        let l: [f64; 6] = std::array::from_fn(|i| {
            let v = (l1[i] - l2[i]) / e.dt_s;
            let (lo, hi) = e.velocity_window(l1[i], v);
            let wanted = (candidate_lengths[i] - l1[i]) / e.dt_s;
            let wanted = if wanted.is_finite() { wanted } else { v };
            let v_new = if lo <= hi {
                // Between the window's velocity nearest the candidate's (s = 1, exactly) and
                // the one nearest its own (s = 0): both in the window, so is the blend.
                let edge = wanted.clamp(lo, hi);
                if s == 1.0 {
                    edge
                } else {
                    let own = v.clamp(lo, hi);
                    (own + s * (edge - own)).clamp(lo, hi)
                }
            } else {
                0.0f64.clamp(
                    v - e.accel_limit_mps2 * e.dt_s,
                    v + e.accel_limit_mps2 * e.dt_s,
                )
            };
            (l1[i] + v_new * e.dt_s).clamp(e.lo_m, e.hi_m)
        });
        let guess = if candidate.is_finite() {
            *candidate
        } else {
            self.poses[0]
        };
        let [p1, p2] = [self.poses[0].to_array(), self.poses[1].to_array()];
        let coast = Pose::from_array(std::array::from_fn(|i| 2.0 * p1[i] - p2[i]));
        let solved = solve(geometry, &l, &coast, &NewtonOptions::default())
            .or_else(|_| solve(geometry, &l, &guess, &NewtonOptions::default()));
        match solved {
            Ok(s) => FeasibleStep {
                pose: s.pose,
                lengths_m: l,
                scale: 0.0,
                acted: true,
                fallback: true,
            },
            // Not reachable for lengths next to a solved pose; hold the last pose exactly.
            Err(_) => FeasibleStep {
                pose: self.poses[0],
                lengths_m: self.lengths[0],
                scale: 0.0,
                acted: true,
                fallback: true,
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::limits::envelope::DEFAULT_LENGTH_MARGIN_M;

    /// The second differences of the pose `p` after `p1`, `p2`, per component.
    fn accel(p: &Pose, p1: &Pose, p2: &Pose, h: f64) -> [f64; 6] {
        let (p, p1, p2) = (p.to_array(), p1.to_array(), p2.to_array());
        std::array::from_fn(|k| (p[k] - 2.0 * p1[k] + p2[k]) / (h * h))
    }

    /// The base moving at 0.5 m/s in x, the candidate a jump away. Each leg braked to its
    /// window's edge nearest the candidate's velocity (±0.6 g each, the daemon limiter's
    /// way) adds up in the pose past Table I's translational acceleration; in the last
    /// pass the legs are drawn towards their own velocities until the pose passes (here
    /// half-way), and coasting alone keeps the pose within the curvature of eq. (A1) of
    /// coasting.
    #[test]
    fn braked_legs_keep_the_pose_inside_table_i_in_the_last_pass() {
        let g = Geometry::langley_default();
        let h = 0.002;
        let limits = FeasibilityLimits::table_i(&g, DEFAULT_LENGTH_MARGIN_M, h);
        let before = Pose::NEUTRAL;
        let last = Pose {
            x: 0.5 * h,
            ..Pose::NEUTRAL
        };
        let mut f = Feasibility::new(&g, limits, last);
        f.set_history(&g, last, before);
        let candidate = Pose {
            x: -0.2,
            y: 0.15,
            theta: 0.1,
            ..Pose::NEUTRAL
        };
        let cl = lengths(&g, &candidate);
        let ax = limits.translational_accel_mps2;
        // The candidate-nearest braking (the gentle pass's, and the last pass's before):
        // past Table I.
        let edge = f.braked_legs(&g, &candidate, &cl, false);
        assert!(edge.fallback);
        let a = accel(&edge.pose, &last, &before, h);
        assert!(
            (0..3).any(|k| a[k].abs() > ax[k] * 1.5),
            "{a:?} against {ax:?}"
        );
        assert!(!f.admits_pose(&edge.pose));
        // The last pass: inside Table I, and still braking towards the candidate.
        let held = f.braked_legs(&g, &candidate, &cl, true);
        assert!(held.fallback);
        assert!(f.admits_pose(&held.pose));
        let a = accel(&held.pose, &last, &before, h);
        for k in 0..3 {
            assert!(a[k].abs() <= ax[k] * (1.0 + ACCEL_SLACK), "{k}: {a:?}");
        }
        // Half-way (s = ½): x at −5.65 of Table I's 5.88 m/s² (0.6 g).
        assert!(
            a[0] < -0.9 * ax[0],
            "x braked towards the candidate: {}",
            a[0]
        );
        // Coasting: the pose's acceleration within 0.1 m/s² (0.015 here).
        let coast = f.braked_legs_towards(&g, &candidate, &cl, 0.0);
        let a = accel(&coast.pose, &last, &before, h);
        for k in 0..3 {
            assert!(a[k].abs() < 0.1, "{k}: {a:?}");
        }
    }
    /// Two commanded poses of the F-16 turns (`data/validation/jsbsim-f16-turns.csv`,
    /// `motiond-2`, t ≈ 47.73 s, from `replay --diagnostics`): legs 3 and 6 at the velocity
    /// limit, leg 2 on its upper bound with 0.4 mm/s into it, the roll's planned stop
    /// ≈ 1 s. Coasting carries leg 2 ≈ 0.2 mm past the stroke over that stop, as does every
    /// coasting factor; the stop-aware projection finds the step, so no leg is braked one
    /// by one (the stage fell back on 4 steps of that flight before it).
    #[test]
    fn a_leg_riding_its_bound_through_a_long_stop_is_not_braked_leg_by_leg() {
        let g = Geometry::langley_default();
        let h = 0.002;
        let limits = FeasibilityLimits::table_i(&g, DEFAULT_LENGTH_MARGIN_M, h);
        let before = Pose::from_array([
            -0.395632915,
            0.260177093,
            -0.360773057,
            -0.194712737,
            0.307397575,
            -0.16839153,
        ]);
        let last = Pose::from_array([
            -0.394606398,
            0.260262971,
            -0.360407225,
            -0.194592041,
            0.307675988,
            -0.168259974,
        ]);
        let mut f = Feasibility::new(&g, limits, last);
        f.set_history(&g, last, before);
        let l1 = lengths(&g, &last);
        let e = limits.legs;
        assert!(
            e.hi_m - l1[1] < 1e-4,
            "leg 2 on its bound: {}",
            e.hi_m - l1[1]
        );
        let (b, a) = (before.to_array(), last.to_array());
        let coast = Pose::from_array(std::array::from_fn(|i| 2.0 * a[i] - b[i]));
        let cl = lengths(&g, &coast);
        assert!(!f.admits(&coast, &cl), "coasting is not stoppable here");
        let out = f.replace_gently(&g, &coast, &cl);
        assert!(!out.fallback);
        assert!(f.admits(&out.pose, &out.lengths_m));
        // Still moving with the motion: within 5 µm (and µrad) of coasting.
        let (o, c) = (out.pose.to_array(), coast.to_array());
        let off = (0..6).fold(0.0f64, |m, i| m.max((o[i] - c[i]).abs()));
        assert!(off < 5e-6, "{off}");
        // Ten more steps of the same candidate motion stay clear of the fallback.
        let mut p = [last, before];
        for k in 0..10 {
            let (a, b) = (p[0].to_array(), p[1].to_array());
            let c = Pose::from_array(std::array::from_fn(|i| 2.0 * a[i] - b[i]));
            let s = f.step(&g, &c, &lengths(&g, &c));
            assert!(!s.fallback, "step {k}");
            p = [s.pose, p[0]];
        }
    }
}

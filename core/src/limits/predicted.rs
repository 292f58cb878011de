//! Predicted translational position limits (seed Appendix A, eqs. A7–A11).
//!
//! For x (and likewise y, z): with the other five degrees of freedom held at their current
//! values, leg `j`'s length is a quadratic in x, `x² + 2 G_j x + E_j = l_j²` (eq. A8). Setting
//! the currently **longest** leg to `l_max` and the currently **shortest** to `l_min` (eq. A11)
//! gives two predicted excursions; the root in the direction of the velocity is taken.
//! Imaginary roots are ignored. The two predictions and the standard limit are compared and
//! the smallest in magnitude wins.
//!
//! Reviewed against Appendix A; two readings and one addition, each commented in the code:
//! - "the root with the sign of the velocity" is taken as the **first crossing from the
//!   current position** in that direction. Appendix A premises one root each side; that holds
//!   for the longest leg, but the shortest leg's two roots at `l_min` usually lie on one side
//!   (e.g. both below in heave); the nearer one is the crossing, the farther one is the cab
//!   passing through the floor joint and is not a limit.
//! - "the smallest (in absolute value) of the three" is taken as the nearest in the direction
//!   of motion. They agree whenever the candidates lie on the far side of zero; where they do
//!   not (the current position already off neutral), the nearest is the one reached first.
//! - A leg already at or past its end (outside Appendix A's premise: a fault, or rounding on a
//!   boundary) limits the direction that drives it further out at the current position.
//!
//! **Optimism.** The prediction watches only the two extreme legs: another leg can reach its
//! end first, and the prediction then promises travel that does not exist. Measured on the
//! Langley base against the exact reach ([`crate::limits::reach()`]), with Table I as the
//! standard limits (`core/tests/limits_properties.rs`): over a 1500-pose sample of the
//! workspace the prediction lies beyond the exact limit by more than 1 cm in 31 % of
//! directions, p99 1.40 m, worst 2.37 m (documented margin 2.45 m); near neutral (poses within
//! a tenth of the workspace box) 15 %, p99 0.14 m, worst 0.32 m (margin 0.35 m). It is optimistic
//! where the motion is stopped by a leg that is neither the longest nor the shortest, typically
//! when the motion shortens the longest leg or lengthens the shortest one, and worst in
//! symmetric poses where the legs tie: in pure heave at z = 0.5 m all legs are equal and the
//! prediction returns Table I's x range [−1.219, 1.245] m where the base reaches only
//! [−0.775, 0.426] m. It is exact whenever the limiting leg is the longest at `l_max` or the
//! shortest at `l_min` (property-tested). [`crate::limits::reach::translation_limits`]
//! computes the same quantity over all six legs (never optimistic, same output type).

use nalgebra::Vector3;
use serde::{Deserialize, Serialize};

use crate::geometry::Geometry;
use crate::kinematics::extension::leg_vectors_with;
use crate::limits::standard::StandardLimits;
use crate::pose::Pose;
use crate::rotation::EulerTrig;

/// Predicted limits of x, y, z, m (absolute positions in the fixed frame, z down).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct PredictedLimits {
    /// `[x, y, z]` limits on the negative side (each ≤ the current position when reachable).
    pub neg: [f64; 3],
    /// `[x, y, z]` limits on the positive side.
    pub pos: [f64; 3],
}

impl PredictedLimits {
    /// The limit of axis `k` in the direction of `velocity` (positive side for `v ≥ 0`).
    #[inline]
    pub fn in_direction(&self, k: usize, velocity: f64) -> f64 {
        if velocity >= 0.0 {
            self.pos[k]
        } else {
            self.neg[k]
        }
    }
}

/// Both-sided predicted limits of x, y, z at `pose` (Appendix A applied to each sign).
///
/// `standard` supplies the "standard x limit value" (Table I); the result on each side is the
/// smallest in magnitude of the standard limit and the real roots of eq. (A8) for the longest
/// leg at `l_max` and eq. (A11) for the shortest leg at `l_min`.
pub fn predict_both(
    geometry: &Geometry,
    pose: &Pose,
    standard: &StandardLimits,
) -> PredictedLimits {
    let trig = EulerTrig::new(pose.psi, pose.theta, pose.phi);
    predict_both_with(geometry, pose, &trig, standard)
}

/// [`predict_both`] with the sines and cosines of the pose's angles already computed
/// (`trig` must be `EulerTrig::new(pose.psi, pose.theta, pose.phi)`).
pub fn predict_both_with(
    geometry: &Geometry,
    pose: &Pose,
    trig: &EulerTrig,
    standard: &StandardLimits,
) -> PredictedLimits {
    let r = pose.translation();
    // l⃗_i = T·D_i + R − F_i (eq. A1), by coordinate.
    let [lx, ly, lz] = leg_vectors_with(geometry, &trig.rows(), [r.x, r.y, r.z]);
    let squared: [f64; 6] = std::array::from_fn(|i| lx[i] * lx[i] + ly[i] * ly[i] + lz[i] * lz[i]);
    // The longest (j) and the shortest (k) leg now.
    let (mut j, mut k) = (0, 0);
    for i in 1..6 {
        if squared[i] > squared[j] {
            j = i;
        }
        if squared[i] < squared[k] {
            k = i;
        }
    }
    let lengths = [squared[j].sqrt(), squared[k].sqrt()];
    // l⃗_i = w_i + R with w_i = T·D_i − F_i (eq. A1).
    let w_long = Vector3::new(lx[j], ly[j], lz[j]) - r;
    let w_short = Vector3::new(lx[k], ly[k], lz[k]) - r;
    let mut out = PredictedLimits::default();
    for axis in 0..3 {
        let std_range = standard.position[axis];
        let mut neg = std_range.neg;
        let mut pos = std_range.pos;
        let s0 = r[axis];
        for (w, target, current) in [
            (&w_long, geometry.l_max(), lengths[0]),
            (&w_short, geometry.l_min(), lengths[1]),
        ] {
            // A leg already at or past its end (a fault, or rounding at the boundary): in the
            // direction that drives it further out the limit is the current position.
            // (Appendix A assumes the base inside its stroke and does not cover this case.)
            let over = if target == geometry.l_max() {
                current >= target
            } else {
                current <= target
            };
            if over {
                // d(l²)/ds = 2(s + G) at s = s0 (eq. A8); the sign says which way lengthens.
                let lengthens_forward = s0 + w[axis] >= 0.0;
                let outward_forward = lengthens_forward == (target == geometry.l_max());
                if outward_forward {
                    pos = pos.min(s0);
                } else {
                    neg = neg.max(s0);
                }
            }
            if let Some((lo, hi)) = roots(w, &r, axis, target) {
                // Appendix A takes the root with the sign of the velocity, premised on one
                // root each side. We take the first crossing from the current position in
                // each direction: the same root whenever that premise holds, and still the
                // right one when both roots lie on one side (the shortest leg outside its
                // l_min sphere). The smallest magnitude wins against the standard limit
                // ("the smallest (in absolute value) of the three is chosen").
                for root in [lo, hi] {
                    if root >= s0 {
                        pos = pos.min(root);
                    }
                    if root <= s0 {
                        neg = neg.max(root);
                    }
                }
            }
        }
        out.neg[axis] = neg;
        out.pos[axis] = pos;
    }
    out
}

/// The Appendix A prediction in the direction of each velocity component, m:
/// `[x_l, y_l, z_l]` (the positive-side limit where the velocity is ≥ 0, else the negative).
pub fn predict(
    geometry: &Geometry,
    pose: &Pose,
    velocity: [f64; 3],
    standard: &StandardLimits,
) -> [f64; 3] {
    let both = predict_both(geometry, pose, standard);
    std::array::from_fn(|k| both.in_direction(k, velocity[k]))
}

/// Roots of eq. (A8) in axis `axis`: `s² + 2 G s + E = target²`, where `s` is the absolute
/// position along the axis, `G = w_axis + (other translations' contribution = 0)` and `E` the
/// squared norm of the rest. `None` for imaginary roots.
#[inline]
fn roots(w: &Vector3<f64>, r: &Vector3<f64>, axis: usize, target: f64) -> Option<(f64, f64)> {
    // l⃗ = w + R; split off the axis component: l⃗ = (w + R with R_axis = 0) + s·e_axis.
    let mut c = w + r;
    c[axis] = w[axis];
    // Seed eq. (A8): s² + 2 G_j s + E_j = l_j², G_j = c_axis (A9), E_j = |c|² (A10).
    let g = c[axis];
    let e = c.norm_squared();
    let disc = g * g - e + target * target;
    if disc < 0.0 {
        return None; // imaginary roots are not considered (Appendix A)
    }
    let sq = disc.sqrt();
    Some((-g - sq, -g + sq))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::extension::lengths;

    #[test]
    fn at_neutral_x_prediction_puts_a_leg_at_its_end() {
        let g = Geometry::langley_default();
        let p = predict_both(&g, &Pose::NEUTRAL, &StandardLimits::table_i());
        // At the zero pose all legs are equal; the root for the "longest" leg at l_max is a
        // real limit of that leg.
        for axis in 0..3 {
            assert!(p.neg[axis] < 0.0 && p.pos[axis] > 0.0);
        }
        // z up (negative) is limited by the legs reaching l_max, or by Table I's 0.991 m.
        let up = Pose {
            z: p.neg[2],
            ..Pose::NEUTRAL
        };
        let l = lengths(&g, &up);
        let max = l.iter().cloned().fold(f64::MIN, f64::max);
        assert!(max <= g.l_max() + 1e-9 || (p.neg[2] + 0.991).abs() < 1e-12);
    }

    #[test]
    fn direction_follows_velocity_sign() {
        let g = Geometry::langley_default();
        let pose = Pose {
            x: 0.3,
            theta: 0.1,
            ..Pose::NEUTRAL
        };
        let s = StandardLimits::table_i();
        let both = predict_both(&g, &pose, &s);
        let fwd = predict(&g, &pose, [1.0, -1.0, 0.0], &s);
        assert_eq!(fwd[0], both.pos[0]);
        assert_eq!(fwd[1], both.neg[1]);
        assert_eq!(fwd[2], both.pos[2]);
    }
}

//! The pose nearest to a candidate whose six legs lie inside given length windows.
//!
//! Not a block of the seed. Used by the feasibility stage ([`super::feasibility`]) when a
//! candidate pose would take a leg outside its window: scaling the whole step back towards
//! the last pose would then freeze every degree of freedom as long as one leg is pinned at its
//! bound (and the washout keeps asking for the same direction, a dead lock); projecting keeps
//! the motion the legs still allow.
//!
//! The problem: minimise `‖p − p_c‖²_W` (weighted in pose space) subject to
//! `a_i ≤ l_i(p) ≤ b_i`. Linearised at the candidate, `p = p_c + M·(q − l_c)` with
//! `M = J⁻¹` (eq. A1's Jacobian inverted), it is a box-constrained quadratic programme in the
//! lengths `q` with the Hessian `H = Mᵀ W M`, solved by an active set (a leg outside its
//! window is fixed at its nearer bound, the others take the least-squares remainder; at most
//! six rounds). The pose is then solved exactly from the lengths (Newton–Raphson), so the
//! lengths are exact and the pose is exact for them. Written here because it is six
//! variables on the stack inside the fixed-rate step: a general QP crate would allocate.

use nalgebra::{Matrix6, Vector6};

use crate::geometry::Geometry;
use crate::kinematics::{jacobian, solve, NewtonOptions};
use crate::pose::Pose;

/// Weights of the pose error `[x, y, z, ψ, θ, φ]` (m⁻², rad⁻²): an angle error of 1 rad
/// costs as much as a translation error of 2 m, so the translation gives way first (the
/// angles carry the sustained tilt and the rate cues).
pub const POSE_WEIGHTS: [f64; 6] = [1.0, 1.0, 1.0, 4.0, 4.0, 4.0];

/// The nearest pose to `candidate` (lengths `candidate_lengths`) with leg `i` inside
/// `windows[i] = (a_i, b_i)`, and its lengths; `None` when the Jacobian is singular or the
/// pose cannot be solved.
pub fn project(
    geometry: &Geometry,
    candidate: &Pose,
    candidate_lengths: &[f64; 6],
    windows: &[(f64, f64); 6],
) -> Option<(Pose, [f64; 6])> {
    // An inverted window (a leg already past its stroke end, whose velocity window the
    // stroke clamps cut) has no point to project on, and `f64::clamp` would panic on it.
    if windows
        .iter()
        .any(|&(a, b)| a.is_nan() || b.is_nan() || a > b)
    {
        return None;
    }
    let m = jacobian(geometry, candidate).try_inverse()?;
    let w = Matrix6::from_diagonal(&Vector6::from(POSE_WEIGHTS));
    let hess = m.transpose() * w * m;
    let lc = candidate_lengths;
    let clamp = |i: usize, x: f64| x.clamp(windows[i].0, windows[i].1);
    let mut active = [false; 6];
    let mut delta = Vector6::zeros();
    for i in 0..6 {
        if clamp(i, lc[i]) != lc[i] {
            active[i] = true;
            delta[i] = clamp(i, lc[i]) - lc[i];
        }
    }
    if !active.iter().any(|&a| a) {
        return Some((*candidate, *lc));
    }
    for _ in 0..6 {
        // Rows of active legs: δ_i fixed; rows of free legs: ∂/∂δ_i of the cost = 0.
        let mut a = hess;
        let mut rhs = Vector6::zeros();
        for i in 0..6 {
            if active[i] {
                a.set_row(i, &Vector6::ith(i, 1.0).transpose());
                rhs[i] = delta[i];
            }
        }
        delta = a.lu().solve(&rhs)?;
        let mut grew = false;
        for i in 0..6 {
            let q = lc[i] + delta[i];
            if !active[i] && clamp(i, q) != q {
                active[i] = true;
                delta[i] = clamp(i, q) - lc[i];
                grew = true;
            }
        }
        if !grew {
            break;
        }
    }
    let q: [f64; 6] = std::array::from_fn(|i| clamp(i, lc[i] + delta[i]));
    let step = m * Vector6::from_fn(|i, _| q[i] - lc[i]);
    let c = candidate.to_array();
    let guess = Pose::from_array(std::array::from_fn(|i| c[i] + step[i]));
    let solved = solve(geometry, &q, &guess, &NewtonOptions::default()).ok()?;
    solved.pose.is_finite().then_some((solved.pose, q))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::lengths;

    #[test]
    fn a_candidate_inside_its_windows_is_kept() {
        let g = Geometry::langley_default();
        let p = Pose::from_array([0.1, -0.05, 0.02, 0.01, 0.05, -0.03]);
        let l = lengths(&g, &p);
        let w = l.map(|x| (x - 0.01, x + 0.01));
        let (q, ql) = project(&g, &p, &l, &w).unwrap();
        assert_eq!(q, p);
        assert_eq!(ql, l);
    }

    #[test]
    fn one_pinned_leg_leaves_the_other_degrees_of_freedom_moving() {
        let g = Geometry::langley_default();
        let p = Pose::from_array([0.2, 0.0, 0.0, 0.0, 0.1, 0.0]);
        let l = lengths(&g, &p);
        // Leg 3 may not go below 5 mm short of its candidate length's neighbourhood.
        let mut w = l.map(|x| (x - 1.0, x + 1.0));
        w[2] = (l[2] + 0.005, l[2] + 1.0);
        let (q, ql) = project(&g, &p, &l, &w).unwrap();
        let exact = lengths(&g, &q);
        for i in 0..6 {
            assert!((exact[i] - ql[i]).abs() < 1e-9, "leg {i}");
            assert!(
                ql[i] >= w[i].0 - 1e-12 && ql[i] <= w[i].1 + 1e-12,
                "leg {i}"
            );
        }
        assert!((ql[2] - (l[2] + 0.005)).abs() < 1e-12);
        // The pose moved by a fraction of the leg's 5 mm (the weighted least-squares share of
        // six degrees of freedom), not frozen and not far.
        let d: f64 = q
            .to_array()
            .iter()
            .zip(p.to_array())
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(d > 0.001 && d < 0.005, "{d}");
    }

    /// A leg already past its stroke end leaves its window inverted (the velocity window
    /// cut by the stroke); there is nothing to project on, and no panic (`f64::clamp`
    /// panics on an inverted range: seen from a stage whose history was 2 mm past `hi`).
    #[test]
    fn an_inverted_or_non_finite_window_projects_nowhere() {
        let g = Geometry::langley_default();
        let p = Pose::from_array([0.1, -0.05, 0.02, 0.01, 0.05, -0.03]);
        let l = lengths(&g, &p);
        let mut w = l.map(|x| (x - 0.01, x + 0.01));
        w[1] = (4.13102, 4.1302);
        assert!(project(&g, &p, &l, &w).is_none());
        w[1] = (f64::NAN, 4.1302);
        assert!(project(&g, &p, &l, &w).is_none());
    }
}

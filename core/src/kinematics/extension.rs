//! The actuator extension transformation (seed Appendix A, eq. A1):
//! `l⃗_i = [T]·D⃗_i + R⃗ − F⃗_i`, `l_i = |l⃗_i|`, with `T` of eq. (A2).

use nalgebra::{Matrix6, Vector3};

use crate::geometry::Geometry;
use crate::pose::Pose;
use crate::rotation::EulerTrig;

/// The six legs at one pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Legs {
    /// Actuator lengths `l_i`, m.
    pub lengths: [f64; 6],
    /// Unit leg vectors `l⃗_i / l_i` (inertial frame, pointing from the lower to the upper joint).
    pub units: [Vector3<f64>; 6],
    /// Upper joints rotated into the inertial frame, `[T]·D⃗_i`, m.
    pub rotated_upper: [Vector3<f64>; 6],
}

/// Lengths, unit vectors and rotated upper joints at `pose` (eq. A1).
#[inline]
pub fn legs(geometry: &Geometry, pose: &Pose) -> Legs {
    let t = EulerTrig::new(pose.psi, pose.theta, pose.phi).matrix();
    let r = pose.translation();
    let mut lengths = [0.0; 6];
    let mut units = [Vector3::zeros(); 6];
    let mut rotated_upper = [Vector3::zeros(); 6];
    for i in 0..6 {
        let b = t * geometry.upper()[i];
        // Seed eq. (A1): l_i = T·D_i + R − F_i.
        let l = b + r - geometry.lower()[i];
        let n = l.norm();
        lengths[i] = n;
        units[i] = l / n;
        rotated_upper[i] = b;
    }
    Legs {
        lengths,
        units,
        rotated_upper,
    }
}

/// The six actuator lengths at `pose`, m (eq. A1).
#[inline]
pub fn lengths(geometry: &Geometry, pose: &Pose) -> [f64; 6] {
    let t = EulerTrig::new(pose.psi, pose.theta, pose.phi).rows();
    lengths_with(geometry, &t, [pose.x, pose.y, pose.z])
}

/// The six actuator lengths, m, for `T` (eq. A2, as [`EulerTrig::rows`]) and the translation
/// `R = (x, y, z)` (eq. A1): for callers that hold the attitude's sines and cosines already.
#[inline]
pub fn lengths_with(geometry: &Geometry, t: &[[f64; 3]; 3], r: [f64; 3]) -> [f64; 6] {
    let [dx, dy, dz] = geometry.upper_columns();
    let [fx, fy, fz] = geometry.lower_columns();
    // Seed eq. (A1), `l_i = |T·D_i + R − F_i|`, over the legs coordinate by coordinate so the
    // compiler computes two or four legs per instruction (one loop: the leg vectors stay in
    // registers).
    let mut out = [0.0; 6];
    for i in 0..6 {
        let lx = t[0][0] * dx[i] + t[0][1] * dy[i] + t[0][2] * dz[i] + (r[0] - fx[i]);
        let ly = t[1][0] * dx[i] + t[1][1] * dy[i] + t[1][2] * dz[i] + (r[1] - fy[i]);
        let lz = t[2][0] * dx[i] + t[2][1] * dy[i] + t[2][2] * dz[i] + (r[2] - fz[i]);
        out[i] = (lx * lx + ly * ly + lz * lz).sqrt();
    }
    out
}

/// The leg vectors `l⃗_i = T·D_i + R − F_i` (eq. A1) by coordinate, `[x₁…x₆], [y₁…y₆],
/// [z₁…z₆]`, m, for `T` as rows and `R = (x, y, z)`.
#[inline]
pub fn leg_vectors_with(geometry: &Geometry, t: &[[f64; 3]; 3], r: [f64; 3]) -> [[f64; 6]; 3] {
    let [dx, dy, dz] = geometry.upper_columns();
    let f = geometry.lower_columns();
    // Seed eq. (A1), written over the legs coordinate by coordinate so the compiler computes
    // two or four legs per instruction.
    std::array::from_fn(|row| {
        let [t0, t1, t2] = t[row];
        std::array::from_fn(|i| t0 * dx[i] + t1 * dy[i] + t2 * dz[i] + (r[row] - f[row][i]))
    })
}

/// The Jacobian `∂l_i/∂(x, y, z, ψ, θ, φ)` at `pose`: row `i` is
/// `[u_iᵀ, (b_i × u_i)·e_ψ, (b_i × u_i)·e_θ, (b_i × u_i)·e_φ]`, where `b_i = T·D_i`,
/// `u_i` the unit leg vector, and `e_ψ = e_z`, `e_θ = Rz(ψ)·e_y`, `e_φ = T·e_x` the inertial
/// axes of the three Euler rotations (`ω = ψ̇ e_ψ + θ̇ e_θ + φ̇ e_φ`).
#[inline]
pub fn jacobian(geometry: &Geometry, pose: &Pose) -> Matrix6<f64> {
    jacobian_from_legs(&legs(geometry, pose), pose)
}

/// [`jacobian`] from legs already computed at `pose`.
#[inline]
pub fn jacobian_from_legs(legs: &Legs, pose: &Pose) -> Matrix6<f64> {
    let trig = EulerTrig::new(pose.psi, pose.theta, pose.phi);
    let e_psi = Vector3::new(0.0, 0.0, 1.0);
    let e_theta = Vector3::new(-trig.spsi, trig.cpsi, 0.0);
    let e_phi = Vector3::new(trig.cpsi * trig.cth, trig.spsi * trig.cth, -trig.sth);
    let mut j = Matrix6::zeros();
    for i in 0..6 {
        let u = legs.units[i];
        let m = legs.rotated_upper[i].cross(&u);
        j[(i, 0)] = u.x;
        j[(i, 1)] = u.y;
        j[(i, 2)] = u.z;
        j[(i, 3)] = m.dot(&e_psi);
        j[(i, 4)] = m.dot(&e_theta);
        j[(i, 5)] = m.dot(&e_phi);
    }
    j
}

/// Ratio of the largest to the smallest singular value (∞ when singular).
pub fn condition_number(m: &Matrix6<f64>) -> f64 {
    let sv = m.singular_values();
    let max = sv.max();
    let min = sv.min();
    if min > 0.0 {
        max / min
    } else {
        f64::INFINITY
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn jacobian_matches_finite_differences() {
        let g = Geometry::langley_default();
        let pose = Pose {
            x: 0.2,
            y: -0.1,
            z: -0.15,
            psi: 0.1,
            theta: 0.12,
            phi: -0.08,
        };
        let j = jacobian(&g, &pose);
        let h = 1e-6;
        for k in 0..6 {
            let mut a = pose.to_array();
            let mut b = pose.to_array();
            a[k] += h;
            b[k] -= h;
            let la = lengths(&g, &Pose::from_array(a));
            let lb = lengths(&g, &Pose::from_array(b));
            for i in 0..6 {
                let fd = (la[i] - lb[i]) / (2.0 * h);
                assert!(
                    (fd - j[(i, k)]).abs() < 1e-8,
                    "leg {i} dof {k}: {fd} vs {}",
                    j[(i, k)]
                );
            }
        }
    }

    #[test]
    fn legs_and_lengths_agree() {
        let g = Geometry::langley_default();
        let pose = Pose {
            x: -0.3,
            y: 0.25,
            z: 0.1,
            psi: -0.2,
            theta: 0.05,
            phi: 0.1,
        };
        let a = legs(&g, &pose);
        let b = lengths(&g, &pose);
        for ((la, lb), u) in a.lengths.iter().zip(b).zip(a.units) {
            assert!((la - lb).abs() < 1e-14);
            assert!((u.norm() - 1.0).abs() < 1e-14);
        }
    }
}

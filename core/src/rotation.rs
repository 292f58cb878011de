//! The Euler-angle transformation matrix `T` (seed Appendix A, eq. A2) and the angular-rate
//! relations of Appendix B ("transformation to Euler rates").
//!
//! `T = Rz(ψ)·Ry(θ)·Rx(φ)` maps cab (body) vectors into the inertial frame; `Tᵀ` maps
//! inertial vectors into the cab. The seed's symbol list indexes `T_ij` transposed from the
//! usual order; this module works with the matrix, not the index formulas
//! (seed-notes.md, Conventions).

use nalgebra::{Matrix3, Vector3};

use crate::sincos::sin_cos;

/// Sines and cosines of the three Euler angles, computed once per pose ([`crate::sincos`]).
#[derive(Debug, Clone, Copy)]
pub struct EulerTrig {
    pub spsi: f64,
    pub cpsi: f64,
    pub sth: f64,
    pub cth: f64,
    pub sphi: f64,
    pub cphi: f64,
}

impl EulerTrig {
    /// Sines and cosines of ψ, θ, φ.
    #[inline]
    pub fn new(psi: f64, theta: f64, phi: f64) -> EulerTrig {
        let (spsi, cpsi) = sin_cos(psi);
        let (sth, cth) = sin_cos(theta);
        let (sphi, cphi) = sin_cos(phi);
        EulerTrig {
            spsi,
            cpsi,
            sth,
            cth,
            sphi,
            cphi,
        }
    }

    /// The matrix `T` of eq. (A2): cab → inertial.
    #[inline]
    pub fn matrix(&self) -> Matrix3<f64> {
        let [r0, r1, r2] = self.rows();
        Matrix3::new(
            r0[0], r0[1], r0[2], r1[0], r1[1], r1[2], r2[0], r2[1], r2[2],
        )
    }

    /// `T` of eq. (A2) as row-major arrays, for hand-unrolled code.
    #[inline]
    pub fn rows(&self) -> [[f64; 3]; 3] {
        let EulerTrig {
            spsi,
            cpsi,
            sth,
            cth,
            sphi,
            cphi,
        } = *self;
        // Seed Appendix A, eq. (A2), row by row.
        [
            [
                cpsi * cth,
                cpsi * sth * sphi - spsi * cphi,
                cpsi * sth * cphi + spsi * sphi,
            ],
            [
                spsi * cth,
                spsi * sth * sphi + cpsi * cphi,
                spsi * sth * cphi - cpsi * sphi,
            ],
            [-sth, cth * sphi, cth * cphi],
        ]
    }
}

/// `T(ψ, θ, φ)` of eq. (A2): cab → inertial.
#[inline]
pub fn body_to_inertial(psi: f64, theta: f64, phi: f64) -> Matrix3<f64> {
    EulerTrig::new(psi, theta, phi).matrix()
}

/// Body rates `(p, q, r)` → Euler rates `(φ̇, θ̇, ψ̇)`, seed Appendix B "Transformation to Euler
/// rates":
/// `φ̇ = p + q sinφ tanθ + r cosφ tanθ`, `θ̇ = q cosφ − r sinφ`, `ψ̇ = (q sinφ + r cosφ) secθ`.
///
/// Returned in the order `(φ̇, θ̇, ψ̇)`. Singular at θ = ±90°, far outside any base's reach;
/// the caller keeps θ inside the hardware limits.
#[inline]
pub fn body_rates_to_euler_rates(pqr: Vector3<f64>, phi: f64, theta: f64) -> Vector3<f64> {
    let (sphi, cphi) = sin_cos(phi);
    let (sth, cth) = sin_cos(theta);
    let (p, q, r) = (pqr.x, pqr.y, pqr.z);
    let sec = 1.0 / cth;
    Vector3::new(
        p + (q * sphi + r * cphi) * sth * sec,
        q * cphi - r * sphi,
        (q * sphi + r * cphi) * sec,
    )
}

/// Euler rates `(φ̇, θ̇, ψ̇)` → body rates `(p, q, r)`: the inverse of
/// [`body_rates_to_euler_rates`] (`p = φ̇ − ψ̇ sinθ`, `q = θ̇ cosφ + ψ̇ cosθ sinφ`,
/// `r = −θ̇ sinφ + ψ̇ cosθ cosφ`). Used by the FlightGear adapter, whose packet carries Euler
/// rates.
#[inline]
pub fn euler_rates_to_body_rates(euler_rates: Vector3<f64>, phi: f64, theta: f64) -> Vector3<f64> {
    let (sphi, cphi) = sin_cos(phi);
    let (sth, cth) = sin_cos(theta);
    let trig = EulerTrig {
        spsi: 0.0,
        cpsi: 1.0,
        sth,
        cth,
        sphi,
        cphi,
    };
    euler_rates_to_body_rates_with(euler_rates, &trig)
}

/// [`euler_rates_to_body_rates`] with the sines and cosines of the attitude already computed
/// (ψ's are not used).
#[inline]
pub fn euler_rates_to_body_rates_with(euler_rates: Vector3<f64>, trig: &EulerTrig) -> Vector3<f64> {
    let (sphi, cphi, sth, cth) = (trig.sphi, trig.cphi, trig.sth, trig.cth);
    let (phid, thetad, psid) = (euler_rates.x, euler_rates.y, euler_rates.z);
    Vector3::new(
        phid - psid * sth,
        thetad * cphi + psid * cth * sphi,
        -thetad * sphi + psid * cth * cphi,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Rotation3;

    #[test]
    fn t_matches_yaw_pitch_roll_composition() {
        let (psi, theta, phi) = (0.3, -0.2, 0.15);
        let t = body_to_inertial(psi, theta, phi);
        // nalgebra's from_euler_angles(roll, pitch, yaw) is Rz(yaw)·Ry(pitch)·Rx(roll).
        let r = Rotation3::from_euler_angles(phi, theta, psi);
        assert!((t - r.matrix()).abs().max() < 1e-15);
    }

    #[test]
    fn nose_up_pitch_tilts_gravity_forward_in_the_cab() {
        // Level flight nose up 8.5°: the body specific force is (g sin θ, 0, −g cos θ).
        let theta = 8.5f64.to_radians();
        let t = body_to_inertial(0.0, theta, 0.0);
        let g_inertial = Vector3::new(0.0, 0.0, crate::G);
        let f_body = -(t.transpose() * g_inertial);
        assert!((f_body.x - crate::G * theta.sin()).abs() < 1e-12);
        assert!((f_body.z + crate::G * theta.cos()).abs() < 1e-12);
        assert!((f_body.x / crate::G - 0.1478).abs() < 1e-3);
    }

    #[test]
    fn euler_rate_conversions_are_inverse() {
        let pqr = Vector3::new(0.1, -0.25, 0.07);
        let (phi, theta) = (0.3, -0.4);
        let e = body_rates_to_euler_rates(pqr, phi, theta);
        let back = euler_rates_to_body_rates(e, phi, theta);
        assert!((back - pqr).abs().max() < 1e-14);
    }
}

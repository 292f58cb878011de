//! The monitoring transform (end of the seed's washout section): the specific force and the
//! angular rates the pilot feels in the cab, for comparison with `f_x,c, f_y,c, f_z,c` and
//! `p_a, q_a, r_a`.
//!
//! Seed: `x̂̈ = ẍ_d cθ cψ + ÿ_d cθ sψ − (z̈_d − g) sθ`, … : the rows of `Tᵀ`, so
//! `f_felt = Tᵀ · (ẍ_d, ÿ_d, z̈_d − g)` (seed-notes.md, correction 8: z down, gravity `+g`).
//! At rest and level it gives `(0, 0, −g)`, the body specific force of level flight. "No
//! transformation is necessary for the rotational channels": the felt rates are the cab body
//! rates, here recovered from the Euler rates actually commanded (`p = φ̇ − ψ̇ sθ`, …).

use nalgebra::{Matrix3, Vector3};
use serde::{Deserialize, Serialize};

use crate::rotation::{
    body_to_inertial, euler_rates_to_body_rates, euler_rates_to_body_rates_with, EulerTrig,
};
use crate::G;

/// The cue felt in the cab, body axes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
pub struct FeltCue {
    /// Specific force `(f_x, f_y, f_z)`, m/s² (level, at rest: `(0, 0, −g)`).
    pub specific_force_mps2: [f64; 3],
    /// Body rates `(p, q, r)`, rad/s.
    pub rates_radps: [f64; 3],
}

/// `Tᵀ · (ẍ, ÿ, z̈ − g)` at attitude `(ψ, θ, φ)`, m/s² (seed monitoring equations).
#[inline]
pub fn felt_specific_force(psi: f64, theta: f64, phi: f64, accel: [f64; 3]) -> Vector3<f64> {
    felt_specific_force_with(&body_to_inertial(psi, theta, phi), accel)
}

/// The same with the matrix `T` already computed.
#[inline]
pub fn felt_specific_force_with(t: &Matrix3<f64>, accel: [f64; 3]) -> Vector3<f64> {
    // Seed monitoring equations (correction 8): the rows of Tᵀ applied to (ẍ, ÿ, z̈ − g).
    t.transpose() * Vector3::new(accel[0], accel[1], accel[2] - G)
}

/// Felt body rates from the Euler rates `[ψ̇, θ̇, φ̇]` at `(θ, φ)`, rad/s.
#[inline]
pub fn felt_rates(theta: f64, phi: f64, euler_rates: [f64; 3]) -> Vector3<f64> {
    euler_rates_to_body_rates(
        Vector3::new(euler_rates[2], euler_rates[1], euler_rates[0]),
        phi,
        theta,
    )
}

/// [`felt_rates`] with the pose's sines and cosines already computed (the same numbers, bit
/// for bit: [`EulerTrig::new`] takes them with the same function).
#[inline]
pub fn felt_rates_with(trig: &EulerTrig, euler_rates: [f64; 3]) -> Vector3<f64> {
    euler_rates_to_body_rates_with(
        Vector3::new(euler_rates[2], euler_rates[1], euler_rates[0]),
        trig,
    )
}

/// Both, as a [`FeltCue`].
#[inline]
pub fn felt_cue(angles: [f64; 3], euler_rates: [f64; 3], accel: [f64; 3]) -> FeltCue {
    let f = felt_specific_force(angles[0], angles[1], angles[2], accel);
    let w = felt_rates(angles[1], angles[2], euler_rates);
    FeltCue {
        specific_force_mps2: [f.x, f.y, f.z],
        rates_radps: [w.x, w.y, w.z],
    }
}

/// The cue felt in the cab from the commanded pose alone, by backward differences: what the
/// pilot feels from whatever is commanded (the washout, a host-loss fade, an engage or a park
/// ramp), not only what the washout meant to command.
///
/// `ẍ_k = (x_k − 2x_{k−1} + x_{k−2}) / h²`, Euler rates `(θ_k − θ_{k−1}) / h`, then the seed's
/// monitoring equations ([`felt_cue`]). The first two steps after [`PoseMonitor::reset`] report
/// zero acceleration and rates. No allocation; exact for the commanded (sampled) trajectory.
#[derive(Debug, Clone, Copy)]
pub struct PoseMonitor {
    h: f64,
    prev: [crate::pose::Pose; 2],
    seen: u8,
}

impl PoseMonitor {
    /// A monitor at step `h` (s), starting at rest at `pose`.
    pub fn new(h: f64, pose: crate::pose::Pose) -> PoseMonitor {
        PoseMonitor {
            h,
            prev: [pose; 2],
            seen: 0,
        }
    }

    /// Forget the history: the next two steps start from rest at `pose`.
    pub fn reset(&mut self, pose: crate::pose::Pose) {
        *self = PoseMonitor::new(self.h, pose);
    }

    /// The felt cue of the commanded `pose` at this step.
    pub fn step(&mut self, pose: &crate::pose::Pose) -> FeltCue {
        let [p1, p2] = self.prev;
        let h = self.h;
        let (accel, euler_rates) = match self.seen {
            0 => ([0.0; 3], [0.0; 3]),
            1 => (
                [0.0; 3],
                [
                    (pose.psi - p1.psi) / h,
                    (pose.theta - p1.theta) / h,
                    (pose.phi - p1.phi) / h,
                ],
            ),
            _ => (
                [
                    (pose.x - 2.0 * p1.x + p2.x) / (h * h),
                    (pose.y - 2.0 * p1.y + p2.y) / (h * h),
                    (pose.z - 2.0 * p1.z + p2.z) / (h * h),
                ],
                [
                    (pose.psi - p1.psi) / h,
                    (pose.theta - p1.theta) / h,
                    (pose.phi - p1.phi) / h,
                ],
            ),
        };
        self.record(pose);
        felt_cue([pose.psi, pose.theta, pose.phi], euler_rates, accel)
    }

    /// Take the commanded `pose` of this step into the history without computing its cue
    /// (the caller has it already): the next steps difference against it.
    #[inline]
    pub fn record(&mut self, pose: &crate::pose::Pose) {
        self.seen = self.seen.saturating_add(1).min(2);
        self.prev = [*pose, self.prev[0]];
    }
}

#[cfg(test)]
mod tests {
    use crate::pose::Pose;

    #[test]
    fn pose_monitor_recovers_acceleration_tilt_and_rates() {
        let h = 1.0 / 500.0;
        let mut m = PoseMonitor::new(h, Pose::NEUTRAL);
        let theta = 0.1;
        let mut last = FeltCue::default();
        // x = ½ a t² with a = 0.5 m/s², pitched 0.1 rad, yawing at 0.2 rad/s.
        for k in 0..100 {
            let t = k as f64 * h;
            let pose = Pose {
                x: 0.25 * t * t,
                theta,
                psi: 0.2 * t,
                ..Pose::NEUTRAL
            };
            last = m.step(&pose);
        }
        let psi = 0.2 * 99.0 * h;
        let want = felt_specific_force(psi, theta, 0.0, [0.5, 0.0, 0.0]);
        for i in 0..3 {
            assert!((last.specific_force_mps2[i] - want[i]).abs() < 1e-6, "{i}");
        }
        // Yaw rate 0.2 rad/s at θ = 0.1 rad: q = ψ̇ cosθ sinφ = 0, r = ψ̇ cosθ cosφ.
        assert!((last.rates_radps[2] - 0.2 * theta.cos()).abs() < 1e-9);
        assert!((last.rates_radps[0] + 0.2 * theta.sin()).abs() < 1e-9);
    }

    use super::*;

    #[test]
    fn matches_the_seed_lines() {
        let (psi, th, ph) = (0.3f64, 0.1f64, -0.2f64);
        let (xa, ya, za) = (0.5, -0.3, 0.2);
        let f = felt_specific_force(psi, th, ph, [xa, ya, za]);
        let (cps, sps, cth, sth, cph, sph) =
            (psi.cos(), psi.sin(), th.cos(), th.sin(), ph.cos(), ph.sin());
        let x = xa * (cth * cps) + ya * (cth * sps) - (za - G) * sth;
        let y = xa * (sph * sth * cps - sps * cph)
            + ya * (sph * sth * sps + cph * cps)
            + (za - G) * (sph * cth);
        let z = xa * (cph * sth * cps + sph * sps)
            + ya * (cph * sth * sps - sph * cps)
            + (za - G) * (cph * cth);
        assert!((f - Vector3::new(x, y, z)).abs().max() < 1e-12);
        let rest = felt_specific_force(0.0, 0.0, 0.0, [0.0; 3]);
        assert_eq!(rest, Vector3::new(0.0, 0.0, -G));
    }
}

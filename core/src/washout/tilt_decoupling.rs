//! Tilt-loop decoupling (departure, opt-in; not a block of the seed's Figure 4).
//!
//! In the seed the error signals of the signal-shaping network are built with the whole cab
//! attitude (`body_to_inertial`: `f*_i,x ≈ f*_c,x − g θ`). The attitude also carries the
//! rotational channel (the scaled aircraft rates, integrated), so the tilt-coordination loop
//! counters every pitch or roll the rate channel commands: that is what washes a sustained
//! angle out in the seed, and also what cancels a pitch-rate cue inside the loop's bandwidth
//! (the OMCT's pitch-rate notch; a stiff pitch loop held at the 3°/s tilt-rate limit takes
//! up to 3°/s off a take-off rotation).
//!
//! With `rotation_decoupling_s = τ > 0` the loop's error is built with the attitude
//!
//! ```text
//! θ_e = θ_T + L(θ − θ_T),   φ_e = φ_T + L(φ − φ_T),   L(s) = 1/(τ s + 1),
//! ```
//!
//! `θ_T, φ_T` the tilt the loop itself commanded (its tilt rates integrated) and `θ − θ_T` the
//! rest of the attitude (the rotational channel, braking, the feasibility stage's changes):
//! the loop sees a rotation cue only after the lag `τ`, so it no longer cancels rate cues
//! faster than `1/τ`, and a sustained angle is still washed out (the lag's output reaches
//! it). The translational command keeps the whole attitude's error, so the gravity a
//! rotation cue tilts into the cab is still met by translation where the stroke allows.
//! `τ = 0` is the seed (this module is not used).

use crate::rotation::body_to_inertial;

use super::body_to_inertial::low_frequency_body;

/// The decoupling's state: the loop's own tilt and the lagged rest of the attitude.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TiltDecoupling {
    /// `[θ_T, φ_T]`: the tilt the loop commanded, integrated, rad.
    own: [f64; 2],
    /// `[L(θ − θ_T), L(φ − φ_T)]`, rad.
    lagged: [f64; 2],
}

impl TiltDecoupling {
    /// The error signals `[f*_i,x, f*_i,y]` at the attitude `(ψ, θ, φ)` for the low-pass
    /// outputs `f_star`, as the loop sees them with the lag `tau_s` (advances the lag by `h`).
    pub fn error(
        &mut self,
        tau_s: f64,
        h: f64,
        attitude: [f64; 3],
        f_star: [f64; 2],
        exact_tilt: bool,
    ) -> [f64; 2] {
        let [psi, theta, phi] = attitude;
        // First-order lag, backward Euler: y += (u − y)·h/(τ + h).
        let a = h / (tau_s + h);
        let rest = [theta - self.own[0], phi - self.own[1]];
        for (y, u) in self.lagged.iter_mut().zip(rest) {
            *y += (u - *y) * a;
        }
        let t = body_to_inertial(
            psi,
            self.own[0] + self.lagged[0],
            self.own[1] + self.lagged[1],
        );
        // Seed, "body to inertial transformation, low-frequency components" (the x, y rows
        // of T·(f*_c,x, f*_c,y, −g)), with the loop's attitude.
        let lf = t * low_frequency_body(f_star[0], f_star[1], exact_tilt);
        [lf.x, lf.y]
    }

    /// Integrate the loop's tilt rates `θ̇_T, φ̇_T` (rad/s) over `h`.
    pub fn advance(&mut self, theta_rate: f64, phi_rate: f64, h: f64) {
        self.own[0] += theta_rate * h;
        self.own[1] += phi_rate * h;
    }

    /// The whole attitude is the loop's tilt (the trim's hold mode: the trim tilt).
    pub fn set_tilt(&mut self, theta: f64, phi: f64) {
        *self = TiltDecoupling {
            own: [theta, phi],
            lagged: [0.0; 2],
        };
    }

    /// At rest, level.
    pub fn reset(&mut self) {
        *self = TiltDecoupling::default();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::washout::body_to_inertial::transform_and_sum;

    #[test]
    fn with_no_rotation_cue_the_error_is_the_seeds() {
        // The loop's own tilt is the whole attitude: the same error as the seed's.
        let mut d = TiltDecoupling::default();
        d.set_tilt(0.1, -0.05);
        let e = d.error(1.0, 0.002, [0.2, 0.1, -0.05], [0.7, -0.3], false);
        let seed = transform_and_sum(
            &body_to_inertial(0.2, 0.1, -0.05),
            0.0,
            [0.7, -0.3],
            false,
            false,
        );
        assert!((e[0] - seed.error[0]).abs() < 1e-12 && (e[1] - seed.error[1]).abs() < 1e-12);
    }

    #[test]
    fn a_rotation_cue_reaches_the_loop_through_the_lag() {
        // A 0.1 rad pitch from the rate channel (θ_T = 0): after one step of 2 ms with τ = 1 s
        // the loop sees 0.2 % of it; after 5τ, 99.3 %.
        let (tau, h) = (1.0, 0.002);
        let mut d = TiltDecoupling::default();
        let e = d.error(tau, h, [0.0, 0.1, 0.0], [0.0, 0.0], false);
        let seen = |e: [f64; 2]| (e[0] / -crate::G).asin();
        assert!((seen(e) - 0.1 * h / (tau + h)).abs() < 1e-9);
        let mut last = e;
        for _ in 0..2500 {
            last = d.error(tau, h, [0.0, 0.1, 0.0], [0.0, 0.0], false);
        }
        assert!(
            (seen(last) / 0.1 - (1.0 - (-5.0f64).exp())).abs() < 2e-3,
            "{}",
            seen(last)
        );
    }
}

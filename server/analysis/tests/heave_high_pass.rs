//! A configuration whose heave channel is a pure second-order high-pass (translational
//! washout and lead off) must give, through the whole chain (pipeline → lengths → inverse
//! transform → pose monitor → fit), the exact frequency response of the pipeline's
//! discretised high-pass (`core/src/washout/vertical_high_pass.rs`):
//!
//! `y_k = (k₁ u_k − 2ξω I₁,k − ω² I₂,k) / k₂`, `I₁,k+1 = I₁,k + h y_k`,
//! `I₂,k+1 = I₂,k + h I₁,k+1`, so with `z` the shift, `I₁ = h Y/(z − 1)`,
//! `I₂ = h² z Y/(z − 1)²` and
//!
//! `H(z) = k₁ / (k₂ + 2ξω h/(z − 1) + ω² h² z/(z − 1)²)` at `z = e^{jωh}`.
//!
//! The felt `f_z + g` is the second difference of the commanded z, which for the pipeline's
//! semi-implicit Euler integration is exactly that step's acceleration command: no delay.

use motiond_analysis::felt::FeltChain;
use motiond_analysis::limits::LimitUse;
use motiond_analysis::measure::{measure, Settings};
use motiond_analysis::omct::{frequencies, Input, Test};
use motiond_analysis::system::EngineSystem;
use motiond_core::washout::WashoutParams;
use nalgebra::Complex;

/// The translational washout cannot be switched off: `WashoutParams::validate` requires
/// `washout_a_per_s` and `washout_b_per_s2` > 0. These values make it act on heave by less
/// than 1e-7 of the response at 0.1 rad/s (`a ω / ω²` and `b / ω²`).
const TINY_A: f64 = 1e-9;
const TINY_B: f64 = 1e-12;

fn pure_high_pass() -> WashoutParams {
    let mut p = WashoutParams::table_v();
    p.washout_a_per_s = [TINY_A; 3];
    p.washout_b_per_s2 = [TINY_B; 3];
    p.lead_accel_s2 = [0.0; 3];
    p.lead_velocity_s = [0.0; 3];
    p.lead_angle_s = [0.0; 3];
    p
}

fn discrete_high_pass(p: &WashoutParams, omega: f64, h: f64) -> Complex<f64> {
    let hp = p.vertical_high_pass;
    let z = Complex::from_polar(1.0, omega * h);
    let one = Complex::new(1.0, 0.0);
    let w = hp.omega_n_z1_radps;
    let den = one * hp.k_z2
        + one * (2.0 * hp.xi_z1 * w * h) / (z - one)
        + z * (w * w * h * h) / ((z - one) * (z - one));
    one * hp.k_z1 / den
}

#[test]
fn heave_matches_the_discretised_high_pass_within_1_percent_and_1_degree() {
    let rate = 500.0;
    let h = 1.0 / rate;
    let params = pure_high_pass();
    let mut system = EngineSystem::langley(params, rate).unwrap();
    let mut chain = FeltChain::new(system.geometry(), rate, None).unwrap();
    let mut limits = LimitUse::new(system.geometry(), h);
    let settings = Settings::default();
    for omega in frequencies() {
        let m = measure(
            &mut system,
            &mut chain,
            &mut limits,
            Input::Heave,
            omega,
            0.5,
            &settings,
        )
        .unwrap();
        assert!(m.converged, "{omega}");
        assert_eq!(m.limited_steps, 0, "{omega}: a nonlinearity acted");
        let g = m.gain(Test::Heave);
        let want = discrete_high_pass(&params, omega, h);
        let gain_error = g.norm() / want.norm() - 1.0;
        let phase_error = (g / want).arg().to_degrees();
        eprintln!(
            "ω {omega:7.3}: gain {:.6} (exact {:.6}, {:+.2e}), phase {:8.3}° (exact {:8.3}°, \
             {:+.2e}°)",
            g.norm(),
            want.norm(),
            gain_error,
            g.arg().to_degrees(),
            want.arg().to_degrees(),
            phase_error
        );
        assert!(
            gain_error.abs() < 0.01,
            "ω {omega}: gain error {gain_error}"
        );
        assert!(
            phase_error.abs() < 1.0,
            "ω {omega}: phase error {phase_error}°"
        );
    }
}

#[test]
fn the_continuous_high_pass_is_matched_up_to_the_one_step_phase() {
    // The same discrete response against the continuous k₁s²/(k₂s² + 2ξωs + ω²): within 1 %
    // in gain and ω·h in phase at every OMCT frequency (the symplectic discretisation's
    // error is of order ω·h).
    let p = pure_high_pass();
    let h = 1.0 / 500.0;
    let hp = p.vertical_high_pass;
    for omega in frequencies() {
        let s = Complex::new(0.0, omega);
        let w = hp.omega_n_z1_radps;
        let c = s * s * hp.k_z1 / (s * s * hp.k_z2 + s * (2.0 * hp.xi_z1 * w) + w * w);
        let d = discrete_high_pass(&p, omega, h);
        assert!((d.norm() / c.norm() - 1.0).abs() < 0.01, "{omega}");
        assert!((d / c).arg().abs() <= omega * h + 1e-12, "{omega}");
    }
}

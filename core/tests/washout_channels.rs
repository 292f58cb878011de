//! Channel-by-channel checks of the coordinated washout (issue 3, "Checks"), with Table V.

use motiond_core::centroid::CentroidOffsets;
use motiond_core::pipeline::{MotionPipeline, PipelineOutput};
use motiond_core::washout::WashoutParams;
use motiond_core::{AircraftState, ForceReference, Geometry, G};
use nalgebra::Vector3;

const RATE: f64 = 100.0;

fn pipeline(params: WashoutParams) -> MotionPipeline {
    pipeline_at(params, RATE)
}

fn pipeline_at(params: WashoutParams, rate_hz: f64) -> MotionPipeline {
    MotionPipeline::new(
        Geometry::langley_default(),
        params,
        CentroidOffsets::default(),
        rate_hz,
    )
    .unwrap()
}

/// At 500 Hz, the rate the default preset is tuned for (its pitch loop is too stiff for
/// 100 Hz).
fn pipeline_500(params: WashoutParams) -> MotionPipeline {
    pipeline_at(params, 500.0)
}

fn state(f: [f64; 3], w: [f64; 3]) -> AircraftState {
    AircraftState {
        specific_force_mps2: Vector3::from(f),
        rates_radps: Vector3::from(w),
        rate_derivs_radps2: None,
        attitude_rad: None,
        force_reference: ForceReference::PilotStation,
    }
}

fn run(p: &mut MotionPipeline, s: &AircraftState, seconds: f64) -> Vec<PipelineOutput> {
    (0..(seconds * RATE) as usize).map(|_| p.step(s)).collect()
}

/// Body specific force of level flight with the nose `theta` up: (g sin θ, 0, −g cos θ).
fn nose_up(sin_theta: f64) -> [f64; 3] {
    [
        sin_theta * G,
        0.0,
        -G * (1.0 - sin_theta * sin_theta).sqrt(),
    ]
}

/// Table V's peak tilt rate during the onset of a 0.15 g step, rad/s: 8.3 °/s measured
/// (light low-pass damping ξ = 0.028 makes the low-pass overshoot 1.9×). Documented
/// threshold: 9 °/s, inside Table I's 15 °/s but above the ~3 °/s rotation threshold the
/// seed wants the tilt to stay under: an anomalous rotational cue, as the seed warns.
const ONSET_TILT_RATE_LIMIT_TABLE_V: f64 = 9.0 * std::f64::consts::PI / 180.0;
/// With a well-damped low-pass (ξ = 0.7) the peak tilt rate is 4.0 °/s; threshold 4.5 °/s.
const ONSET_TILT_RATE_LIMIT_DAMPED: f64 = 4.5 * std::f64::consts::PI / 180.0;

fn sustained(params: WashoutParams) -> (Vec<PipelineOutput>, f64) {
    let mut p = pipeline(params);
    let out = run(&mut p, &state(nose_up(0.15), [0.0; 3]), 300.0);
    let peak_rate = out[..(60.0 * RATE) as usize]
        .iter()
        .map(|o| o.pose_rates[4].abs())
        .fold(0.0, f64::max);
    (out, peak_rate)
}

#[test]
fn sustained_0_15_g_is_carried_by_pitch_tilt() {
    // Exact tilt coordination: θ → asin(0.15) (the felt force equals the input).
    let mut params = WashoutParams::table_v();
    params.exact_tilt_coordination = true;
    let (out, peak_rate) = sustained(params);
    let last = out.last().unwrap();
    let target = 0.15f64.asin();
    assert!(
        (last.pose.theta - target).abs() < 0.01 * target,
        "θ = {}°, asin(0.15) = {}°",
        last.pose.theta.to_degrees(),
        target.to_degrees()
    );
    assert!((last.felt.specific_force_mps2[0] - 0.15 * G).abs() < 0.01 * 0.15 * G);
    assert!(
        peak_rate < ONSET_TILT_RATE_LIMIT_TABLE_V,
        "peak {}°/s",
        peak_rate.to_degrees()
    );
    // The onset was carried by translation, which then returned to neutral.
    let max_x = out.iter().map(|o| o.pose.x).fold(0.0, f64::max);
    assert!(max_x > 0.1, "onset translation {max_x}");
    assert!(last.pose.x.abs() < 0.005, "x = {}", last.pose.x);
    assert!(out.iter().all(|o| !o.flags.limited()));

    // The seed's form (default): the error vanishes at θ = atan(0.15), 1.1 % below asin.
    let (out, _) = sustained(WashoutParams::table_v());
    let theta = out.last().unwrap().pose.theta;
    assert!(
        (theta - 0.15f64.atan()).abs() < 1e-3 * 0.15f64.atan(),
        "θ = {theta}"
    );
    assert!((theta - target).abs() < 0.012 * target);
}

#[test]
fn onset_tilt_rate_with_a_damped_low_pass_stays_under_4_5_deg_per_s() {
    let mut params = WashoutParams::table_v();
    params.low_pass_x.xi = 0.7;
    let (_, peak_rate) = sustained(params);
    assert!(
        peak_rate < ONSET_TILT_RATE_LIMIT_DAMPED,
        "peak {}°/s",
        peak_rate.to_degrees()
    );
}

#[test]
fn a_step_in_f_z_washes_out_to_zero() {
    let mut p = pipeline(WashoutParams::table_v());
    // +0.1 g extra load (pull-up): f_z = −1.1 g.
    let out = run(&mut p, &state([0.0, 0.0, -1.1 * G], [0.0; 3]), 200.0);
    // Onset: the cab accelerates up (z̈ < 0) and the pilot feels the extra load.
    let first = &out[1];
    assert!(first.accel_mps2[2] < -0.5, "{}", first.accel_mps2[2]);
    assert!(first.felt.specific_force_mps2[2] < -G - 0.5);
    let last = out.last().unwrap();
    assert!(
        last.accel_mps2[2].abs() < 1e-3,
        "z̈ = {}",
        last.accel_mps2[2]
    );
    assert!(
        (last.felt.specific_force_mps2[2] + G).abs() < 1e-3,
        "felt fz = {}",
        last.felt.specific_force_mps2[2]
    );
    assert!(last.pose.z.abs() < 0.05, "z = {}", last.pose.z);
    assert!(out
        .iter()
        .all(|o| o.pose.z >= o.predicted_limits.neg[2] - 1e-12));
}

#[test]
fn a_yaw_rate_step_gives_yaw_that_washes_back() {
    let mut p = pipeline(WashoutParams::table_v());
    let r = 0.05; // rad/s
    let out = run(&mut p, &state([0.0, 0.0, -G], [0.0, 0.0, r]), 300.0);
    let peak = out.iter().map(|o| o.pose.psi).fold(0.0, f64::max);
    assert!(peak > 0.02, "peak ψ {peak}");
    // Onset cue: the cab yaws at k_r r = 0.025 rad/s at first.
    assert!(
        (out[1].felt.rates_radps[2] - 0.5 * r).abs() < 2e-3,
        "{}",
        out[1].felt.rates_radps[2]
    );
    let last = out.last().unwrap();
    assert!(
        last.pose.psi.abs() < 0.1 * peak,
        "ψ = {} (peak {peak})",
        last.pose.psi
    );
    assert!(
        last.pose.x.abs() < 1e-9 && last.pose.y.abs() < 1e-9,
        "yaw moves no translation"
    );
}

#[test]
fn a_roll_rate_pulse_gives_roll_and_lateral_translation_cancelling_the_side_force() {
    let mut p = pipeline(WashoutParams::table_v());
    let pulse = state([0.0, 0.0, -G], [0.2, 0.0, 0.0]);
    let level = state([0.0, 0.0, -G], [0.0; 3]);
    let mut out = run(&mut p, &pulse, 1.0);
    out.extend(run(&mut p, &level, 60.0));
    let peak_phi = out.iter().map(|o| o.pose.phi).fold(0.0, f64::max);
    assert!(peak_phi > 0.01, "roll {peak_phi}");
    // Onset cue: the cab rolls at k_p p = 0.14 rad/s at first, reached within 0.1 s (a rate
    // step is an infinite acceleration: the feasibility stage ramps it at the legs' 0.6 g).
    let onset = &out[..(0.1 * RATE) as usize];
    assert!(
        onset
            .iter()
            .any(|o| (o.felt.rates_radps[0] - 0.14).abs() < 0.01),
        "felt p over the first 0.1 s: {:?}",
        onset
            .iter()
            .map(|o| o.felt.rates_radps[0])
            .collect::<Vec<_>>()
    );
    assert!(onset.iter().any(|o| o.flags.feasibility));
    // The roll tilts gravity (false side force g sin φ); the lateral acceleration cancels it.
    let i = out.iter().position(|o| o.pose.phi == peak_phi).unwrap();
    let o = &out[i];
    let false_cue = G * o.pose.phi.sin();
    assert!(
        o.accel_mps2[1] > 0.5 * false_cue,
        "ÿ = {} vs g sin φ = {false_cue}",
        o.accel_mps2[1]
    );
    assert!(
        o.felt.specific_force_mps2[1].abs() < 0.1 * false_cue,
        "felt fy {} vs uncancelled {false_cue}",
        o.felt.specific_force_mps2[1]
    );
    assert!(out.iter().skip(1).take(50).any(|o| o.pose.y > 0.0));
    let last = out.last().unwrap();
    assert!(last.pose.phi.abs() < 0.01 * peak_phi);
}

#[test]
fn slow_specific_force_is_reproduced_with_the_right_sign() {
    // A 0.05 rad/s sine of ±0.05 g in x and y: tilt coordination tracks it.
    let mut p = pipeline(WashoutParams::table_v());
    let n = (400.0 * RATE) as usize;
    let (mut sxx, mut sxf, mut syy, mut syf) = (0.0, 0.0, 0.0, 0.0);
    for k in 0..n {
        let t = k as f64 / RATE;
        let a = 0.05 * G * (0.05 * t).sin();
        let o = p.step(&state([a, -a, -G], [0.0; 3]));
        if t > 100.0 {
            sxx += a * a;
            sxf += a * o.felt.specific_force_mps2[0];
            syy += a * a;
            syf += -a * o.felt.specific_force_mps2[1];
        }
    }
    assert!(sxf / sxx > 0.9 && sxf / sxx < 1.1, "x gain {}", sxf / sxx);
    assert!(syf / syy > 0.9 && syf / syy < 1.1, "y gain {}", syf / syy);
}

#[test]
fn hold_mode_trim_converges_and_release_is_smooth() {
    let mut p = pipeline(WashoutParams::table_v());
    let s = state([0.1 * G, -0.05 * G, -G], [0.0; 3]);
    p.set_hold(true);
    let mut converged_at = None;
    for k in 0..(60.0 * RATE) as usize {
        let o = p.step(&s);
        assert!(o.flags.hold && o.pose.x == 0.0 && o.pose.y == 0.0);
        if o.flags.trim_converged {
            converged_at = Some(k);
            break;
        }
    }
    // τ/g = 2.04 s time constant; 0.98 m/s² down to 1e-4 m/s² takes ≈ 19 s.
    let k = converged_at.expect("trim converged within 60 s");
    assert!((k as f64) < 25.0 * RATE, "{k} steps");
    let o = p.step(&s);
    assert!(o.error_mps2[0].abs() < 1e-4 && o.error_mps2[1].abs() < 1e-4);
    // Nose up for forward force; right wing down for a leftward force (felt −g sin φ).
    assert!(
        o.pose.theta > 0.09 && o.pose.phi > 0.04,
        "θ {} φ {}",
        o.pose.theta,
        o.pose.phi
    );
    let felt = o.felt.specific_force_mps2;
    assert!(
        (felt[0] - 0.1 * G).abs() < 0.02 && (felt[1] + 0.05 * G).abs() < 0.02,
        "{felt:?}"
    );
    p.set_hold(false);
    let out = run(&mut p, &s, 10.0);
    for o in &out {
        assert!((o.pose.theta - out[0].pose.theta).abs() < 1e-4);
        assert!(o.pose.x.abs() < 1e-4 && o.pose.y.abs() < 1e-4);
    }
}

#[test]
fn reset_returns_to_neutral() {
    let mut p = pipeline(WashoutParams::table_v());
    run(&mut p, &state([2.0, 1.0, -G], [0.1, 0.1, 0.1]), 5.0);
    p.reset();
    let o = p.step(&AircraftState::level());
    assert!(
        o.pose.to_array().iter().all(|v| v.abs() < 1e-9),
        "{:?}",
        o.pose
    );
}

/// A take-off rotation on the default preset at 500 Hz (the preset's rate): the aircraft
/// pitches up at 3°/s for 5 s (specific force along the body axis, as in a rotation), then
/// holds its attitude. Returns the felt pitch rate over the rotation's first second (mean,
/// rad/s) and |θ| 60 s after it (rad).
fn rotation(tau_s: f64) -> (f64, f64) {
    const RATE_500: f64 = 500.0;
    let params = WashoutParams {
        rotation_decoupling_s: tau_s,
        ..WashoutParams::default()
    };
    let mut p = pipeline_500(params);
    let mut run = |s: &AircraftState, seconds: f64| -> Vec<PipelineOutput> {
        (0..(seconds * RATE_500) as usize)
            .map(|_| p.step(s))
            .collect()
    };
    let level = state([0.0, 0.0, -G], [0.0; 3]);
    run(&level, 5.0);
    let during = run(&state([0.0, 0.0, -G], [0.0, 3f64.to_radians(), 0.0]), 5.0);
    let after = run(&level, 60.0);
    let first = &during[..RATE_500 as usize];
    let felt_q = first.iter().map(|o| o.felt.rates_radps[1]).sum::<f64>() / first.len() as f64;
    let theta_end = after.last().map_or(f64::NAN, |o| o.pose.theta.abs());
    (felt_q, theta_end)
}

/// Tilt-loop decoupling (opt-in, `rotation_decoupling_s`). Measured: the default's stiff pitch
/// loop leaves 1.6 % of the scaled rotation cue in the first second (0.0005 of 0.0333 rad/s);
/// with τ = 1 s, 62 %; 60 s later θ is 5e-6 rad and 8e-4 rad. Thresholds: below 10 %, above
/// 50 %, both below 0.01 rad (0.6°, washed out).
#[test]
fn tilt_decoupling_keeps_a_rotation_cue_and_still_washes_the_angle_out() {
    let cue = WashoutParams::default().rate_scale[1] * 3f64.to_radians();
    let (coupled, coupled_end) = rotation(0.0);
    let (decoupled, decoupled_end) = rotation(1.0);
    assert!(
        coupled < 0.1 * cue,
        "coupled: felt {coupled} of {cue} rad/s"
    );
    assert!(
        decoupled > 0.5 * cue,
        "decoupled: felt {decoupled} of {cue} rad/s"
    );
    assert!(
        coupled_end < 0.01 && decoupled_end < 0.01,
        "θ left {coupled_end}, {decoupled_end}"
    );
}

/// Switching the decoupling on mid-flight (`MotionPipeline::set_params`, which keeps the
/// state) starts from the seed's error: no step in the tilt. A sustained 0.15 g surge at
/// 500 Hz, tilted in for 20 s with τ = 0, then τ = 1 s: the largest change of the pitch
/// rate from one step to the next after the switch, against the same run without it
/// (4e-11 rad/s). Without the tracking while off the switch stepped θ̇ by 0.0071 rad/s in one
/// step (the loop's own tilt at 0 against the whole tilt).
#[test]
fn switching_the_decoupling_on_in_flight_steps_nothing() {
    let run = |switch: bool| -> f64 {
        let mut p = pipeline_500(WashoutParams::default());
        let s = state(nose_up(0.15), [0.0; 3]);
        for _ in 0..10_000 {
            p.step(&s);
        }
        if switch {
            let on = WashoutParams {
                rotation_decoupling_s: 1.0,
                ..WashoutParams::default()
            };
            p.set_params(on).unwrap();
        }
        let rates: Vec<f64> = (0..500).map(|_| p.step(&s).pose_rates[4]).collect();
        rates
            .windows(2)
            .map(|w| (w[1] - w[0]).abs())
            .fold(0.0, f64::max)
    };
    let (without, with) = (run(false), run(true));
    assert!(
        with <= without + 1e-6,
        "largest one-step change of θ̇: {with} against {without} rad/s"
    );
}

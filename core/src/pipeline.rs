//! The whole washout tick: centroid transformation → every Figure 4 block → braking with
//! Appendix A's predicted limits → lead → actuator lengths (eq. A1) → felt cue. Used by the
//! daemon's pipeline thread, `motiond replay`, the demo and the benchmarks, so they all
//! compute the same numbers.
//!
//! # Integration
//! Fixed step `h = 1/rate`, semi-implicit (symplectic) Euler throughout: each block computes
//! its output from the state at the start of the step, then its state advances (velocities
//! first, positions with the new velocities). First order; stable from 30 Hz to 2 kHz with
//! Table V (every `ω·h ≤ 0.5`, checked by [`WashoutParams::validate_for_rate`]). The same
//! flight at 500 Hz and 2 kHz agrees to about 1 % of each channel's range (test
//! `washout_rates.rs`).
//!
//! # Order within one step
//! 1. Input guard: a non-finite sample is replaced by the last good one; values beyond
//!    ±10 g, ±10 rad/s, ±100 rad/s² are saturated (both flagged). With
//!    `input_filter_tau_s > 0` (the default preset) a first-order low-pass removes the
//!    staircase of a 30–120 Hz host.
//! 2. `ṗ, q̇, ṙ`: from the host when sent, else [`RateDerivative`] (filtered difference).
//! 3. Centroid: `f_c = f + ω̇×R + ω×(ω×R)`.
//! 4. Variation about 1 g and the z high-pass; x/y low-pass.
//! 5. Body→inertial transforms at the current attitude; sums `f_i`.
//! 6. Signal shaping → tilt rates → body (`Tᵀ`); plus scaled aircraft rates; → Euler rates;
//!    integrate `ψ, θ, φ` (held inside Table I's angle ranges, anti-windup).
//! 7. Predicted limits (Appendix A) at the current translation and the new attitude, every
//!    step; translational washout; braking; integrate `x_d, y_d, z_d`.
//! 8. Lead compensation → candidate pose; actuator lengths (eq. A1); the **feasibility
//!    stage** ([`crate::washout::feasibility`]): the candidate passes only if every leg stays
//!    inside the daemon limiter's envelope (stroke with margin, 0.61 m/s, 0.6 g,
//!    braking-aware), the translational accelerations inside Table I and the angles inside
//!    Table I's ranges; otherwise the step is scaled along its own direction from a feasible
//!    coasting pose (flag `feasibility`), and the washout's states are moved to the pose
//!    commanded (anti-windup).
//! 9. Felt cue of the commanded pose, differenced: `Tᵀ (Δ²x/h², Δ²y/h², Δ²z/h² − g)` and the
//!    cab body rates from `Δ(ψ, θ, φ)/h` (the seed's monitoring equations). It equals what the
//!    commanded lengths give (their inverse transform, differenced), to the inverse
//!    transform's tolerance.
//!
//! # Hold mode (trim option)
//! With [`MotionPipeline::set_hold`]`(true)` each step sets the low-pass filters to their
//! steady state for the current input, keeps the translational, high-pass and shaping states
//! at rest, and makes one trim iteration of `θ, φ` ([`crate::washout::trim`]). Releasing hold
//! continues from the trimmed attitude with zero error signals: no transient. The translation
//! resting without demand, braking has nothing to do (from rest it commands nothing whatever
//! the limits), so Appendix A's prediction is not evaluated in hold; the output reports
//! Table I's ranges as its limits there.

use nalgebra::Vector3;

use crate::aircraft::AircraftState;
use crate::centroid::{to_centroid, CentroidOffsets};
use crate::derivative::RateDerivative;
use crate::geometry::Geometry;
use crate::kinematics::lengths_with;
use crate::limits::envelope::DEFAULT_LENGTH_MARGIN_M;
use crate::limits::{predict_both_with, translation_limits, PredictedLimits, StandardLimits};
use crate::monitor::{felt_rates_with, felt_specific_force_with, FeltCue};
use crate::pose::Pose;
use crate::rotation::EulerTrig;
use crate::washout::body_to_inertial::transform_and_sum;
use crate::washout::braking::{AxisState, BrakeAxis, FreeDistances};
use crate::washout::euler_rates::{AngleBraking, Attitude};
use crate::washout::feasibility::{Feasibility, FeasibilityLimits};
use crate::washout::lead::{compensate, Commands};
use crate::washout::low_pass::LowPassFilter;
use crate::washout::params::LimitPrediction;
use crate::washout::rate_scaling::{scale_rates, sum_rates, RateWashout};
use crate::washout::signal_shaping::SignalShaping;
use crate::washout::tilt_decoupling::TiltDecoupling;
use crate::washout::tilt_rates::inertial_to_body;
use crate::washout::translational_washout::washout_accel;
use crate::washout::trim;
use crate::washout::vertical_high_pass::{variation_about_1g, VerticalHighPassFilter};
use crate::washout::{ParamsError, WashoutParams};
use crate::G;

/// Input saturation: specific force magnitude per axis, m/s².
pub const INPUT_FORCE_LIMIT_MPS2: f64 = 10.0 * G;
/// Input saturation: body rates per axis, rad/s.
pub const INPUT_RATE_LIMIT_RADPS: f64 = 10.0;
/// Input saturation: body rate derivatives per axis, rad/s².
pub const INPUT_RATE_DERIV_LIMIT_RADPS2: f64 = 100.0;

/// The washout input at the centroid (the seed's `f_x,c, f_y,c, f_z,c, p_a, q_a, r_a`).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct CentroidSignals {
    /// `(f_x,c, f_y,c, f_z,c)`, m/s².
    pub specific_force_mps2: [f64; 3],
    /// `(p_a, q_a, r_a)`, rad/s.
    pub rates_radps: [f64; 3],
    /// `(ṗ_a, q̇_a, ṙ_a)` used (sent or derived), rad/s².
    pub rate_derivs_radps2: [f64; 3],
}

/// Flags of one step.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct Flags {
    /// Braking active on `[x, y, z]`.
    pub braking: [bool; 3],
    /// A rotation or the prediction's own change moved Appendix A's predicted limit inside
    /// the stopping distance on `[x, y, z]`: braking kept the acceleration limit and let the
    /// prediction be passed (it is a means, not a limit; the feasibility stage holds the
    /// real limits).
    pub braking_infeasible: [bool; 3],
    /// `[ψ, θ, φ]` held at a Table I angle limit.
    pub angle_held: [bool; 3],
    /// The feasibility stage replaced the candidate pose (a limit of the leg envelope, a
    /// translational acceleration or an angle range would have been passed).
    pub feasibility: bool,
    /// The feasibility stage found no decelerated coasting pose and set the legs one by one
    /// (a defect if it ever shows up).
    pub feasibility_fallback: bool,
    /// The input was not finite; the last good input was used.
    pub input_rejected: bool,
    /// An input value was saturated.
    pub input_saturated: bool,
    /// The step ran in hold mode (trim iteration).
    pub hold: bool,
    /// Hold mode: both trim error signals are below the tolerance.
    pub trim_converged: bool,
}

impl Flags {
    /// Whether any limit other than braking acted on the command (angle held, feasibility
    /// stage, infeasible braking).
    pub fn limited(&self) -> bool {
        self.feasibility
            || self.angle_held.iter().any(|&b| b)
            || self.braking_infeasible.iter().any(|&b| b)
    }

    /// Whether braking was active on any axis.
    pub fn any_braking(&self) -> bool {
        self.braking.iter().any(|&b| b)
    }
}

/// Everything one step produced. `Copy`, no allocation.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct PipelineOutput {
    /// The input at the centroid.
    pub centroid: CentroidSignals,
    /// Commanded pose after lead compensation and the feasibility stage: what the base gets.
    pub pose: Pose,
    /// Rates of the commanded motion `[ẋ_d, ẏ_d, ż_d, ψ̇, θ̇, φ̇]` (before lead), m/s, rad/s.
    pub pose_rates: [f64; 6],
    /// Inertial acceleration commands after braking `[ẍ_b, ÿ_b, z̈_b]`, m/s².
    pub accel_mps2: [f64; 3],
    /// The six actuator lengths of `pose` (eq. A1), m.
    pub lengths_m: [f64; 6],
    /// Appendix A's predicted limits at the pose used for braking (raw), m. In hold mode,
    /// where the translation rests and braking has nothing to do, Table I's ranges (the
    /// prediction is not evaluated).
    pub predicted_limits: PredictedLimits,
    /// The (soft) limits of the seed's braking law: the prediction / LF, m. `x_d, y_d, z_d`
    /// may pass them by the soft law's overshoot; they never pass `predicted_limits`. In hold
    /// mode Table I's ranges, as `predicted_limits`.
    pub braking_limits: PredictedLimits,
    /// Inertial tilt rates from the signal-shaping network `[φ̇_T, θ̇_T, ψ̇_T]`, rad/s.
    pub tilt_rates_radps: [f64; 3],
    /// Specific-force error signals `[f*_i,x, f*_i,y]` the signal-shaping network was given,
    /// m/s² (with `rotation_decoupling_s > 0`, those of the decoupled attitude).
    pub error_mps2: [f64; 2],
    /// Inertial acceleration commands before washout `[f_i,x, f_i,y, f_i,z]`, m/s².
    pub f_i_mps2: [f64; 3],
    /// The cue felt in the cab.
    pub felt: FeltCue,
    /// Flags.
    pub flags: Flags,
}

/// The washout pipeline at a fixed rate: the Langley washout, the first implementation of the
/// cueing seam ([`crate::cueing::Cueing`], in [`crate::cueing::langley`]).
#[derive(Debug, Clone)]
pub struct MotionPipeline {
    geometry: Geometry,
    params: WashoutParams,
    offsets: CentroidOffsets,
    standard: StandardLimits,
    brake: [BrakeAxis; 3],
    /// `brake`'s free distances at this rate (computed with it).
    brake_free: [FreeDistances; 3],
    rate_hz: f64,
    h: f64,
    hold: bool,
    // State.
    derivative: RateDerivative,
    high_pass: VerticalHighPassFilter,
    /// The high-pass translational paths `[x, y]` (departure; idle when off).
    high_pass_xy: [VerticalHighPassFilter; 2],
    low_pass: [LowPassFilter; 2],
    shaping: SignalShaping,
    /// The shaping network's own tilt and the lagged rotation cue (departure; idle when
    /// `rotation_decoupling_s` is 0).
    decoupling: TiltDecoupling,
    /// The rate washout on the scaled aircraft rates (departure; identity when off).
    rate_washout: RateWashout,
    attitude: Attitude,
    /// Sines and cosines of `attitude` (computed once per step, used by the next).
    trig: EulerTrig,
    axes: [AxisState; 3],
    freeze: [bool; 3],
    last_input: AircraftState,
    /// The smoothed input of the last step (input filter on).
    smoothed: Option<AircraftState>,
    feasibility: Feasibility,
}

impl MotionPipeline {
    /// A pipeline at rest at the neutral point. Fails if the parameters are invalid or not
    /// stable at `rate_hz` (see [`WashoutParams::validate_for_rate`]). Uses Table I as the
    /// standard limits.
    pub fn new(
        geometry: Geometry,
        params: WashoutParams,
        offsets: CentroidOffsets,
        rate_hz: f64,
    ) -> Result<MotionPipeline, ParamsError> {
        params.validate_for_rate(rate_hz)?;
        if !offsets.is_finite() {
            return Err(ParamsError::NotFinite {
                field: "centroid offsets",
                value: f64::NAN,
            });
        }
        let standard = StandardLimits::table_i();
        let h = 1.0 / rate_hz;
        let limits =
            FeasibilityLimits::from_standard(&geometry, &standard, DEFAULT_LENGTH_MARGIN_M, h);
        let feasibility = Feasibility::new(&geometry, limits, Pose::NEUTRAL);
        let brake = brake_axes(&params, &standard);
        Ok(MotionPipeline {
            brake_free: free_distances(&brake, h),
            brake,
            geometry,
            params,
            offsets,
            standard,
            rate_hz,
            h: 1.0 / rate_hz,
            hold: false,
            derivative: RateDerivative::new(),
            high_pass: VerticalHighPassFilter::default(),
            high_pass_xy: [VerticalHighPassFilter::default(); 2],
            low_pass: [LowPassFilter::default(); 2],
            shaping: SignalShaping::default(),
            decoupling: TiltDecoupling::default(),
            rate_washout: RateWashout::default(),
            attitude: Attitude::default(),
            trig: EulerTrig::new(0.0, 0.0, 0.0),
            axes: [AxisState::default(); 3],
            freeze: [false; 3],
            last_input: AircraftState::level(),
            smoothed: None,
            feasibility,
        })
    }

    /// Replace the standard (Table I) limits used for the prediction, the angle ranges and the
    /// hardware velocity and acceleration limits.
    pub fn set_standard_limits(&mut self, standard: StandardLimits) {
        self.standard = standard;
        self.brake = brake_axes(&self.params, &standard);
        self.brake_free = free_distances(&self.brake, self.h);
        let margin = self.geometry.l_max() - self.feasibility.limits().legs.hi_m;
        self.feasibility
            .set_limits(FeasibilityLimits::from_standard(
                &self.geometry,
                &standard,
                margin,
                self.h,
            ));
    }

    /// Replace the limits of the feasibility stage (e.g. the daemon limiter's envelope: its
    /// length margin, velocity and acceleration limits). Their step must be this pipeline's.
    pub fn set_feasibility_limits(&mut self, mut limits: FeasibilityLimits) {
        limits.legs.dt_s = self.h;
        self.feasibility.set_limits(limits);
    }

    /// The limits of the feasibility stage.
    pub fn feasibility_limits(&self) -> &FeasibilityLimits {
        self.feasibility.limits()
    }

    /// Replace the parameters, keeping the state (cheap). Fails, changing nothing, if they are
    /// invalid at this rate.
    pub fn set_params(&mut self, params: WashoutParams) -> Result<(), ParamsError> {
        params.validate_for_rate(self.rate_hz)?;
        self.params = params;
        self.brake = brake_axes(&params, &self.standard);
        self.brake_free = free_distances(&self.brake, self.h);
        Ok(())
    }

    /// Back to the neutral state: every filter, integrator and command at rest.
    pub fn reset(&mut self) {
        self.derivative.reset();
        self.high_pass.reset();
        self.high_pass_xy = [VerticalHighPassFilter::default(); 2];
        self.low_pass = [LowPassFilter::default(); 2];
        self.shaping.reset();
        self.decoupling.reset();
        self.rate_washout.reset();
        self.attitude = Attitude::default();
        self.trig = EulerTrig::new(0.0, 0.0, 0.0);
        self.axes = [AxisState::default(); 3];
        self.freeze = [false; 3];
        self.last_input = AircraftState::level();
        self.smoothed = None;
        self.feasibility.reset(&self.geometry, Pose::NEUTRAL);
    }

    /// Enter (`true`) or leave the hold mode, in which each step iterates the trim tilt.
    pub fn set_hold(&mut self, hold: bool) {
        self.hold = hold;
    }

    /// Whether the hold mode is on.
    pub fn hold(&self) -> bool {
        self.hold
    }

    /// The rate, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The step `h = 1/rate`, s.
    pub fn step_s(&self) -> f64 {
        self.h
    }

    /// The parameters.
    pub fn params(&self) -> &WashoutParams {
        &self.params
    }

    /// The geometry.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// The centroid offsets.
    pub fn offsets(&self) -> &CentroidOffsets {
        &self.offsets
    }

    /// One tick.
    pub fn step(&mut self, input: &AircraftState) -> PipelineOutput {
        let h = self.h;
        let mut flags = Flags::default();
        // 1. Input guard.
        let input = if input.is_finite() {
            self.last_input = *input;
            *input
        } else {
            flags.input_rejected = true;
            self.last_input
        };
        let input = self.smooth_input(&input);
        let f = saturate(
            &input.specific_force_mps2,
            INPUT_FORCE_LIMIT_MPS2,
            &mut flags,
        );
        let w = saturate(&input.rates_radps, INPUT_RATE_LIMIT_RADPS, &mut flags);
        // 2. Rate derivatives: sent, or the filtered difference (always stepped).
        let derived = self
            .derivative
            .step(&w, h, self.params.rate_derivative_tau_s);
        let wd = match input.rate_derivs_radps2 {
            Some(d) => saturate(&d, INPUT_RATE_DERIV_LIMIT_RADPS2, &mut flags),
            None => derived,
        };
        // 3. Centroid transformation.
        let r = self.offsets.lever_arm(input.force_reference);
        let fc = to_centroid(&f, &w, &wd, &r);
        let centroid = CentroidSignals {
            specific_force_mps2: [fc.x, fc.y, fc.z],
            rates_radps: [w.x, w.y, w.z],
            rate_derivs_radps2: [wd.x, wd.y, wd.z],
        };
        if self.hold {
            return self.hold_step(centroid, flags);
        }
        let p = &self.params;
        // 4. Variation about 1 g, high-pass (z); low-pass (x, y).
        let f_c_z = self
            .high_pass
            .step(&p.vertical_high_pass, variation_about_1g(fc.z), h);
        let f_star = [
            self.low_pass[0].step(&p.low_pass_x, fc.x, h),
            self.low_pass[1].step(&p.low_pass_y, fc.y, h),
        ];
        // 5. Body → inertial, sums.
        let a = self.attitude;
        let t = self.trig.matrix();
        let mut sig = transform_and_sum(
            &t,
            f_c_z,
            f_star,
            p.include_low_pass_in_vertical,
            p.exact_tilt_coordination,
        );
        // 5a. Departure (opt-in): the classical high-pass translational path, added to the
        // translational acceleration command in the inertial frame.
        if p.high_pass_x.is_on() || p.high_pass_y.is_on() {
            let hx = self.high_pass_xy[0].step(&p.high_pass_x.as_high_pass(), fc.x, h);
            let hy = self.high_pass_xy[1].step(&p.high_pass_y.as_high_pass(), fc.y, h);
            let v = t * Vector3::new(hx, hy, 0.0);
            sig.f_i[0] += v.x;
            sig.f_i[1] += v.y;
            sig.f_i[2] += v.z;
        }
        // 6. Signal shaping → tilt rates → body; + scaled rates; → Euler; integrate.
        // Departure (opt-in): the shaping network sees the rotation cue through a lag.
        let tau_d = p.rotation_decoupling_s;
        if tau_d > 0.0 {
            sig.error = self.decoupling.error(
                tau_d,
                h,
                [a.psi, a.theta, a.phi],
                f_star,
                p.exact_tilt_coordination,
            );
        }
        let tilt = self.shaping.step(p, sig.error, a.psi, h, self.freeze);
        if tau_d > 0.0 {
            self.decoupling.advance(tilt.theta, tilt.phi, h);
        } else {
            // Off, the loop's view is the whole attitude: switched on later (`set_params`
            // mid-flight) it starts from the seed's error, without a step.
            self.decoupling.set_tilt(a.theta, a.phi);
        }
        let scaled =
            self.rate_washout
                .step(p.rate_washout_radps, &scale_rates(p.rate_scale, &w), h);
        let omega = sum_rates(&scaled, &inertial_to_body(&t, &tilt));
        let ranges = [
            self.standard.position[3],
            self.standard.position[4],
            self.standard.position[5],
        ];
        let s = &self.standard;
        let brake = AngleBraking {
            velocity_radps: [s.velocity[3], s.velocity[4], s.velocity[5]],
            accel_radps2: [s.acceleration[3], s.acceleration[4], s.acceleration[5]],
        };
        let att_step = self
            .attitude
            .step_braked(&omega, &self.trig, h, ranges, Some(brake));
        let n = self.attitude;
        self.trig = EulerTrig::new(n.psi, n.theta, n.phi);
        self.freeze = att_step.held;
        flags.angle_held = att_step.held;
        // 7. Predicted limits, translational washout, braking.
        let position = self.axes.map(|s| s.position);
        let velocity = self.axes.map(|s| s.velocity);
        let accel_d = washout_accel(
            sig.f_i,
            velocity,
            position,
            p.washout_a_per_s,
            p.washout_b_per_s2,
        );
        let (predicted, braking_limits, accel) = self.brake_all(accel_d, &mut flags);
        let out = Motion {
            centroid,
            predicted,
            braking_limits,
            accel,
            euler_rates: att_step.euler_rates,
            tilt_rates: [tilt.phi, tilt.theta, tilt.psi],
            error: sig.error,
            f_i: sig.f_i,
        };
        self.finish(out, flags)
    }

    /// Departure (opt-in, `input_filter_tau_s > 0`): a first-order low-pass on the host's
    /// specific force, rates and rate derivatives, so samples arriving at 30–120 Hz reach the
    /// washout without a staircase at the host's frame rate (a rate step every frame would be
    /// an infinite angular acceleration). Filtering, not interpolation: interpolating needs
    /// the next sample, i.e. a whole host frame of delay; the filter's delay is its `τ`.
    fn smooth_input(&mut self, input: &AircraftState) -> AircraftState {
        let tau = self.params.input_filter_tau_s;
        if tau <= 0.0 {
            return *input;
        }
        let Some(prev) = self.smoothed else {
            self.smoothed = Some(*input);
            return *input;
        };
        let a = self.h / (tau + self.h);
        let mut s = *input;
        s.specific_force_mps2 =
            prev.specific_force_mps2 + (input.specific_force_mps2 - prev.specific_force_mps2) * a;
        s.rates_radps = prev.rates_radps + (input.rates_radps - prev.rates_radps) * a;
        s.rate_derivs_radps2 = match (input.rate_derivs_radps2, prev.rate_derivs_radps2) {
            (Some(d), Some(pd)) => Some(pd + (d - pd) * a),
            (d, _) => d,
        };
        self.smoothed = Some(s);
        s
    }

    /// Hold mode: trim initial conditions and one trim iteration.
    fn hold_step(&mut self, centroid: CentroidSignals, mut flags: Flags) -> PipelineOutput {
        let h = self.h;
        flags.hold = true;
        let fc = centroid.specific_force_mps2;
        let p = self.params;
        // Trim option initial conditions (correction 6); everything else at rest.
        self.low_pass[0].set_steady(&p.low_pass_x, fc[0]);
        self.low_pass[1].set_steady(&p.low_pass_y, fc[1]);
        self.high_pass.reset();
        // The high-pass paths at their steady state for this input (zero output), so the
        // release from hold steps nothing.
        self.high_pass_xy[0].set_steady(&p.high_pass_x.as_high_pass(), fc[0]);
        self.high_pass_xy[1].set_steady(&p.high_pass_y.as_high_pass(), fc[1]);
        // The rate washout likewise: a steady rate at release is already washed out.
        let [wp, wq, wr] = centroid.rates_radps;
        self.rate_washout
            .set_steady(&scale_rates(p.rate_scale, &Vector3::new(wp, wq, wr)));
        self.shaping.reset();
        self.axes = [AxisState::default(); 3];
        self.freeze = [false; 3];
        let a = self.attitude;
        let t = self.trig.matrix();
        let f_star = [self.low_pass[0].value, self.low_pass[1].value];
        let sig = transform_and_sum(
            &t,
            0.0,
            f_star,
            p.include_low_pass_in_vertical,
            p.exact_tilt_coordination,
        );
        flags.trim_converged = trim::converged(sig.error, p.trim_tolerance_mps2);
        let (theta, phi) = trim::iterate(a.theta, a.phi, sig.error, h, p.trim_tau_mps);
        let theta_c = self.standard.position[4].clamp(theta);
        let phi_c = self.standard.position[5].clamp(phi);
        flags.angle_held = [false, theta_c != theta, phi_c != phi];
        self.attitude.theta = theta_c;
        self.attitude.phi = phi_c;
        // The trim tilt is the shaping network's own (decoupling: nothing to lag).
        self.decoupling.set_tilt(theta_c, phi_c);
        self.trig = EulerTrig::new(a.psi, theta_c, phi_c);
        let euler_rates = [0.0, (theta_c - a.theta) / h, (phi_c - a.phi) / h];
        // The translation rests (reset above) and has no demand: from rest the braking block
        // commands nothing whatever the limits (its velocity windows always hold 0, so the
        // state stays at rest and no flag is set), so Appendix A's prediction is not
        // evaluated on the trim's ticks; the output carries Table I's ranges in its place.
        let ranges = translation_ranges(&self.standard);
        let (predicted, braking_limits, accel) = (ranges, ranges, [0.0; 3]);
        let out = Motion {
            centroid,
            predicted,
            braking_limits,
            accel,
            euler_rates,
            tilt_rates: [0.0; 3],
            error: sig.error,
            f_i: [0.0; 3],
        };
        self.finish(out, flags)
    }

    /// Predicted limits at the current translation and attitude; braking and integration of
    /// the three axes.
    fn brake_all(
        &mut self,
        accel_d: [f64; 3],
        flags: &mut Flags,
    ) -> (PredictedLimits, PredictedLimits, [f64; 3]) {
        let a = self.attitude;
        let pose = Pose {
            x: self.axes[0].position,
            y: self.axes[1].position,
            z: self.axes[2].position,
            psi: a.psi,
            theta: a.theta,
            phi: a.phi,
        };
        // Appendix A (or, opt-in, every leg's exact crossing), at the current pose, every step.
        let predicted = match self.params.limit_prediction {
            // `self.trig` is the attitude's.
            LimitPrediction::AppendixA => {
                predict_both_with(&self.geometry, &pose, &self.trig, &self.standard)
            }
            LimitPrediction::AllLegs => translation_limits(&self.geometry, &pose, &self.standard),
        };
        let mut used = PredictedLimits::default();
        let mut accel = [0.0; 3];
        for k in 0..3 {
            let raw = [predicted.neg[k], predicted.pos[k]];
            let st = self.axes[k].brake_and_step_clear_of(
                accel_d[k],
                raw,
                &self.brake[k],
                &self.brake_free[k],
                self.h,
            );
            used.neg[k] = st.limits[0];
            used.pos[k] = st.limits[1];
            accel[k] = st.accel;
            flags.braking[k] = st.braking;
            flags.braking_infeasible[k] = st.infeasible;
        }
        (predicted, used, accel)
    }

    /// Lead, lengths, feasibility stage, felt cue.
    fn finish(&mut self, m: Motion, mut flags: Flags) -> PipelineOutput {
        let a = self.attitude;
        let commands = Commands {
            position: self.axes.map(|s| s.position),
            velocity: self.axes.map(|s| s.velocity),
            accel: m.accel,
            angles: [a.psi, a.theta, a.phi],
            angle_rates: m.euler_rates,
        };
        let candidate = compensate(&commands, &self.params);
        // The attitude's sines and cosines serve the lengths unless the lead changed the
        // angles.
        let same_angles =
            candidate.psi == a.psi && candidate.theta == a.theta && candidate.phi == a.phi;
        let trig = if same_angles {
            self.trig
        } else {
            EulerTrig::new(candidate.psi, candidate.theta, candidate.phi)
        };
        // Seed eq. (A1) with the candidate's matrix.
        let l = lengths_with(
            &self.geometry,
            &trig.rows(),
            [candidate.x, candidate.y, candidate.z],
        );
        let last = self.feasibility.last_pose();
        let before = self.feasibility.last_two()[1];
        let st = self.feasibility.step(&self.geometry, &candidate, &l);
        flags.feasibility = st.acted;
        flags.feasibility_fallback = st.fallback;
        let pose = st.pose;
        if st.acted {
            self.follow(&candidate, &pose);
        }
        let h = self.h;
        // Felt cue of the commanded pose (seed monitoring equations, correction 8):
        // f = Tᵀ (ẍ, ÿ, z̈ − g) with the accelerations and rates differenced.
        let accel = [
            (pose.x - 2.0 * last.x + before.x) / (h * h),
            (pose.y - 2.0 * last.y + before.y) / (h * h),
            (pose.z - 2.0 * last.z + before.z) / (h * h),
        ];
        let euler_rates = [
            (pose.psi - last.psi) / h,
            (pose.theta - last.theta) / h,
            (pose.phi - last.phi) / h,
        ];
        // The commanded pose's sines and cosines: the candidate's unless the stage moved it.
        let pose_trig = if st.acted {
            EulerTrig::new(pose.psi, pose.theta, pose.phi)
        } else {
            trig
        };
        let f = felt_specific_force_with(&pose_trig.matrix(), accel);
        let w = felt_rates_with(&pose_trig, euler_rates);
        let felt = FeltCue {
            specific_force_mps2: [f.x, f.y, f.z],
            rates_radps: [w.x, w.y, w.z],
        };
        PipelineOutput {
            centroid: m.centroid,
            pose,
            pose_rates: [
                (pose.x - last.x) / h,
                (pose.y - last.y) / h,
                (pose.z - last.z) / h,
                euler_rates[0],
                euler_rates[1],
                euler_rates[2],
            ],
            accel_mps2: accel,
            lengths_m: st.lengths_m,
            predicted_limits: m.predicted,
            braking_limits: m.braking_limits,
            tilt_rates_radps: m.tilt_rates,
            error_mps2: m.error,
            f_i_mps2: m.f_i,
            felt,
            flags,
        }
    }

    /// Anti-windup after the feasibility stage replaced `candidate` by `commanded`: the
    /// translational and attitude states move by the difference (and the translational
    /// velocities by the difference over the step), so the next step continues from the pose
    /// the base was given.
    fn follow(&mut self, candidate: &Pose, commanded: &Pose) {
        let (c, p) = (candidate.to_array(), commanded.to_array());
        let c = if candidate.is_finite() { c } else { p };
        for k in 0..3 {
            let d = p[k] - c[k];
            self.axes[k].position += d;
            self.axes[k].velocity += d / self.h;
        }
        self.attitude.psi += p[3] - c[3];
        self.attitude.theta += p[4] - c[4];
        self.attitude.phi += p[5] - c[5];
        let n = self.attitude;
        self.trig = EulerTrig::new(n.psi, n.theta, n.phi);
    }
}

/// Intermediate results handed to [`MotionPipeline::finish`].
struct Motion {
    centroid: CentroidSignals,
    predicted: PredictedLimits,
    braking_limits: PredictedLimits,
    accel: [f64; 3],
    euler_rates: [f64; 3],
    tilt_rates: [f64; 3],
    error: [f64; 2],
    f_i: [f64; 3],
}

fn brake_axes(p: &WashoutParams, s: &StandardLimits) -> [BrakeAxis; 3] {
    std::array::from_fn(|k| BrakeAxis {
        accel_limit: p.brake_accel_limit_mps2[k].min(s.acceleration[k]),
        gain: p.brake_gain_per_s[k],
        boundary_velocity_cap: p.brake_velocity_limit_mps,
        hard_velocity_limit: s.velocity[k],
        limit_factor: p.limit_factor[k],
        band: p.brake_band_mps,
        boundary_accel: p.brake_boundary_accel_mps2,
    })
}

/// Table I's translational ranges as limits (hold mode's, see [`PipelineOutput`]).
fn translation_ranges(s: &StandardLimits) -> PredictedLimits {
    PredictedLimits {
        neg: std::array::from_fn(|k| s.position[k].neg),
        pos: std::array::from_fn(|k| s.position[k].pos),
    }
}

fn free_distances(brake: &[BrakeAxis; 3], h: f64) -> [FreeDistances; 3] {
    brake.map(|b| b.free_distances(h))
}

fn saturate(v: &Vector3<f64>, limit: f64, flags: &mut Flags) -> Vector3<f64> {
    let c = v.map(|x| x.clamp(-limit, limit));
    if c != *v {
        flags.input_saturated = true;
    }
    c
}

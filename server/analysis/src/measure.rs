//! One OMCT point: one input at one frequency through the system and the felt chain, then
//! the fit of the fundamental over whole periods after the transient.
//!
//! # Schedule
//! 1. **Ramp**: the input's amplitude rises by a raised cosine over
//!    `T_r = max(ramp_periods · T, min_ramp_s)` (`T = 2π/ω`). A smooth start excites the
//!    system's own modes far less than a switched-on sinusoid, so the run starts near its
//!    sinusoidal steady state (the black box gives no access to the filter states to start
//!    them there exactly).
//! 2. **Settle**: `max(settle_periods · T, min_settle_s)` more.
//! 3. **Blocks**: consecutive windows of whole periods, each at least `min_block_s` long;
//!    every channel's fundamental is fitted on each ([`crate::fit`]). The point is done
//!    when the gain of every test of this input changes between two consecutive blocks by
//!    less than `tolerance` (relative to `max(|G|, GAIN_FLOOR)`), or when `max_time_s` is
//!    reached (reported as not converged, with the last change). The last block's fit is
//!    the result.
//!
//! Table V's x/y low-pass (ω_n = 1 rad/s, ξ = 0.028) decays with 1/(ξω) ≈ 36 s: points near
//! 1 rad/s take the longest; the block test makes each point run as long as it needs.

use motiond_core::servo::ServoParams;
use nalgebra::Complex;

use crate::error::OmctError;
use crate::felt::FeltChain;
use crate::felt::FeltSample;
use crate::fit::FundamentalFit;
use crate::limits::LimitUse;
use crate::omct::{Channel, Input, InputSignal, Test, CHANNELS};
use crate::system::EngineSystem;
use motiond_core::AircraftState;

/// Gains below this are compared absolutely (`tolerance · GAIN_FLOOR`) by the block test.
pub const GAIN_FLOOR: f64 = 0.01;

/// How each point is run.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Settings {
    /// Ramp length in periods (at least `min_ramp_s`).
    pub ramp_periods: f64,
    /// Shortest ramp, s.
    pub min_ramp_s: f64,
    /// Settling after the ramp, in periods (at least `min_settle_s`).
    pub settle_periods: f64,
    /// Shortest settling, s.
    pub min_settle_s: f64,
    /// Shortest fit block, s (a block is a whole number of periods, at least one).
    pub min_block_s: f64,
    /// Relative change of the gain between two blocks below which the point is done.
    pub tolerance: f64,
    /// Longest run of one point, s of simulated time.
    pub max_time_s: f64,
    /// With `Some`, the commanded lengths go through this servo model first (`--servo`).
    pub servo: Option<ServoParams>,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            ramp_periods: 1.0,
            min_ramp_s: 20.0,
            settle_periods: 0.0,
            min_settle_s: 10.0,
            min_block_s: 10.0,
            tolerance: 1e-3,
            max_time_s: 600.0,
            servo: None,
        }
    }
}

impl Settings {
    /// Check the values.
    pub fn validate(&self) -> Result<(), OmctError> {
        let ok = |v: f64| v.is_finite() && v >= 0.0;
        if !(ok(self.ramp_periods)
            && ok(self.min_ramp_s)
            && ok(self.settle_periods)
            && ok(self.min_settle_s)
            && ok(self.min_block_s))
        {
            return Err(OmctError::Settings {
                what: "ramp, settle and block lengths must be finite and non-negative",
            });
        }
        if !(self.tolerance.is_finite() && self.tolerance > 0.0) {
            return Err(OmctError::Settings {
                what: "tolerance must be positive",
            });
        }
        if !(self.max_time_s.is_finite() && self.max_time_s > 0.0) {
            return Err(OmctError::Settings {
                what: "max_time_s must be positive",
            });
        }
        Ok(())
    }
}

/// The result of one point (one input at one frequency).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Measurement {
    /// The input.
    pub input: Input,
    /// ω, rad/s.
    pub omega: f64,
    /// Amplitude, SI.
    pub amplitude: f64,
    /// Fundamental phasor of every channel over the last block.
    pub phasors: [Complex<f64>; CHANNELS],
    /// Whether the block test was met before `max_time_s`.
    pub converged: bool,
    /// The largest relative gain change between the last two blocks, over this input's tests.
    pub settle_change: f64,
    /// The largest fraction of any limit during the run, and that limit.
    pub limit_fraction: f64,
    /// The limit of `limit_fraction`.
    pub binding_limit: &'static str,
    /// Steps on which the system reported a nonlinearity (braking, limits, guard).
    pub limited_steps: u64,
    /// Steps run.
    pub steps: u64,
    /// The system's rate, Hz.
    pub rate_hz: f64,
}

impl Measurement {
    /// The complex gain of `test` (which must read this measurement's input).
    pub fn gain(&self, test: Test) -> Complex<f64> {
        complex_gain(&self.phasors, test)
    }
}

fn complex_gain(p: &[Complex<f64>; CHANNELS], test: Test) -> Complex<f64> {
    let (r, scale) = test.reference();
    p[test.output().index()] / (p[r.index()] * scale)
}

/// The values recorded at one step, in [`Channel::index`] order.
#[inline]
fn record(state: &AircraftState, s: &FeltSample) -> [f64; CHANNELS] {
    let f = state.specific_force_mps2;
    let w = state.rates_radps;
    let ff = s.felt.specific_force_mps2;
    let fw = s.felt.rates_radps;
    let mut v = [0.0; CHANNELS];
    for i in 0..3 {
        v[Channel::AircraftForce(i).index()] = f[i];
        v[Channel::AircraftRate(i).index()] = w[i];
        v[Channel::FeltForce(i).index()] = ff[i];
        v[Channel::FeltRate(i).index()] = fw[i];
    }
    v[Channel::CabPitch.index()] = s.pose.theta;
    v[Channel::CabRoll.index()] = s.pose.phi;
    v
}

/// The step counts of one point's schedule (see the module's doc).
#[derive(Debug, Clone, Copy)]
struct Schedule {
    h: f64,
    ramp_s: f64,
    block_steps: u64,
    first_fit_step: u64,
    max_steps: u64,
}

impl Schedule {
    fn new(settings: &Settings, omega: f64, rate: f64) -> Result<Schedule, OmctError> {
        if !(rate.is_finite() && rate > 0.0) {
            return Err(OmctError::BadRate { rate_hz: rate });
        }
        let h = 1.0 / rate;
        let period = 2.0 * std::f64::consts::PI / omega;
        let ramp_s = (settings.ramp_periods * period).max(settings.min_ramp_s);
        let fit_start = ramp_s + (settings.settle_periods * period).max(settings.min_settle_s);
        let block_periods = (settings.min_block_s / period).ceil().max(1.0);
        Ok(Schedule {
            h,
            ramp_s,
            block_steps: (block_periods * period / h).round() as u64,
            first_fit_step: (fit_start / h).ceil() as u64,
            max_steps: (settings.max_time_s / h).ceil() as u64,
        })
    }
}

/// One point's system, felt chain and limit monitor, stepped together.
struct Rig<'a> {
    system: &'a mut EngineSystem,
    chain: &'a mut FeltChain,
    limits: &'a mut LimitUse,
    input: Input,
    omega: f64,
    limited_steps: u64,
}

impl Rig<'_> {
    /// One step on `state`: the felt sample.
    fn step(&mut self, state: &AircraftState, step: u64) -> Result<FeltSample, OmctError> {
        let out = self.system.step(state)?;
        if !out.lengths_m.iter().all(|l| l.is_finite()) {
            return Err(OmctError::NonFiniteLength {
                test: self.input.name(),
                omega_radps: self.omega,
                step,
            });
        }
        self.limited_steps += u64::from(out.limited);
        let sample = self
            .chain
            .step(&out.lengths_m)
            .map_err(|source| OmctError::Inverse {
                test: self.input.name(),
                omega_radps: self.omega,
                step,
                source,
            })?;
        self.limits.observe(&out.lengths_m, &sample.pose);
        Ok(sample)
    }
}

/// The last block's phasors, their change from the block before, whether the block test was
/// met and the steps run.
type Blocks = ([Complex<f64>; CHANNELS], f64, bool, u64);

/// Run one point on `system` (reset first) through `chain` (reset first), observing limits
/// with `limits` (reset first).
pub fn measure(
    system: &mut EngineSystem,
    chain: &mut FeltChain,
    limits: &mut LimitUse,
    input: Input,
    omega: f64,
    amplitude: f64,
    settings: &Settings,
) -> Result<Measurement, OmctError> {
    let rate = system.rate_hz();
    let schedule = Schedule::new(settings, omega, rate)?;
    let signal = InputSignal {
        input,
        omega,
        amplitude,
        ramp_s: schedule.ramp_s,
    };
    system.reset();
    chain.reset();
    limits.reset();
    let mut rig = Rig {
        system: &mut *system,
        chain: &mut *chain,
        limits: &mut *limits,
        input,
        omega,
        limited_steps: 0,
    };
    let (phasors, settle_change, converged, steps) =
        run_blocks(&mut rig, &signal, &schedule, settings.tolerance)?;
    let limited_steps = rig.limited_steps;
    let (limit_fraction, binding_limit) = limits.binding();
    Ok(Measurement {
        input,
        omega,
        amplitude,
        phasors,
        converged,
        settle_change,
        limit_fraction,
        binding_limit,
        limited_steps,
        steps,
        rate_hz: rate,
    })
}

/// Step `signal` through `rig`, fitting consecutive blocks after the transient until the
/// gains of the input's tests change by at most `tolerance` or the time is up.
fn run_blocks(
    rig: &mut Rig<'_>,
    signal: &InputSignal,
    schedule: &Schedule,
    tolerance: f64,
) -> Result<Blocks, OmctError> {
    let (h, omega, block_steps) = (schedule.h, signal.omega, schedule.block_steps);
    let tests = tests_of(signal.input);
    let mut block_start = schedule.first_fit_step;
    let mut fit = FundamentalFit::<CHANNELS>::new(omega, block_mid(block_start, block_steps, h));
    let mut previous: Option<[Complex<f64>; CHANNELS]> = None;
    let mut last: Option<([Complex<f64>; CHANNELS], f64)> = None;
    let mut step = 0u64;
    let converged = loop {
        let t = step as f64 * h;
        let state = signal.state(t);
        let sample = rig.step(&state, step)?;
        if step >= block_start {
            fit.add(t, &record(&state, &sample));
        }
        step += 1;
        if step == block_start + block_steps {
            let p = fit.phasors().ok_or(OmctError::SingularFit {
                omega_radps: omega,
                samples: fit.samples(),
            })?;
            let change = previous.map_or(f64::INFINITY, |q| max_change(&p, &q, tests));
            last = Some((p, change));
            if change <= tolerance {
                break true;
            }
            previous = Some(p);
            block_start = step;
            fit = FundamentalFit::new(omega, block_mid(block_start, block_steps, h));
        }
        if step >= schedule.max_steps && last.is_some() {
            break false;
        }
    };
    // `last` is set: the loop ends only after a block.
    let (phasors, change) = last.ok_or(OmctError::SingularFit {
        omega_radps: omega,
        samples: 0,
    })?;
    Ok((phasors, change, converged, step))
}

fn block_mid(start: u64, steps: u64, h: f64) -> f64 {
    (start as f64 + 0.5 * steps as f64) * h
}

/// The tests that read `input`'s run.
fn tests_of(input: Input) -> &'static [Test] {
    match input {
        Input::Pitch => &[Test::Pitch, Test::PitchToSurge],
        Input::Roll => &[Test::Roll, Test::RollToSway],
        Input::Yaw => &[Test::Yaw],
        Input::Surge => &[Test::Surge, Test::SurgeToPitch],
        Input::Sway => &[Test::Sway, Test::SwayToRoll],
        Input::Heave => &[Test::Heave],
    }
}

fn max_change(a: &[Complex<f64>; CHANNELS], b: &[Complex<f64>; CHANNELS], tests: &[Test]) -> f64 {
    tests
        .iter()
        .map(|&t| {
            let (ga, gb) = (complex_gain(a, t), complex_gain(b, t));
            let d = (ga - gb).norm() / ga.norm().max(GAIN_FLOOR);
            if d.is_nan() {
                f64::INFINITY
            } else {
                d
            }
        })
        .fold(0.0, f64::max)
}

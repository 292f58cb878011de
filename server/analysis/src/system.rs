//! The motion system the OMCT measures: the daemon's engine ([`EngineSystem`]: washout,
//! supervisor and output limiter, in simulated time against an ideal base, through
//! `motiond replay`'s [`Replayer`]), aircraft state in, six commanded actuator lengths out,
//! at a fixed rate.
//!
//! The OMCT sees nothing of the engine but its commanded lengths (the felt cue is rebuilt
//! from them by [`crate::felt`]). Each point starts from the engine engaged at neutral with
//! its washout at rest (a copy of one engine engaged once), so a point's result
//! does not depend on the points run before it. The engine's fade brings the cue in over
//! the first `host_watchdog.fade_s` of the run (on the washout's input), inside the OMCT's
//! own input ramp.

use motiond_config::Config;
use motiond_core::washout::WashoutParams;
use motiond_core::{AircraftState, Geometry};
use motiond_engine::EngineParams;
use motiond_tools::replay::{ReplayError, Replayer};

use crate::error::OmctError;

/// One step of the engine with what the OMCT needs to judge it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SystemStep {
    /// The commanded actuator lengths (after the output limiter), m.
    pub lengths_m: [f64; 6],
    /// A nonlinearity acted on this step (braking, a held angle, the length guard, input
    /// saturation, the tilt-rate limit, the output limiter): the response is then not the
    /// linear one the OMCT measures, and the point is flagged.
    pub limited: bool,
}

/// The daemon's engine as a motion system.
#[derive(Clone)]
pub struct EngineSystem {
    /// The engine engaged at neutral, its washout at rest, built once.
    engaged: Replayer,
    /// The engine of the current point: a copy of `engaged`.
    engine: Replayer,
    geometry: Geometry,
    rate_hz: f64,
    tilt_rate_limit_radps: Option<f64>,
}

fn engine_error(e: ReplayError) -> OmctError {
    OmctError::System(Box::new(e))
}

impl EngineSystem {
    /// The engine of `params`, engaged at neutral.
    pub fn new(params: EngineParams) -> Result<EngineSystem, OmctError> {
        let geometry = params.geometry.clone();
        let rate_hz = params.rate_hz;
        let tilt_rate_limit_radps = params.washout.tilt_rate_limit_radps;
        let engaged = Replayer::new(params).map_err(engine_error)?;
        Ok(EngineSystem {
            engine: engaged.clone(),
            engaged,
            geometry,
            rate_hz,
            tilt_rate_limit_radps,
        })
    }

    /// The engine a configuration describes (what `motiond run` builds: geometry, washout,
    /// centroid offsets, rate, safety settings). The default configuration gives the
    /// default preset (`motiond-2`) on the Langley base at 500 Hz with zero offsets.
    pub fn from_config(config: &Config) -> Result<EngineSystem, OmctError> {
        EngineSystem::new(EngineParams::from_config(config)?)
    }

    /// The engine of the default configuration with `washout` on the Langley base at
    /// Table V's neutral point, centroid offsets zero, at `rate_hz`.
    pub fn langley(washout: WashoutParams, rate_hz: f64) -> Result<EngineSystem, OmctError> {
        let defaults = EngineParams::from_config(&Config::default())?;
        EngineSystem::new(EngineParams {
            rate_hz,
            geometry: Geometry::langley_default(),
            washout,
            offsets: Default::default(),
            ..defaults
        })
    }

    /// The fixed step rate, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    /// The base geometry the lengths are for.
    pub fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    /// Back to the engine engaged at neutral, its washout at rest.
    pub fn reset(&mut self) {
        self.engine.clone_from(&self.engaged);
    }

    /// One engine tick on `input`: the commanded lengths and whether anything nonlinear
    /// acted (a host event's fade included). An engine that leaves the cue (a fault) is an
    /// error.
    pub fn step(&mut self, input: &AircraftState) -> Result<SystemStep, OmctError> {
        let limited_before = self.engine.limited_ticks();
        let (out, lengths_m) = self.engine.step_commanded(input).map_err(engine_error)?;
        // A host event faded the cue out (no OMCT input should): the engine's commands are
        // not the washout's response, so the step is limited.
        let Some(out) = out else {
            return Ok(SystemStep {
                lengths_m,
                limited: true,
            });
        };
        let f = out.flags;
        // The tilt-rate limit (a departure, `motiond-1` and `motiond-2`) clamps the two tilt-coordination
        // rates without a flag: at the limit is limited.
        let tilt_limited = self.tilt_rate_limit_radps.is_some_and(|l| {
            out.tilt_rates_radps[..2]
                .iter()
                .any(|r| r.abs() >= l * (1.0 - 1e-9))
        });
        Ok(SystemStep {
            lengths_m,
            limited: f.limited()
                || f.any_braking()
                || f.input_saturated
                || f.input_rejected
                || tilt_limited
                || self.engine.limited_ticks() != limited_before,
        })
    }
}

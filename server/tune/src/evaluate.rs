//! Fast evaluation: a candidate parameter set replayed over the flights in process, exactly as
//! `motiond replay` runs them: the daemon's engine ([`Replayer`]: washout, supervisor and
//! output limiter, in simulated time against an ideal base), engaged, the seed's trim on
//! the first sample, then one step every `1/rate` with the flight's samples held
//! ([`StepTimes`]). Scored by the replay's own fidelity statistics
//! ([`motiond_tools::flight::fidelity`]), the output limiter's count taken from the engine.
//!
//! The flights are parsed once; each job owns one [`Evaluator`]: a parked engine built
//! once, copied for each run (no heap in the engine, so the copy allocates nothing), given
//! the candidate through the engine's `set-params` path and engaged; one recorder whose
//! buffers are sized once. A step allocates nothing.

use std::path::{Path, PathBuf};

use motiond_config::{Config, ConfigError};
use motiond_core::limits::StandardLimits;
use motiond_core::washout::WashoutParams;
use motiond_core::Geometry;
use motiond_engine::{EngineParams, LimiterParams};
use motiond_tools::flight::drive::StepTimes;
use motiond_tools::flight::fidelity::{FidelityRecorder, Summary};
use motiond_tools::flight::{read_flight, FlightError, FlightSample};
use motiond_tools::replay::{ReplayError, Replayer};

/// The base and loop a candidate is flown on: the engine settings `motiond run` would use
/// (one conversion from the configuration, [`EngineParams::from_config`]).
#[derive(Debug, Clone)]
pub struct Base {
    /// The engine's settings; their washout parameters are replaced by each candidate's.
    pub engine: EngineParams,
}

impl Base {
    /// The Langley base at `rate_hz` with the daemon's default settings (what `motiond
    /// replay` runs).
    pub fn default_at(rate_hz: f64) -> Result<Base, ConfigError> {
        let defaults = EngineParams::from_config(&Config::default())?;
        Ok(Base {
            engine: EngineParams {
                rate_hz,
                geometry: Geometry::langley_default(),
                ..defaults
            },
        })
    }

    /// The settings of a validated configuration.
    pub fn from_config(config: &Config) -> Result<Base, ConfigError> {
        Ok(Base {
            engine: EngineParams::from_config(config)?,
        })
    }

    /// The engine's rate, Hz.
    pub fn rate_hz(&self) -> f64 {
        self.engine.rate_hz
    }

    /// The daemon's output limiter (its envelope is also the feasibility stage's).
    pub fn limiter(&self) -> LimiterParams {
        self.engine.limiter()
    }
}

/// A flight, parsed once.
#[derive(Debug, Clone)]
pub struct Flight {
    pub path: PathBuf,
    /// The file name, for tables.
    pub name: String,
    pub samples: Vec<FlightSample>,
}

impl Flight {
    /// Read a flight CSV (the replay's reader: missing columns, non-finite values, time not
    /// increasing and an empty flight are errors naming the line).
    pub fn read(path: &Path) -> Result<Flight, FlightError> {
        let samples = read_flight(path)?;
        Ok(Flight {
            name: path.file_name().map_or_else(
                || path.display().to_string(),
                |n| n.to_string_lossy().into_owned(),
            ),
            path: path.to_path_buf(),
            samples,
        })
    }

    /// Its steps at `rate_hz`.
    pub fn steps(&self, rate_hz: f64) -> usize {
        StepTimes::count(&self.samples, 1.0 / rate_hz)
    }
}

/// One job's engine and recorder.
pub struct Evaluator {
    /// The engine seeded and parked, built once.
    parked: Replayer,
    /// The engine of the current run: a copy of `parked`.
    engine: Replayer,
    recorder: FidelityRecorder,
}

impl Evaluator {
    /// An evaluator on `base`, its buffers sized for `max_steps` (the longest flight).
    pub fn new(base: &Base, max_steps: usize) -> Result<Evaluator, ReplayError> {
        let parked = Replayer::parked(base.engine.clone())?;
        let g = &base.engine.geometry;
        let mut recorder = FidelityRecorder::new(
            base.rate_hz(),
            (g.l_min(), g.l_max()),
            StandardLimits::table_i(),
        )
        .with_limiter(base.limiter());
        recorder.reserve(max_steps);
        Ok(Evaluator {
            engine: parked.clone(),
            parked,
            recorder,
        })
    }

    /// Replay `flight` with `params`; the summary (delays only when `with_delay`).
    pub fn run(
        &mut self,
        params: &WashoutParams,
        flight: &Flight,
        with_delay: bool,
    ) -> Result<Summary, ReplayError> {
        self.replay(params, flight)?;
        Ok(self.recorder.summary_with(with_delay))
    }

    /// Replay `flight` with `params` into the recorder, nothing else (what the benchmark
    /// times); the recorder is left holding the run. An engine that refuses the
    /// parameters, does not engage or leaves the cue (a fault) is an error.
    pub fn replay(&mut self, params: &WashoutParams, flight: &Flight) -> Result<(), ReplayError> {
        self.engine.clone_from(&self.parked);
        self.engine.set_washout(*params)?;
        self.engine.engage()?;
        self.recorder.clear();
        self.recorder
            .set_tilt_rate_limit(params.tilt_rate_limit_radps);
        let Some(first) = flight.samples.first() else {
            return Ok(());
        };
        self.engine.trim(&first.state)?;
        let limited_before = self.engine.limited_ticks();
        for (_, i) in StepTimes::new(&flight.samples, self.engine.step_s()) {
            let out = self.engine.step(&flight.samples[i].state)?;
            self.recorder.push(&out);
        }
        self.recorder
            .set_output_limiter_ticks(self.engine.limited_ticks() - limited_before);
        Ok(())
    }

    /// The recorder of the last run.
    pub fn recorder(&self) -> &FidelityRecorder {
        &self.recorder
    }
}

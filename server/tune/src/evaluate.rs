//! Fast evaluation: a candidate parameter set replayed over the flights in process, exactly as
//! `motiond replay` runs them: the daemon's engine ([`Replayer`]: washout, supervisor and
//! output limiter, in simulated time against an ideal base), engaged, the seed's trim on
//! the first sample, then one step every `1/rate` with the flight's samples held
//! ([`StepTimes`]). Scored by the replay's own fidelity statistics
//! ([`motiond_tools::flight::fidelity`]), the output limiter's count taken from the engine.
//!
//! The flights are parsed once; each job owns one [`Evaluator`]: an engine built, engaged
//! and put in hold (the trim's mode) once, copied for each run (no heap in the engine, so
//! the copy allocates nothing) and given the candidate through the engine's `set-params`
//! path (allowed in hold; one tick without a host sample follows, so the engine's
//! parameter cross-fade starts from the resting washout and changes nothing), then trimmed
//! and flown: the same engine states as `motiond replay --params` without the engage ramp
//! of every run (checked by the test below). One recorder whose buffers are sized once. A
//! step allocates nothing.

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

    /// A fidelity recorder for this base: its stroke, Table I, the output limiter (whose
    /// count the engine gives: no replica).
    pub fn recorder(&self) -> FidelityRecorder {
        let g = &self.engine.geometry;
        FidelityRecorder::new(
            self.rate_hz(),
            (g.l_min(), g.l_max()),
            StandardLimits::table_i(),
        )
        .with_limiter(self.limiter())
        .without_limiter_replica()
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
    /// The engine engaged and in hold, its washout at rest, built once.
    held: Replayer,
    /// The engine of the current run: a copy of `held`.
    engine: Replayer,
    recorder: FidelityRecorder,
    /// Hold ticks the trim of the last run took.
    trim_ticks: u64,
}

impl Evaluator {
    /// An evaluator on `base`, its buffers sized for `max_steps` (the longest flight).
    pub fn new(base: &Base, max_steps: usize) -> Result<Evaluator, ReplayError> {
        let mut held = Replayer::new(base.engine.clone())?;
        held.hold()?;
        let mut recorder = base.recorder();
        recorder.reserve(max_steps);
        Ok(Evaluator {
            engine: held.clone(),
            held,
            recorder,
            trim_ticks: 0,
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
        self.engine.clone_from(&self.held);
        self.engine.set_washout(*params)?;
        self.engine.idle();
        self.recorder.clear();
        self.trim_ticks = 0;
        self.recorder
            .set_tilt_rate_limit(params.tilt_rate_limit_radps);
        let Some(first) = flight.samples.first() else {
            return Ok(());
        };
        let before_trim = self.engine.ticks();
        self.engine.trim_held(&first.state)?;
        self.trim_ticks = self.engine.ticks() - before_trim;
        let limited_before = self.engine.limited_ticks();
        let recorder = &mut self.recorder;
        for (_, i) in StepTimes::new(&flight.samples, self.engine.step_s()) {
            // A host event's fade writes no row in replay, and scores none here (the probe
            // sees only the ticks whose washout ran, the rows replay writes); where the
            // washout rests the records start over from rest, as replay's.
            let ran = self
                .engine
                .step_into(&flight.samples[i].state, &mut |o| recorder.push(o))?;
            if !ran {
                recorder.restart_motion();
            }
        }
        self.recorder
            .set_output_limiter_ticks(self.engine.limited_ticks() - limited_before);
        Ok(())
    }

    /// The recorder of the last run.
    pub fn recorder(&self) -> &FidelityRecorder {
        &self.recorder
    }

    /// The hold ticks of the last run's trim (the seed's trim option on its first sample,
    /// before the flight's steps).
    pub fn trim_ticks(&self) -> u64 {
        self.trim_ticks
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The summary of the flight replayed as `motiond replay --params` does: an engine
    /// built with `params`, engaged, trimmed, flown.
    fn replayed(base: &Base, params: &WashoutParams, flight: &Flight) -> String {
        let mut engine = Replayer::new(EngineParams {
            washout: *params,
            ..base.engine.clone()
        })
        .unwrap();
        let mut recorder = base
            .recorder()
            .with_tilt_rate_limit(params.tilt_rate_limit_radps);
        engine.trim(&flight.samples[0].state).unwrap();
        let before = engine.limited_ticks();
        for (_, i) in StepTimes::new(&flight.samples, engine.step_s()) {
            if let Some(out) = engine.step_or_faded(&flight.samples[i].state).unwrap() {
                recorder.push(&out);
            }
        }
        recorder.set_output_limiter_ticks(engine.limited_ticks() - before);
        serde_json::to_string(&recorder.summary_with(false)).unwrap()
    }

    #[test]
    fn an_evaluation_scores_exactly_what_replay_shows() {
        let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/jsbsim-737-doublets.csv");
        let mut flight = Flight::read(&path).unwrap();
        // 10 s of the flight: enough to move every channel, short for a debug build.
        let t0 = flight.samples[0].t_s;
        flight.samples.retain(|s| s.t_s - t0 <= 10.0);
        let base = Base::default_at(500.0).unwrap();
        let mut ev = Evaluator::new(&base, flight.steps(500.0)).unwrap();
        // Table V, the default, then Table V again on the same evaluator (no state carried).
        for params in [
            WashoutParams::table_v(),
            WashoutParams::motiond_default(),
            WashoutParams::table_v(),
        ] {
            let got = serde_json::to_string(&ev.run(&params, &flight, false).unwrap()).unwrap();
            assert_eq!(got, replayed(&base, &params, &flight));
            assert_eq!(ev.recorder().steps(), 5001);
        }
    }
}

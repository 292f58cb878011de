//! Running all 120 points in parallel, and the `motiond omct` entry point.
//!
//! The six inputs at twelve frequencies are 72 runs (the cross-coupling and tilt-coordination
//! tests read the runs of their direct tests); they are spread over `jobs` threads
//! (`std::thread::scope`), longest first, each thread with its own system from the factory,
//! its own felt chain and limit monitor. The result does not depend on the number of jobs.

use std::path::PathBuf;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};

use motiond_config::Config;
use motiond_core::servo::ServoParams;

use crate::error::OmctError;
use crate::felt::FeltChain;
use crate::limits::LimitUse;
use crate::measure::{measure, Measurement, Settings};
use crate::omct::{frequencies, Amplitudes, Input, Test};
use crate::report::{Point, Report};
use crate::system::EngineSystem;

/// `motiond omct [--config FILE] [--out DIR] [--json] [--servo] [--jobs N]`.
#[derive(Debug, Clone, Default, PartialEq, clap::Args)]
pub struct Args {
    /// The daemon's configuration (geometry, washout, centroid offsets, rate); default: the
    /// built-in defaults (the default washout preset on the Langley base at 500 Hz).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Write omct.txt, omct.json and the Bode plots (`bode_<test>.png`/`.svg`) here.
    #[arg(long, value_name = "DIR")]
    pub out: Option<PathBuf>,
    /// Print the report as JSON instead of the text table.
    #[arg(long)]
    pub json: bool,
    /// Put the simulated base's servo model (motiond sim-base's defaults) between the
    /// commanded lengths and the inverse transform.
    #[arg(long)]
    pub servo: bool,
    /// Worker threads (default: all cores).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
}

/// The default number of jobs: the available parallelism.
pub fn default_jobs() -> usize {
    std::thread::available_parallelism().map_or(1, |n| n.get())
}

/// `motiond omct`: load the configuration, build one system per job with `system_factory`,
/// run the 120 points, write `--out` if given, and return the report. The caller prints it
/// ([`Report::to_json`] with `--json`, else [`Report::to_text`]).
pub fn run<F>(args: &Args, system_factory: F) -> Result<Report, OmctError>
where
    F: Fn(&Config) -> Result<EngineSystem, OmctError> + Sync,
{
    let config = motiond_config::load(args.config.as_deref())?;
    config.validate()?;
    let settings = Settings {
        servo: args.servo.then(ServoParams::default),
        ..Settings::default()
    };
    let name = args.config.as_ref().map_or_else(
        || "the default configuration".to_owned(),
        |p| p.display().to_string(),
    );
    let jobs = args.jobs.unwrap_or_else(default_jobs);
    let report = run_points(
        &name,
        || system_factory(&config),
        &Amplitudes::motiond(),
        &settings,
        jobs,
    )?;
    if let Some(dir) = &args.out {
        write_outputs(&report, dir)?;
    }
    Ok(report)
}

/// Write `omct.txt`, `omct.json` and the Bode plots into `dir`; returns the paths.
pub fn write_outputs(report: &Report, dir: &std::path::Path) -> Result<Vec<PathBuf>, OmctError> {
    std::fs::create_dir_all(dir).map_err(|source| OmctError::Io {
        path: dir.display().to_string(),
        source,
    })?;
    let mut written = Vec::new();
    for (name, text) in [
        ("omct.txt", report.to_text()),
        ("omct.json", report.to_json()?),
    ] {
        let path = dir.join(name);
        std::fs::write(&path, text).map_err(|source| OmctError::Io {
            path: path.display().to_string(),
            source,
        })?;
        written.push(path);
    }
    written.extend(crate::bode::write_all(report, dir)?);
    Ok(written)
}

/// What one worker thread hands back: its measurements (by work index) and the system's
/// rate.
type WorkerResult = Result<(Vec<(usize, Measurement)>, f64), OmctError>;

/// Run the 72 runs (six inputs × twelve frequencies) on `jobs` threads and assemble the
/// 120-point report. `factory` is called once per thread.
pub fn run_points<F>(
    system_name: &str,
    factory: F,
    amplitudes: &Amplitudes,
    settings: &Settings,
    jobs: usize,
) -> Result<Report, OmctError>
where
    F: Fn() -> Result<EngineSystem, OmctError> + Sync,
{
    settings.validate()?;
    if !amplitudes.is_valid() {
        return Err(OmctError::Settings {
            what: "every amplitude must be finite and positive",
        });
    }
    let omegas = frequencies();
    // Longest runs first (low frequencies), for an even spread over the threads.
    let mut work: Vec<(Input, usize)> = Vec::with_capacity(72);
    for k in 0..omegas.len() {
        for input in Input::ALL {
            work.push((input, k));
        }
    }
    let queue = Queue {
        work: &work,
        omegas: &omegas,
        next: AtomicUsize::new(0),
        abort: AtomicBool::new(false),
    };
    let jobs = jobs.clamp(1, work.len());
    let worker = || queue.worker(&factory, amplitudes, settings);
    let results: Vec<WorkerResult> = std::thread::scope(|s| {
        let handles: Vec<_> = (0..jobs).map(|_| s.spawn(worker)).collect();
        handles
            .into_iter()
            .map(|h| h.join().unwrap_or(Err(OmctError::WorkerPanicked)))
            .collect()
    });
    let mut measured: Vec<Option<Measurement>> = vec![None; work.len()];
    let mut rate_hz = f64::NAN;
    for r in results {
        let (done, rate) = r?;
        rate_hz = rate;
        for (i, m) in done {
            measured[i] = Some(m);
        }
    }
    Ok(Report {
        system: system_name.to_owned(),
        rate_hz,
        servo: settings.servo.is_some(),
        settings: *settings,
        amplitudes: *amplitudes,
        points: points(&measured, omegas.len())?,
    })
}

/// The runs to do, shared by the worker threads.
struct Queue<'a> {
    work: &'a [(Input, usize)],
    omegas: &'a [f64],
    next: AtomicUsize,
    abort: AtomicBool,
}

impl Queue<'_> {
    /// One worker thread: its own system, felt chain and limit monitor, taking runs until
    /// none is left (or another worker failed).
    fn worker<F>(&self, factory: &F, amplitudes: &Amplitudes, settings: &Settings) -> WorkerResult
    where
        F: Fn() -> Result<EngineSystem, OmctError>,
    {
        let fail = |e: OmctError| {
            self.abort.store(true, Ordering::Relaxed);
            e
        };
        let mut done = Vec::new();
        let mut system = factory().map_err(fail)?;
        let rate = system.rate_hz();
        let mut chain =
            FeltChain::new(system.geometry(), rate, settings.servo.as_ref()).map_err(fail)?;
        let mut limits = LimitUse::new(system.geometry(), 1.0 / rate);
        while !self.abort.load(Ordering::Relaxed) {
            let i = self.next.fetch_add(1, Ordering::Relaxed);
            let Some(&(input, k)) = self.work.get(i) else {
                break;
            };
            let m = measure(
                &mut system,
                &mut chain,
                &mut limits,
                input,
                self.omegas[k],
                amplitudes.of(input)[k],
                settings,
            )
            .map_err(fail)?;
            done.push((i, m));
        }
        Ok((done, rate))
    }
}

/// The 120 points (ten tests × `n_omegas` frequencies) of the runs `measured`, indexed as
/// the work list (frequency-major, inputs in [`Input::ALL`] order).
fn points(measured: &[Option<Measurement>], n_omegas: usize) -> Result<Vec<Point>, OmctError> {
    let mut points = Vec::with_capacity(120);
    for test in Test::ALL {
        for k in 0..n_omegas {
            let i = k * Input::ALL.len()
                + Input::ALL
                    .iter()
                    .position(|&x| x == test.input())
                    .unwrap_or(0);
            let m = measured
                .get(i)
                .copied()
                .flatten()
                .ok_or(OmctError::WorkerPanicked)?;
            let g = m.gain(test);
            points.push(Point {
                test,
                frequency_radps: m.omega,
                gain: g.norm(),
                phase_deg: g.arg().to_degrees(),
                gain_unit: test.gain_unit(),
                input: m.input,
                input_quantity: m.input.quantity(),
                amplitude: m.amplitude,
                amplitude_unit: m.input.amplitude_unit(),
                converged: m.converged,
                settle_change: m.settle_change,
                limit_fraction: m.limit_fraction,
                binding_limit: m.binding_limit,
                limited_steps: m.limited_steps,
                simulated_s: m.steps as f64 / m.rate_hz,
            });
        }
    }
    Ok(points)
}

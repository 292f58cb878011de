//! `motiond tune`: fit the washout parameters to recorded flights.
//!
//! The flights are replayed in process exactly as `motiond replay` runs them ([`evaluate`]),
//! each candidate scored by the replay's fidelity statistics ([`objective`]) and rejected
//! outright when any step passes a limit; CMA-ES (the `cmaes` crate) searches the space of
//! [`space`] in parallel over `--jobs` threads, deterministic for a given seed and job count
//! (the candidates of a generation are drawn from the seeded generator before they are
//! evaluated, and each evaluation is a pure function of its candidate). The result is a
//! TOML file with the full parameter set ([`report`]).
//!
//! The library's entry point is [`run`]; the `motiond` binary adds it as a subcommand:
//!
//! ```ignore
//! Command::Tune(args) => Ok(ExitCode::from(motiond_tune::run(args)?.exit_code())),
//! ```

pub mod evaluate;
pub mod objective;
pub mod omct;
pub mod report;
pub mod space;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Arc, Mutex, OnceLock};
use std::time::{Duration, Instant};

use cmaes::{CMAESOptions, DVector};
use motiond_core::cueing::Algorithm;
use motiond_core::washout::{Preset, WashoutParams};
use motiond_tools::flight::fidelity::Summary;
use motiond_tools::flight::params::load_params;

use evaluate::{Base, Evaluator, Flight};
use objective::Weights;
use space::Param;

/// Arguments of `motiond tune`.
#[derive(Debug, Clone, clap::Args)]
#[command(
    about = "Fit the washout parameters to recorded flights (CMA-ES on the replay's fidelity)",
    after_long_help = concat!(
        "Objective (minimised):\n",
        "  J = Σ_C w_c·[(1 − ρ) + a·nrms + b·max(0, g₀ − G) + h·max(0, ρ* − ρ)] / Σ_C w_c\n",
        "    + d·Σ_N w_c·(σ_felt/σ_ref)² / Σ_N w_c\n",
        "over the training flights × channels (fx fy fz p q r) whose aircraft signal has content\n",
        "(C: std > 0.1 m/s², 0.5°/s) and those without (N). ρ: correlation of felt on aircraft;\n",
        "nrms: RMS(felt − aircraft) / std(aircraft); G: least-squares gain of felt on aircraft\n",
        "(cov/var: a cue smaller than the aircraft's is penalised, so shrinking the motion cannot\n",
        "win); ρ*: the per-flight correlation goal (fx 0.75, fy 0.5, fz 0.3, p q r 0.75);\n",
        "σ_felt: the false cue where the aircraft has no content, σ_ref 0.3 m/s² and 1°/s.\n",
        "Defaults w_c = 1, a = 0.5 (nrms), b = 2 (gain), g₀ = 0.5 (gain_target), h = 2 (goal),\n",
        "d = 1 (false_cue);\n",
        "set them with --weight, e.g. --weight fy=2,gain=3.\n",
        "Off by default: --weight range=e adds e·(mean range excess past 1 m/s², 3°/s);\n",
        "--weight sustained=e_s adds e_s·(mean over flights × fx, fy of the largest 5 s\n",
        "mean of felt − aircraft past 0.5 m/s², over 0.5 m/s²: a cab left tilted);\n",
        "--weight omct=e_o adds e_o·P, P the mean shortfall of a short OMCT of each\n",
        "candidate (direct pitch-rate and roll-rate tests at 1.585, 2.512, 3.981, 6.310,\n",
        "10 rad/s; per point max(0, 0.4 − G)/0.4 + max(0, |φ| − 60°)/120°, G and φ the\n",
        "gain and phase of felt on aircraft rate), ≈ +13 % CPU per evaluation.\n",
        "Hard constraints: a candidate whose replay of any flight passes a limit (stroke, Table I\n",
        "velocity/acceleration/angles, the daemon's output limiter acting, the feasibility stage's\n",
        "fallback, the tilt-rate limit) or whose parameters fail validation is rejected.\n",
        "Ctrl-C writes the best so far and exits 130."
    )
)]
pub struct Args {
    /// A training flight CSV (columns of data/jsbsim-737-doublets.csv); repeat for several.
    #[arg(long = "flight", value_name = "CSV")]
    pub flights: Vec<PathBuf>,
    /// A hold-out flight: reported before and after, never used by the search.
    #[arg(long = "holdout", value_name = "CSV")]
    pub holdouts: Vec<PathBuf>,
    /// Starting parameters: a preset (`table-v`, `default` = `motiond-2`, `motiond-1`) or a parameter file
    /// (`replay --params` format). Default: the --config file's `[washout]`, else `default`.
    #[arg(long, value_name = "PRESET|FILE")]
    pub from: Option<String>,
    /// Objective evaluations (each replays every training flight).
    #[arg(long, default_value_t = 600)]
    pub evaluations: usize,
    /// Seed of the search (the result is a function of the seed, the job count and inputs).
    #[arg(long, default_value_t = 1)]
    pub seed: u64,
    /// Parallel jobs (default: every core).
    #[arg(long)]
    pub jobs: Option<usize>,
    /// motiond configuration: base geometry, centroid offsets, pipeline rate, output-limiter
    /// settings (and the starting `[washout]` unless --from).
    #[arg(long, value_name = "FILE")]
    pub config: Option<PathBuf>,
    /// Where to write the tuned parameters (TOML; written only on success or Ctrl-C).
    #[arg(long, value_name = "FILE", required_unless_present = "list")]
    pub out: Option<PathBuf>,
    /// Print the result (parameters, objective, fidelity before/after) as one JSON document.
    #[arg(long)]
    pub json: bool,
    /// Print the search space (name, bounds, scale, starting value) and exit.
    #[arg(long)]
    pub list: bool,
    /// Objective weights, NAME=VALUE: a channel (fx fy fz p q r), nrms, gain, gain_target,
    /// goal, false_cue, range, sustained, omct. Repeat or separate with commas.
    #[arg(long = "weight", value_name = "NAME=VALUE")]
    pub weights: Vec<String>,
    /// Tune only these parameters (a name from --list, or a group such as `low_pass_x`);
    /// repeat or separate with commas. Default: the default space; `default` names it, so
    /// `--param default,brake_band_mps` adds an opt-in parameter (listed by --list).
    #[arg(long = "param", value_name = "NAME")]
    pub params: Vec<String>,
    /// Initial CMA-ES step, in units of each parameter's normalised range [0, 1].
    #[arg(long, default_value_t = 0.15)]
    pub sigma: f64,
    /// CMA-ES population per generation (default 4 + 3·ln(dimension)).
    #[arg(long)]
    pub population: Option<usize>,
    /// No progress bar.
    #[arg(long)]
    pub quiet: bool,
}

/// Why `motiond tune` stopped before writing anything (exit 1).
#[derive(Debug, thiserror::Error)]
pub enum TuneError {
    #[error("no --flight given: tune needs at least one training flight")]
    NoFlights,
    #[error("flight {path}: {source}")]
    Flight {
        path: String,
        source: motiond_tools::flight::FlightError,
    },
    #[error("--from {from}: {message}")]
    From { from: String, message: String },
    #[error("--config {path}: {message}")]
    Config { path: String, message: String },
    #[error("--param: unknown parameter `{0}` (see --list)")]
    UnknownParam(String),
    #[error("--weight: {0}")]
    Weight(String),
    #[error("{0}")]
    BadArgument(String),
    #[error("invalid washout parameters: {0}")]
    Params(#[from] motiond_core::washout::ParamsError),
    #[error("the engine: {0}")]
    Replay(#[from] motiond_tools::replay::ReplayError),
    #[error("the OMCT term: {0}")]
    Omct(#[from] motiond_analysis::OmctError),
    #[error(
        "no candidate (the start included) kept every flight inside the limits; nothing written"
    )]
    NoFeasible,
    #[error("cannot write {path}: {source}")]
    Write {
        path: String,
        source: std::io::Error,
    },
    #[error("internal error: {0}")]
    Internal(String),
}

/// How the run ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Outcome {
    /// `--list` printed, or the search finished and the result was written.
    Done,
    /// Ctrl-C: the best so far was written.
    Interrupted,
}

impl Outcome {
    /// The process exit code: 0, or 130 after Ctrl-C.
    pub fn exit_code(self) -> u8 {
        match self {
            Outcome::Done => 0,
            Outcome::Interrupted => 130,
        }
    }
}

/// The search's inputs, resolved.
pub struct Problem {
    pub base: Base,
    pub start: WashoutParams,
    /// What the start was (`preset motiond-1`, a file name).
    pub start_name: String,
    pub space: Vec<Param>,
    pub weights: Weights,
    pub training: Vec<Flight>,
    pub holdout: Vec<Flight>,
}

/// One flight's fidelity before and after.
#[derive(Debug, Clone, serde::Serialize)]
pub struct FlightResult {
    pub flight: String,
    pub role: &'static str,
    pub before: Summary,
    pub after: Summary,
}

/// The result of a search.
pub struct Tuned {
    pub params: WashoutParams,
    pub objective_before: f64,
    pub objective_after: f64,
    pub evaluations: usize,
    pub rejected: usize,
    pub generations: usize,
    pub wall_s: f64,
    pub jobs: usize,
    pub seed: u64,
    pub interrupted: bool,
    pub flights: Vec<FlightResult>,
    /// The OMCT term's points at the start and tuned (only with `--weight omct=e_o > 0`).
    pub omct: Option<(omct::Score, omct::Score)>,
}

/// The Ctrl-C flag (one handler per process; each run clears it).
fn interrupt_flag() -> Arc<AtomicBool> {
    static FLAG: OnceLock<Arc<AtomicBool>> = OnceLock::new();
    FLAG.get_or_init(|| {
        let flag = Arc::new(AtomicBool::new(false));
        let f = flag.clone();
        // No handler (another one installed by the embedding program): Ctrl-C then ends
        // the process as usual, without writing the best so far.
        let _ = ctrlc::set_handler(move || f.store(true, Ordering::SeqCst));
        flag
    })
    .clone()
}

/// Run `motiond tune`.
pub fn run(args: Args) -> Result<Outcome, TuneError> {
    let problem = prepare(&args)?;
    if args.list {
        report::print_space(&mut std::io::stdout().lock(), &problem)
            .map_err(|e| TuneError::Internal(e.to_string()))?;
        return Ok(Outcome::Done);
    }
    if problem.training.is_empty() {
        return Err(TuneError::NoFlights);
    }
    let out = args
        .out
        .clone()
        .ok_or_else(|| TuneError::BadArgument("--out is required".into()))?;
    let interrupt = interrupt_flag();
    interrupt.store(false, Ordering::SeqCst);
    let tuned = search(&problem, &args, &interrupt)?;
    let text = report::toml_document(&problem, &tuned, &args)
        .map_err(|e| TuneError::Internal(e.to_string()))?;
    write_atomically(&out, text.as_bytes())?;
    if args.json {
        let doc = report::json_document(&problem, &tuned, &args);
        println!(
            "{}",
            serde_json::to_string_pretty(&doc).map_err(|e| TuneError::Internal(e.to_string()))?
        );
    } else {
        report::print_table(&mut std::io::stdout().lock(), &problem, &tuned)
            .map_err(|e| TuneError::Internal(e.to_string()))?;
        println!("wrote {}", out.display());
    }
    Ok(if tuned.interrupted {
        Outcome::Interrupted
    } else {
        Outcome::Done
    })
}

/// Resolve the arguments: base, start, space, weights, flights (every error before any work).
pub fn prepare(args: &Args) -> Result<Problem, TuneError> {
    let (mut base, config_washout) = load_base(args.config.as_deref())?;
    let (start, start_name) = resolve_start(args, config_washout, &mut base)?;
    start.validate_for_rate(base.rate_hz())?;
    let space = space::select(&args.params).map_err(TuneError::UnknownParam)?;
    let mut weights = Weights::default();
    weights.apply(&args.weights).map_err(TuneError::Weight)?;
    if !(args.sigma.is_finite() && args.sigma > 0.0) {
        return Err(TuneError::BadArgument(format!(
            "--sigma must be positive, got {}",
            args.sigma
        )));
    }
    if args.jobs == Some(0) {
        return Err(TuneError::BadArgument("--jobs must be at least 1".into()));
    }
    let training = read_flights(&args.flights)?;
    let holdout = read_flights(&args.holdouts)?;
    if !args.list && training.is_empty() {
        return Err(TuneError::NoFlights);
    }
    Ok(Problem {
        base,
        start,
        start_name,
        space,
        weights,
        training,
        holdout,
    })
}

/// The engine's settings of `--config` (and its `[washout]`), else the defaults at 500 Hz.
fn load_base(config: Option<&Path>) -> Result<(Base, Option<WashoutParams>), TuneError> {
    let Some(path) = config else {
        let base = Base::default_at(500.0).map_err(|e| TuneError::Internal(e.to_string()))?;
        return Ok((base, None));
    };
    let cfg = |message: String| TuneError::Config {
        path: path.display().to_string(),
        message,
    };
    let c = motiond_config::load_with_env(Some(path), &Default::default())
        .map_err(|e| cfg(e.to_string()))?;
    c.validate().map_err(|e| cfg(e.to_string()))?;
    // The search space is the Langley washout's parameters.
    if c.cueing.algorithm != Algorithm::Langley {
        return Err(cfg(format!(
            "cueing.algorithm = \"{}\": motiond tune searches the parameters of the \
             \"langley\" algorithm only",
            c.cueing.algorithm
        )));
    }
    let base = Base::from_config(&c).map_err(|e| cfg(e.to_string()))?;
    Ok((base, Some(c.washout)))
}

/// The starting parameters and what they are: `--from` (a preset or a file, whose centroid
/// offsets apply without `--config`), else the configuration's `[washout]`, else the
/// default preset.
fn resolve_start(
    args: &Args,
    config_washout: Option<WashoutParams>,
    base: &mut Base,
) -> Result<(WashoutParams, String), TuneError> {
    Ok(match (&args.from, config_washout) {
        (Some(from), _) => match Preset::from_name(from) {
            Some(p) => (p.params(), format!("preset {}", p.name())),
            None => {
                let (params, offsets) =
                    load_params(Path::new(from)).map_err(|e| TuneError::From {
                        from: from.clone(),
                        message: format!(
                            "{e} (a preset is one of table-v, motiond-1, motiond-2, default)"
                        ),
                    })?;
                if args.config.is_none() {
                    base.engine.offsets = offsets;
                }
                (
                    params,
                    format!("file {from} (preset {})", params.preset.name()),
                )
            }
        },
        (None, Some(w)) => (
            w,
            format!("--config [washout] (preset {})", w.preset.name()),
        ),
        (None, None) => {
            let p = Preset::default();
            (p.params(), format!("preset {}", p.name()))
        }
    })
}

/// Read every flight of `paths`.
fn read_flights(paths: &[PathBuf]) -> Result<Vec<Flight>, TuneError> {
    paths
        .iter()
        .map(|p| {
            Flight::read(p).map_err(|source| TuneError::Flight {
                path: p.display().to_string(),
                source,
            })
        })
        .collect()
}

/// One job's evaluator, and its OMCT probe when the OMCT term is weighted.
pub struct Job {
    pub evaluator: Evaluator,
    pub probe: Option<omct::Probe>,
}

impl Job {
    /// A job on `problem`'s base, its buffers sized for `max_steps`.
    pub fn new(problem: &Problem, max_steps: usize) -> Result<Job, TuneError> {
        Ok(Job {
            evaluator: Evaluator::new(&problem.base, max_steps)?,
            probe: if problem.weights.omct > 0.0 {
                Some(omct::Probe::new(&problem.base.engine)?)
            } else {
                None
            },
        })
    }

    /// `params` scored on `flights` (delays skipped), the OMCT term added when the job has a
    /// probe and the candidate is accepted; a failed OMCT is [`objective::INVALID`].
    pub fn score(
        &mut self,
        params: &WashoutParams,
        flights: &[Flight],
        weights: &Weights,
        stop: &AtomicBool,
    ) -> f64 {
        let j = score(&mut self.evaluator, params, flights, weights, stop);
        match self.probe.as_mut() {
            Some(probe) if j < objective::REJECTED && !stop.load(Ordering::Relaxed) => {
                match probe.score(params) {
                    Ok(s) => objective::with_omct(j, s.penalty, weights),
                    Err(_) => objective::INVALID,
                }
            }
            _ => j,
        }
    }
}

/// Score `params` on `flights` with one evaluator (delays skipped).
fn score(
    ev: &mut Evaluator,
    params: &WashoutParams,
    flights: &[Flight],
    weights: &Weights,
    stop: &AtomicBool,
) -> f64 {
    let mut summaries = Vec::with_capacity(flights.len());
    for f in flights {
        if stop.load(Ordering::Relaxed) {
            return objective::INVALID;
        }
        // Every flight even after one past a limit: the total count of steps past a limit
        // steers the search back to the feasible region.
        match ev.run(params, f, false) {
            Ok(s) => summaries.push(s),
            Err(_) => return objective::INVALID,
        }
    }
    objective::objective(&summaries, weights)
}

/// Every flight (training, then hold-out) with `params`, delays included.
pub fn fidelity(
    problem: &Problem,
    params: &WashoutParams,
) -> Result<Vec<(String, &'static str, Summary)>, TuneError> {
    let max_steps = problem
        .training
        .iter()
        .chain(&problem.holdout)
        .map(|f| f.steps(problem.base.rate_hz()))
        .max()
        .unwrap_or(0);
    let mut ev = Evaluator::new(&problem.base, max_steps)?;
    let mut out = Vec::new();
    for (flights, role) in [
        (&problem.training, "training"),
        (&problem.holdout, "holdout"),
    ] {
        for f in flights {
            out.push((f.name.clone(), role, ev.run(params, f, true)?));
        }
    }
    Ok(out)
}

/// The counters the objective updates from every job.
struct Progress {
    started: Instant,
    evals: AtomicUsize,
    rejected: AtomicUsize,
    bar: indicatif::ProgressBar,
}

impl Progress {
    /// A progress bar for `evaluations` (hidden with `--quiet`).
    fn new(started: Instant, evaluations: usize, quiet: bool) -> Progress {
        let bar = if quiet {
            indicatif::ProgressBar::hidden()
        } else {
            let b = indicatif::ProgressBar::new(evaluations as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "tune {bar:30} {pos}/{len} evals  {msg}  [{elapsed_precise}, eta {eta}]",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b.enable_steady_tick(Duration::from_millis(250));
            b
        };
        Progress {
            started,
            evals: AtomicUsize::new(0),
            rejected: AtomicUsize::new(0),
            bar,
        }
    }

    /// One evaluation done with `value`.
    fn count(&self, value: f64) {
        if value >= objective::REJECTED {
            self.rejected.fetch_add(1, Ordering::Relaxed);
        }
        self.evals.fetch_add(1, Ordering::Relaxed);
        self.bar.inc(1);
    }

    /// After a generation: the best so far and the rate on the bar (or one log line when
    /// the bar is hidden but not quiet).
    fn report(&self, generation: usize, best: Option<f64>, start: f64, quiet: bool) {
        let n = self.evals.load(Ordering::Relaxed);
        let rate_eps = n as f64 / self.started.elapsed().as_secs_f64().max(1e-9);
        let message = match best {
            Some(v) => format!("best J {v:.4} (start {start:.4}), {rate_eps:.1} evals/s"),
            None => format!("no feasible candidate yet, {rate_eps:.1} evals/s"),
        };
        if self.bar.is_hidden() && !quiet {
            // Not a terminal (a log): one line per generation instead of the bar.
            eprintln!(
                "tune: generation {generation}, {n} evals ({} rejected): {message}",
                self.rejected.load(Ordering::Relaxed)
            );
        }
        self.bar.set_message(message);
    }
}

/// How the generations ended: the best feasible point, generations run, interrupted.
struct Searched {
    best: Option<(f64, Vec<f64>)>,
    generations: usize,
    interrupted: bool,
}

/// The CMA-ES search.
pub fn search(problem: &Problem, args: &Args, interrupt: &AtomicBool) -> Result<Tuned, TuneError> {
    let started = Instant::now();
    let jobs = args.jobs.unwrap_or_else(|| {
        std::thread::available_parallelism().map_or(1, std::num::NonZeroUsize::get)
    });
    let rate = problem.base.rate_hz();
    let max_steps = problem
        .training
        .iter()
        .map(|f| f.steps(rate))
        .max()
        .unwrap_or(0);
    let evaluators: Vec<Mutex<Job>> = (0..jobs)
        .map(|_| Job::new(problem, max_steps).map(Mutex::new))
        .collect::<Result<_, _>>()?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| TuneError::Internal(e.to_string()))?;

    let (before, objective_before, omct_before) = start_objective(problem, &evaluators)?;

    let progress = Progress::new(started, args.evaluations, args.quiet);
    let stop = AtomicBool::new(false);
    let space = &problem.space;
    let objective_fn = |u: &DVector<f64>| -> f64 {
        let params = space::apply(space, &problem.start, u.as_slice());
        let value = if params.validate_for_rate(rate).is_err() {
            objective::INVALID
        } else {
            let slot = rayon::current_thread_index().unwrap_or(0) % evaluators.len();
            match evaluators[slot].lock() {
                Ok(mut job) => job.score(&params, &problem.training, &problem.weights, &stop),
                Err(_) => objective::INVALID,
            }
        };
        progress.count(value);
        value
    };
    let mut options = CMAESOptions::new(space::coordinates(space, &problem.start), args.sigma)
        .seed(args.seed)
        .max_function_evals(args.evaluations.max(1));
    if let Some(p) = args.population {
        options = options.population_size(p.max(2));
    }
    let mut cmaes = options
        .build(objective_fn)
        .map_err(|e| TuneError::BadArgument(format!("CMA-ES options: {e:?}")))?;
    let start_point = (objective_before < objective::REJECTED)
        .then(|| (objective_before, space::coordinates(space, &problem.start)));
    let searched = generations(
        &mut cmaes,
        &pool,
        start_point,
        &progress,
        objective_before,
        args,
        interrupt,
    );
    stop.store(true, Ordering::SeqCst);
    progress.bar.finish_and_clear();
    drop(cmaes);
    let mut tuned = finish(
        problem,
        args,
        jobs,
        before,
        objective_before,
        searched,
        &progress,
    )?;
    if let Some(before) = omct_before {
        tuned.omct = omct_score(&evaluators, &tuned.params)?.map(|after| (before, after));
    }
    Ok(tuned)
}

/// The start's fidelity on every flight, its objective (the OMCT term included when
/// weighted) and its OMCT points.
#[allow(clippy::type_complexity)]
fn start_objective(
    problem: &Problem,
    jobs: &[Mutex<Job>],
) -> Result<
    (
        Vec<(String, &'static str, Summary)>,
        f64,
        Option<omct::Score>,
    ),
    TuneError,
> {
    let before = fidelity(problem, &problem.start)?;
    let training_before: Vec<Summary> = before
        .iter()
        .filter(|(_, r, _)| *r == "training")
        .map(|(_, _, s)| s.clone())
        .collect();
    let j = objective::objective(&training_before, &problem.weights);
    let omct_before = omct_score(jobs, &problem.start)?;
    let j = omct_before
        .as_ref()
        .map_or(j, |s| objective::with_omct(j, s.penalty, &problem.weights));
    Ok((before, j, omct_before))
}

/// The OMCT term's points of `params` on the first job's probe (`None` without the term).
fn omct_score(
    jobs: &[Mutex<Job>],
    params: &WashoutParams,
) -> Result<Option<omct::Score>, TuneError> {
    match jobs.first().map(Mutex::lock) {
        Some(Ok(mut job)) => match job.probe.as_mut() {
            Some(p) => Ok(Some(p.score(params)?)),
            None => Ok(None),
        },
        Some(Err(_)) => Err(TuneError::Internal("a job's lock is poisoned".into())),
        None => Ok(None),
    }
}

/// Run generations until the evaluations are spent, CMA-ES terminates or Ctrl-C.
fn generations<F: cmaes::ParallelObjectiveFunction + Send>(
    cmaes: &mut cmaes::CMAES<F>,
    pool: &rayon::ThreadPool,
    mut best: Option<(f64, Vec<f64>)>,
    progress: &Progress,
    objective_before: f64,
    args: &Args,
    interrupt: &AtomicBool,
) -> Searched {
    let mut generations = 0;
    let mut interrupted = false;
    loop {
        if interrupt.load(Ordering::SeqCst) {
            interrupted = true;
            break;
        }
        let done = pool.install(|| cmaes.next_parallel());
        generations += 1;
        if interrupt.load(Ordering::SeqCst) {
            // The generation may have been cut short: its values are not trusted.
            interrupted = true;
            break;
        }
        if let Some(ind) = cmaes.current_best_individual() {
            if ind.value < objective::REJECTED && best.as_ref().is_none_or(|(v, _)| ind.value < *v)
            {
                best = Some((ind.value, ind.point.as_slice().to_vec()));
            }
        }
        let best_value = best.as_ref().map(|(v, _)| *v);
        progress.report(generations, best_value, objective_before, args.quiet);
        if done.is_some() || progress.evals.load(Ordering::Relaxed) >= args.evaluations {
            break;
        }
    }
    Searched {
        best,
        generations,
        interrupted,
    }
}

/// The best point's parameters and every flight's fidelity before and after.
fn finish(
    problem: &Problem,
    args: &Args,
    jobs: usize,
    before: Vec<(String, &'static str, Summary)>,
    objective_before: f64,
    searched: Searched,
    progress: &Progress,
) -> Result<Tuned, TuneError> {
    let Some((objective_after, u)) = searched.best else {
        return Err(TuneError::NoFeasible);
    };
    let mut params = space::apply(&problem.space, &problem.start, &u);
    params.preset = problem.start.preset;
    let after = fidelity(problem, &params)?;
    let flights = before
        .into_iter()
        .zip(after)
        .map(|((flight, role, before), (_, _, after))| FlightResult {
            flight,
            role,
            before,
            after,
        })
        .collect();
    Ok(Tuned {
        params,
        objective_before,
        objective_after,
        evaluations: progress.evals.load(Ordering::Relaxed),
        rejected: progress.rejected.load(Ordering::Relaxed),
        generations: searched.generations,
        wall_s: progress.started.elapsed().as_secs_f64(),
        jobs,
        seed: args.seed,
        interrupted: searched.interrupted,
        flights,
        omct: None,
    })
}

/// Write `bytes` to `path` through a temporary file in the same directory, renamed into
/// place: a failure leaves no partial file.
fn write_atomically(path: &Path, bytes: &[u8]) -> Result<(), TuneError> {
    let err = |source| TuneError::Write {
        path: path.display().to_string(),
        source,
    };
    let name = path
        .file_name()
        .map_or_else(|| "tuned".into(), |n| n.to_string_lossy().into_owned());
    let tmp = path.with_file_name(format!(".{name}.tmp-{}", std::process::id()));
    std::fs::write(&tmp, bytes).map_err(err)?;
    std::fs::rename(&tmp, path).map_err(|e| {
        let _ = std::fs::remove_file(&tmp);
        err(e)
    })
}

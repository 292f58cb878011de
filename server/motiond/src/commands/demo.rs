//! `motiond demo [--speed X] [--out DIR]`: the whole loop without hardware, in one command.
//! Flies the bundled sample flight (JSBSim 737 doublets, compiled into the binary) through the
//! washout pipeline onto the simulated base (servo model), parks, then prints a summary
//! (per-channel cue fidelity, excursions against the limits, loop timing, latency), writes the
//! recording and the plots, and exits non-zero if anything faulted or violated a limit.
//!
//! Two paths produce the same recording columns, checks and plots:
//! - `--mode daemon` (default): `motiond run`, `motiond sim-base` and `motiond send` as child
//!   processes of this binary on free loopback ports, engaged and parked through `motiond ctl`
//!   (`motiond_tools::demo::daemon_run`). The daemon runs in real time: engage and park take
//!   their configured 5 s each; `--speed X` plays the flight X times faster into it.
//! - `--mode in-process`: the loop of `motiond_tools::demo::in_process` in this process — the
//!   daemon's own engine (washout, supervisor, command limiter) → the simulated base → the
//!   engine's inverse transformation — in simulated time, paced at `--speed` times real time,
//!   so the flight is the same at any speed; the summary says how many ticks the limiter
//!   shaped.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::Context;
use motiond_core::limits::StandardLimits;
use motiond_core::servo::ServoParams;
use motiond_engine::EngineParams;

use super::plot as plot_cmd;
use motiond_tools::demo::daemon_run::{self, DaemonOptions, DaemonRun};
use motiond_tools::demo::in_process::{self, InProcessOptions, InProcessRun};
use motiond_tools::demo::recording;
use motiond_tools::demo::summary::{self, CheckLimits, Checks};
use motiond_tools::flight::fidelity::Jolts;
use motiond_tools::flight::Flight;
use motiond_tools::plot as charts;

/// Which loop the demo runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Mode {
    /// `motiond run` + `motiond sim-base` + `motiond send` on loopback, in real time.
    Daemon,
    /// Pipeline, servo model and inverse transformation in this process, in simulated time.
    InProcess,
}

/// Arguments of `motiond demo`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Time scale of the flight: 10 plays the 75 s flight in 7.5 s.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Directory for the recording and the plots.
    #[arg(long, default_value = "motiond-demo")]
    pub out: PathBuf,
    /// Configuration (geometry, washout, rates, safety limits); default: built-in defaults.
    #[arg(long)]
    pub config: Option<PathBuf>,
    /// A flight CSV to fly instead of the bundled sample flight.
    #[arg(long)]
    pub input: Option<PathBuf>,
    /// Which loop to run.
    #[arg(long, value_enum, default_value_t = Mode::Daemon)]
    pub mode: Mode,
    /// No progress lines (the summary is still printed).
    #[arg(long, short)]
    pub quiet: bool,
}

/// Run the subcommand.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    if !(args.speed.is_finite() && args.speed > 0.0 && args.speed <= 1000.0) {
        anyhow::bail!("--speed must be within (0, 1000], got {}", args.speed);
    }
    let config =
        motiond_config::load(args.config.as_deref()).context("loading the configuration")?;
    config.validate().context("validating the configuration")?;
    let geometry = config.geometry().context("building the geometry")?;
    let (flight, source) = match &args.input {
        Some(path) => (Flight::read(path)?, path.display().to_string()),
        None => (
            Flight::sample()?,
            "bundled sample flight (data/jsbsim-737-doublets.csv)".to_string(),
        ),
    };
    let rate_hz = f64::from(config.pipeline.rate_hz);
    let standard = StandardLimits::table_i();
    let limits = CheckLimits {
        l_min: geometry.l_min(),
        l_max: geometry.l_max(),
        margin: config.safety.length_margin_m,
        velocity_mps: config.safety.velocity_limit_mps,
        accel_mps2: config.safety.accel_limit_mps2,
        following_error_m: config.safety.following_error_m,
        following_error_s: config.safety.following_error_ms as f64 / 1000.0,
        standard,
        dt: 1.0 / rate_hz,
    };
    let servo = ServoParams::default();
    std::fs::create_dir_all(&args.out)
        .with_context(|| format!("creating {}", args.out.display()))?;
    if !args.quiet {
        eprintln!(
            "demo: flying the {source} ({:.1} s at {:.0} Hz) at {}× through {}",
            flight.duration(),
            flight.rate_hz(),
            args.speed,
            match args.mode {
                Mode::Daemon => "the daemon (motiond run + sim-base + send on loopback)",
                Mode::InProcess => "the in-process loop",
            }
        );
    }
    let report = match args.mode {
        Mode::InProcess => run_in_process(&args, &config, &flight, limits, servo)?,
        Mode::Daemon => run_daemon(&args, &config, &geometry, limits)?,
    };
    let plot_limits = charts::Limits {
        l_min: limits.l_min,
        l_max: limits.l_max,
        margin: limits.margin,
    };
    let files = plot_cmd::write_all(&report.table, &plot_limits, &args.out)?;
    let ok = print_summary(&report, &files);
    Ok(if ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// `--mode in-process`: the daemon's engine on the simulated base in this process.
fn run_in_process(
    args: &Args,
    config: &motiond_config::Config,
    flight: &Flight,
    limits: CheckLimits,
    servo: ServoParams,
) -> anyhow::Result<Report> {
    let substeps = 2;
    let rate_hz = f64::from(config.pipeline.rate_hz);
    let params = EngineParams::from_config(config).context("engine settings")?;
    let run = in_process::fly(
        params,
        Checks::new(limits),
        flight,
        &InProcessOptions {
            servo_substeps: substeps,
            servo,
            speed: args.speed,
            settle_s: 0.5,
            record_every: 5,
            progress: !args.quiet,
        },
    )?;
    let recording = args.out.join("recording.csv");
    run.recorder
        .write_csv(&recording)
        .with_context(|| format!("writing {}", recording.display()))?;
    Ok(in_process_report(
        run, &servo, rate_hz, substeps, args.speed, recording,
    ))
}

/// `--mode daemon`: the real processes on loopback; the checks from their recording.
fn run_daemon(
    args: &Args,
    config: &motiond_config::Config,
    geometry: &motiond_core::Geometry,
    limits: CheckLimits,
) -> anyhow::Result<Report> {
    let exe = std::env::current_exe().context("finding this binary")?;
    let run = daemon_run::fly(
        config,
        &DaemonOptions {
            exe,
            out: args.out.clone(),
            input: args.input.clone(),
            speed: args.speed,
            progress: !args.quiet,
        },
    )?;
    let raw = charts::Table::read(&run.record)
        .with_context(|| format!("reading the daemon's recording {}", run.record.display()))?;
    let table = recording::canonical(&raw, geometry);
    let mut checks = Checks::new(limits);
    for k in 0..table.rows() {
        if let Some((t, phase, pose, lengths, measured)) = recording::row(&table, k) {
            checks.observe(t, phase, &pose, &lengths, measured.as_ref(), true);
        }
    }
    Ok(daemon_report(run, table, checks, args.speed))
}

/// Everything the summary prints, whichever loop ran.
struct Report {
    title: String,
    table: charts::Table,
    checks: Checks,
    timing: String,
    latency: String,
    faults: Vec<String>,
    recording: PathBuf,
}

fn in_process_report(
    run: InProcessRun,
    servo: &ServoParams,
    rate_hz: f64,
    substeps: usize,
    speed: f64,
    recording: PathBuf,
) -> Report {
    let h = &run.tick_ns;
    let base_hz = rate_hz * substeps as f64;
    Report {
        title: "in-process loop: the daemon's engine (washout, supervisor, command limiter) → \
                simulated base → inverse transformation"
            .into(),
        table: run.recorder.table(),
        timing: format!(
            "{} ticks at {rate_hz} Hz in {:.1} s wall ({speed}× real time); the command \
             limiter shaped {} of them; compute per tick p50 {:.1} µs, p99 {:.1} µs, max {:.1} µs \
             (budget {:.0} µs)",
            run.checks.ticks,
            run.wall_s,
            run.limited_ticks,
            h.value_at_quantile(0.5) as f64 / 1e3,
            h.value_at_quantile(0.99) as f64 / 1e3,
            h.max() as f64 / 1e3,
            1e6 / rate_hz
        ),
        latency: format!(
            "host sample → command: same tick (in-process, no network); command → base \
             response: transport delay {:.1} ms + servo ({:.1} Hz, ζ {:.2}, lag ≈ {:.0} ms), \
             base {base_hz} Hz",
            (servo.delay_s * base_hz).round() / base_hz * 1e3,
            servo.natural_freq_hz,
            servo.damping_ratio,
            2.0 * servo.damping_ratio / (2.0 * std::f64::consts::PI * servo.natural_freq_hz) * 1e3,
        ),
        faults: run.faults,
        checks: run.checks,
        recording,
    }
}

fn daemon_report(run: DaemonRun, table: charts::Table, checks: Checks, speed: f64) -> Report {
    let s = &run.status;
    let num = |p: &str| s.pointer(p).and_then(serde_json::Value::as_f64);
    let us = |p: &str| num(p).map_or("?".to_string(), |v| format!("{v:.1}"));
    Report {
        title: if speed == 1.0 {
            "motiond run + motiond sim-base + motiond send on loopback".into()
        } else {
            format!(
                "motiond run + motiond sim-base + motiond send on loopback; the daemon runs in \
                 real time, so at --speed {speed} it flies a {speed}× faster flight"
            )
        },
        table,
        timing: format!(
            "{} ticks at {} Hz, {:.1} s wall (flight at {speed}×); compute p50 {} µs, p99 {} µs, \
             max {} µs; lateness p99 {} µs, max {} µs; overruns {}, skipped ticks {}",
            num("/loop/ticks").unwrap_or(f64::NAN),
            num("/loop/rate_hz").unwrap_or(f64::NAN),
            run.wall_s,
            us("/loop/compute_us/p50"),
            us("/loop/compute_us/p99"),
            us("/loop/compute_us/max"),
            us("/loop/lateness_us/p99"),
            us("/loop/lateness_us/max"),
            num("/loop/overruns").unwrap_or(f64::NAN),
            num("/loop/skipped_ticks").unwrap_or(f64::NAN),
        ),
        latency: format!(
            "host packet → driver command p50 {} µs, p99 {} µs, max {} µs (daemon status)",
            us("/latency_us/p50"),
            us("/latency_us/p99"),
            us("/latency_us/max"),
        ),
        faults: run.faults,
        checks,
        recording: run.record,
    }
}

/// The cue fidelity per channel and the excursions against Table I.
fn print_fidelity_and_excursions(report: &Report) {
    let c = &report.checks;
    let l = c.limits();
    println!("cue fidelity while engaged (aircraft at the centroid vs felt in the cab):");
    println!(
        "  channel  correlation   gain  aircraft rms   error rms   5 s error   false cue std / peak (no content)"
    );
    for f in summary::fidelity(&report.table) {
        let opt = |v: Option<f64>| v.map_or("     -".to_string(), |x| format!("{x:>6.3}"));
        let false_cue = f.stats.false_cue.map_or(String::new(), |c| {
            let k = f.scale;
            format!(
                "   {:.4} / {:.4} {}",
                c.felt_std * k,
                c.felt_peak * k,
                f.unit
            )
        });
        println!(
            "  {:<7}  {:>11}  {}  {:>8.4} {:<5} {:>8.4} {:<5} {:>+7.3} {:<5}{false_cue}",
            f.name,
            opt(f.stats.correlation),
            opt(f.stats.gain),
            f.aircraft_rms,
            f.unit,
            f.error_rms,
            f.unit,
            f.stats.sustained_error * f.scale,
            f.unit
        );
    }
    let felt = |name| report.table.get(name).unwrap_or(&[]);
    let jolts = Jolts::of([felt("fx_felt"), felt("fy_felt"), felt("fz_felt")]);
    println!("  {jolts} (whole recording)");
    println!("excursions while engaged (commanded) against Table I:");
    for k in 0..6 {
        let scale = if k < 3 {
            1.0
        } else {
            180.0 / std::f64::consts::PI
        };
        let (lo, hi, unit) = summary::range_display(k, &l.standard.position[k]);
        let (min, max) = (c.pose_min[k] * scale, c.pose_max[k] * scale);
        let used = (max / hi).max(min / lo) * 100.0;
        println!(
            "  {:<6} {:>+8.3} … {:>+8.3} {:<3}   limits [{:+.3}, {:+.3}] {unit}   ({used:.0} % used)",
            summary::dof_name(k),
            min,
            max,
            unit,
            lo,
            hi
        );
    }
}

/// Print the summary; returns whether the run had no fault and no violation.
fn print_summary(report: &Report, files: &[PathBuf]) -> bool {
    let c = &report.checks;
    let l = c.limits();
    println!("motiond demo summary ({})", report.title);
    print_fidelity_and_excursions(report);
    println!(
        "actuators: commanded {:.4} … {:.4} m within [{:.4}, {:.4}] m; max speed {:.3} m/s \
         at t = {:.2} s (limit {:.3}); max acceleration {:.3} m/s² at t = {:.2} s (limit {:.3})",
        c.length_range.0,
        c.length_range.1,
        l.l_min,
        l.l_max,
        c.max_leg_speed,
        c.max_at.0,
        l.velocity_mps,
        c.max_leg_accel,
        c.max_at.1,
        l.accel_mps2
    );
    println!(
        "following: max |commanded − measured| {:.1} mm (fault above {:.0} mm for {:.0} ms)",
        c.max_following_error * 1e3,
        l.following_error_m * 1e3,
        l.following_error_s * 1e3
    );
    println!("loop timing: {}", report.timing);
    println!("latency: {}", report.latency);
    let violations = c.violations();
    let mut faults = report.faults.clone();
    faults.extend(c.faults());
    println!(
        "violations: {}",
        if violations.is_empty() {
            "none".to_string()
        } else {
            violations.join("; ")
        }
    );
    println!(
        "faults: {}",
        if faults.is_empty() {
            "none".to_string()
        } else {
            faults.join("; ")
        }
    );
    println!("recording: {}", report.recording.display());
    for f in files {
        println!("plot: {}", f.display());
    }
    let ok = violations.is_empty() && faults.is_empty();
    println!("result: {}", if ok { "OK" } else { "FAILED" });
    ok
}

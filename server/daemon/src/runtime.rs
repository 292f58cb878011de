//! Runtime assembly of `motiond run`: the tokio runtime for every socket, the fixed-rate
//! thread, the recorder, systemd notifications and the signal handling.
//!
//! Start-up order: build the engine (configuration errors end here, nothing moves) → bind
//! every socket (host listeners, driver feedback, control; an address in use ends here) →
//! start the fixed-rate thread → wait for its first tick → `READY=1`.
//!
//! Shutdown (SIGTERM or SIGINT): `STOPPING=1`, the supervisor parks the base (from any state;
//! a fault is already parking), the daemon waits for the park to finish, at most
//! `shutdown.park_timeout_s`, then the thread makes a safe stop (every leg brought to rest by
//! the limiter) and the process exits — 0 when the base was parked in time *as measured*
//! (fresh driver feedback puts every leg at the park commands, see `ParkCheck`), 1 otherwise.
//! A second signal during the park skips the wait (safe stop at once, exit 1).

use std::process::ExitCode;
use std::sync::atomic::AtomicU64;
use std::sync::mpsc::SyncSender;
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use motiond_config::Config;
use motiond_engine::supervisor::MIN_JERK_PEAK_SPEED;
use motiond_engine::{Command, Engine, EngineParams, RecordRow};
use motiond_rt::{RtLoop, Shared, ThreadSettings};
use tokio::net::TcpListener;
use tokio::signal::unix::{signal, SignalKind};
use tokio::task::JoinHandle;

use crate::control::server::{serve, ControlContext};
use crate::driver::{link_for, FeedbackGuard, FeedbackListener, SentSequences, UdpCommandSink};
use crate::host::HostListener;
use crate::metrics::MetricsServer;
use crate::notify::Notifier;
use crate::record::{Recorder, RECORD_QUEUE};
use crate::tasks;
use crate::telemetry::Telemetry;

/// Run the daemon with a validated configuration until a signal ends it.
pub fn run(config: Config) -> anyhow::Result<ExitCode> {
    for w in config.warnings() {
        tracing::warn!(key = %w.key, "configuration: {}", w.message);
    }
    if !config.control.bind.ip().is_loopback() && config.control.token().is_none() {
        anyhow::bail!(
            "control.bind: {} is not a loopback address, so control.token must be set",
            config.control.bind
        );
    }
    let m = &config.metrics;
    if m.enabled && !m.bind.ip().is_loopback() && config.control.token().is_none() {
        anyhow::bail!(
            "metrics.bind: {} is not a loopback address, so control.token must be set",
            m.bind
        );
    }
    let preset = config.washout.preset;
    tracing::info!(
        algorithm = config.cueing.algorithm.name(),
        preset = preset.name(),
        version = preset.version(),
        "cueing algorithm and washout preset (keys set in the configuration override it)"
    );
    let params = EngineParams::from_config(&config).context("configuration")?;
    warn_if_ramps_exceed_limits(&params);
    let engine = Engine::new(params).context("pipeline")?;
    if let Some(cpu) = config.pipeline.cpu() {
        reserve_cpu(cpu);
    }
    let runtime = tokio::runtime::Builder::new_multi_thread()
        .worker_threads(2)
        .thread_name("motiond-io")
        .enable_all()
        .build()
        .context("tokio runtime")?;
    runtime.block_on(daemon(config, engine))
}

/// `pipeline.cpu`: keep the calling (main) thread, and so every thread created after it —
/// the tokio workers, the recorder — off the pipeline's CPU; the pipeline thread then pins
/// itself to it (see [`motiond_rt::affinity`] for why).
fn reserve_cpu(cpu: usize) {
    match motiond_rt::affinity::keep_off(cpu) {
        Ok(true) => tracing::info!(
            cpu,
            others = ?motiond_rt::affinity::allowed().unwrap_or_default(),
            "CPU reserved for the pipeline thread; the daemon's other threads use the others"
        ),
        Ok(false) => tracing::warn!(
            cpu,
            "pipeline.cpu: cannot reserve the CPU (not allowed, or the only one allowed); \
             other threads may share it"
        ),
        Err(error) => tracing::warn!(cpu, error = %error, "pipeline.cpu: cannot reserve the CPU"),
    }
}

/// Every socket, bound: nothing starts unless all are.
struct Sockets {
    hosts: Vec<HostListener>,
    feedback: FeedbackListener,
    control: TcpListener,
    metrics: Option<MetricsServer>,
}

async fn bind_sockets(config: &Config) -> anyhow::Result<Sockets> {
    let mut hosts = Vec::new();
    for (i, h) in config.host.iter().enumerate() {
        let l = HostListener::bind(h)
            .await
            .with_context(|| format!("host[{i}].bind: cannot bind {}", h.bind))?
            .switching_sources_after(config.host_watchdog.timeout());
        hosts.push(l);
    }
    let fb = config.driver.feedback_bind;
    let feedback = FeedbackListener::bind(fb)
        .await
        .with_context(|| format!("driver.feedback_bind: cannot bind {fb}"))?;
    let control = TcpListener::bind(config.control.bind)
        .await
        .with_context(|| format!("control.bind: cannot bind {}", config.control.bind))?;
    let m = &config.metrics;
    let metrics = if m.enabled {
        let server = MetricsServer::bind(m, config.control.token())
            .await
            .with_context(|| format!("metrics.bind: cannot bind {}", m.bind))?;
        Some(server)
    } else {
        None
    };
    Ok(Sockets {
        hosts,
        feedback,
        control,
        metrics,
    })
}

/// The recorder of `[record]`, if a path is set.
fn start_recorder(
    config: &Config,
) -> anyhow::Result<(Option<SyncSender<RecordRow>>, Option<Recorder>)> {
    Ok(match config.record.path() {
        Some(path) => {
            let (tx, rx) = std::sync::mpsc::sync_channel(RECORD_QUEUE);
            let rec = Recorder::start_rotated(&config.record, rx).with_context(|| {
                format!(
                    "record.path: cannot start a recording of {}",
                    path.display()
                )
            })?;
            (Some(tx), Some(rec))
        }
        None => (None, None),
    })
}

/// Start the socket tasks; returns them and the control context.
fn spawn_io(
    config: &Config,
    sockets: Sockets,
    rt: &RtLoop,
    telemetry: &Arc<Telemetry>,
    geometry: motiond_core::Geometry,
    rate_hz: f64,
    sent: Arc<SentSequences>,
) -> anyhow::Result<(Vec<JoinHandle<()>>, Arc<ControlContext>)> {
    let mut tasks = Vec::new();
    let host_seq = Arc::new(AtomicU64::new(0));
    for l in sockets.hosts {
        tracing::info!(addr = %l.local_addr()?, "host listener bound");
        tasks.push(tokio::spawn(
            l.run(Arc::clone(telemetry), Arc::clone(&host_seq)),
        ));
    }
    let to = config.driver.command_to;
    tracing::info!(addr = %sockets.feedback.local_addr()?, %to, "driver link");
    let link = link_for(&config.driver, rate_hz);
    let guard = FeedbackGuard::new(
        config.driver.feedback_from(),
        config.driver.echo_window_ticks(rate_hz),
    );
    tracing::info!(from = %guard.from(), "driver feedback accepted only from this address");
    tasks.push(tokio::spawn(sockets.feedback.run(
        link,
        geometry,
        Arc::clone(telemetry),
        guard,
        sent,
        crate::driver::latch::FaultLatch::for_rate(rate_hz),
    )));
    let ctx = Arc::new(ControlContext::new(
        Arc::clone(telemetry),
        rt.commands(),
        config.control.clone(),
    ));
    tracing::info!(addr = %sockets.control.local_addr()?, "control socket bound");
    tasks.push(tokio::spawn(serve(sockets.control, Arc::clone(&ctx))));
    if let Some(task) = crate::control::unix::spawn_admin(&config.control, &ctx) {
        tasks.push(task);
    }
    if let Some(m) = sockets.metrics {
        tracing::info!(addr = %m.local_addr()?, "metrics endpoint bound (/metrics)");
        tasks.push(tokio::spawn(m.run(Arc::clone(telemetry))));
    }
    Ok((tasks, ctx))
}

async fn daemon(config: Config, engine: Engine) -> anyhow::Result<ExitCode> {
    // The signal handlers first: a SIGTERM during start-up (before READY=1 too) must park
    // and exit, not kill the process by the default action.
    let signals = Signals::install().context("cannot install the SIGTERM/SIGINT handlers")?;
    let sockets = bind_sockets(&config).await?;
    let settings = ThreadSettings::from_config(&config);
    let to = config.driver.command_to;
    let sent = Arc::new(SentSequences::default());
    let sink = UdpCommandSink::connect(to, link_for(&config.driver, settings.rate_hz))
        .with_context(|| format!("driver.command_to: {to}"))?
        .noting_sequences(Arc::clone(&sent));
    let (record_tx, recorder) = start_recorder(&config)?;
    let geometry = engine.params().geometry.clone();
    let rt =
        RtLoop::spawn(engine, settings, Box::new(sink), record_tx).context("pipeline thread")?;
    let shared = Arc::clone(rt.shared());
    let telemetry = Arc::new(Telemetry::new(Arc::clone(&shared)));
    let (mut tasks, ctx) = spawn_io(
        &config,
        sockets,
        &rt,
        &telemetry,
        geometry,
        settings.rate_hz,
        sent,
    )?;
    let logged = Arc::new(AtomicU64::new(0));
    tasks.push(tokio::spawn(tasks::log_transitions(
        Arc::clone(&shared),
        Arc::clone(&logged),
    )));
    if config.pipeline.cpu_dma_latency {
        tasks.push(tokio::spawn(tasks::hold_dma_latency(Arc::clone(&shared))));
    }
    let notifier = notify_ready(&shared, &mut tasks).await;
    tracing::info!("motiond running");

    let parked = shutdown(signals, &config, &ctx, &shared, &notifier).await;
    for t in &tasks {
        t.abort();
    }
    tasks::log_new_transitions(&shared, &logged);
    stop(rt, recorder).await;
    Ok(if parked {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    })
}

/// `READY=1` after the first tick, then the systemd watchdog if one is asked for.
async fn notify_ready(shared: &Arc<Shared>, tasks: &mut Vec<JoinHandle<()>>) -> Arc<Notifier> {
    let notifier = Notifier::from_env().unwrap_or_else(|e| {
        tracing::warn!(error = %e, "systemd notifications disabled");
        Notifier::disabled()
    });
    wait_first_tick(shared).await;
    if let Err(e) = notifier.ready() {
        tracing::warn!(error = %e, "READY=1 not sent");
    }
    let notifier = Arc::new(notifier);
    match crate::notify::watchdog_interval() {
        Ok(Some(interval)) => {
            tasks.push(tokio::spawn(tasks::watchdog(
                Arc::clone(shared),
                Arc::clone(&notifier),
                interval / 2,
            )));
        }
        Ok(None) => {}
        Err(e) => tracing::warn!(error = %e, "systemd watchdog disabled"),
    }
    notifier
}

/// The safe stop of the fixed-rate thread, then the recorder's flush.
async fn stop(rt: RtLoop, recorder: Option<Recorder>) {
    let exit = tokio::task::spawn_blocking(move || rt.stop())
        .await
        .ok()
        .flatten();
    if let Some(rec) = recorder {
        let _ = tokio::task::spawn_blocking(move || rec.finish()).await;
    }
    if let Some(exit) = exit {
        let s = exit.stats;
        tracing::info!(
            ticks = s.ticks,
            overruns = s.overruns,
            skipped = s.skipped,
            lateness_p99_us = s.lateness.p99_us,
            "pipeline stopped"
        );
    }
}

/// The engage and park ramps are minimum-jerk (peak speed 1.875·Δl/T); when that exceeds
/// the velocity limit the limiter shapes them (safe, but slower and less smooth): say so.
fn warn_if_ramps_exceed_limits(p: &EngineParams) {
    let park = p.park_pose();
    let a = motiond_core::kinematics::lengths(&p.geometry, &park);
    let b = motiond_core::kinematics::lengths(&p.geometry, &motiond_core::Pose::NEUTRAL);
    let stroke = (0..6).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max);
    let s = &p.safety;
    for (key, t) in [("safety.engage_s", s.engage_s), ("safety.park_s", s.park_s)] {
        let peak = MIN_JERK_PEAK_SPEED * stroke / t;
        if peak > s.velocity_limit_mps {
            tracing::warn!(
                key,
                seconds = t,
                peak_mps = peak,
                limit_mps = s.velocity_limit_mps,
                "the ramp is faster than the velocity limit; the limiter will shape it \
                 (use at least {:.2} s)",
                MIN_JERK_PEAK_SPEED * stroke / s.velocity_limit_mps
            );
        }
    }
}

async fn wait_first_tick(shared: &Shared) {
    let deadline = Instant::now() + Duration::from_secs(2);
    while Instant::now() < deadline {
        if shared
            .status()
            .is_some_and(|s| s.stats.ticks > 0 || s.tick > 0)
        {
            return;
        }
        tokio::time::sleep(Duration::from_millis(2)).await;
    }
    tracing::warn!("the pipeline thread has not ticked within 2 s");
}

/// Wait for SIGTERM/SIGINT, then park; `true` if the base parked within the timeout.
/// When a shutdown may say "parked" (issue 14 item 12): the commands at park *and* the
/// driver's fresh feedback measuring every leg there, within `safety.following_error_m`. The
/// commands alone prove nothing when the driver is frozen or gone.
struct ParkCheck {
    tolerance_m: f64,
    feedback_timeout_ms: f64,
}

impl ParkCheck {
    fn of(config: &Config) -> ParkCheck {
        ParkCheck {
            tolerance_m: config.safety.following_error_m,
            feedback_timeout_ms: config.driver.feedback_timeout_ms as f64,
        }
    }

    /// `None` while the park goes on (commands not at park yet, or the legs still on their
    /// way with fresh feedback); `Some(Ok)` when measured at park; `Some(Err(why))` when the
    /// commands are at park but no fresh feedback can confirm it.
    fn verdict(&self, s: &motiond_engine::Snapshot) -> Option<Result<(), String>> {
        if s.state == motiond_engine::State::Unparked {
            // Nothing moves a base away from park but the operator's park or engage (issue
            // 14 item 1); the safe stop brings any motion left to rest.
            return Some(Err(
                "the base is not parked (unparked: away from park, or no driver feedback); \
                 a shutdown does not move it"
                    .into(),
            ));
        }
        if !s.parked {
            return None;
        }
        let fresh = s
            .feedback_age_ms
            .is_some_and(|a| a <= self.feedback_timeout_ms);
        let Some(meas) = s.lengths_meas.filter(|_| fresh) else {
            return Some(Err(format!(
                "no fresh driver feedback (age {:?} ms, driver.feedback_timeout_ms = {})",
                s.feedback_age_ms, self.feedback_timeout_ms
            )));
        };
        // NaN never compares below the tolerance: not measured. Above it: still settling,
        // or stuck — the deadline decides.
        (worst_error(&meas, &s.lengths_cmd) <= self.tolerance_m).then_some(Ok(()))
    }

    /// Why the base is not measured at park (for the log at the deadline).
    fn why_not(&self, s: &motiond_engine::Snapshot) -> String {
        match (s.parked, s.lengths_meas) {
            (false, _) => "the commands have not reached park".into(),
            (true, None) => "no driver feedback".into(),
            (true, Some(m)) => format!(
                "measured lengths {:.4} m from the park commands (tolerance {} m)",
                worst_error(&m, &s.lengths_cmd),
                self.tolerance_m
            ),
        }
    }
}

/// Poll the snapshot until the park is measured (`Ok`) or a negative verdict has held for
/// `driver.feedback_timeout_ms` (at least 100 ms): a stall of the daemon makes the feedback
/// look stale for a moment (and an engine that lost feedback at rest is unparked until the
/// driver's next packets seed it again), which is no reason to report an unmeasured park.
async fn await_verdict(shared: &Shared, check: &ParkCheck) -> Result<(), String> {
    let grace = Duration::from_secs_f64(check.feedback_timeout_ms.max(100.0) / 1000.0);
    let mut doubt: Option<Instant> = None;
    loop {
        if let Some(s) = shared.status() {
            match check.verdict(&s) {
                Some(Ok(())) => return Ok(()),
                Some(Err(why)) => {
                    if doubt.get_or_insert_with(Instant::now).elapsed() >= grace {
                        return Err(why);
                    }
                }
                None => doubt = None,
            }
        }
        tokio::time::sleep(Duration::from_millis(5)).await;
    }
}

/// The largest |measured − commanded| of the six legs (NaN if any is NaN).
fn worst_error(meas: &[f64; 6], cmd: &[f64; 6]) -> f64 {
    (0..6).map(|i| (meas[i] - cmd[i]).abs()).fold(0.0, |w, e| {
        if e.is_nan() || w.is_nan() {
            f64::NAN
        } else {
            w.max(e)
        }
    })
}

/// SIGTERM and SIGINT, installed at the start of the daemon.
struct Signals {
    term: tokio::signal::unix::Signal,
    int: tokio::signal::unix::Signal,
}

impl Signals {
    fn install() -> std::io::Result<Signals> {
        Ok(Signals {
            term: signal(SignalKind::terminate())?,
            int: signal(SignalKind::interrupt())?,
        })
    }
}

async fn shutdown(
    mut signals: Signals,
    config: &Config,
    ctx: &ControlContext,
    shared: &Shared,
    notifier: &Notifier,
) -> bool {
    let which = tokio::select! {
        _ = signals.term.recv() => "SIGTERM",
        _ = signals.int.recv() => "SIGINT",
    };
    let deadline = tokio::time::Instant::now() + config.shutdown.park_timeout();
    tracing::info!(signal = which, "shutting down: parking the base");
    if let Err(e) = notifier.stopping() {
        tracing::debug!(error = %e, "STOPPING=1 not sent");
    }
    if let Err(e) = ctx.command(Command::Shutdown).await {
        tracing::error!(error = %e, "park request not acknowledged");
    }
    let timeout = config.shutdown.park_timeout();
    let check = ParkCheck::of(config);
    // The bound counts from the signal, not from the acknowledgement.
    let parked = await_verdict(shared, &check);
    tokio::select! {
        r = tokio::time::timeout_at(deadline, parked) => match r {
            Ok(Ok(())) => {
                tracing::info!(tolerance_m = check.tolerance_m, "base parked (measured); exiting");
                true
            }
            Ok(Err(why)) => {
                tracing::error!("park not measured: {why}; exiting with failure");
                false
            }
            Err(_) => {
                let why = shared.status().map_or_else(|| "no status".into(), |s| check.why_not(&s));
                tracing::error!(timeout_s = timeout.as_secs_f64(), "park did not finish in time ({why}); safe stop");
                false
            }
        },
        _ = signals.term.recv() => { tracing::warn!("second signal: safe stop now"); false }
        _ = signals.int.recv() => { tracing::warn!("second signal: safe stop now"); false }
    }
}

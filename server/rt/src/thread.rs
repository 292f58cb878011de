//! The fixed-rate thread: a dedicated `std::thread` running [`Engine::tick`] at a fixed rate on
//! absolute deadlines `t_k = t_0 + k/rate` (no drift).
//!
//! Each wake-up:
//! 1. wait for the deadline (`sleep`: `clock_nanosleep(TIMER_ABSTIME)`; `spin`: sleep to
//!    `spin_us` before it, then spin); record the lateness `now − t_k`;
//! 2. drain the control queue (bounded `try_recv`, never blocks);
//! 3. read the input slots (lock-free, never blocks);
//! 4. run the due ticks. Normally one. After a stall (this VM's hypervisor stops threads for
//!    milliseconds now and then) every grid tick up to now is due: up to
//!    `max_catch_up_ticks` missed ticks are computed back-to-back, each on its own grid time
//!    with the fixed step (so the washout filters and the ramps see exactly the time that
//!    passed), and any older ones are **skipped** and counted — their commands would be stale
//!    anyway, and the limiter keeps the jump to the newest target smooth. Each computed tick
//!    sends its command;
//! 5. publish the status snapshot (a seqlock slot) and the record row (bounded queue; a full
//!    queue drops the row and counts it); record the compute time; an *overrun* is a wake-up
//!    that finishes after the next deadline; `overrun_fault_streak` consecutive ones raise a
//!    fault.
//!
//! Steady state allocates nothing and takes no lock: slots are seqlocks, the queues are
//! `std::sync::mpsc::sync_channel`s (lock-free array channels) used with `try_*` only, the
//! histograms are preallocated and the command sink is a non-blocking socket.
//!
//! Stop ([`RtLoop::stop`]): the thread brings every leg to rest with the limiter (a safe
//! stop, at most `v_max/a_max` ≈ 0.1 s), sends those commands, and exits.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::sync::Arc;
use std::thread::JoinHandle;

use motiond_engine::{
    ControlMsg, Engine, FeedbackInput, HostInput, LoopSummary, RecordRow, Snapshot, TickInput,
};

use motiond_config::Config;

use crate::clock::{now_ns, wait_until, Timing};
use crate::sink::CommandSink;
use crate::slot::Slot;
use crate::stats::LoopStats;

/// Control requests handled per wake-up at most (the rest wait for the next one).
const MAX_REQUESTS_PER_WAKE: usize = 8;
/// Capacity of the control queue.
pub const CONTROL_QUEUE: usize = 32;
/// Longest safe stop, s (a full-speed leg stops in ≈ 0.1 s at Table I limits).
const MAX_STOP_S: f64 = 2.0;

/// How the thread runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ThreadSettings {
    pub rate_hz: f64,
    pub timing: Timing,
    /// With [`Timing::Spin`]: spin for this long before each deadline, ns.
    pub spin_ns: u64,
    /// SCHED_FIFO priority (1..=99), `None` for normal scheduling.
    pub realtime_priority: Option<u32>,
    /// Pin to this CPU.
    pub cpu: Option<usize>,
    /// Missed ticks computed after a stall before the rest are skipped.
    pub max_catch_up_ticks: u64,
}

impl ThreadSettings {
    /// The settings of the `[pipeline]` section of a configuration.
    pub fn from_config(c: &Config) -> ThreadSettings {
        let p = &c.pipeline;
        ThreadSettings {
            rate_hz: f64::from(p.rate_hz),
            timing: p.timing,
            spin_ns: p.spin_us.saturating_mul(1000),
            realtime_priority: p.realtime_priority(),
            cpu: p.cpu(),
            max_catch_up_ticks: u64::from(p.max_catch_up_ticks),
        }
    }
}

/// State shared between the fixed-rate thread and the rest of the daemon.
pub struct Shared {
    /// Newest host sample (written by the host listeners).
    pub host: Slot<Option<HostInput>>,
    /// Newest driver feedback (written by the feedback listener).
    pub feedback: Slot<Option<FeedbackInput>>,
    /// Status, written by the thread every tick.
    pub snapshot: Slot<Snapshot>,
    stop: AtomicBool,
    reset_stats: AtomicBool,
}

impl Shared {
    /// Ask the fixed-rate thread to forget its loop statistics at its next wake-up.
    pub fn request_stats_reset(&self) {
        self.reset_stats.store(true, Ordering::Release);
    }

    /// Whether a requested reset has not been done yet.
    pub fn stats_reset_pending(&self) -> bool {
        self.reset_stats.load(Ordering::Acquire)
    }

    /// The newest snapshot (retrying a few times; a snapshot is a ~2 kB copy).
    pub fn status(&self) -> Option<Snapshot> {
        (0..16).find_map(|_| self.snapshot.read())
    }
}

/// What the thread reports when it ends.
#[derive(Debug, Clone, Copy)]
pub struct RtExit {
    pub stats: LoopSummary,
    /// The last snapshot.
    pub snapshot: Snapshot,
}

/// How the real-time settings went.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct RtOutcome {
    pub pinned: bool,
    pub realtime: bool,
}

/// A running fixed-rate thread (the OS thread is named `motiond-pipeline`, after the
/// `[pipeline]` section that configures it).
pub struct RtLoop {
    shared: Arc<Shared>,
    commands: SyncSender<ControlMsg>,
    join: Option<JoinHandle<RtExit>>,
}

impl RtLoop {
    /// Start the thread. `record` receives one row per tick when set.
    pub fn spawn(
        engine: Engine,
        settings: ThreadSettings,
        sink: Box<dyn CommandSink>,
        record: Option<SyncSender<RecordRow>>,
    ) -> std::io::Result<RtLoop> {
        let initial = engine.snapshot(LoopSummary::default(), 0, 0, now_ns());
        let shared = Arc::new(Shared {
            host: Slot::new(None),
            feedback: Slot::new(None),
            snapshot: Slot::new(initial),
            stop: AtomicBool::new(false),
            reset_stats: AtomicBool::new(false),
        });
        let (tx, rx) = std::sync::mpsc::sync_channel(CONTROL_QUEUE);
        let stats = LoopStats::new().map_err(std::io::Error::other)?;
        let thread_shared = Arc::clone(&shared);
        let join = std::thread::Builder::new()
            .name("motiond-pipeline".into())
            .spawn(move || run(engine, settings, stats, sink, record, rx, &thread_shared))?;
        Ok(RtLoop {
            shared,
            commands: tx,
            join: Some(join),
        })
    }

    /// The shared slots.
    pub fn shared(&self) -> &Arc<Shared> {
        &self.shared
    }

    /// A sender for control requests (`try_send` only: the queue is bounded).
    pub fn commands(&self) -> SyncSender<ControlMsg> {
        self.commands.clone()
    }

    /// Forget the loop statistics (e.g. after a benchmark's warm-up).
    pub fn reset_stats(&self) {
        self.shared.request_stats_reset();
    }

    /// Whether the thread is still running.
    pub fn is_running(&self) -> bool {
        self.join.as_ref().is_some_and(|j| !j.is_finished())
    }

    /// Safe stop: bring the legs to rest, then end the thread; returns its report.
    pub fn stop(mut self) -> Option<RtExit> {
        self.shared.stop.store(true, Ordering::Release);
        self.join.take().and_then(|j| j.join().ok())
    }
}

impl Drop for RtLoop {
    fn drop(&mut self) {
        self.shared.stop.store(true, Ordering::Release);
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

/// Apply CPU pinning and SCHED_FIFO to the calling thread; each failure is logged once and
/// the thread carries on with normal scheduling.
pub fn apply_realtime(settings: &ThreadSettings) -> RtOutcome {
    let mut out = RtOutcome::default();
    if let Some(cpu) = settings.cpu {
        match crate::affinity::pin_to(cpu) {
            Ok(()) => out.pinned = true,
            Err(error) => tracing::warn!(
                cpu,
                error = %error,
                "cannot pin the pipeline thread; running unpinned"
            ),
        }
    }
    if let Some(prio) = settings.realtime_priority {
        let param = libc::sched_param {
            sched_priority: prio as libc::c_int,
        };
        // SAFETY: valid param pointer; pthread_self() is the calling thread.
        let rc =
            unsafe { libc::pthread_setschedparam(libc::pthread_self(), libc::SCHED_FIFO, &param) };
        if rc == 0 {
            out.realtime = true;
            // Keep the pages resident so a page fault never stalls a tick.
            // SAFETY: plain syscall.
            if unsafe { libc::mlockall(libc::MCL_CURRENT | libc::MCL_FUTURE) } != 0 {
                tracing::warn!(
                    error = %std::io::Error::last_os_error(),
                    "mlockall failed (LimitMEMLOCK?); pages may be swapped"
                );
            }
        } else {
            tracing::warn!(
                priority = prio,
                error = %std::io::Error::from_raw_os_error(rc),
                "SCHED_FIFO not permitted (CAP_SYS_NICE / LimitRTPRIO?); using normal scheduling"
            );
        }
    }
    out
}

/// After waking at `woke` for grid tick `next` (grid `epoch + k·period`): how many missed
/// ticks to compute back-to-back after tick `next` (`catch_up`, at most `max_catch_up`) and
/// how many of the oldest to skip. Every grid tick up to the one containing `woke` is due.
pub fn due_ticks(
    woke: u64,
    epoch: u64,
    period_ns: u64,
    next: u64,
    max_catch_up: u64,
) -> (u64, u64) {
    let latest = woke.saturating_sub(epoch) / period_ns.max(1);
    let missed = latest.saturating_sub(next);
    let catch_up = missed.min(max_catch_up);
    (catch_up, missed - catch_up)
}

/// The thread's state between wake-ups.
struct Runner<'a> {
    engine: Engine,
    settings: ThreadSettings,
    stats: LoopStats,
    sink: Box<dyn CommandSink>,
    record: Option<SyncSender<RecordRow>>,
    control: Receiver<ControlMsg>,
    shared: &'a Shared,
    period_ns: u64,
    epoch: u64,
    /// The next grid tick.
    next: u64,
    summary: LoopSummary,
    send_failures: u64,
    record_dropped: u64,
    overrun_streak: u64,
    host: Option<HostInput>,
    feedback: Option<FeedbackInput>,
}

fn run(
    engine: Engine,
    settings: ThreadSettings,
    stats: LoopStats,
    sink: Box<dyn CommandSink>,
    record: Option<SyncSender<RecordRow>>,
    control: Receiver<ControlMsg>,
    shared: &Shared,
) -> RtExit {
    let rt = apply_realtime(&settings);
    tracing::info!(
        rate_hz = settings.rate_hz,
        timing = ?settings.timing,
        pinned = rt.pinned,
        realtime = rt.realtime,
        "pipeline thread running"
    );
    let period_ns = (1e9 / settings.rate_hz).round().max(1.0) as u64;
    let mut r = Runner {
        engine,
        settings,
        stats,
        sink,
        record,
        control,
        shared,
        period_ns,
        epoch: now_ns() + period_ns,
        next: 0,
        summary: LoopSummary::default(),
        send_failures: 0,
        record_dropped: 0,
        overrun_streak: 0,
        host: None,
        feedback: None,
    };
    let summary_every = (settings.rate_hz / 10.0).ceil().max(1.0) as u64;
    let mut wakes: u64 = 0;
    while !shared.stop.load(Ordering::Acquire) {
        let woke = r.wake();
        r.take_inputs();
        r.run_due_ticks(woke);
        let done = r.finish_wake(woke);
        wakes += 1;
        if wakes % summary_every == 0 {
            r.summary = r.stats.summary();
        }
        r.publish(done);
    }
    r.safe_stop()
}

impl Runner<'_> {
    fn deadline(&self) -> u64 {
        self.epoch + self.next * self.period_ns
    }

    /// Step 1: wait for the next deadline; record the lateness. Returns the wake-up time.
    fn wake(&mut self) -> u64 {
        let deadline = self.deadline();
        wait_until(deadline, self.settings.timing, self.settings.spin_ns);
        let woke = now_ns();
        if self.shared.reset_stats.load(Ordering::Acquire) {
            // Zeroing the three histograms (≈ 640 kB of counters, tens of µs) delays this one
            // tick's command by as much; it is done only on request (`reset-stats`), before
            // this wake-up's lateness is recorded. The empty summary goes out with this tick.
            self.stats.reset();
            self.summary = self.stats.summary();
            self.shared.reset_stats.store(false, Ordering::Release);
        }
        self.stats.record_lateness(woke.saturating_sub(deadline));
        woke
    }

    /// Steps 2 and 3: the control requests, then the input slots (never blocks).
    fn take_inputs(&mut self) {
        for _ in 0..MAX_REQUESTS_PER_WAKE {
            match self.control.try_recv() {
                Ok(msg) => {
                    self.engine.handle(msg);
                }
                Err(_) => break,
            }
        }
        if let Some(h) = self.shared.host.read() {
            self.host = h;
        }
        if let Some(f) = self.shared.feedback.read() {
            self.feedback = f;
        }
    }

    /// Step 4: the due ticks (normally one), each sending its command.
    fn run_due_ticks(&mut self, woke: u64) {
        let (catch_up, skipped) = due_ticks(
            woke,
            self.epoch,
            self.period_ns,
            self.next,
            self.settings.max_catch_up_ticks,
        );
        self.stats.skipped += skipped;
        self.stats.caught_up += catch_up;
        self.next += skipped;
        for _ in 0..=catch_up {
            self.run_tick(woke);
        }
    }

    fn run_tick(&mut self, woke: u64) {
        let out = self.engine.tick(&TickInput {
            tick: self.next,
            now_ns: woke,
            host: self.host,
            feedback: self.feedback,
            overrun_streak: self.overrun_streak,
        });
        // Nothing leaves before the driver's feedback has seeded the engine (issue 14 item 1).
        if out.send && !self.sink.send(&out.command) {
            self.send_failures += 1;
        }
        let sent = now_ns();
        if let Some(arrival) = out.new_host_arrival_ns {
            self.stats.record_latency(sent.saturating_sub(arrival));
        }
        if let Some(tx) = &self.record {
            if let Err(TrySendError::Full(_)) = tx.try_send(out.row) {
                self.record_dropped += 1;
            }
        }
        self.stats.ticks += 1;
        self.next += 1;
    }

    /// Step 5 (timing): the compute time and the overrun streak. Returns the time done.
    fn finish_wake(&mut self, woke: u64) -> u64 {
        let done = now_ns();
        self.stats.record_compute(done.saturating_sub(woke));
        if done > self.deadline() {
            self.stats.overruns += 1;
            self.overrun_streak += 1;
        } else {
            self.overrun_streak = 0;
        }
        done
    }

    /// Step 5 (status): the snapshot of this wake-up.
    fn publish(&self, beat_ns: u64) {
        self.shared.snapshot.write(self.engine.snapshot(
            self.summary,
            self.send_failures,
            self.record_dropped,
            beat_ns,
        ));
    }

    /// Safe stop on the same grid: every leg brought to rest by the limiter.
    fn safe_stop(mut self) -> RtExit {
        let max_stop_ticks = (MAX_STOP_S * self.settings.rate_hz) as u64;
        for _ in 0..max_stop_ticks {
            if self.engine.limiter().at_rest() {
                break;
            }
            wait_until(self.deadline(), self.settings.timing, self.settings.spin_ns);
            let cmd = self.engine.stop_tick(self.next);
            if !self.sink.send(&cmd) {
                self.send_failures += 1;
            }
            self.next += 1;
        }
        let summary = self.stats.summary();
        let snapshot =
            self.engine
                .snapshot(summary, self.send_failures, self.record_dropped, now_ns());
        self.shared.snapshot.write(snapshot);
        tracing::info!(
            ticks = summary.ticks,
            overruns = summary.overruns,
            "pipeline thread stopped"
        );
        RtExit {
            stats: summary,
            snapshot,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::sink::NullSink;

    #[test]
    fn stalls_are_caught_up_within_the_bound_then_skipped() {
        let (epoch, p) = (1_000_000_000u64, 2_000_000u64);
        // On time, or late within the period: just this tick.
        assert_eq!(due_ticks(epoch + 5 * p, epoch, p, 5, 10), (0, 0));
        assert_eq!(due_ticks(epoch + 5 * p + p - 1, epoch, p, 5, 10), (0, 0));
        // A 7.5 ms stall: ticks 6, 7, 8 are due as well.
        assert_eq!(
            due_ticks(epoch + 5 * p + 7_500_000, epoch, p, 5, 10),
            (3, 0)
        );
        // A 100 ms stall: 50 missed, 10 caught up, the 40 oldest skipped.
        assert_eq!(
            due_ticks(epoch + 5 * p + 100_000_000, epoch, p, 5, 10),
            (10, 40)
        );
        // Woken before the grid (cannot happen with absolute sleeps): nothing extra.
        assert_eq!(due_ticks(epoch - 1, epoch, p, 0, 10), (0, 0));
    }

    #[test]
    fn the_thread_ticks_at_its_rate_and_stops_safely() {
        let params = motiond_engine::EngineParams {
            rate_hz: 250.0,
            ..motiond_engine::EngineParams::example()
        };
        let engine = Engine::new(params).unwrap();
        let settings = ThreadSettings {
            rate_hz: 250.0,
            timing: Timing::Sleep,
            spin_ns: 0,
            realtime_priority: None,
            cpu: None,
            max_catch_up_ticks: 10,
        };
        let p = RtLoop::spawn(engine, settings, Box::new(NullSink), None).unwrap();
        let t0 = std::time::Instant::now();
        std::thread::sleep(std::time::Duration::from_millis(400));
        let snap = p.shared().status().unwrap();
        let exit = p.stop().unwrap();
        let elapsed = t0.elapsed().as_secs_f64();
        // Every grid tick up to now is computed or counted as skipped: no drift.
        let grid = exit.stats.ticks + exit.stats.skipped;
        assert!(
            grid as f64 <= elapsed * 250.0 + 2.0,
            "{grid} ticks in {elapsed} s"
        );
        assert!(grid as f64 >= 0.3 * 250.0, "{grid} ticks in {elapsed} s");
        assert!(snap.tick > 0);
        // No driver here: nothing was sent and the base is not known to be parked.
        assert_eq!(exit.snapshot.state, motiond_engine::State::Unparked);
        assert!(exit.stats.lateness.count > 0);
    }
}

//! The allocation check: the real pipeline thread (`Pipeline::spawn`, the daemon's own
//! loop) with the default configuration, fed in-process with the sample flight and with
//! feedback that echoes the commands, engaged; over `ticks` steady-state ticks the counting
//! allocator (`alloc_count`) must see no allocation, reallocation or free on the
//! pipeline thread.
//!
//! How the pipeline thread is opted in without touching the daemon's code: the command sink
//! is ours, and the thread calls [`CommandSink::send`] on itself every tick — the first call
//! switches counting on for the calling (pipeline) thread. Everything that thread does after
//! that is counted: the control queue, the input slots, the engine tick, the status
//! snapshot, the statistics summary.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use serde::Serialize;

use motiond_engine::{
    Command, ControlMsg, ControlRequest, DriverCommand, Engine, EngineParams, FeedbackInput,
    HostInput, State,
};
use motiond_rt::alloc_count::{count_this_thread, counts, Counts};
use motiond_rt::{now_ns, CommandSink, RtLoop, Shared, ThreadSettings};

use crate::flight::Flight;

/// What the check saw.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct AllocReport {
    pub rate_hz: f64,
    /// Ticks before the counted window (after engage complete).
    pub warmup_ticks: u64,
    /// Ticks inside the counted window (at least the requested number).
    pub ticks: u64,
    pub allocs: u64,
    pub reallocs: u64,
    pub deallocs: u64,
    pub bytes: u64,
    /// Allocator calls per tick in the window.
    pub calls_per_tick: f64,
}

/// Our sink: opts the pipeline thread in on its first call, counts ticks, and keeps the last
/// commanded lengths (as f64 bits) for the feedback echo. No allocation.
struct CountingSink {
    opted_in: bool,
    /// When set, the next send allocates (and frees) one box: the check's self-test.
    probe: Arc<AtomicBool>,
    ticks: Arc<AtomicU64>,
    lengths: Arc<[AtomicU64; 6]>,
}

impl CommandSink for CountingSink {
    fn send(&mut self, cmd: &DriverCommand) -> bool {
        if !self.opted_in {
            count_this_thread(true);
            self.opted_in = true;
        }
        if self.probe.swap(false, Ordering::Relaxed) {
            drop(std::hint::black_box(Box::new(cmd.tick)));
        }
        for (slot, l) in self.lengths.iter().zip(cmd.lengths_m) {
            slot.store(l.to_bits(), Ordering::Relaxed);
        }
        self.ticks.fetch_add(1, Ordering::Release);
        true
    }
}

fn wait(what: &str, timeout: Duration, mut f: impl FnMut() -> bool) -> anyhow::Result<()> {
    let t0 = Instant::now();
    while !f() {
        if t0.elapsed() > timeout {
            bail!("timed out waiting for {what}");
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    Ok(())
}

/// Run the check at `rate_hz`: engage, `warmup_ticks` more ticks, then count over `ticks`.
pub fn check_pipeline(rate_hz: u32, warmup_ticks: u64, ticks: u64) -> anyhow::Result<AllocReport> {
    run_check(rate_hz, warmup_ticks, ticks, false)
}

/// The check; with `probe`, the sink allocates once inside the window (to show that the
/// pipeline thread's allocations are seen).
fn run_check(
    rate_hz: u32,
    warmup_ticks: u64,
    ticks: u64,
    probe: bool,
) -> anyhow::Result<AllocReport> {
    let mut config = motiond_config::Config::default();
    config.pipeline.rate_hz = rate_hz;
    config.safety.engage_s = 1.0;
    config
        .validate()
        .context("allocation check configuration")?;
    let params = EngineParams::from_config(&config).context("engine parameters")?;
    let engine = Engine::new(params).context("engine")?;
    let settings = ThreadSettings::from_config(&config);
    let sink = CountingSink {
        opted_in: false,
        probe: Arc::new(AtomicBool::new(false)),
        ticks: Arc::new(AtomicU64::new(0)),
        // The base rests at the engine's park lengths: the feeder reports them before the
        // first command (the engine sends nothing before feedback seeds it).
        lengths: Arc::new(std::array::from_fn(|i| {
            AtomicU64::new(engine.limiter().positions()[i].to_bits())
        })),
    };
    let watch = Watch {
        probe: Arc::clone(&sink.probe),
        sent: Arc::clone(&sink.ticks),
        per_tick: Duration::from_secs_f64(1.0 / f64::from(rate_hz)),
    };
    let lengths = Arc::clone(&sink.lengths);
    let pipeline = RtLoop::spawn(engine, settings, Box::new(sink), None)?;
    let shared = Arc::clone(pipeline.shared());
    let flight = Flight::sample().context("sample flight")?;
    let stop = Arc::new(AtomicBool::new(false));
    let feeder = spawn_feeder(Arc::clone(&shared), lengths, Arc::clone(&stop), flight);
    let result = measure(&pipeline, &shared, &watch, warmup_ticks, ticks, probe);
    stop.store(true, Ordering::Relaxed);
    let _ = feeder.join();
    let _ = pipeline.stop();
    result.map(|r| AllocReport {
        rate_hz: f64::from(rate_hz),
        ..r
    })
}

/// The sink's counters, as the check reads them.
struct Watch {
    probe: Arc<AtomicBool>,
    sent: Arc<AtomicU64>,
    per_tick: Duration,
}

/// The feeder (not counted): feedback echoing the commands every millisecond, the sample
/// flight at 120 Hz, looping.
fn spawn_feeder(
    shared: Arc<Shared>,
    lengths: Arc<[AtomicU64; 6]>,
    stop: Arc<AtomicBool>,
    flight: Flight,
) -> std::thread::JoinHandle<()> {
    std::thread::spawn(move || {
        let mut k = 0u64;
        let t0 = Instant::now();
        while !stop.load(Ordering::Relaxed) {
            let l: [f64; 6] =
                std::array::from_fn(|i| f64::from_bits(lengths[i].load(Ordering::Relaxed)));
            if l.iter().all(|x| *x > 0.0) {
                shared.feedback.write(Some(FeedbackInput {
                    lengths_m: l,
                    arrival_ns: now_ns(),
                    count: k + 1,
                    fault_bits: 0,
                }));
            }
            if k % 8 == 0 {
                let i = flight.index_at(t0.elapsed().as_secs_f64() % flight.duration());
                shared.host.write(Some(HostInput {
                    state: flight.states[i],
                    hold_request: false,
                    arrival_ns: now_ns(),
                    count: k / 8 + 1,
                    host_time_s: None,
                    sequence: None,
                }));
            }
            k += 1;
            std::thread::sleep(Duration::from_millis(1));
        }
    })
}

/// Engage, warm up, then count the allocations over `ticks` ticks.
fn measure(
    pipeline: &RtLoop,
    shared: &Shared,
    w: &Watch,
    warmup_ticks: u64,
    ticks: u64,
    probe: bool,
) -> anyhow::Result<AllocReport> {
    // Parked: the feedback has seeded the engine (engage is refused before).
    wait("feedback", Duration::from_secs(5), || {
        shared.status().is_some_and(|s| s.state == State::Parked)
    })?;
    pipeline
        .commands()
        .try_send(ControlMsg {
            id: 1,
            request: ControlRequest::Command(Command::Engage),
        })
        .map_err(|e| anyhow::anyhow!("engage not queued: {e}"))?;
    wait("engaged", Duration::from_secs(10), || {
        shared.status().is_some_and(|s| s.state == State::Engaged)
    })?;
    let start = w.sent.load(Ordering::Acquire) + warmup_ticks;
    wait(
        "warm-up",
        w.per_tick * (warmup_ticks as u32 + 1000) * 2,
        || w.sent.load(Ordering::Acquire) >= start,
    )?;
    let c0: Counts = counts();
    let t0 = w.sent.load(Ordering::Acquire);
    w.probe.store(probe, Ordering::Relaxed);
    wait(
        "the counted ticks",
        w.per_tick * (ticks as u32 + 1000) * 3,
        || w.sent.load(Ordering::Acquire) > t0 + ticks,
    )?;
    let t1 = w.sent.load(Ordering::Acquire);
    let c = counts().since(&c0);
    let snap = shared.status().context("no status")?;
    if snap.state != State::Engaged {
        bail!(
            "the pipeline left the engaged state: {:?} {:?}",
            snap.state,
            snap.fault
        );
    }
    // The window spans from before t0's tick to after t1's: at least t1 − t0 − 1 ticks.
    let window = t1 - t0 - 1;
    Ok(AllocReport {
        rate_hz: 0.0,
        warmup_ticks,
        ticks: window,
        allocs: c.allocs,
        reallocs: c.reallocs,
        deallocs: c.deallocs,
        bytes: c.bytes,
        calls_per_tick: c.calls() as f64 / window.max(1) as f64,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_pipeline_thread_allocates_nothing_over_10000_steady_state_ticks() {
        let _lock = motiond_rt::alloc_count::TEST_LOCK
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        let r = check_pipeline(1000, 500, 10_000).unwrap();
        assert!(r.ticks >= 10_000, "{r:?}");
        assert_eq!(
            (r.allocs, r.reallocs, r.deallocs),
            (0, 0, 0),
            "the pipeline thread allocated in steady state: {r:?}"
        );
    }

    #[test]
    fn an_allocation_on_the_pipeline_thread_is_seen() {
        let _lock = motiond_rt::alloc_count::TEST_LOCK
            .lock()
            .unwrap_or_else(|e| e.into_inner());
        let r = run_check(1000, 100, 300, true).unwrap();
        assert!(r.allocs >= 1 && r.deallocs >= 1, "{r:?}");
        assert!(r.bytes >= 8, "{r:?}");
    }
}

//! CPU time of the OMCT term ([`motiond_tune::omct::Probe::score`], 10 points) against one
//! evaluation of the seven training flights of the default preset's tune command
//! (`scripts/reproduce-default.sh`), both for `motiond-2` on one thread, timed on this
//! thread's CPU clock (`/proc/thread-self/schedstat`; a loaded machine inflates it less
//! than wall time).
//!
//! `cargo run --release -p motiond-tune --example omct_cpu -- [N]` (default 5 runs of each)

use std::path::Path;

use motiond_core::washout::WashoutParams;
use motiond_tune::evaluate::{Base, Evaluator, Flight};
use motiond_tune::omct::Probe;

/// This thread's CPU time, ns (`None` where the kernel does not say).
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

/// CPU ms per call of `f` over `n` calls (after one warm-up call).
fn cpu_ms<E>(n: usize, mut f: impl FnMut() -> Result<(), E>) -> Result<f64, E> {
    f()?;
    let a = thread_cpu_ns().unwrap_or(0);
    for _ in 0..n {
        f()?;
    }
    let b = thread_cpu_ns().unwrap_or(0);
    Ok(b.saturating_sub(a) as f64 / 1e6 / n as f64)
}

const TRAINING: [&str; 7] = [
    "jsbsim-737-doublets.csv",
    "jsbsim-737-approach-doublets.csv",
    "jsbsim-737-takeoff.csv",
    "jsbsim-737-landing.csv",
    "jsbsim-c172-turbulence.csv",
    "jsbsim-f16-aggressive.csv",
    "jsbsim-f16-split-s.csv",
];

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args().nth(1).map_or(Ok(5), |a| a.parse())?;
    let data = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data");
    let flights = TRAINING
        .iter()
        .map(|f| Flight::read(&data.join(f)))
        .collect::<Result<Vec<_>, _>>()?;
    let base = Base::default_at(500.0)?;
    let params = WashoutParams::motiond_default();
    let max_steps = flights.iter().map(|f| f.steps(500.0)).max().unwrap_or(0);
    let mut ev = Evaluator::new(&base, max_steps)?;
    let flights_ms = cpu_ms(n, || {
        flights
            .iter()
            .try_for_each(|f| ev.run(&params, f, false).map(|_| ()))
    })?;
    let mut probe = Probe::new(&base.engine)?;
    let omct_ms = cpu_ms(n, || probe.score(&params).map(|_| ()))?;
    println!(
        "CPU per candidate ({n} runs): 7 training flights {flights_ms:.1} ms, OMCT term \
         {omct_ms:.1} ms (+{:.0} %)",
        100.0 * omct_ms / flights_ms
    );
    Ok(())
}

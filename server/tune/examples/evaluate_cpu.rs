//! CPU time of one evaluation (the tuner's unit of work): the bundled 75 s flight (37 501
//! steps at 500 Hz, trim included) replayed through the engine into the fidelity recorder,
//! `N` times on one thread (default 50), timed on this thread's CPU clock
//! (`/proc/thread-self/schedstat`), so a loaded machine inflates it less than wall time.
//!
//! `cargo run --release -p motiond-tune --example evaluate_cpu -- [N]`

use std::path::Path;
use std::time::Instant;

use motiond_core::washout::WashoutParams;
use motiond_tune::evaluate::{Base, Evaluator, Flight};

/// This thread's CPU time, ns (`None` where the kernel does not say).
fn thread_cpu_ns() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/thread-self/schedstat").ok()?;
    s.split_whitespace().next()?.parse().ok()
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args().nth(1).map_or(Ok(50), |a| a.parse())?;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/jsbsim-737-doublets.csv");
    let flight = Flight::read(&path)?;
    let base = Base::default_at(500.0)?;
    let params = WashoutParams::motiond_default();
    let mut ev = Evaluator::new(&base, flight.steps(500.0))?;
    ev.replay(&params, &flight)?;
    let (cpu0, wall0) = (thread_cpu_ns(), Instant::now());
    for _ in 0..n {
        ev.replay(&params, &flight)?;
    }
    let wall = wall0.elapsed().as_secs_f64() / n as f64;
    let cpu = match (cpu0, thread_cpu_ns()) {
        (Some(a), Some(b)) => format!("{:.2} ms", (b - a) as f64 / 1e6 / n as f64),
        _ => "unknown".into(),
    };
    println!(
        "{} steps: CPU {cpu}, wall {:.2} ms per evaluation ({n} runs)",
        ev.recorder().steps(),
        wall * 1e3
    );
    Ok(())
}

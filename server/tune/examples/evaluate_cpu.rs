//! CPU time of one evaluation (the tuner's unit of work): the bundled 75 s flight (37 501
//! steps at 500 Hz) replayed through the engine into the fidelity recorder, after the seed's
//! trim on its first sample (hold ticks until the error signals vanish), `N` times on one
//! thread (default 50), timed on this thread's CPU clock (`/proc/thread-self/schedstat`), so
//! a loaded machine inflates it less than wall time. The trim's share is timed apart, on
//! the flight's first sample alone.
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

/// CPU (or, where unknown, wall) ms per replay of `flight`, over `n` replays.
fn per_replay_ms(
    ev: &mut Evaluator,
    params: &WashoutParams,
    flight: &Flight,
    n: usize,
) -> Result<(f64, f64), Box<dyn std::error::Error>> {
    ev.replay(params, flight)?;
    let (cpu0, wall0) = (thread_cpu_ns(), Instant::now());
    for _ in 0..n {
        ev.replay(params, flight)?;
    }
    let wall = wall0.elapsed().as_secs_f64() * 1e3 / n as f64;
    let cpu = match (cpu0, thread_cpu_ns()) {
        (Some(a), Some(b)) => (b - a) as f64 / 1e6 / n as f64,
        _ => wall,
    };
    Ok((cpu, wall))
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let n: usize = std::env::args().nth(1).map_or(Ok(50), |a| a.parse())?;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/jsbsim-737-doublets.csv");
    let flight = Flight::read(&path)?;
    let base = Base::default_at(500.0)?;
    let params = WashoutParams::motiond_default();
    let mut ev = Evaluator::new(&base, flight.steps(500.0))?;
    let (cpu, wall) = per_replay_ms(&mut ev, &params, &flight, n)?;
    let (steps, trim_ticks) = (ev.recorder().steps(), ev.trim_ticks());
    let first = Flight {
        samples: flight.samples[..1].to_vec(),
        ..flight.clone()
    };
    let (trim_cpu, _) = per_replay_ms(&mut ev, &params, &first, n)?;
    println!(
        "{steps} steps after a trim of {trim_ticks} hold ticks: CPU {cpu:.2} ms, wall \
         {wall:.2} ms per evaluation ({n} runs); the trim alone {trim_cpu:.2} ms, the \
         flight's steps {:.2} ms",
        cpu - trim_cpu
    );
    Ok(())
}

//! One candidate on one flight, the tuner's unit of work: the bundled 75 s flight (37 501
//! steps at 500 Hz, trim included) replayed into the fidelity recorder, and the same with
//! the summary the objective reads (correlations, gains, false cues; no delays).

use std::hint::black_box;
use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use motiond_core::washout::WashoutParams;
use motiond_tune::evaluate::{Base, Evaluator, Flight};

fn flight() -> Flight {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/jsbsim-737-doublets.csv");
    Flight::read(&path).expect("the bundled flight")
}

fn bench(c: &mut Criterion) {
    let base = Base::default_at(500.0).expect("the default settings");
    let flight = flight();
    let params = WashoutParams::motiond_default();
    let mut ev = Evaluator::new(&base, flight.steps(500.0)).expect("valid default");
    let mut g = c.benchmark_group("tune_evaluate");
    g.sample_size(20);
    g.bench_function("replay_75s_flight_500hz", |b| {
        b.iter(|| ev.replay(black_box(&params), &flight).expect("valid"))
    });
    g.bench_function("replay_and_summary_75s_flight_500hz", |b| {
        b.iter(|| black_box(ev.run(black_box(&params), &flight, false).expect("valid")))
    });
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);

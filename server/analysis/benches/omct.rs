//! The whole OMCT (120 points) of Table V on all cores, and one step of the chain.

use std::hint::black_box;

use criterion::{criterion_group, criterion_main, Criterion};
use motiond_analysis::felt::FeltChain;
use motiond_analysis::omct::{Input, InputSignal};
use motiond_analysis::run::default_jobs;
use motiond_analysis::system::EngineSystem;
use motiond_analysis::{run_points, Amplitudes, Settings};
use motiond_core::washout::WashoutParams;

fn whole_omct(c: &mut Criterion) {
    let mut g = c.benchmark_group("omct");
    g.sample_size(10);
    g.bench_function("table_v_120_points_all_cores", |b| {
        b.iter(|| {
            run_points(
                "table-v",
                || EngineSystem::langley(WashoutParams::table_v(), 500.0),
                &Amplitudes::motiond(),
                &Settings::default(),
                default_jobs(),
            )
            .map(|r| black_box(r.points.len()))
        })
    });
    g.finish();
}

fn one_step(c: &mut Criterion) {
    let mut system = EngineSystem::langley(WashoutParams::table_v(), 500.0).unwrap();
    let mut chain = FeltChain::new(system.geometry(), 500.0, None).unwrap();
    let signal = InputSignal {
        input: Input::Pitch,
        omega: 1.0,
        amplitude: 0.005,
        ramp_s: 10.0,
    };
    let mut k = 0u64;
    c.bench_function("omct_step_pipeline_and_felt_chain", |b| {
        b.iter(|| {
            let state = signal.state(k as f64 / 500.0);
            k += 1;
            let out = system.step(&state).unwrap();
            black_box(chain.step(&out.lengths_m).ok())
        })
    });
}

criterion_group!(benches, whole_omct, one_step);
criterion_main!(benches);

//! Washout benchmarks: one `MotionPipeline::step` (centroid transformation, every Figure 4
//! block, Appendix A prediction at the current pose, braking, lead, the six actuator lengths
//! (eq. A1) with the length guard, felt cue), driven by the bundled 737 doublet flight held
//! at 500 Hz.
//!
//! `cargo bench -p motiond-core --bench washout` (target: ≤ 500 ns median per step).

use std::hint::black_box;
use std::time::Duration;

use criterion::{criterion_group, criterion_main, Criterion};
use motiond_core::centroid::CentroidOffsets;
use motiond_core::pipeline::MotionPipeline;
use motiond_core::washout::WashoutParams;
use motiond_core::{AircraftState, ForceReference, Geometry};
use nalgebra::Vector3;

/// The bundled flight at 500 Hz (each 60 Hz sample held ~8 steps).
fn flight_500hz() -> Vec<AircraftState> {
    let path = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../data/jsbsim-737-doublets.csv"
    );
    let mut samples = Vec::new();
    if let Ok(mut rdr) = csv::Reader::from_path(path) {
        for rec in rdr.records().flatten() {
            let v = |i: usize| {
                rec.get(i)
                    .and_then(|s| s.parse::<f64>().ok())
                    .unwrap_or(0.0)
            };
            samples.push((
                v(0),
                AircraftState {
                    specific_force_mps2: Vector3::new(v(2), v(3), v(4)),
                    rates_radps: Vector3::new(v(5), v(6), v(7)),
                    rate_derivs_radps2: Some(Vector3::new(v(8), v(9), v(10))),
                    attitude_rad: None,
                    force_reference: ForceReference::PilotStation,
                },
            ));
        }
    }
    if samples.is_empty() {
        samples.push((0.0, AircraftState::level()));
    }
    let (t0, t_end) = (samples[0].0, samples[samples.len() - 1].0);
    let mut out = Vec::new();
    let mut i = 0;
    let mut k = 0;
    loop {
        let t = t0 + k as f64 / 500.0;
        if t > t_end {
            break;
        }
        while i + 1 < samples.len() && samples[i + 1].0 <= t {
            i += 1;
        }
        out.push(samples[i].1);
        k += 1;
    }
    out
}

fn pipeline() -> MotionPipeline {
    pipeline_with(WashoutParams::table_v())
}

fn pipeline_with(params: WashoutParams) -> MotionPipeline {
    match MotionPipeline::new(
        Geometry::langley_default(),
        params,
        CentroidOffsets::default(),
        500.0,
    ) {
        Ok(p) => p,
        Err(e) => panic!("the presets at 500 Hz are valid: {e}"),
    }
}

/// One step of `p` per iteration over the flight, from the start again at its end.
fn bench_flight(c: &mut Criterion, name: &str, mut p: MotionPipeline, flight: &[AircraftState]) {
    c.bench_function(name, |b| {
        let mut k = 0;
        b.iter(|| {
            k += 1;
            if k == flight.len() {
                k = 0;
                p.reset();
            }
            p.step(black_box(&flight[k]))
        })
    });
}

fn washout(c: &mut Criterion) {
    let flight = flight_500hz();
    bench_flight(
        c,
        "pipeline step: washout + predicted limits + IK (737 flight, 500 Hz)",
        pipeline(),
        &flight,
    );
    // The shipped default (tilt-rate limit, input filter, rate washout, feasibility stage
    // with its planned stop): the figure issue 12's goal (≤ 500 ns median) is about.
    bench_flight(
        c,
        "pipeline step: default preset (737 flight, 500 Hz)",
        pipeline_with(WashoutParams::default()),
        &flight,
    );
    let mut p = pipeline();
    p.set_hold(true);
    c.bench_function("pipeline step: hold mode (trim iteration)", |b| {
        b.iter(|| p.step(black_box(&flight[0])))
    });
    let mut p = pipeline();
    let level = AircraftState {
        rate_derivs_radps2: None,
        ..AircraftState::level()
    };
    c.bench_function(
        "pipeline step: level flight, derived rate derivatives",
        |b| b.iter(|| p.step(black_box(&level))),
    );
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(50)
        .warm_up_time(Duration::from_secs(1))
        .measurement_time(Duration::from_secs(3));
    targets = washout
}
criterion_main!(benches);

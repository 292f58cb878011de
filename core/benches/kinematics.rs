//! Kinematics benchmarks: the actuator extension transformation (eq. A1, "IK"), the
//! Newton–Raphson inverse warm-started from the previous tick ("FK"), the Appendix A
//! prediction and the exact reach.
//!
//! `cargo bench -p motiond-core --bench kinematics` (targets on this 2-core machine: IK
//! ≤ 50 ns, warm FK ≤ 700 ns, predicted limits ≤ 200 ns).
//!
//! Every benchmark runs twice: `wall/…` with criterion's wall clock, and `cpu/…` with the
//! thread's CPU time (`CLOCK_THREAD_CPUTIME_ID`), which excludes the time the thread waits
//! for a core. The machine is shared by several builds; under load the wall figures include
//! preemption and the CPU-time figures are the ones to compare with the targets.

use std::hint::black_box;
use std::time::Duration;

use criterion::measurement::{Measurement, ValueFormatter};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use motiond_core::geometry::Geometry;
use motiond_core::kinematics::{lengths, solve, InverseTracker, NewtonOptions};
use motiond_core::limits::{
    predict, predict_both, reach_all, reachable, translation_limits, StandardLimits,
};
use motiond_core::pose::Pose;

/// A washout-like trajectory sampled at `rate_hz`: every DOF a sinusoid near its working
/// amplitude (0.25 m, 0.2 m, 0.1 m, 6°, 8.5° ± 3°, 6°) at 0.2–0.7 Hz; at 32 Hz ~1–3 cm and
/// ~0.3° per tick.
fn trajectory(n: usize, rate_hz: f64) -> Vec<Pose> {
    let dt = 1.0 / rate_hz;
    (0..n)
        .map(|k| {
            let t = k as f64 * dt;
            let w = std::f64::consts::TAU;
            Pose {
                x: 0.25 * (w * 0.5 * t).sin(),
                y: 0.2 * (w * 0.4 * t + 1.0).sin(),
                z: 0.1 * (w * 0.7 * t + 2.0).sin(),
                psi: 6f64.to_radians() * (w * 0.3 * t).sin(),
                theta: 8.5f64.to_radians() + 3f64.to_radians() * (w * 0.2 * t + 0.5).sin(),
                phi: 6f64.to_radians() * (w * 0.6 * t + 1.5).sin(),
            }
        })
        .collect()
}

/// The plain prototype the issue compares with, for a same-load reference: eq. (A1) with
/// nalgebra and `f64::sin_cos`, Newton–Raphson with nalgebra's LU on every iteration, stop at
/// 1e-9 m.
mod reference {
    use motiond_core::geometry::Geometry;
    use motiond_core::pose::Pose;
    use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

    fn t(p: &Pose) -> Matrix3<f64> {
        let (spsi, cpsi) = p.psi.sin_cos();
        let (sth, cth) = p.theta.sin_cos();
        let (sphi, cphi) = p.phi.sin_cos();
        motiond_core::rotation::EulerTrig {
            spsi,
            cpsi,
            sth,
            cth,
            sphi,
            cphi,
        }
        .matrix()
    }

    pub fn lengths(g: &Geometry, p: &Pose) -> [f64; 6] {
        let t = t(p);
        let r = p.translation();
        std::array::from_fn(|i| (t * g.upper()[i] + r - g.lower()[i]).norm())
    }

    pub fn fk(g: &Geometry, measured: &[f64; 6], guess: &Pose) -> Option<(Pose, u32)> {
        let mut x = guess.to_vector();
        for it in 0..10 {
            let p = Pose::from_vector(&x);
            let tm = t(&p);
            let (sp, cp) = p.psi.sin_cos();
            let (st, ct) = p.theta.sin_cos();
            let e = [
                Vector3::new(0.0, 0.0, 1.0),
                Vector3::new(-sp, cp, 0.0),
                Vector3::new(cp * ct, sp * ct, -st),
            ];
            let mut j = Matrix6::zeros();
            let mut r = Vector6::zeros();
            for i in 0..6 {
                let b = tm * g.upper()[i];
                let l = b + p.translation() - g.lower()[i];
                let n = l.norm();
                let u = l / n;
                let m = b.cross(&u);
                r[i] = n - measured[i];
                j[(i, 0)] = u.x;
                j[(i, 1)] = u.y;
                j[(i, 2)] = u.z;
                for k in 0..3 {
                    j[(i, 3 + k)] = m.dot(&e[k]);
                }
            }
            if r.amax() <= 1e-9 {
                return Some((p, it));
            }
            x -= j.lu().solve(&r)?;
        }
        None
    }
}

/// The next index of a cyclic walk over `n` samples, without the integer division of `%`
/// (≈ 10 ns here, a fifth of the IK being measured).
#[inline(always)]
fn next(k: usize, n: usize) -> usize {
    if k + 1 >= n {
        0
    } else {
        k + 1
    }
}

/// The calling thread's CPU time, ns.
struct ThreadCpuTime;

fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; CLOCK_THREAD_CPUTIME_ID is always available
    // on Linux.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

impl Measurement for ThreadCpuTime {
    type Intermediate = u64;
    type Value = u64;
    fn start(&self) -> u64 {
        thread_cpu_ns()
    }
    fn end(&self, start: u64) -> u64 {
        thread_cpu_ns() - start
    }
    fn add(&self, a: &u64, b: &u64) -> u64 {
        a + b
    }
    fn zero(&self) -> u64 {
        0
    }
    fn to_f64(&self, v: &u64) -> f64 {
        *v as f64
    }
    fn formatter(&self) -> &dyn ValueFormatter {
        &CpuNanos
    }
}

/// Formats CPU nanoseconds like criterion's wall-clock durations.
struct CpuNanos;

impl ValueFormatter for CpuNanos {
    fn scale_values(&self, typical: f64, values: &mut [f64]) -> &'static str {
        let (factor, unit) = if typical < 1e3 {
            (1.0, "ns (cpu)")
        } else if typical < 1e6 {
            (1e-3, "µs (cpu)")
        } else {
            (1e-6, "ms (cpu)")
        };
        for v in values {
            *v *= factor;
        }
        unit
    }
    fn scale_throughputs(
        &self,
        _typical: f64,
        _t: &Throughput,
        values: &mut [f64],
    ) -> &'static str {
        for v in values {
            *v = 0.0;
        }
        "n/a"
    }
    fn scale_for_machines(&self, _values: &mut [f64]) -> &'static str {
        "ns"
    }
}

fn wall(c: &mut Criterion) {
    kinematics(c, "wall");
}

fn cpu(c: &mut Criterion<ThreadCpuTime>) {
    kinematics(c, "cpu");
}

fn kinematics<M: Measurement + 'static>(c: &mut Criterion<M>, clock: &str) {
    let g = Geometry::langley_default();
    let poses = trajectory(512, 32.0);
    assert!(
        poses.iter().all(|p| reachable(&g, p)),
        "trajectory inside the workspace"
    );
    let measured: Vec<[f64; 6]> = poses.iter().map(|p| lengths(&g, p)).collect();
    let options = NewtonOptions::default();
    let standard = StandardLimits::table_i();

    c.bench_function(&format!("{clock}/ik: pose -> six lengths (eq. A1)"), |b| {
        let mut k = 0;
        b.iter(|| {
            k = next(k, poses.len());
            lengths(black_box(&g), black_box(&poses[k]))
        })
    });

    // FK warm-started from the previous tick's solution, to 1e-9 m.
    let mut max_iterations = 0;
    let mut total_iterations = 0;
    for k in 1..poses.len() {
        let s = solve(&g, &measured[k], &poses[k - 1], &options).expect("trajectory solves");
        max_iterations = max_iterations.max(s.iterations);
        total_iterations += s.iterations;
    }
    println!(
        "{clock}: warm FK over the trajectory: mean {:.2}, max {} iterations",
        total_iterations as f64 / (poses.len() - 1) as f64,
        max_iterations
    );
    let mut tracker = InverseTracker::new(poses[0], options);
    let mut tracker_max = 0;
    let mut tracker_total = 0;
    for m in &measured[1..] {
        let s = tracker.step(&g, m).expect("trajectory solves");
        tracker_max = tracker_max.max(s.iterations);
        tracker_total += s.iterations;
    }
    println!(
        "{clock}: InverseTracker over the trajectory: mean {:.2}, max {} iterations",
        tracker_total as f64 / (poses.len() - 1) as f64,
        tracker_max
    );
    // The same motion sampled at 500 Hz (the pipeline accepts 30–2000 Hz): smaller changes
    // per tick, so the tracker's carried factorization serves more ticks.
    let poses_500 = trajectory(4096, 500.0);
    let measured_500: Vec<[f64; 6]> = poses_500.iter().map(|p| lengths(&g, p)).collect();
    let mut tracker = InverseTracker::new(poses_500[0], options);
    let (mut max_500, mut total_500) = (0, 0);
    for m in &measured_500[1..] {
        let s = tracker.step(&g, m).expect("trajectory solves");
        max_500 = max_500.max(s.iterations);
        total_500 += s.iterations;
    }
    println!(
        "{clock}: InverseTracker over the 500 Hz trajectory: mean {:.2}, max {} iterations",
        total_500 as f64 / (poses_500.len() - 1) as f64,
        max_500
    );
    c.bench_function(
        &format!("{clock}/fk: six lengths -> pose, warm start from previous tick"),
        |b| {
            let mut k = 0;
            let mut previous = poses[0];
            b.iter(|| {
                k = next(k, poses.len());
                if k == 0 {
                    previous = poses[0]; // the trajectory restarts: no jump
                }
                let s = solve(black_box(&g), black_box(&measured[k]), &previous, &options);
                if let Ok(s) = s {
                    previous = s.pose;
                }
                s
            })
        },
    );

    c.bench_function(
        &format!("{clock}/fk: InverseTracker::step (extrapolated warm start)"),
        |b| {
            let mut k = 0;
            let mut tracker = InverseTracker::new(poses[0], options);
            b.iter(|| {
                k = next(k, poses.len());
                if k == 0 {
                    tracker.reset(poses[0]);
                }
                tracker.step(black_box(&g), black_box(&measured[k]))
            })
        },
    );

    c.bench_function(
        &format!("{clock}/fk: InverseTracker::step at 500 Hz"),
        |b| {
            let mut k = 0;
            let mut tracker = InverseTracker::new(poses_500[0], options);
            b.iter(|| {
                k = next(k, poses_500.len());
                if k == 0 {
                    tracker.reset(poses_500[0]);
                }
                tracker.step(black_box(&g), black_box(&measured_500[k]))
            })
        },
    );

    c.bench_function(
        &format!("{clock}/reference ik: nalgebra, f64::sin_cos"),
        |b| {
            let mut k = 0;
            b.iter(|| {
                k = next(k, poses.len());
                reference::lengths(black_box(&g), black_box(&poses[k]))
            })
        },
    );

    c.bench_function(
        &format!("{clock}/reference fk: nalgebra LU every iteration, warm start"),
        |b| {
            let mut k = 0;
            let mut previous = poses[0];
            b.iter(|| {
                k = next(k, poses.len());
                if k == 0 {
                    previous = poses[0];
                }
                let s = reference::fk(black_box(&g), black_box(&measured[k]), &previous);
                if let Some((p, _)) = s {
                    previous = p;
                }
                s
            })
        },
    );

    c.bench_function(
        &format!("{clock}/fk: six lengths -> pose, cold start from neutral"),
        |b| {
            let mut k = 0;
            b.iter(|| {
                k = next(k, poses.len());
                solve(
                    black_box(&g),
                    black_box(&measured[k]),
                    &Pose::NEUTRAL,
                    &options,
                )
            })
        },
    );

    c.bench_function(
        &format!("{clock}/predict: Appendix A limits in the direction of motion"),
        |b| {
            let mut k = 0;
            b.iter(|| {
                k = next(k, poses.len());
                predict(
                    black_box(&g),
                    black_box(&poses[k]),
                    black_box([0.1, -0.2, 0.3]),
                    &standard,
                )
            })
        },
    );

    c.bench_function(
        &format!("{clock}/predict_both: Appendix A limits, both sides"),
        |b| {
            let mut k = 0;
            b.iter(|| {
                k = next(k, poses.len());
                predict_both(black_box(&g), black_box(&poses[k]), &standard)
            })
        },
    );

    c.bench_function(
        &format!("{clock}/translation_limits: exact x, y, z limits, all legs"),
        |b| {
            let mut k = 0;
            b.iter(|| {
                k = next(k, poses.len());
                translation_limits(black_box(&g), black_box(&poses[k]), &standard)
            })
        },
    );

    c.bench_function(
        &format!("{clock}/reach_all: exact reach of all six DOF"),
        |b| {
            let mut k = 0;
            b.iter(|| {
                k = next(k, poses.len());
                reach_all(black_box(&g), black_box(&poses[k]))
            })
        },
    );
}

criterion_group! {
    name = wall_clock;
    config = Criterion::default()
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(50);
    targets = wall
}
criterion_group! {
    name = cpu_time;
    config = Criterion::default()
        .with_measurement(ThreadCpuTime)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .sample_size(50);
    targets = cpu
}
criterion_main!(wall_clock, cpu_time);

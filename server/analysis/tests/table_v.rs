//! The OMCT of Table V on the Langley base at 500 Hz: every point finite and inside half of
//! every limit with no nonlinearity acting (the amplitudes' promise), the pitch channel's
//! known resonance, and (ignored, release) the default schedule against a long one.

use motiond_analysis::system::EngineSystem;
use motiond_analysis::{run_points, Amplitudes, Report, Settings, Test};
use motiond_core::washout::WashoutParams;

fn table_v(settings: &Settings, jobs: usize) -> Report {
    run_points(
        "table-v",
        || EngineSystem::langley(WashoutParams::table_v(), 500.0),
        &Amplitudes::motiond(),
        settings,
        jobs,
    )
    .unwrap()
}

/// A short schedule for the debug-build test suite: the same inputs and amplitudes, half a
/// period of ramp, no settling beyond 5 s and a single fit block (`max_time_s` ends each
/// point after its first block, reported as not converged). Gains within a few per cent of
/// the default schedule's away from the 1 rad/s resonance, which has not built up yet (the
/// limit use at the resonance is checked with the default schedule by the ignored test).
fn quick() -> Settings {
    Settings {
        ramp_periods: 0.5,
        min_ramp_s: 5.0,
        settle_periods: 0.0,
        min_settle_s: 5.0,
        min_block_s: 5.0,
        tolerance: 1e-3,
        max_time_s: 1.0,
        ..Settings::default()
    }
}

#[test]
fn all_120_points_are_finite_and_inside_half_of_every_limit() {
    let r = table_v(&quick(), 2);
    assert_eq!(r.points.len(), 120);
    for p in &r.points {
        assert!(
            p.gain.is_finite() && p.phase_deg.is_finite(),
            "{:?} at {}: {} {}",
            p.test,
            p.frequency_radps,
            p.gain,
            p.phase_deg
        );
        assert!(
            p.limit_fraction <= 0.5,
            "{:?} at {} rad/s uses {:.0} % of the {} limit",
            p.test,
            p.frequency_radps,
            100.0 * p.limit_fraction,
            p.binding_limit
        );
        assert_eq!(p.limited_steps, 0, "{:?} at {}", p.test, p.frequency_radps);
    }
    // Yaw: k_r = 0.5 above the yaw washout (the yaw channel has no tilt coupling).
    let yaw = r.at(Test::Yaw, 10.0).unwrap();
    assert!((yaw.gain - 0.5).abs() < 0.01, "{}", yaw.gain);
    // Heave: k_z1 = 0.8 at high frequency.
    let heave = r.at(Test::Heave, 15.85).unwrap();
    assert!((heave.gain - 0.8).abs() < 0.01, "{}", heave.gain);
    // Surge at 0.1 rad/s: the tilt coordination passes f_x (felt ≈ aircraft).
    let surge = r.at(Test::Surge, 0.1).unwrap();
    assert!((surge.gain - 1.0).abs() < 0.05, "{}", surge.gain);
    let json = r.to_json().unwrap();
    assert!(json.contains("\"frequency_radps\""));
    // Two header lines, then per test a blank line, a title, a column header, 12 rows.
    assert_eq!(r.to_text().lines().count(), 2 + 10 * 15);
}

/// The default schedule against one five times longer with a 100× tighter block test:
/// gains agree within 0.5 % (relative to max(gain, 0.01)) and phases within 0.5° wherever
/// the gain is above 0.01. Also: the result does not depend on the number of jobs, and with
/// the full build-up of the 1 rad/s resonance every point still stays inside half of every
/// limit with no nonlinearity acting, and has converged.
#[test]
#[ignore = "long: run with --release -- --ignored"]
fn the_default_schedule_agrees_with_a_long_one() {
    let d = table_v(&Settings::default(), 2);
    let one = table_v(&Settings::default(), 1);
    for p in &d.points {
        assert!(p.clean(), "{:?} at {}: {:?}", p.test, p.frequency_radps, p);
    }
    for (a, b) in d.points.iter().zip(one.points.iter()) {
        assert_eq!(
            (a.gain, a.phase_deg),
            (b.gain, b.phase_deg),
            "{:?} at {}: 2 jobs vs 1",
            a.test,
            a.frequency_radps
        );
    }
    let long = table_v(
        &Settings {
            min_settle_s: 300.0,
            settle_periods: 3.0,
            tolerance: 1e-5,
            max_time_s: 3000.0,
            ..Settings::default()
        },
        2,
    );
    let (mut worst_gain, mut worst_phase) = (0.0f64, 0.0f64);
    for (a, b) in d.points.iter().zip(long.points.iter()) {
        assert_eq!((a.test, a.frequency_radps), (b.test, b.frequency_radps));
        let dg = (a.gain - b.gain).abs() / b.gain.max(0.01);
        let mut dp = (a.phase_deg - b.phase_deg).abs();
        if dp > 180.0 {
            dp = 360.0 - dp;
        }
        eprintln!(
            "{:>15} {:7.3}: gain {:.5} vs {:.5} ({dg:.1e}), phase {:8.2} vs {:8.2} ({dp:.2e})",
            a.test.name(),
            a.frequency_radps,
            a.gain,
            b.gain,
            a.phase_deg,
            b.phase_deg
        );
        worst_gain = worst_gain.max(dg);
        if b.gain > 0.01 {
            worst_phase = worst_phase.max(dp);
        }
    }
    eprintln!("worst: gain {worst_gain:.2e}, phase {worst_phase:.2e}°");
    assert!(worst_gain < 5e-3, "{worst_gain}");
    assert!(worst_phase < 0.5, "{worst_phase}");
}

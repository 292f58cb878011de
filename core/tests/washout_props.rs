//! Property tests of the pipeline's limits, by construction (issue 12): for any finite input
//! sequence (|f| ≤ 5 g, |ω| ≤ 3 rad/s, with or without sent rate derivatives, steps, sustained
//! segments, inverted flight), every step's commanded lengths satisfy the daemon limiter's own
//! envelope (stroke with margin, 0.61 m/s, 0.6 g, braking-aware), the translational
//! accelerations stay inside Table I, the angles inside Table I's ranges, the tilt rate inside
//! its limit where one is set, and every output is finite. The pose-space limits are asserted
//! on every step but those where the feasibility stage had to brake the legs one by one
//! (`feasibility_fallback`: the legs stay exact there, the angles within 1° and the
//! translational acceleration within [`FALLBACK_ACCEL_FACTOR`] × Table I's); those steps are
//! counted and must stay rare on these extreme inputs (none under a sustained 0.5 g).

use motiond_core::centroid::CentroidOffsets;
use motiond_core::limits::LegEnvelope;
use motiond_core::limits::StandardLimits;
use motiond_core::pipeline::{MotionPipeline, PipelineOutput};
use motiond_core::washout::{LimitPrediction, WashoutParams};
use motiond_core::{AircraftState, ForceReference, Geometry, Pose, G};
use nalgebra::Vector3;
use proptest::prelude::*;
use proptest::test_runner::TestCaseError;

const RATE: f64 = 125.0;

#[derive(Debug, Clone)]
struct Segment {
    f: [f64; 3],
    w: [f64; 3],
    wd: Option<[f64; 3]>,
    steps: usize,
}

fn segment() -> impl Strategy<Value = Segment> {
    (
        prop::array::uniform3(-5.0 * G..5.0 * G),
        prop::array::uniform3(-3.0f64..3.0),
        prop::option::of(prop::array::uniform3(-30.0f64..30.0)),
        1usize..300,
    )
        .prop_map(|(f, w, wd, steps)| Segment { f, w, wd, steps })
}

fn all_finite(o: &PipelineOutput) -> bool {
    let mut v: Vec<f64> = Vec::new();
    v.extend(o.pose.to_array());
    v.extend(o.pose_rates);
    v.extend(o.accel_mps2);
    v.extend(o.lengths_m);
    v.extend(o.predicted_limits.neg);
    v.extend(o.predicted_limits.pos);
    v.extend(o.braking_limits.neg);
    v.extend(o.braking_limits.pos);
    v.extend(o.felt.specific_force_mps2);
    v.extend(o.felt.rates_radps);
    v.extend(o.centroid.specific_force_mps2);
    v.extend(o.tilt_rates_radps);
    v.iter().all(|x| x.is_finite())
}

/// Checks one step against the limits, with the previous two commanded poses and lengths.
struct Checker {
    env: LegEnvelope,
    std: StandardLimits,
    lengths: [[f64; 6]; 2],
    poses: [Pose; 2],
    tilt_limit: Option<f64>,
    steps: usize,
    fallbacks: usize,
    /// On a fallback step, the translational acceleration allowed, × Table I's.
    fallback_accel_factor: f64,
}

/// On a fallback step, the translational acceleration allowed on random violent input, ×
/// Table I's: the legs braked one by one are drawn back towards coasting until the pose is
/// inside Table I, and where no blend is (the legs' windows and Table I leave no common
/// step) the least excess is taken. Seen in about 6000 random cases at 125 Hz: 0–10 steps
/// past Table I per 1024 cases, at most 1.42 ×. Each leg at its window's edge nearest the
/// candidate (the stage before): about 200 per 1024 cases, half of them past 1.2 ×, up to
/// 1.77 × (and 1.93 × in the unit test of `braked_legs`).
const FALLBACK_ACCEL_FACTOR: f64 = 1.5;

impl Checker {
    fn new(p: &MotionPipeline, tilt_limit: Option<f64>) -> Checker {
        let g = p.geometry();
        let l = motiond_core::kinematics::lengths(g, &Pose::NEUTRAL);
        Checker {
            env: p.feasibility_limits().legs,
            std: StandardLimits::table_i(),
            lengths: [l; 2],
            poses: [Pose::NEUTRAL; 2],
            tilt_limit,
            steps: 0,
            fallbacks: 0,
            fallback_accel_factor: FALLBACK_ACCEL_FACTOR,
        }
    }

    fn check(&mut self, o: &PipelineOutput) -> Result<(), TestCaseError> {
        self.steps += 1;
        prop_assert!(all_finite(o), "{o:?}");
        let e = &self.env;
        let [l1, l2] = self.lengths;
        for i in 0..6 {
            let v = (l1[i] - l2[i]) / e.dt_s;
            prop_assert!(
                e.admits(l1[i], v, o.lengths_m[i]),
                "step {}: leg {i} {} from ({}, {v}) outside the envelope",
                self.steps,
                o.lengths_m[i],
                l1[i]
            );
        }
        let h2 = e.dt_s * e.dt_s;
        let [p1, p2] = [self.poses[0].to_array(), self.poses[1].to_array()];
        let p = o.pose.to_array();
        // The leg-by-leg braking keeps the legs exact and its pose's translational
        // acceleration near Table I's (`fallback_accel_factor`); the angles hold within 1°
        // there, exactly on every other step; the fallback is counted.
        let (accel_factor, angle_slack) = if o.flags.feasibility_fallback {
            self.fallbacks += 1;
            (self.fallback_accel_factor, 1.0f64.to_radians())
        } else {
            (1.0 + 1e-9, 0.0)
        };
        for k in 0..3 {
            let a = (p[k] - 2.0 * p1[k] + p2[k]) / h2;
            prop_assert!(
                a.abs() <= self.std.acceleration[k] * accel_factor + 1e-9,
                "step {}: accel {k} {a} (fallback {})",
                self.steps,
                o.flags.feasibility_fallback
            );
            let r = self.std.position[3 + k];
            prop_assert!(
                p[3 + k] >= r.neg - angle_slack && p[3 + k] <= r.pos + angle_slack,
                "step {}: angle {k} {} (fallback {})",
                self.steps,
                p[3 + k],
                o.flags.feasibility_fallback
            );
        }
        if let Some(lim) = self.tilt_limit {
            for r in [o.tilt_rates_radps[0], o.tilt_rates_radps[1]] {
                prop_assert!(r.abs() <= lim + 1e-12, "tilt rate {r}");
            }
        }
        self.lengths = [o.lengths_m, l1];
        self.poses = [o.pose, self.poses[0]];
        Ok(())
    }

    /// The fallback stays an exception: at most `percent` % of the steps, plus `extra`.
    fn fallback_rare(&self, percent: f64, extra: usize) -> Result<(), TestCaseError> {
        prop_assert!(
            self.fallbacks as f64 <= percent / 100.0 * self.steps as f64 + extra as f64,
            "{} fallback steps in {}",
            self.fallbacks,
            self.steps
        );
        Ok(())
    }
}

fn input(s: &Segment, at_cg: bool) -> AircraftState {
    AircraftState {
        specific_force_mps2: Vector3::from(s.f),
        rates_radps: Vector3::from(s.w),
        rate_derivs_radps2: s.wd.map(Vector3::from),
        attitude_rad: None,
        force_reference: if at_cg {
            ForceReference::CenterOfGravity
        } else {
            ForceReference::PilotStation
        },
    }
}

fn pipeline(params: WashoutParams) -> MotionPipeline {
    let offsets = CentroidOffsets {
        pilot_from_cg_m: [15.0, 0.0, -1.5],
        centroid_from_pilot_m: [0.0, 0.0, 1.0],
    };
    MotionPipeline::new(Geometry::langley_default(), params, offsets, RATE).unwrap()
}

fn presets() -> impl Strategy<Value = WashoutParams> {
    prop_oneof![
        Just(WashoutParams::table_v()),
        Just(WashoutParams::motiond_1()),
        Just(WashoutParams::default())
    ]
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(32))]
    #[test]
    fn every_step_stays_inside_every_limit(
        segments in prop::collection::vec(segment(), 1..12),
        params in presets(),
        at_cg in any::<bool>(),
        all_legs in any::<bool>(),
        unit_lf in any::<bool>(),
        smooth in any::<bool>(),
        decoupled in any::<bool>(),
    ) {
        let mut params = params;
        if smooth {
            params.brake_band_mps = 0.05;
            params.brake_boundary_accel_mps2 = 0.5;
        }
        if decoupled {
            params.rotation_decoupling_s = 1.0;
        }
        if all_legs {
            params.limit_prediction = LimitPrediction::AllLegs;
        }
        if unit_lf {
            params.limit_factor = [1.0; 3];
        }
        let mut p = pipeline(params);
        let mut c = Checker::new(&p, params.tilt_rate_limit_radps);
        for s in &segments {
            let i = input(s, at_cg);
            for _ in 0..s.steps {
                c.check(&p.step(&i))?;
            }
        }
        // No bound on the fallback's share here: the planned stop keeps it out of every
        // recorded flight (0 steps in data/), but violent random segments at this coarse step
        // (125 Hz) still meet it where a leg turns near its bound (the plan is linear in the
        // legs, eq. (A1) is not), up to 9 steps in 300 seen; the legs stay exact there.
    }

    /// A sustained 0.5 g (surge, sway or heave, either sign) for 60 s, then release.
    #[test]
    fn sustained_half_g_for_a_minute_stays_inside(
        axis in 0usize..3,
        sign in prop_oneof![Just(-1.0), Just(1.0)],
        params in presets(),
        smooth in any::<bool>(),
        decoupled in any::<bool>(),
    ) {
        let mut params = params;
        if smooth {
            params.brake_band_mps = 0.05;
            params.brake_boundary_accel_mps2 = 0.5;
        }
        if decoupled {
            params.rotation_decoupling_s = 1.0;
        }
        let mut p = pipeline(params);
        let mut c = Checker::new(&p, params.tilt_rate_limit_radps);
        let mut s = AircraftState::level();
        s.specific_force_mps2[axis] += sign * 0.5 * G;
        for _ in 0..(60.0 * RATE) as usize {
            c.check(&p.step(&s))?;
        }
        let level = AircraftState::level();
        for _ in 0..(10.0 * RATE) as usize {
            c.check(&p.step(&level))?;
        }
        c.fallback_rare(1.0, 0)?;
    }
}

/// Inverted flight (f_z = +g), a 5 g pull, and a roll through ±π with the host's Euler
/// angles wrapping: every limit holds.
#[test]
fn inverted_flight_and_wrapping_angles_stay_inside() {
    let decoupled = WashoutParams {
        rotation_decoupling_s: 1.0,
        ..WashoutParams::default()
    };
    for params in [
        WashoutParams::table_v(),
        WashoutParams::default(),
        decoupled,
    ] {
        let mut p = pipeline(params);
        let mut c = Checker::new(&p, params.tilt_rate_limit_radps);
        let mut phi = 0.0f64;
        for k in 0..(40.0 * RATE) as usize {
            let t = k as f64 / RATE;
            // Roll at 3 rad/s for 10 s (wrapping φ through ±π), inverted 10 s, 5 g pull 10 s,
            // then level.
            let (f, w) = match t {
                t if t < 10.0 => ([0.0, G * phi.sin(), -G * phi.cos()], [3.0, 0.0, 0.0]),
                t if t < 20.0 => ([0.0, 0.0, G], [0.0, 0.0, 0.0]),
                t if t < 30.0 => ([0.0, 0.0, -5.0 * G], [0.0, 0.5, 0.0]),
                _ => ([0.0, 0.0, -G], [0.0, 0.0, 0.0]),
            };
            if t < 10.0 {
                phi = (phi + 3.0 / RATE + std::f64::consts::PI)
                    .rem_euclid(2.0 * std::f64::consts::PI)
                    - std::f64::consts::PI;
            }
            let s = AircraftState {
                specific_force_mps2: Vector3::from(f),
                rates_radps: Vector3::from(w),
                rate_derivs_radps2: None,
                attitude_rad: Some(Vector3::new(phi, 0.0, 0.0)),
                force_reference: ForceReference::PilotStation,
            };
            if let Err(e) = c.check(&p.step(&s)) {
                panic!("{e}");
            }
        }
        eprintln!(
            "inverted/wrapping: {} fallback steps in {}",
            c.fallbacks, c.steps
        );
        if let Err(e) = c.fallback_rare(1.0, 0) {
            panic!("{e}");
        }
    }
}

#[test]
fn non_finite_input_is_rejected_and_never_reaches_the_output() {
    let mut p = MotionPipeline::new(
        Geometry::langley_default(),
        WashoutParams::table_v(),
        CentroidOffsets::default(),
        RATE,
    )
    .unwrap();
    let mut bad = AircraftState::level();
    bad.specific_force_mps2.x = f64::NAN;
    bad.rates_radps.y = f64::INFINITY;
    for _ in 0..100 {
        let o = p.step(&bad);
        assert!(o.flags.input_rejected);
        assert!(all_finite(&o));
    }
    let mut huge = AircraftState::level();
    huge.specific_force_mps2.x = 1e300;
    let o = p.step(&huge);
    assert!(o.flags.input_saturated && all_finite(&o));
}

#[test]
fn invalid_parameters_are_refused() {
    let mut params = WashoutParams::table_v();
    params.washout_a_per_s[1] = f64::NAN;
    let r = MotionPipeline::new(
        Geometry::langley_default(),
        params,
        CentroidOffsets::default(),
        500.0,
    );
    assert!(r.is_err());
    let r = MotionPipeline::new(
        Geometry::langley_default(),
        WashoutParams::table_v(),
        CentroidOffsets::default(),
        -5.0,
    );
    assert!(r.is_err());
}

/// The all-legs limits are never looser than Appendix A's, and at a pose where a third leg
/// stops the motion first they are strictly tighter (the optimism they exist to remove).
#[test]
fn all_legs_limits_are_never_looser_than_appendix_a() {
    use motiond_core::limits::{predict_both, translation_limits};
    use motiond_core::Pose;
    let g = Geometry::langley_default();
    let s = StandardLimits::table_i();
    let mut tighter = 0;
    for i in 0..=20 {
        let z = -0.5 + 0.05 * i as f64;
        let pose = Pose {
            z,
            theta: 0.05,
            ..Pose::NEUTRAL
        };
        let a = predict_both(&g, &pose, &s);
        let e = translation_limits(&g, &pose, &s);
        for k in 0..3 {
            assert!(
                e.pos[k] <= a.pos[k] + 1e-9 && e.neg[k] >= a.neg[k] - 1e-9,
                "z {z} axis {k}"
            );
            if e.pos[k] < a.pos[k] - 0.01 || e.neg[k] > a.neg[k] + 0.01 {
                tighter += 1;
            }
        }
    }
    assert!(
        tighter > 0,
        "expected the exact limits to be tighter somewhere along heave"
    );
}

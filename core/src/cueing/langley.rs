//! The Langley coordinated washout of the seed behind the cueing seam: [`Cueing`] for
//! [`MotionPipeline`] (centroid transformation, every Figure 4 block, braking with Appendix
//! A's predicted limits, lead, the feasibility stage, the felt cue; see
//! [`crate::pipeline`]) with [`WashoutParams`] as its parameters and [`PipelineOutput`] as
//! its output and diagnostics.

use crate::aircraft::AircraftState;
use crate::geometry::Geometry;
use crate::limits::LegEnvelope;
use crate::monitor::FeltCue;
use crate::pipeline::{MotionPipeline, PipelineOutput};
use crate::pose::Pose;
use crate::washout::{ParamsError, WashoutParams};

use super::{CueFlags, CueOutput, Cueing};

/// The Langley washout, the first [`Cueing`] implementation.
pub type LangleyWashout = MotionPipeline;

impl Cueing for MotionPipeline {
    type Params = WashoutParams;
    type ParamsError = ParamsError;
    type Output = PipelineOutput;

    #[inline]
    fn step(&mut self, input: &AircraftState) -> PipelineOutput {
        MotionPipeline::step(self, input)
    }

    fn reset(&mut self) {
        MotionPipeline::reset(self);
    }

    fn set_hold(&mut self, hold: bool) {
        MotionPipeline::set_hold(self, hold);
    }

    fn hold(&self) -> bool {
        MotionPipeline::hold(self)
    }

    fn params(&self) -> &WashoutParams {
        MotionPipeline::params(self)
    }

    fn set_params(&mut self, params: WashoutParams) -> Result<(), ParamsError> {
        MotionPipeline::set_params(self, params)
    }

    fn rate_hz(&self) -> f64 {
        MotionPipeline::rate_hz(self)
    }

    fn geometry(&self) -> &Geometry {
        MotionPipeline::geometry(self)
    }

    fn leg_envelope(&self) -> LegEnvelope {
        self.feasibility_limits().legs
    }

    fn set_leg_envelope(&mut self, legs: LegEnvelope) {
        let mut limits = *self.feasibility_limits();
        limits.legs = legs;
        self.set_feasibility_limits(limits);
    }
}

impl CueOutput for PipelineOutput {
    #[inline]
    fn pose(&self) -> &Pose {
        &self.pose
    }

    /// The candidate's lengths when the feasibility stage passed it (eq. A1 of the pose);
    /// none when the stage replaced it (flag `feasibility`): its pose and lengths may then
    /// agree only to the inverse transform's tolerance (legs set one by one, the pose solved
    /// from them).
    #[inline]
    fn lengths_m(&self) -> Option<&[f64; 6]> {
        (!self.flags.feasibility).then_some(&self.lengths_m)
    }

    #[inline]
    fn felt(&self) -> &FeltCue {
        &self.felt
    }

    #[inline]
    fn flags(&self) -> CueFlags {
        let f = &self.flags;
        CueFlags {
            limited: f.limited(),
            input_rejected: f.input_rejected,
            input_saturated: f.input_saturated,
            hold: f.hold,
            hold_settled: f.trim_converged,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::centroid::CentroidOffsets;
    use crate::kinematics;
    use crate::monitor::PoseMonitor;
    use crate::G;

    fn langley() -> LangleyWashout {
        MotionPipeline::new(
            Geometry::langley_default(),
            WashoutParams::table_v(),
            CentroidOffsets::default(),
            500.0,
        )
        .unwrap()
    }

    /// Level flight at neutral, a sustained surge carried by pitch tilt, reset back to
    /// neutral: through the trait only.
    fn level_surge_reset<C: Cueing>(c: &mut C) {
        for _ in 0..500 {
            let out = c.step(&AircraftState::level());
            assert!(out.pose().to_array().iter().all(|v| v.abs() < 1e-9));
            assert!((out.felt().specific_force_mps2[2] + G).abs() < 1e-9);
        }
        let mut s = AircraftState::level();
        s.specific_force_mps2.x = 0.15 * G;
        for _ in 0..5000 {
            c.step(&s);
        }
        let th = c.step(&s).pose().theta;
        assert!(th > 0.05, "{th}");
        c.reset();
        assert!(c.step(&AircraftState::level()).pose().theta.abs() < 1e-9);
    }

    #[test]
    fn level_flight_stays_at_neutral_and_a_surge_tilts_the_cab() {
        level_surge_reset(&mut langley());
    }

    #[test]
    fn lengths_are_the_poses_and_the_felt_cue_is_the_poses_differenced() {
        let mut c = langley();
        let g = c.geometry().clone();
        let mut monitor = PoseMonitor::new(1.0 / c.rate_hz(), Pose::NEUTRAL);
        // Prime the monitor's history with the neutral poses the pipeline starts from.
        monitor.record(&Pose::NEUTRAL);
        monitor.record(&Pose::NEUTRAL);
        let (mut worst_force, mut worst_rate, mut limited, mut replaced) = (0.0f64, 0.0f64, 0, 0);
        for k in 0..10_000 {
            // Surge, sway and heave doublets strong enough to bring the limits in.
            let t = k as f64 / 500.0;
            let mut s = AircraftState::level();
            let sq = |p: f64| if (t / p).fract() < 0.5 { 1.0 } else { -1.0 };
            s.specific_force_mps2.x = 1.5 * sq(8.0);
            s.specific_force_mps2.y = 1.0 * sq(6.0);
            s.specific_force_mps2.z = -G + 1.0 * sq(5.0);
            s.rates_radps.z = 0.2 * sq(10.0);
            let out = c.step(&s);
            limited += usize::from(out.flags().limited);
            match out.lengths_m() {
                Some(l) => assert_eq!(*l, kinematics::lengths(&g, out.pose()), "step {k}"),
                None => {
                    replaced += 1;
                    assert!(out.flags.feasibility);
                    let want = kinematics::lengths(&g, out.pose());
                    for (l, w) in out.lengths_m.iter().zip(want) {
                        assert!((l - w).abs() < 1e-8, "{l} {w}");
                    }
                }
            }
            let want = monitor.step(out.pose());
            for i in 0..3 {
                let f = out.felt().specific_force_mps2[i] - want.specific_force_mps2[i];
                let w = out.felt().rates_radps[i] - want.rates_radps[i];
                worst_force = worst_force.max(f.abs());
                worst_rate = worst_rate.max(w.abs());
            }
        }
        assert!(limited > 0, "the limits never acted");
        assert!(replaced > 100 && replaced < 9000, "{replaced} of {limited}");
        assert!(worst_force < 1e-9, "{worst_force}");
        assert!(worst_rate < 1e-12, "{worst_rate}");
    }

    #[test]
    fn refused_parameters_change_nothing_and_the_envelope_is_kept() {
        let mut c = langley();
        let before = *Cueing::params(&c);
        let mut bad = before;
        bad.low_pass_x.xi = f64::NAN;
        assert!(Cueing::set_params(&mut c, bad).is_err());
        assert_eq!(*Cueing::params(&c), before);
        let mut good = before;
        good.limit_factor = [2.0, 2.0, 3.0];
        Cueing::set_params(&mut c, good).unwrap();
        assert_eq!(Cueing::params(&c).limit_factor, [2.0, 2.0, 3.0]);

        let mut legs = c.leg_envelope();
        legs.velocity_limit_mps = 0.3;
        legs.dt_s = 1.0; // the algorithm's own step is kept
        c.set_leg_envelope(legs);
        let got = c.leg_envelope();
        assert_eq!(got.velocity_limit_mps, 0.3);
        assert_eq!(got.dt_s, 1.0 / 500.0);
        Cueing::set_hold(&mut c, true);
        assert!(Cueing::hold(&c));
        assert!(c.step(&AircraftState::level()).flags().hold);
    }
}

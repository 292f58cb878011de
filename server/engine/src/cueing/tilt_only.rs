//! A second cueing algorithm, for the tests only: the proof that one new module is all a
//! second algorithm needs. Pure tilt coordination — the cab pitches and rolls until gravity
//! gives the aircraft's sustained specific force (`f_x = g sin θ`, `f_y = −g sin φ cos θ`),
//! scaled by a gain, no translation, no yaw — each angle through a critically damped
//! second-order filter (so the legs' velocity and acceleration stay small) and held inside
//! `±max_tilt`. The real engine (supervisor, fade, limiter, monitoring, set-params) flies it
//! through engage, a flight and park.

use motiond_core::cueing::{CueFlags, CueOutput, Cueing};
use motiond_core::kinematics;
use motiond_core::limits::LegEnvelope;
use motiond_core::monitor::{FeltCue, PoseMonitor};
use motiond_core::{AircraftState, Geometry, Pose, G};

/// The parameters of [`TiltOnly`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TiltParams {
    /// Fraction of the sustained specific force given by tilt, `0..=1`.
    pub gain: f64,
    /// Largest pitch and roll angle, rad (> 0).
    pub max_tilt_rad: f64,
    /// Natural frequency of the angle filters, rad/s (> 0, at most `0.5·rate`).
    pub omega_radps: f64,
}

/// Why [`TiltParams`] were refused.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum TiltError {
    #[error("gain must lie in [0, 1], is {0}")]
    Gain(f64),
    #[error("{0} must be finite and positive")]
    NotPositive(&'static str),
    #[error("omega_radps · h must be at most 0.5 (omega {omega} rad/s at {rate_hz} Hz)")]
    TooFast { omega: f64, rate_hz: f64 },
}

impl TiltParams {
    fn validate_for_rate(&self, rate_hz: f64) -> Result<(), TiltError> {
        if !(0.0..=1.0).contains(&self.gain) {
            return Err(TiltError::Gain(self.gain));
        }
        for (name, v) in [
            ("max_tilt_rad", self.max_tilt_rad),
            ("omega_radps", self.omega_radps),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(TiltError::NotPositive(name));
            }
        }
        if self.omega_radps / rate_hz > 0.5 {
            return Err(TiltError::TooFast {
                omega: self.omega_radps,
                rate_hz,
            });
        }
        Ok(())
    }
}

/// One step of [`TiltOnly`].
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct TiltOutput {
    pub pose: Pose,
    pub lengths_m: [f64; 6],
    pub felt: FeltCue,
    pub flags: CueFlags,
    /// Diagnostics: the tilt targets `[θ*, φ*]`, rad.
    pub target_rad: [f64; 2],
}

impl CueOutput for TiltOutput {
    fn pose(&self) -> &Pose {
        &self.pose
    }
    fn lengths_m(&self) -> Option<&[f64; 6]> {
        Some(&self.lengths_m)
    }
    fn felt(&self) -> &FeltCue {
        &self.felt
    }
    fn flags(&self) -> CueFlags {
        self.flags
    }
}

/// Pure tilt coordination (see the module).
#[derive(Debug, Clone)]
pub struct TiltOnly {
    geometry: Geometry,
    rate_hz: f64,
    params: TiltParams,
    legs: LegEnvelope,
    hold: bool,
    /// `[θ, φ]` and their rates.
    angles: [f64; 2],
    rates: [f64; 2],
    monitor: PoseMonitor,
    last_input: AircraftState,
}

impl TiltOnly {
    /// At rest at neutral; the leg envelope is the whole stroke until the engine sets its own.
    pub fn new(
        geometry: Geometry,
        params: TiltParams,
        rate_hz: f64,
    ) -> Result<TiltOnly, TiltError> {
        params.validate_for_rate(rate_hz)?;
        let legs = LegEnvelope {
            lo_m: geometry.l_min(),
            hi_m: geometry.l_max(),
            velocity_limit_mps: 0.61,
            accel_limit_mps2: 0.6 * G,
            dt_s: 1.0 / rate_hz,
        };
        let mut t = TiltOnly {
            geometry,
            rate_hz,
            params,
            legs,
            hold: false,
            angles: [0.0; 2],
            rates: [0.0; 2],
            monitor: PoseMonitor::new(1.0 / rate_hz, Pose::NEUTRAL),
            last_input: AircraftState::level(),
        };
        t.reset();
        Ok(t)
    }
}

impl Cueing for TiltOnly {
    type Params = TiltParams;
    type ParamsError = TiltError;
    type Output = TiltOutput;

    fn step(&mut self, input: &AircraftState) -> TiltOutput {
        let mut flags = CueFlags {
            hold: self.hold,
            hold_settled: self.hold,
            ..CueFlags::default()
        };
        if input.is_finite() {
            self.last_input = *input;
        } else {
            flags.input_rejected = true;
        }
        let f = self.last_input.specific_force_mps2;
        let p = self.params;
        let tilt = |ratio: f64| p.gain * (ratio / G).clamp(-1.0, 1.0).asin();
        let wanted = [tilt(f.x), -tilt(f.y)];
        let target = wanted.map(|a| a.clamp(-p.max_tilt_rad, p.max_tilt_rad));
        flags.limited = target != wanted;
        let (h, w) = (1.0 / self.rate_hz, p.omega_radps);
        let angles = self.angles;
        if !self.hold {
            for ((angle, rate), goal) in self.angles.iter_mut().zip(&mut self.rates).zip(target) {
                // Critically damped: a = ω² (target − θ) − 2ω θ̇; semi-implicit Euler.
                let a = w * w * (goal - *angle) - 2.0 * w * *rate;
                *rate += a * h;
                *angle += *rate * h;
            }
        }
        let mut pose = Pose {
            theta: self.angles[0],
            phi: self.angles[1],
            ..Pose::NEUTRAL
        };
        let mut lengths_m = kinematics::lengths(&self.geometry, &pose);
        if !lengths_m
            .iter()
            .all(|l| (self.legs.lo_m..=self.legs.hi_m).contains(l))
        {
            // Outside the stroke: stay where it was.
            (self.angles, self.rates) = (angles, [0.0; 2]);
            pose.theta = angles[0];
            pose.phi = angles[1];
            lengths_m = kinematics::lengths(&self.geometry, &pose);
            flags.limited = true;
        }
        TiltOutput {
            pose,
            lengths_m,
            felt: self.monitor.step(&pose),
            flags,
            target_rad: target,
        }
    }

    fn reset(&mut self) {
        self.angles = [0.0; 2];
        self.rates = [0.0; 2];
        self.last_input = AircraftState::level();
        // The felt cue differences against neutral before the first step (the contract).
        self.monitor.reset(Pose::NEUTRAL);
        self.monitor.record(&Pose::NEUTRAL);
        self.monitor.record(&Pose::NEUTRAL);
    }

    fn set_hold(&mut self, hold: bool) {
        self.hold = hold;
    }

    fn hold(&self) -> bool {
        self.hold
    }

    fn params(&self) -> &TiltParams {
        &self.params
    }

    fn set_params(&mut self, params: TiltParams) -> Result<(), TiltError> {
        params.validate_for_rate(self.rate_hz)?;
        self.params = params;
        Ok(())
    }

    fn rate_hz(&self) -> f64 {
        self.rate_hz
    }

    fn geometry(&self) -> &Geometry {
        &self.geometry
    }

    fn leg_envelope(&self) -> LegEnvelope {
        self.legs
    }

    fn set_leg_envelope(&mut self, mut legs: LegEnvelope) {
        legs.dt_s = 1.0 / self.rate_hz;
        self.legs = legs;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::tests::{test_params, Rig};
    use crate::messages::{ControlMsg, ControlRequest, LoopSummary};
    use crate::{AckError, Command, Engine, EngineError, State};

    const PARAMS: TiltParams = TiltParams {
        gain: 1.0,
        max_tilt_rad: 0.2,
        omega_radps: 2.0,
    };

    fn engine() -> Engine<TiltOnly> {
        let params = test_params();
        let tilt = TiltOnly::new(params.geometry.clone(), PARAMS, params.rate_hz).unwrap();
        Engine::with_cueing(params, tilt).unwrap()
    }

    #[test]
    fn the_engine_refuses_an_algorithm_at_another_rate() {
        let params = test_params();
        let tilt = TiltOnly::new(params.geometry.clone(), PARAMS, 250.0).unwrap();
        assert!(matches!(
            Engine::with_cueing(params, tilt),
            Err(EngineError::CueingMismatch("rate"))
        ));
    }

    #[test]
    fn the_real_engine_engages_flies_a_second_algorithm_and_parks() {
        let mut rig = Rig::with_engine(engine());
        let limit = rig.engine.limiter().params().velocity_limit_mps;
        assert_eq!(rig.engine.cueing().leg_envelope().velocity_limit_mps, limit);
        rig.run(10);
        rig.command(Command::Engage).unwrap();
        rig.run(700);
        assert_eq!(rig.engine.supervisor().state(), State::Engaged);
        // A sustained 0.1 g surge: the cab pitches to asin(0.1) and the pilot feels 0.1 g.
        let mut surge = AircraftState::level();
        surge.specific_force_mps2.x = 0.1 * G;
        rig.host = Some(surge);
        rig.run(5000);
        let snap = rig.engine.snapshot(LoopSummary::default(), 0, 0, 0);
        assert!(
            (snap.pose_cmd.theta - 0.1f64.asin()).abs() < 1e-6,
            "{snap:?}"
        );
        assert!(snap.pose_cmd.x.abs() < 1e-12 && snap.pose_cmd.phi.abs() < 1e-12);
        assert!((snap.felt_mps2[0] - 0.1 * G).abs() < 1e-6, "{snap:?}");
        assert!((snap.felt_mps2[2] + G * 0.1f64.asin().cos()).abs() < 1e-6);
        assert_eq!(snap.params, PARAMS);
        // A sideslip beyond the tilt limit is held at it.
        let mut side = surge;
        side.specific_force_mps2.y = 0.5 * G;
        rig.host = Some(side);
        rig.run(5000);
        let phi = rig
            .engine
            .snapshot(LoopSummary::default(), 0, 0, 0)
            .pose_cmd
            .phi;
        assert!((phi + 0.2).abs() < 1e-6, "{phi}");

        // set-params: the algorithm's own, in hold only, nothing changes on an error.
        let set = |rig: &mut Rig<TiltOnly>, p: TiltParams| {
            rig.engine
                .handle(ControlMsg {
                    id: 9,
                    request: ControlRequest::SetParams(p),
                })
                .result
        };
        assert_eq!(
            set(&mut rig, PARAMS),
            Err(AckError::ParamsNotNow(State::Engaged))
        );
        rig.command(Command::Hold).unwrap();
        rig.run(10);
        let bad = TiltParams {
            omega_radps: 1000.0,
            ..PARAMS
        };
        assert_eq!(set(&mut rig, bad), Err(AckError::BadParams));
        assert_eq!(*rig.engine.cueing().params(), PARAMS);
        let softer = TiltParams {
            gain: 0.5,
            ..PARAMS
        };
        assert_eq!(set(&mut rig, softer), Ok(()));
        assert_eq!(rig.engine.cueing().params().gain, 0.5);
        rig.run(600);
        rig.command(Command::Resume).unwrap();
        rig.run(5000);
        let theta = rig
            .engine
            .snapshot(LoopSummary::default(), 0, 0, 0)
            .pose_cmd
            .theta;
        assert!((theta - 0.5 * 0.1f64.asin()).abs() < 1e-6, "{theta}");

        rig.command(Command::Park).unwrap();
        rig.run(1500);
        assert_eq!(rig.engine.supervisor().state(), State::Parked);
        assert!(rig.engine.settled());
        rig.assert_limits();
    }
}

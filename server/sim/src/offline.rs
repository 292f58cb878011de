//! The engine in simulated time: the daemon's [`Engine`] (supervisor and limiter included),
//! ticked on its fixed grid by a caller instead of the real-time thread, with a base that
//! answers each command — the servo model ([`ServoBase`], the in-process demo) or an ideal
//! one that measures exactly what was commanded ([`IdealBase`], `motiond replay`). The
//! sources and sinks change; the engine does not, so an offline run computes the numbers a
//! live flight would.
//!
//! Simulated time: tick `k` happens at `k · period` ns; a host sample given to a tick arrives
//! at that tick (the caller holds a flight's samples between frames), stamped with the
//! simulated time as the host's clock; the base's answer to a command arrives just before
//! the next tick (a driver faster than the engine).

use motiond_core::cueing::{Cueing, Selected};
use motiond_core::servo::{ServoError, ServoParams};
use motiond_core::{AircraftState, Geometry};
use motiond_engine::{
    AckError, Command, ControlMsg, ControlRequest, DriverCommand, Engine, FeedbackInput, HostInput,
    TickInput, TickOutput, TickProbe,
};
use motiond_protocol::driver::CommandPacket;

use crate::SimBase;

/// A base answering the engine's commands.
pub trait SimulatedBase {
    /// Follow `cmd` for one engine tick of `dt_s`; the measured lengths and fault bits, or
    /// `None` when no feedback comes back this tick.
    fn follow(&mut self, cmd: &DriverCommand, dt_s: f64) -> Option<([f64; 6], u32)>;
}

/// A base that is exactly where it was commanded.
#[derive(Debug, Clone, Copy, Default)]
pub struct IdealBase;

impl SimulatedBase for IdealBase {
    fn follow(&mut self, cmd: &DriverCommand, _dt_s: f64) -> Option<([f64; 6], u32)> {
        Some((cmd.lengths_m, 0))
    }
}

/// The simulated base ([`SimBase`], the servo model with fault injection), ticked
/// `substeps` times per engine tick.
#[derive(Debug, Clone)]
pub struct ServoBase {
    base: SimBase,
    substeps: usize,
}

impl ServoBase {
    /// A base of `geometry` at rest at `rest` (the engine's park lengths, so that the engine
    /// finds it parked), its servo model ticked `substeps` (≥ 1) times per engine tick at
    /// `rate_hz`.
    pub fn new(
        geometry: &Geometry,
        servo: &ServoParams,
        rate_hz: f64,
        substeps: usize,
        rest: [f64; 6],
    ) -> Result<ServoBase, ServoError> {
        let substeps = substeps.max(1);
        Ok(ServoBase {
            base: SimBase::resting_at(geometry, servo, rate_hz * substeps as f64, rest)?,
            substeps,
        })
    }
}

impl SimulatedBase for ServoBase {
    fn follow(&mut self, cmd: &DriverCommand, dt_s: f64) -> Option<([f64; 6], u32)> {
        self.base.command(&CommandPacket {
            sequence: cmd.tick as u32,
            timestamp_us: (cmd.tick as f64 * dt_s * 1e6) as u64,
            state: cmd.state.code(),
            lengths_m: cmd.lengths_m,
            velocities_mps: [0.0; 6],
        });
        let mut feedback = None;
        for _ in 0..self.substeps {
            feedback = self.base.tick().feedback;
        }
        feedback.map(|f| (f.lengths_m, f.faults))
    }
}

/// The engine (over any cueing algorithm `C`, the Langley washout by default) and a base,
/// ticked in simulated time.
#[derive(Clone)]
pub struct Rig<B: SimulatedBase, C = Selected> {
    engine: Engine<C>,
    base: B,
    tick: u64,
    period_ns: u64,
    feedback: Option<FeedbackInput>,
    feedback_count: u64,
    host_count: u64,
    requests: u64,
}

/// The clock of tick 0, ns (ages are differences; any origin would do).
const EPOCH_NS: u64 = 1_000_000_000;
/// [`Rig::new`] gives the engine at most this many ticks to be seeded.
pub const MAX_SEED_TICKS: u64 = 1000;

impl<B: SimulatedBase, C: Cueing> Rig<B, C> {
    /// The engine and the base, ticked (without host samples) until the base's feedback has
    /// seeded the engine and the commands have come to rest (a few ticks; at most
    /// [`MAX_SEED_TICKS`]), as the daemon does before it sends its first command. The base
    /// answers every command the engine computes, sent or not (unsent ones are the engine's
    /// hold of its initial lengths, where a base built at the park lengths rests).
    pub fn new(engine: Engine<C>, base: B) -> Rig<B, C> {
        let period_ns = (1e9 / engine.params().rate_hz).round().max(1.0) as u64;
        let mut rig = Rig {
            engine,
            base,
            tick: 0,
            period_ns,
            feedback: None,
            feedback_count: 0,
            host_count: 0,
            requests: 0,
        };
        let park = DriverCommand {
            tick: 0,
            lengths_m: rig.engine.limiter().positions(),
            state: rig.engine.supervisor().state(),
        };
        rig.answer(&park, EPOCH_NS);
        while !rig.engine.is_commanding() && rig.tick < MAX_SEED_TICKS {
            rig.tick(None);
        }
        rig
    }

    /// The engine.
    pub fn engine(&self) -> &Engine<C> {
        &self.engine
    }

    /// The base.
    pub fn base(&self) -> &B {
        &self.base
    }

    /// The next tick's index.
    pub fn tick_index(&self) -> u64 {
        self.tick
    }

    /// Simulated seconds since tick 0.
    pub fn time_s(&self) -> f64 {
        self.tick as f64 / self.engine.params().rate_hz
    }

    /// A state-machine command, handled before the next tick (as the control queue is).
    pub fn command(&mut self, cmd: Command) -> Result<(), AckError> {
        self.requests += 1;
        self.engine
            .handle(ControlMsg {
                id: self.requests,
                request: ControlRequest::Command(cmd),
            })
            .result
    }

    /// New cueing parameters (the daemon's `set-params`: parked or in hold only), handled
    /// before the next tick.
    pub fn set_params(&mut self, params: C::Params) -> Result<(), AckError> {
        self.requests += 1;
        self.engine
            .handle(ControlMsg {
                id: self.requests,
                request: ControlRequest::SetParams(params),
            })
            .result
    }

    /// One tick with `host` as the newest host sample (arrived now), or none.
    pub fn tick(&mut self, host: Option<&AircraftState>) -> TickOutput {
        self.tick_probed(host, &mut ())
    }

    /// [`Rig::tick`], showing `probe` what happens inside the engine.
    pub fn tick_probed<P: TickProbe<C::Output>>(
        &mut self,
        host: Option<&AircraftState>,
        probe: &mut P,
    ) -> TickOutput {
        let now_ns = EPOCH_NS + self.tick * self.period_ns;
        if host.is_some() {
            self.host_count += 1;
        }
        let host = host.map(|state| HostInput {
            state: *state,
            hold_request: false,
            arrival_ns: now_ns,
            count: self.host_count,
            // The host's clock runs with the simulated time (a steady input is flight,
            // not a paused host: `motiond_engine::host_events`).
            host_time_s: Some(self.time_s()),
            sequence: None,
        });
        let out = self.engine.tick_probed(
            &TickInput {
                tick: self.tick,
                now_ns,
                host,
                feedback: self.feedback,
                overrun_streak: 0,
            },
            probe,
        );
        self.answer(&out.command, now_ns + self.period_ns);
        self.tick += 1;
        out
    }

    fn answer(&mut self, cmd: &DriverCommand, arrival_ns: u64) {
        let dt_s = self.period_ns as f64 / 1e9;
        if let Some((lengths_m, fault_bits)) = self.base.follow(cmd, dt_s) {
            self.feedback_count += 1;
            self.feedback = Some(FeedbackInput {
                lengths_m,
                fault_bits,
                arrival_ns,
                count: self.feedback_count,
            });
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use motiond_engine::{EngineParams, State};

    #[test]
    fn the_real_engine_engages_flies_and_parks_inside_the_limiter() {
        let params = EngineParams::example();
        let geometry = params.geometry.clone();
        let engine = Engine::new(params).unwrap();
        let park = motiond_core::kinematics::lengths(&geometry, &params_park());
        let base = ServoBase::new(&geometry, &ServoParams::default(), 500.0, 2, park).unwrap();
        let mut rig = Rig::new(engine, base);
        assert_eq!(rig.engine().supervisor().state(), State::Parked);
        let t0 = rig.time_s();
        assert!(t0 > 0.0 && t0 < 0.05, "seeded after {t0} s");
        rig.tick(None);
        rig.command(Command::Engage).unwrap();
        let level = AircraftState::level();
        for _ in 0..700 {
            rig.tick(Some(&level));
        }
        assert_eq!(rig.engine().supervisor().state(), State::Engaged);
        let mut surge = level;
        surge.specific_force_mps2.x = 3.0;
        let lim = *rig.engine().limiter().params();
        let mut last = rig.engine().limiter().positions();
        for _ in 0..1500 {
            let out = rig.tick(Some(&surge));
            for (l, p) in out.command.lengths_m.iter().zip(last.iter()) {
                assert!(*l >= lim.lo_m - 1e-9 && *l <= lim.hi_m + 1e-9, "{l}");
                assert!((l - p).abs() / lim.dt_s <= lim.velocity_limit_mps + 1e-6);
            }
            last = out.command.lengths_m;
        }
        assert_eq!(rig.engine().supervisor().fault(), None);
        rig.command(Command::Park).unwrap();
        // Legs at the top of their stroke come down at the velocity limit: ≈ 2.5 s.
        for _ in 0..3000 {
            rig.tick(None);
        }
        assert_eq!(rig.engine().supervisor().state(), State::Parked);
        assert!(rig.engine().settled());
        assert!((rig.time_s() - t0 - 5201.0 / 500.0).abs() < 1e-12);
    }

    fn params_park() -> motiond_core::Pose {
        EngineParams::example().park_pose()
    }
}

//! One engine tick, without a thread or a clock: control requests, host-loss watchdog and
//! cue fade, washout, supervisor (state machine and fault checks), inverse transform of the
//! feedback, the command limiter. The real-time thread (`motiond_rt`) calls [`Engine::tick`]
//! on the fixed time grid; replay, the in-process demo, tests and `motiond bench` call it in
//! simulated time.
//!
//! Order within a tick (each tick uses the fixed step `1/rate`), one method per phase:
//! 1. `Engine::monitor`: the newest feedback (range, finiteness, warm-started inverse
//!    transform);
//! 2. `Engine::check`: fault checks against the *previous* command (what the driver is
//!    following);
//! 3. `Engine::cue`: washout of the newest host sample (held between frames), faded by the
//!    host-loss watchdog;
//! 4. `Engine::command`: the supervisor's target pose → six lengths (eq. A1) → the limiter
//!    → the command;
//! 5. `Engine::feel`: the pose of the command sent and the cue it gives the pilot.
//!
//! The washout is any [`Cueing`] algorithm (`Engine<C>`, static dispatch: the tick is
//! monomorphised, nothing is boxed); [`Engine::new`] builds the one the settings select
//! (`[cueing] algorithm`, [`crate::cueing`]), [`Engine::with_cueing`] any other.
//!
//! Lengths and felt cue once per tick: when the target is the washout's pose, its lengths
//! are the washout's; when the limiter passes the target's lengths, the commanded pose is
//! the target, and its felt cue is the washout's when the commanded poses of this and the
//! two ticks before were the washout's (otherwise the cue of the target, differenced). Only
//! a command the limiter changed is solved back to a pose (Newton–Raphson).

use motiond_core::cueing::{CueOutput, Cueing, Selected};
use motiond_core::kinematics::{self, InverseTracker, NewtonOptions};
use motiond_core::limits::standard::Range;
use motiond_core::monitor::{FeltCue, PoseMonitor};
use motiond_core::washout::feasibility::{Feasibility, FeasibilityLimits};
use motiond_core::{AircraftState, Geometry, Pose, G};

use crate::coast::Coast;
use crate::following::FollowingBound;
use crate::host_events::{Gate, HostEventParams, HostEvents};
use crate::intensity::{scale_about_level, Intensity, BLEND_S};
use crate::limiter_activity::{LimiterActivity, LimiterCounts, RECOVERY_WINDOW_S, STALL_PERIODS};
use crate::messages::{
    Ack, AckError, ControlMsg, ControlRequest, DriverCommand, FeedbackInput, HostInput,
    LoopSummary, RecordRow, Snapshot, ACK_RING,
};
pub use crate::params::{park_pose_at, EngineError, EngineParams, MEASURED_TOLERANCE_M};
use crate::seed::FeedbackSeed;
use crate::supervisor::{
    min_jerk, min_jerk_duration_s, PARK_COAST_MAX_WAY, PARK_COAST_S, PARK_TOLERANCE_M,
};
use crate::{
    Command, CueFade, FaultCause, Health, Limiter, LimiterParams, NonFiniteSource, Rejection,
    State, Supervisor,
};

/// The result of one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickOutput {
    /// The command to send.
    pub command: DriverCommand,
    /// Whether to send it: false until the driver's feedback has seeded the engine (and
    /// again after feedback was lost at rest), issue 14 item 1.
    pub send: bool,
    /// Arrival time of a host sample used for the first time this tick (for the latency).
    pub new_host_arrival_ns: Option<u64>,
    /// The row to record.
    pub row: RecordRow,
}

/// The inputs of one tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TickInput {
    /// Tick index on the fixed grid.
    pub tick: u64,
    /// The clock at this wake-up, ns (ages are measured against it).
    pub now_ns: u64,
    pub host: Option<HostInput>,
    pub feedback: Option<FeedbackInput>,
    /// Consecutive overrun wake-ups so far.
    pub overrun_streak: u64,
}

/// What an offline run may watch inside a tick: the whole output `O` of the cueing
/// algorithm ([`Cueing::Output`], its diagnostics included) of the ticks that ran it
/// (`motiond replay` writes its rows from the Langley washout's). The daemon watches nothing
/// (`()`), and the call compiles away.
pub trait TickProbe<O> {
    /// The washout ran this tick and gave `out`.
    fn washout(&mut self, out: &O);
}

impl<O> TickProbe<O> for () {
    #[inline]
    fn washout(&mut self, _out: &O) {}
}

impl<O, F: FnMut(&O)> TickProbe<O> for F {
    #[inline]
    fn washout(&mut self, out: &O) {
        self(out)
    }
}

/// A limited command within this of its target on every leg (m) is the target's: the
/// limiter's arithmetic (`l + Δl/dt·dt`) rounds, it does not limit. At 500 Hz a pose this far
/// off would change the differenced felt cue by less than 1e-6 m/s².
pub const PASSED_TOLERANCE_M: f64 = 1e-13;

/// Largest length residual (m) at which the pose of the last command is taken as the
/// measured pose of feedback that echoes that command bitwise: 1000 times below the
/// measured-pose solve's tolerance (`measured_tracker`).
const ECHO_RESIDUAL_M: f64 = 1e-10;

/// Ticks between the measured-pose solves of feedback that echoes the command (see
/// `Engine::echoed_command`): the solver's own reuse bound for a Jacobian factorization.
const ECHO_SOLVE_EVERY: u64 = 64;

/// The part of the washout's output of this tick that phases 4 and 5 reuse.
#[derive(Debug, Clone, Copy)]
struct CueSample {
    pose: Pose,
    lengths_m: Option<[f64; 6]>,
    felt: FeltCue,
}

/// What phase 1 found in the feedback, for the fault checks of phase 2.
#[derive(Debug, Clone, Copy)]
struct Monitored {
    age_ticks: Option<u64>,
    measured: Option<[f64; 6]>,
    new: bool,
    non_finite: Option<NonFiniteSource>,
}

/// The engine's per-tick state, over the cueing algorithm `C` (the configuration's choice,
/// [`Selected`], unless built with [`Engine::with_cueing`]).
#[derive(Clone)]
pub struct Engine<C = Selected> {
    params: EngineParams,
    dt_ns: u64,
    cueing: C,
    /// The washout's output of this tick, if it ran.
    cue_sample: Option<CueSample>,
    /// Consecutive ticks whose commanded pose was the washout's own (reset with it).
    cue_run: u8,
    /// The cueing has stepped since its last reset (it is not at rest).
    cueing_stepped: bool,
    supervisor: Supervisor,
    limiter: Limiter,
    fade: CueFade,
    /// The fade-in in progress acts on the washout's input (a fade-in from a washout at rest
    /// outside the hold mode), not on its pose: see [`Engine::washout`].
    fade_on_input: bool,
    /// The fade-out in progress: the last targets coasting into the ramp to neutral, and the
    /// fade's ramp variable when it started (the gain runs down from there).
    fade_out: Option<(Coast, f64)>,
    /// The feasibility stage on the fade-out's targets while its coast decays (`None`
    /// otherwise), as the park's.
    fade_stage: Option<Feasibility>,
    fade_ticks: u64,
    last_host_count: u64,
    last_feedback_count: u64,
    pose_meas: Option<Pose>,
    lengths_meas: Option<[f64; 6]>,
    inverse_failed: bool,
    overrun_streak: u64,
    driver_fault_bits: u32,
    /// The target pose of the last tick (after any feasibility stage of the engine's), and
    /// its six lengths (computed once).
    pose_cmd: Pose,
    /// The target pose of the tick before: with `pose_cmd`, the motion a fade-out coasts on.
    pose_cmd_before: Pose,
    lengths_target: [f64; 6],
    /// The command sent (after the limiter).
    lengths_cmd: [f64; 6],
    /// The cue felt from the commanded pose, in every state (see `PoseMonitor`).
    felt_monitor: PoseMonitor,
    /// Inverse transform of the measured lengths, warm-started tick to tick.
    meas_tracker: InverseTracker,
    /// Inverse transform of the commanded (limited) lengths, for the felt cue and status.
    cmd_tracker: InverseTracker,
    felt: FeltCue,
    /// The pose of the command actually sent (after the limiter), for status and record.
    pose_sent: Pose,
    /// The six lengths of `pose_sent` when they are known without solving: the target's
    /// (eq. A1, computed once by the cueing or by `Engine::command`) when the limiter
    /// passed it; `None` after a limited command, whose pose is solved back.
    lengths_sent: Option<[f64; 6]>,
    input: Option<AircraftState>,
    cue_pose: Pose,
    params_blend: Option<ParamsBlend>,
    host_live: bool,
    host_age_ms: Option<f64>,
    feedback_age_ms: Option<f64>,
    limited_ticks: u64,
    /// The limiter's counts, ordinary and after a start or a stall (issue 12 item 1).
    limiter_activity: LimiterActivity,
    /// This tick is the first or follows a stall.
    start_or_stall: bool,
    /// Paused host, reset/teleport, replay restart (issue 12 item 4).
    host_events: HostEvents,
    /// The master intensity on the cue input.
    intensity: Intensity,
    acks: [Option<Ack>; ACK_RING],
    acks_next: usize,
    last_tick: u64,
    /// The wake-up time of the previous tick (none before the first).
    last_now_ns: Option<u64>,
    /// The seed of the limiter from the driver's feedback (issue 14 item 1).
    seed: FeedbackSeed,
    /// Commands are sent (the limiter was seeded and feedback has not been lost at rest).
    live: bool,
    /// A seeded base is being brought to rest where it is.
    stopping: bool,
    /// The velocity-aware following-error thresholds (issue 14 item 14).
    following: FollowingBound,
    park_lengths: [f64; 6],
    /// The feasibility stage on the targets of an operator's park that coasts out of the cue
    /// (while parking; `None` otherwise): the coast works in pose space, and a leg riding its
    /// stroke end when the park starts would coast on past it into the limiter.
    park_stage: Option<Feasibility>,
    /// The tick the stage is dropped at (the coast has decayed by then: three of its time
    /// constants after the park).
    park_stage_until: u64,
}

/// A cross-fade from the old washout's pose to the new one after set-params in hold.
#[derive(Debug, Clone, Copy)]
struct ParamsBlend {
    offset: Option<Pose>,
    start_tick: u64,
}

impl Engine<Selected> {
    /// An engine at rest on the park pose, running the cueing algorithm of `params.cueing`
    /// (the Langley washout of `params.washout` by default, see [`crate::cueing`]).
    pub fn new(params: EngineParams) -> Result<Engine, EngineError> {
        let cueing = crate::cueing::from_params(&params)?;
        Engine::with_cueing(params, cueing)
    }
}

impl<C: Cueing> Engine<C> {
    /// An engine at rest on the park pose, running `cueing` (at rest too). Fails if the
    /// limiter's settings are not usable, or if `cueing` runs at another rate or for another
    /// base than `params`.
    pub fn with_cueing(params: EngineParams, mut cueing: C) -> Result<Engine<C>, EngineError> {
        let lim = check_cueing(&params, &cueing)?;
        cueing.reset();
        // The washout holds the limiter's own envelope (the Langley washout in its
        // feasibility stage), so on the same step the limiter below has nothing left to
        // change.
        cueing.set_leg_envelope(lim);
        let sup = params.supervisor();
        let park = sup.park_pose;
        let park_lengths = kinematics::lengths(&params.geometry, &park);
        let fade_ticks = params.fade_ticks();
        Ok(Engine {
            dt_ns: (1e9 / params.rate_hz) as u64,
            cueing,
            cue_sample: None,
            cue_run: 0,
            cueing_stepped: false,
            supervisor: Supervisor::new(sup),
            limiter: Limiter::new(lim, park_lengths),
            fade: CueFade::new(fade_ticks),
            fade_on_input: false,
            fade_out: None,
            fade_stage: None,
            fade_ticks,
            last_host_count: 0,
            last_feedback_count: 0,
            pose_meas: None,
            lengths_meas: None,
            inverse_failed: false,
            overrun_streak: 0,
            driver_fault_bits: 0,
            pose_cmd: park,
            pose_cmd_before: park,
            lengths_target: park_lengths,
            lengths_cmd: park_lengths,
            felt_monitor: PoseMonitor::new(1.0 / params.rate_hz, Pose::NEUTRAL),
            meas_tracker: measured_tracker(park),
            cmd_tracker: commanded_tracker(park),
            felt: FeltCue::default(),
            pose_sent: park,
            lengths_sent: Some(park_lengths),
            input: None,
            cue_pose: Pose::NEUTRAL,
            params_blend: None,
            host_live: false,
            host_age_ms: None,
            feedback_age_ms: None,
            limited_ticks: 0,
            limiter_activity: LimiterActivity::new(params.ticks(RECOVERY_WINDOW_S)),
            start_or_stall: true,
            host_events: HostEvents::new(HostEventParams::from_section(&params.host_watchdog)),
            intensity: Intensity::new(params.ticks(BLEND_S)),
            acks: [None; ACK_RING],
            acks_next: 0,
            last_tick: 0,
            last_now_ns: None,
            seed: FeedbackSeed::new(params.measured_range_m(), (1e9 / params.rate_hz) as u64),
            live: false,
            stopping: false,
            following: FollowingBound::new(
                params.safety.following_error_m,
                params.safety.following_lag_s,
                params.dt_s(),
            ),
            park_lengths,
            park_stage: None,
            park_stage_until: 0,
            params,
        })
    }

    /// The settings the engine was built with (the washout's parameters in use:
    /// [`Engine::cueing`]`.params()`).
    pub fn params(&self) -> &EngineParams {
        &self.params
    }

    /// The cueing algorithm.
    pub fn cueing(&self) -> &C {
        &self.cueing
    }

    /// The supervisor (state, fault, transitions).
    pub fn supervisor(&self) -> &Supervisor {
        &self.supervisor
    }

    /// The limiter (commanded lengths and velocities).
    pub fn limiter(&self) -> &Limiter {
        &self.limiter
    }

    /// Whether commands are sent and the seeded base has come to rest (issue 14 item 1):
    /// false before the driver's feedback has seeded the engine, while a seeded base is
    /// still being stopped, and after feedback was lost at rest.
    pub fn is_commanding(&self) -> bool {
        self.live && !self.stopping
    }

    /// The measured pose (inverse transform of the newest finite feedback).
    pub fn measured_pose(&self) -> Option<Pose> {
        self.pose_meas
    }

    /// Ticks in which the limiter changed at least one leg.
    pub fn limited_ticks(&self) -> u64 {
        self.limited_ticks
    }

    /// Those ticks, ordinary and inside the window after a start or a stall.
    pub fn limiter_counts(&self) -> LimiterCounts {
        self.limiter_activity.counts()
    }

    /// The host-event detectors (counts, the event faded out for).
    pub fn host_events(&self) -> &HostEvents {
        &self.host_events
    }

    /// The master intensity.
    pub fn intensity(&self) -> &Intensity {
        &self.intensity
    }

    fn feedback_fresh(&self) -> bool {
        self.feedback_age_ms
            .is_some_and(|age| age <= self.params.feedback_timeout_s() * 1000.0)
    }

    /// Whether every fault check passes now: fresh, finite, in-range feedback that follows
    /// the command, a working inverse transform, no overrun streak.
    fn fault_cleared(&self) -> bool {
        let Some(meas) = self.lengths_meas else {
            return false;
        };
        let (lo, hi) = self.params.measured_range_m();
        let following = self.params.safety.following_error_m;
        self.feedback_fresh()
            && self.driver_fault_bits == 0
            && !self.inverse_failed
            && self.overrun_streak == 0
            && meas
                .iter()
                .zip(self.lengths_cmd.iter())
                .all(|(m, c)| (lo..=hi).contains(m) && (m - c).abs() <= following)
    }

    /// Handle one control request (between ticks); the acknowledgement is also published in
    /// the snapshot.
    pub fn handle(&mut self, msg: ControlMsg<C::Params>) -> Ack {
        let result = match msg.request {
            ControlRequest::Command(Command::ResetFault)
                if self.supervisor.state() == State::Fault && !self.fault_cleared() =>
            {
                Err(AckError::Rejected(Rejection::CauseActive))
            }
            ControlRequest::Command(cmd) => {
                let r = self
                    .supervisor
                    .command(self.last_tick, cmd, self.feedback_fresh() && self.live)
                    .map_err(AckError::Rejected);
                if r.is_ok() && self.supervisor.coasting() && self.park_stage.is_none() {
                    // The stage takes over from the last two targets, which the limiter
                    // passed (the washout's, inside the same envelope).
                    let [last, before] = self.supervisor.last_targets();
                    let legs = *self.limiter.params();
                    self.park_stage = Some(coast_stage(&self.params.geometry, legs, last, before));
                    let coast = self.params.supervisor().park_coast_ticks;
                    self.park_stage_until = self.last_tick + 3 * coast.max(1);
                }
                r
            }
            ControlRequest::SetParams(p) => self.set_params(p),
            ControlRequest::SetIntensity(k) => {
                self.intensity.set(k).map_err(|_| AckError::BadIntensity)
            }
        };
        let ack = Ack { id: msg.id, result };
        self.acks[self.acks_next % ACK_RING] = Some(ack);
        self.acks_next = self.acks_next.wrapping_add(1);
        ack
    }

    fn set_params(&mut self, p: C::Params) -> Result<(), AckError> {
        let state = self.supervisor.state();
        if !matches!(state, State::Parked | State::Hold) {
            return Err(AckError::ParamsNotNow(state));
        }
        self.cueing.set_params(p).map_err(|_| AckError::BadParams)?;
        if state == State::Hold {
            self.params_blend = Some(ParamsBlend {
                offset: None,
                start_tick: self.last_tick,
            });
        }
        Ok(())
    }

    /// One tick.
    pub fn tick(&mut self, inp: &TickInput) -> TickOutput {
        self.tick_probed(inp, &mut ())
    }

    /// One tick, showing `probe` what happens inside it.
    pub fn tick_probed<P: TickProbe<C::Output>>(
        &mut self,
        inp: &TickInput,
        probe: &mut P,
    ) -> TickOutput {
        let gap_ns = self.last_now_ns.map(|prev| inp.now_ns.saturating_sub(prev));
        let elapsed = self.elapsed_ticks(inp);
        self.start_or_stall =
            elapsed > 1 || gap_ns.is_none_or(|gap| gap > STALL_PERIODS.saturating_mul(self.dt_ns));
        self.last_tick = inp.tick;
        self.overrun_streak = inp.overrun_streak;
        self.driver_fault_bits = inp.feedback.map_or(0, |f| f.fault_bits);
        let monitored = self.monitor(inp);
        self.link(inp);
        self.check(inp, &monitored);
        let new_host_arrival_ns = self.cue(inp, probe);
        let (cmd, target, passed) = self.command(inp.tick, elapsed);
        let commanded_pose = self.feel(&cmd, target, passed);
        self.come_to_rest(inp.tick);
        let state = self.supervisor.state();
        TickOutput {
            command: DriverCommand {
                tick: inp.tick,
                lengths_m: cmd,
                state,
            },
            send: self.live,
            new_host_arrival_ns,
            row: RecordRow {
                tick: inp.tick,
                t_s: inp.tick as f64 / self.params.rate_hz,
                state,
                input: self.input,
                cue_gain: self.fade.gain(),
                pose_cmd: commanded_pose,
                lengths_cmd: cmd,
                lengths_meas: monitored.measured,
                felt_mps2: self.felt.specific_force_mps2,
            },
        }
    }

    /// Grid ticks since the previous computed tick (1 normally, more after a stall whose
    /// oldest ticks were skipped: the limiter steps over them, issue 14 item 2), and the
    /// stall check: the thread's own wake-ups on the monotonic clock more than
    /// `safety.stall_fault_ms` apart are a fault with a controlled park (item 3). Catch-up
    /// ticks share their wake-up time, so a stall counts once, in full.
    fn elapsed_ticks(&mut self, inp: &TickInput) -> u64 {
        let first = self.last_now_ns.is_none();
        if let Some(prev) = self.last_now_ns.replace(inp.now_ns) {
            let stalled_ns = inp.now_ns.saturating_sub(prev);
            let bound_ns = self.params.safety.stall_fault_ms.saturating_mul(1_000_000);
            // Parked, a stall moves nothing: only a moving base is parked for it.
            let moving = !matches!(
                self.supervisor.state(),
                State::Parked | State::Fault | State::Unparked
            );
            if stalled_ns > bound_ns && moving {
                let ms = u32::try_from(stalled_ns / 1_000_000).unwrap_or(u32::MAX);
                self.supervisor.raise(inp.tick, FaultCause::Stall { ms });
            }
        }
        if first {
            1
        } else {
            inp.tick.saturating_sub(self.last_tick).max(1)
        }
    }

    /// Phase 1: monitoring of the newest feedback.
    fn monitor(&mut self, inp: &TickInput) -> Monitored {
        let mut non_finite = None;
        self.feedback_age_ms = inp
            .feedback
            .map(|f| inp.now_ns.saturating_sub(f.arrival_ns) as f64 / 1e6);
        let age_ticks = inp
            .feedback
            .map(|f| inp.now_ns.saturating_sub(f.arrival_ns) / self.dt_ns.max(1));
        let measured = inp.feedback.map(|f| f.lengths_m);
        let new = inp
            .feedback
            .is_some_and(|f| f.count != self.last_feedback_count);
        self.lengths_meas = measured;
        if let Some(fb) = inp.feedback.filter(|_| new) {
            self.last_feedback_count = fb.count;
            if fb.lengths_m.iter().all(|l| l.is_finite()) {
                self.measure(&fb.lengths_m);
            } else {
                non_finite = Some(NonFiniteSource::Feedback);
            }
        }
        if self.pose_meas.is_some_and(|p| !p.is_finite()) {
            non_finite = non_finite.or(Some(NonFiniteSource::MeasuredPose));
        }
        Monitored {
            age_ticks,
            measured,
            new,
            non_finite,
        }
    }

    /// The measured pose of finite measured lengths.
    fn measure(&mut self, lengths: &[f64; 6]) {
        if let Some(pose) = self.echoed_command(lengths) {
            self.meas_tracker.accept(pose);
            self.pose_meas = Some(pose);
            self.inverse_failed = false;
            return;
        }
        // Warm start from the previous solutions (the tracker extrapolates and reuses the
        // last factorization); from the command before the first.
        if self.pose_meas.is_none() {
            self.meas_tracker.reset(self.pose_cmd);
        }
        match self.meas_tracker.step(&self.params.geometry, lengths) {
            Ok(sol) => {
                self.pose_meas = Some(sol.pose);
                self.inverse_failed = false;
            }
            Err(_) => self.inverse_failed = true,
        }
    }

    /// The pose of the last command sent, when the measured lengths are bitwise that
    /// command's (an ideal base echoing it: replay, tune, the simulator) and that pose
    /// reproduces them, checked here, to [`ECHO_RESIDUAL_M`]: a solution the Newton
    /// solve would accept (its tolerance is 1e-7 m; the pose sent is the target, whose
    /// lengths the command is within 1e-13 m of, or the command solved back to 1e-13 m),
    /// so solving again is skipped. The pose's own lengths are the target's, computed once
    /// this tick ([`Engine::sent_pose_lengths`]; after a limited command, computed here).
    /// Lengths outside the solver's range are left to it (its error is a fault), and every
    /// [`ECHO_SOLVE_EVERY`]th tick is solved anyway, so the solver still forms a new
    /// Jacobian and checks its condition regularly: its factorization ages with every
    /// accepted pose and is renewed after 64 ticks (`REUSE_MAX_TICKS`), i.e. on the first
    /// or second of these solves, at most 128 ticks apart (or sooner once the base has
    /// moved 5 cm). Real feedback, never bitwise the command, is solved as before.
    fn echoed_command(&self, lengths: &[f64; 6]) -> Option<Pose> {
        if lengths != &self.lengths_cmd || self.last_tick % ECHO_SOLVE_EVERY == 0 {
            return None;
        }
        let g = &self.params.geometry;
        let (lo, hi) = (g.l_min(), g.l_max());
        let pose = self.pose_sent;
        let own = self.sent_pose_lengths();
        let exact = lengths
            .iter()
            .zip(own.iter())
            .all(|(l, o)| (lo..=hi).contains(l) && (l - o).abs() <= ECHO_RESIDUAL_M);
        exact.then_some(pose)
    }

    /// The six lengths of the pose sent: those eq. (A1) gave for it this tick (bit for bit
    /// what `kinematics::lengths` computes again: the same sines, cosines and sums), else
    /// computed.
    fn sent_pose_lengths(&self) -> [f64; 6] {
        self.lengths_sent
            .unwrap_or_else(|| kinematics::lengths(&self.params.geometry, &self.pose_sent))
    }

    /// Phase 1½ (issue 14 item 1): no command before the driver's feedback seeds the
    /// limiter at the measured lengths and velocities ([`crate::seed`]); a seeded base is
    /// then brought to rest where it is ([`Engine::come_to_rest`]). Feedback lost while at
    /// rest stops the commands until the driver seeds the engine again (while moving, the
    /// feedback timeout's fault parks the base first).
    fn link(&mut self, inp: &TickInput) {
        let timeout_ns = self.params.feedback_timeout_ms.saturating_mul(1_000_000);
        // A live engine never reads the seed (and empties it when it stops being live):
        // only the packet count is kept then (`FeedbackSeed::note`), not the fit.
        let seed = if self.live {
            self.seed.note(inp.feedback.as_ref());
            None
        } else {
            self.seed
                .observe(inp.feedback.as_ref(), inp.now_ns, timeout_ns)
        };
        if self.live {
            let at_rest = !self.stopping && self.supervisor.is_parked() && self.limiter.at_rest();
            if !self.feedback_fresh() && at_rest {
                self.live = false;
                self.seed.clear();
                self.supervisor.lost(inp.tick);
            }
        } else if let Some(s) = seed {
            self.limiter.seed(s.lengths_m, s.velocities_mps);
            self.lengths_cmd = self.limiter.positions();
            // The pose of the commands from now on, warm-started where the base was measured.
            let pose = self.pose_meas.unwrap_or(Pose::NEUTRAL);
            self.cmd_tracker.reset(pose);
            self.pose_cmd = pose;
            self.pose_cmd_before = pose;
            self.following.reset();
            self.live = true;
            self.stopping = true;
            self.seed.clear();
        }
    }

    /// After a seed: once the limiter has brought every leg to rest, the supervisor is told
    /// where the base is (at park within [`PARK_TOLERANCE_M`], measured and commanded, or
    /// away from it); until then it holds the pose of the commands.
    fn come_to_rest(&mut self, tick: u64) {
        if !self.stopping {
            return;
        }
        let cmd = self.lengths_cmd;
        let exact = self
            .sent_pose_lengths()
            .iter()
            .zip(cmd.iter())
            .all(|(a, b)| (a - b).abs() < 1e-6);
        if !self.supervisor.is_parked() || !exact {
            // A ramp took over, or no pose for these lengths yet (held where they are).
            self.stopping = self.supervisor.is_parked();
            return;
        }
        if !self.limiter.at_rest() {
            self.supervisor.hold_at(self.pose_sent);
            return;
        }
        self.stopping = false;
        let away = |l: &[f64; 6]| {
            (0..6)
                .map(|i| (l[i] - self.park_lengths[i]).abs())
                .fold(0.0, f64::max)
        };
        let meas = self.lengths_meas.map_or(f64::INFINITY, |m| away(&m));
        let at_park = away(&cmd).max(meas) <= PARK_TOLERANCE_M;
        let away_mm = (away(&cmd) * 1000.0).round().min(f64::from(u32::MAX)) as u32;
        self.supervisor
            .found(tick, self.pose_sent, at_park, away_mm);
    }

    /// Whether fresh feedback measures every leg within [`PARK_TOLERANCE_M`] of park.
    fn measured_at_park(&self) -> bool {
        self.feedback_fresh()
            && self.lengths_meas.is_some_and(|m| {
                m.iter()
                    .zip(self.park_lengths.iter())
                    .all(|(m, p)| (m - p).abs() <= PARK_TOLERANCE_M)
            })
    }

    /// Phase 2: fault checks against the command the driver is following.
    fn check(&mut self, inp: &TickInput, m: &Monitored) {
        let following_threshold_m = self.following.update(&self.limiter.velocities());
        let health = Health {
            following_threshold_m,
            feedback_age_ticks: m.age_ticks,
            measured_lengths_m: m.measured,
            feedback_new: m.new,
            commanded_lengths_m: self.lengths_cmd,
            inverse_failed: self.inverse_failed,
            non_finite: m.non_finite,
            overrun_streak: inp.overrun_streak,
            driver_fault_bits: inp.feedback.map_or(0, |f| f.fault_bits),
        };
        self.supervisor.check(inp.tick, &health);
    }

    /// Phase 3: the cue pose around neutral; returns the arrival time of a host sample used
    /// for the first time.
    fn cue<P: TickProbe<C::Output>>(&mut self, inp: &TickInput, probe: &mut P) -> Option<u64> {
        let mut new_host_arrival_ns = None;
        self.cue_sample = None;
        self.host_age_ms = inp
            .host
            .map(|h| inp.now_ns.saturating_sub(h.arrival_ns) as f64 / 1e6);
        self.host_live = self
            .host_age_ms
            .is_some_and(|age| age <= self.params.host_timeout_s() * 1000.0);
        if let Some(h) = inp.host.filter(|h| h.count != self.last_host_count) {
            self.last_host_count = h.count;
            new_host_arrival_ns = Some(h.arrival_ns);
        }
        let hold = self.supervisor.state() == State::Hold
            || inp.host.is_some_and(|h| h.hold_request && self.host_live);
        if let Some(h) = inp.host.filter(|_| new_host_arrival_ns.is_some()) {
            // A host frozen in hold (the trim mode) is no pause.
            self.host_events.observe(&h, hold);
        }
        self.intensity.step();
        self.input = inp.host.map(|h| h.state);
        self.cue_pose = if self.supervisor.cue_active() {
            self.washout(inp.tick, hold, probe)
        } else {
            self.fade.reset();
            self.fade_out = None;
            self.fade_stage = None;
            self.reset_cueing();
            self.params_blend = None;
            Pose::NEUTRAL
        };
        new_host_arrival_ns
    }

    /// The washout's pose of this tick, faded by the host-loss watchdog (engaged or hold).
    ///
    /// How the cue fades, so that neither way needs the output limiter:
    /// - *In*: from a washout at rest (reset at zero gain). Outside the hold mode the fade
    ///   scales the washout's *input* around the 1 g level-flight state (as the master
    ///   intensity does), so the pose commanded is the washout's own and every limit its
    ///   feasibility stage holds (the legs' envelope, Table I, the tilt rate) holds through
    ///   the fade-in as well. Begun in the hold mode (the trim's, the cab still but for the
    ///   trim tilt), it scales the pose around neutral.
    /// - *Out* (the host lost, or a host event): the last targets coast into the
    ///   minimum-jerk ramp to neutral over the fade ([`Coast`], as an operator's park leaves
    ///   the cue), the coast through a feasibility stage with the limiter's envelope; the
    ///   washout runs on (the last normal sample, or level flight) but no longer moves the
    ///   cab. A fade-out runs to zero before the cue fades in again.
    ///
    /// Scaling the pose instead, the gain's slope times a pose that moves fast adds leg speed
    /// and acceleration the pose itself did not have: a host starting in a manoeuvre of
    /// ±1.6 m/s² and 11°/s made the limiter act on 241 ticks of the fade-in; the host lost 5 s
    /// into it, on 281 ticks of the fade-out (`server/engine/tests/host_events.rs`).
    fn washout<P: TickProbe<C::Output>>(&mut self, tick: u64, hold: bool, probe: &mut P) -> Pose {
        if self.cueing.hold() != hold {
            self.cueing.set_hold(hold);
        }
        // A host event closes the gate: the fade runs down on the last normal sample.
        let gate = self.host_events.gate(self.fade.is_zero());
        // A fade at zero always fades in from a washout at rest. The gate reopens on the
        // tick after the fade reached zero, before the reset of the faded-out arm below has
        // run: the old states (a tilt, a yaw) would wind back in under the rising gain.
        if self.fade.is_zero() {
            self.fade_out = None;
            if self.cueing_stepped {
                // The washout rests on this tick at least: a replay sees the reset as a tick
                // without a row, so its records start over from rest there.
                self.reset_cueing();
                return self.blend_params(tick, Pose::NEUTRAL);
            }
        }
        // A fade-out runs to zero: until then an open gate changes nothing.
        let gate = match (gate, self.fade_out.is_some()) {
            (Gate::Open, true) => Gate::Closed(self.input.unwrap_or(AircraftState::level())),
            (g, _) => g,
        };
        let open = matches!(
            (self.host_live, self.input, gate),
            (true, Some(_), Gate::Open)
        );
        if open && self.fade.is_zero() {
            // A fade-in from rest.
            self.fade_on_input = !hold;
        } else if !open && !self.fade.is_zero() && self.fade_out.is_none() {
            self.start_fade_out(tick);
        }
        let (input, gain) = match (self.host_live, self.input, gate) {
            (true, Some(state), Gate::Open) => {
                let g = self.fade.step(true);
                let input = self.intensity.apply(&state);
                if self.fade_on_input {
                    (scale_about_level(&input, g), 1.0)
                } else {
                    (input, g)
                }
            }
            (true, Some(_), Gate::Closed(held)) if !self.fade.is_zero() => {
                (self.intensity.apply(&held), self.fade_down(tick))
            }
            _ if self.fade.is_zero() => {
                self.reset_cueing();
                return self.blend_params(tick, Pose::NEUTRAL);
            }
            _ => (AircraftState::level(), self.fade_down(tick)),
        };
        // One call site: the output is built in place, not moved out of a match arm.
        let out = self.cueing.step(&input);
        self.cueing_stepped = true;
        probe.washout(&out);
        let (cue_pose, felt) = (*out.pose(), *out.felt());
        if !cue_pose.is_finite() || !felt.specific_force_mps2.iter().all(|v| v.is_finite()) {
            self.supervisor
                .raise(tick, FaultCause::NonFinite(NonFiniteSource::Cue));
        }
        self.cue_sample = Some(CueSample {
            pose: cue_pose,
            lengths_m: out.lengths_m().copied(),
            felt,
        });
        let pose = match &self.fade_out {
            Some((coast, _)) => coast.pose(tick),
            None => scale_pose(&cue_pose, gain),
        };
        self.blend_params(tick, pose)
    }

    /// The fade-out from the last two targets commanded: their coast into the ramp to
    /// neutral, the coast through a feasibility stage (see [`Engine::washout`]). The ramp
    /// takes the fade's time, or longer where the legs need it: the minimum-jerk profile
    /// peaks at 1.875 d/T in speed and 5.77 d/T² in acceleration over a way d, and a cab far
    /// from neutral (d up to the 1.5 m stroke) would need more than the 0.61 m/s and 0.6 g
    /// of the legs in 2 s. `d` is the largest leg's way from the last target to neutral plus
    /// what the coast adds (the fastest leg's speed over the coast's time constant), and the
    /// ramp keeps within [`FADE_OUT_LIMIT_FRACTION`] of both limits.
    fn start_fade_out(&mut self, tick: u64) {
        let (last, before) = (self.pose_cmd, self.pose_cmd_before);
        let g = &self.params.geometry;
        let (from, to) = (
            kinematics::lengths(g, &last),
            kinematics::lengths(g, &Pose::NEUTRAL),
        );
        let speed = self.limiter.velocities();
        let way = (0..6).fold(0.0f64, |m, i| m.max((from[i] - to[i]).abs()))
            + speed.iter().fold(0.0f64, |m, v| m.max(v.abs())) * PARK_COAST_S;
        // A non-finite way (not reachable from a finite command): the most a coast adds.
        let way = if way.is_finite() {
            way
        } else {
            PARK_COAST_MAX_WAY[0]
        };
        let lim = *self.limiter.params();
        let f = FADE_OUT_LIMIT_FRACTION;
        let t_s = min_jerk_duration_s(way, f * lim.velocity_limit_mps, f * lim.accel_limit_mps2);
        // The ramp outlasts the coast's decay (three time constants), so its stage is gone
        // before the end and the last target is neutral exactly.
        let coast_ticks = self.params.supervisor().park_coast_ticks;
        let ticks = self
            .fade_ticks
            .max((t_s / lim.dt_s).ceil() as u64)
            .max(3 * coast_ticks + 1);
        let coast = Coast::out_of(last, before, Pose::NEUTRAL, tick, ticks, coast_ticks);
        self.fade_out = Some((coast, self.fade.ramp()));
        self.fade_stage = Some(coast_stage(g, lim, last, before));
    }

    /// One tick of the fade-out: the fade's gain follows its coast's ramp, reaching zero on
    /// the tick the ramp ends, whose target is neutral exactly (the cue at rest from the
    /// next). A gain of zero therefore always comes with a neutral command: one tick ahead,
    /// the status showed a zero gain with the cab up to `10/n³` of its way short of neutral.
    fn fade_down(&mut self, tick: u64) -> f64 {
        match &self.fade_out {
            Some((coast, from)) => {
                self.fade.set_ramp(from * coast.remaining(tick));
                self.fade.gain()
            }
            None => self.fade.step(false),
        }
    }

    /// The washout back to rest; the felt cue's history is no longer its own.
    fn reset_cueing(&mut self) {
        self.cueing.reset();
        self.cueing_stepped = false;
        self.cue_run = 0;
    }

    /// Phase 4: target → lengths (the washout's own when the target is its pose) → limiter
    /// (over the `elapsed` grid ticks since the last command); returns the command, the
    /// target pose and whether the limiter passed the target's lengths (to
    /// [`PASSED_TOLERANCE_M`]). Before the engine is seeded from feedback it holds its
    /// initial command; a stop while parked brings the legs to rest where they are.
    fn command(&mut self, tick: u64, elapsed: u64) -> ([f64; 6], Pose, bool) {
        if !self.live {
            return (self.lengths_cmd, self.pose_cmd, false);
        }
        if self.stopping && self.supervisor.is_parked() {
            let (cmd, _) = self.limiter.step_over(&[f64::NAN; 6], elapsed);
            self.lengths_cmd = cmd;
            return (cmd, self.pose_cmd, false);
        }
        let ends = self.supervisor.move_ends(tick);
        let mut target = self.supervisor.target(tick, &self.cue_pose);
        let mut lengths = match self.cue_sample {
            Some(CueSample {
                pose,
                lengths_m: Some(l),
                ..
            }) if pose == target => l,
            _ => kinematics::lengths(&self.params.geometry, &target),
        };
        if let Some((from, to, s)) = ends {
            if let Some((p, l)) = leg_blend(&self.params.geometry, &from, &to, s, &target) {
                target = p;
                lengths = l;
            }
        }
        if self.supervisor.state() != State::Parking {
            self.park_stage = None;
        } else if let Some(stage) = self.park_stage.as_mut() {
            // A coasting park's target through the feasibility stage (the limiter's envelope,
            // braking-aware): what the limiter would have to change, the stage slows along
            // the motion's own direction instead.
            if target.is_finite() && lengths.iter().all(|l| l.is_finite()) {
                through_stage(stage, &self.params.geometry, &mut target, &mut lengths);
                // The coast over: the ramp to park needs no stage (its legs are blended
                // between the two ends, `leg_blend`; a stage kept on a pose blend crawled
                // where it took legs below the park pose's lowest command, README
                // "Operating").
                if tick >= self.park_stage_until {
                    self.park_stage = None;
                }
            }
        }
        if ends.is_some() && target.is_finite() {
            // The move's next start (a park during the engage, a fault during a park) is the
            // pose commanded, not the supervisor's pose blend (up to 21 mm away mid-engage).
            self.supervisor.set_last_target(target);
        }
        let cue_state = matches!(self.supervisor.state(), State::Engaged | State::Hold);
        // The fade-out's coast through the limiter's envelope, as the park's; dropped once the
        // coast has decayed (a ramp from there, as every ramp the limiter's) or the cue left.
        let coasting = self
            .fade_out
            .is_some_and(|(c, _)| tick < c.coast_decayed_at());
        if !(cue_state && coasting) {
            self.fade_stage = None;
        }
        let finite = target.is_finite() && lengths.iter().all(|l| l.is_finite());
        if let Some(stage) = self.fade_stage.as_mut().filter(|_| finite) {
            through_stage(stage, &self.params.geometry, &mut target, &mut lengths);
        }
        if !target.is_finite() || !lengths.iter().all(|l| l.is_finite()) {
            self.supervisor
                .raise(tick, FaultCause::NonFinite(NonFiniteSource::Target));
            // The limiter turns non-finite targets into a controlled stop; the park ramp
            // takes over from the next tick.
            target = self.pose_cmd;
            lengths = [f64::NAN; 6];
        } else {
            self.lengths_target = lengths;
        }
        let (cmd, report) = self.limiter.step_over(&lengths, elapsed);
        self.limited_ticks += u64::from(report.limited_legs > 0);
        self.limiter_activity
            .record(tick, self.start_or_stall, report.limited_legs > 0);
        // NaN targets fail the comparison: never passed.
        let passed = cmd
            .iter()
            .zip(lengths.iter())
            .all(|(c, l)| (c - l).abs() <= PASSED_TOLERANCE_M);
        self.pose_cmd_before = self.pose_cmd;
        self.pose_cmd = target;
        self.lengths_cmd = cmd;
        // Parked means measured at park too, not only commanded there.
        let settled = self.settled() && self.measured_at_park();
        self.supervisor.settled(tick, settled);
        (cmd, target, passed)
    }

    /// Phase 5: what the pilot feels from what is commanded, whatever the state (engage and
    /// park ramps, host-loss fades), not only what the washout meant. The commanded pose is
    /// the target when the limiter `passed` its lengths, else the limited command solved
    /// back (inverse transform, warm-started on the previous commanded poses). Its cue is the
    /// washout's when the washout commanded the same poses ([`Cueing`]'s contract), else the
    /// commanded poses differenced.
    fn feel(&mut self, cmd: &[f64; 6], target: Pose, passed: bool) -> Pose {
        if !passed {
            self.cue_run = 0;
            let commanded_pose = match self.cmd_tracker.step(&self.params.geometry, cmd) {
                Ok(s) => s.pose,
                Err(_) => {
                    self.cmd_tracker.reset(target);
                    target
                }
            };
            self.felt = self.felt_monitor.step(&commanded_pose);
            self.pose_sent = commanded_pose;
            self.lengths_sent = None;
            return commanded_pose;
        }
        // The next limited command is solved from here.
        self.cmd_tracker.accept(target);
        let own = self.cue_sample.filter(|c| c.pose == target);
        self.cue_run = match own {
            Some(_) => self.cue_run.saturating_add(1),
            None => 0,
        };
        self.felt = match own {
            // This tick's pose and the two before are the washout's: so is the cue.
            Some(c) if self.cue_run >= 3 => {
                self.felt_monitor.record(&target);
                c.felt
            }
            _ => self.felt_monitor.step(&target),
        };
        self.pose_sent = target;
        // Passed: the target's lengths are finite and this tick's (`Engine::command`).
        self.lengths_sent = Some(self.lengths_target);
        target
    }

    /// Whether the limiter has caught up with the target and is at rest.
    pub fn settled(&self) -> bool {
        self.limiter.at_rest()
            && self
                .lengths_target
                .iter()
                .zip(self.lengths_cmd.iter())
                .all(|(t, c)| (t - c).abs() < 1e-6)
    }

    /// A stop tick: every leg decelerates to rest where it is (the safe stop).
    pub fn stop_tick(&mut self, tick: u64) -> DriverCommand {
        self.last_tick = tick;
        // The felt cue's history misses this command.
        self.cue_run = 0;
        let (cmd, _) = self.limiter.step_stop();
        self.lengths_cmd = cmd;
        DriverCommand {
            tick,
            lengths_m: cmd,
            state: self.supervisor.state(),
        }
    }

    fn blend_params(&mut self, tick: u64, pose: Pose) -> Pose {
        let Some(blend) = self.params_blend.as_mut() else {
            return pose;
        };
        let offset = *blend.offset.get_or_insert_with(|| {
            let (a, b) = (self.cue_pose.to_array(), pose.to_array());
            Pose::from_array(std::array::from_fn(|i| a[i] - b[i]))
        });
        let s = min_jerk(tick.saturating_sub(blend.start_tick) as f64 / self.fade_ticks as f64);
        if s >= 1.0 {
            self.params_blend = None;
        }
        let (p, o) = (pose.to_array(), offset.to_array());
        Pose::from_array(std::array::from_fn(|i| p[i] + (1.0 - s) * o[i]))
    }

    /// The status snapshot after the last tick; `stats` come from the thread.
    pub fn snapshot(
        &self,
        stats: LoopSummary,
        send_failures: u64,
        record_dropped: u64,
        beat_ns: u64,
    ) -> Snapshot<C::Params> {
        Snapshot {
            tick: self.last_tick,
            rate_hz: self.params.rate_hz,
            state: self.supervisor.state(),
            // Unparked holds the park pose only as a placeholder until the seed.
            parked: self.supervisor.state() != State::Unparked
                && self.supervisor.at_park()
                && self.settled(),
            fault: self.supervisor.fault(),
            transitions: *self.supervisor.log(),
            pose_cmd: self.pose_sent,
            pose_meas: self.pose_meas,
            lengths_cmd: self.lengths_cmd,
            lengths_meas: self.lengths_meas,
            felt_mps2: self.felt.specific_force_mps2,
            cab_rates_radps: self.felt.rates_radps,
            aircraft_force_mps2: self
                .input
                .map_or([0.0, 0.0, -G], |s| s.specific_force_mps2.into()),
            aircraft_rates_radps: self.input.map_or([0.0; 3], |s| s.rates_radps.into()),
            cue_gain: self.fade.gain(),
            host_live: self.host_live,
            host_age_ms: self.host_age_ms,
            feedback_age_ms: self.feedback_age_ms,
            stats,
            limited_ticks: self.limited_ticks,
            limiter: self.limiter_activity.counts(),
            intensity: self.intensity.current(),
            intensity_target: self.intensity.target(),
            host_events: self.host_events.counts(),
            host_event: self.host_events.active(),
            send_failures,
            record_dropped,
            acks: self.acks,
            params: *self.cueing.params(),
            beat_ns,
        }
    }
}

/// The fraction of the legs' velocity and acceleration limits a fade-out's ramp to neutral
/// keeps within (the rest for the curvature of eq. A1 along the ramp and the coast's speed).
const FADE_OUT_LIMIT_FRACTION: f64 = 0.8;

/// The feasibility stage on a coast's targets (an operator's park coasting out of the cue, a
/// fade-out coasting to neutral), taking over the motion whose last two targets are `last`
/// and `before`. Its limits are the limiter's own envelope `legs` alone (stroke, velocity,
/// acceleration, braking-aware, its stop planned at the full acceleration), so the stage acts
/// exactly where the limiter would, slowing the motion along its direction instead of leg by
/// leg, and a park takes as long as the limiter would make it.
fn coast_stage(geometry: &Geometry, legs: LimiterParams, last: Pose, before: Pose) -> Feasibility {
    let unbounded = Range {
        neg: f64::NEG_INFINITY,
        pos: f64::INFINITY,
    };
    let limits = FeasibilityLimits {
        legs,
        translational_velocity_mps: [f64::INFINITY; 3],
        translational_accel_mps2: [f64::INFINITY; 3],
        angle_ranges: [unbounded; 3],
        angle_accel_radps2: [f64::INFINITY; 3],
        stop_decel_fraction: 1.0,
    };
    let mut stage = Feasibility::new(geometry, limits, last);
    stage.set_history(geometry, last, before);
    stage
}

/// A move's target blended leg by leg: each length `s` of the way between its lengths at
/// the two ends, the pose solved from them (Newton–Raphson from `guess`, the pose blend, to
/// 1e-13 m). No leg leaves the range between its two ends, so a move between poses inside
/// the stroke stays inside it: a straight line in pose space into the park pose, where every
/// leg is at its lowest command, takes some legs below it on the way (the output limiter then
/// shaped 670 ticks of the park at the end of the 747 turns' in-process demo, 821 of one cut
/// at 60 s). `None` (the pose blend stays) where an end or the solve is not finite.
fn leg_blend(
    geometry: &Geometry,
    from: &Pose,
    to: &Pose,
    s: f64,
    guess: &Pose,
) -> Option<(Pose, [f64; 6])> {
    let (a, b) = (
        kinematics::lengths(geometry, from),
        kinematics::lengths(geometry, to),
    );
    let l: [f64; 6] = std::array::from_fn(|i| a[i] + (b[i] - a[i]) * s);
    if !l.iter().all(|v| v.is_finite()) || !guess.is_finite() {
        return None;
    }
    // Tight: the felt cue is the commanded pose's, differenced at 500 Hz, and must be the
    // commanded lengths' (1e-13 m of pose is 2.5e-8 m/s²); two or three steps from the
    // pose blend, which is within millimetres.
    // The margin: a coasting park's end may carry a leg past the stroke (its stage and the
    // limiter bound the command); a solve refused there would switch the move to the pose
    // blend for some ticks and back, a step in the command at each switch.
    let tight = NewtonOptions {
        tolerance_m: 1e-13,
        max_iterations: 20,
        length_margin_m: 1.0,
        ..NewtonOptions::default()
    };
    let solved = kinematics::solve(geometry, &l, guess, &tight).ok()?;
    solved.pose.is_finite().then_some((solved.pose, l))
}

/// `target` and its `lengths` (finite) through a coast's `stage`. Where it acts, its pose
/// with the pose's own lengths: where the stage projected onto the legs' windows its lengths
/// agree with its pose only to the solve's 1e-9 m, and the felt cue is the commanded pose's
/// (the limiter takes up the rest).
fn through_stage(
    stage: &mut Feasibility,
    geometry: &Geometry,
    target: &mut Pose,
    lengths: &mut [f64; 6],
) {
    let st = stage.step(geometry, target, lengths);
    if st.acted {
        *target = st.pose;
        *lengths = kinematics::lengths(geometry, target);
    }
}

fn scale_pose(p: &Pose, gain: f64) -> Pose {
    Pose::from_array(p.to_array().map(|v| v * gain))
}

/// The engine's checks of its parameters and of the cueing algorithm it is given: a usable
/// limiter envelope, the same rate and geometry; the envelope.
fn check_cueing<C: Cueing>(
    params: &EngineParams,
    cueing: &C,
) -> Result<LimiterParams, EngineError> {
    let lim = params.limiter();
    // `is_valid` already requires a finite, positive step, i.e. a usable rate.
    if !lim.is_valid() {
        return Err(EngineError::Limiter(lim));
    }
    if cueing.rate_hz() != params.rate_hz {
        return Err(EngineError::CueingMismatch("rate"));
    }
    if *cueing.geometry() != params.geometry {
        return Err(EngineError::CueingMismatch("geometry"));
    }
    Ok(lim)
}

/// The inverse transform of the measured lengths: monitoring needs 0.1 µm, not the 1 nm of
/// the CLI's `fk`.
fn measured_tracker(start: Pose) -> InverseTracker {
    InverseTracker::new(
        start,
        NewtonOptions {
            tolerance_m: 1e-7,
            length_margin_m: MEASURED_TOLERANCE_M,
            ..NewtonOptions::default()
        },
    )
}

/// The inverse transform of the commanded lengths, to 1e-13 m: the felt cue
/// second-differences this pose, next to targets taken as they are (1 nm would be 1e-3 m/s²
/// of noise at 500 Hz, 1e-7 m 0.1 m/s²); it is solved only for the commands the limiter
/// changed (by rounding at the edge of the envelope, often: warm-started, 1–3 chord steps).
fn commanded_tracker(start: Pose) -> InverseTracker {
    InverseTracker::new(
        start,
        NewtonOptions {
            tolerance_m: 1e-13,
            max_iterations: 20,
            ..NewtonOptions::default()
        },
    )
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;
    use crate::FaultCause;
    use motiond_core::washout::WashoutParams;

    pub(crate) fn test_params() -> EngineParams {
        EngineParams::example()
    }

    /// Drives an engine with an ideal driver (feedback = last command) and a host at 60 Hz.
    pub(crate) struct Rig<C = Selected> {
        pub(crate) engine: Engine<C>,
        tick: u64,
        fb_count: u64,
        host_count: u64,
        pub(crate) cmds: Vec<[f64; 6]>,
        pub(crate) host: Option<AircraftState>,
        feedback_on: bool,
        feedback_offset: [f64; 6],
        feedback_override: Option<[f64; 6]>,
        overrun_streak: u64,
        last_arrival: u64,
    }

    impl Rig {
        fn new() -> Rig {
            Rig::with_engine(Engine::new(test_params()).unwrap())
        }
    }

    impl<C: Cueing> Rig<C> {
        pub(crate) fn with_engine(engine: Engine<C>) -> Rig<C> {
            Rig {
                engine,
                tick: 0,
                fb_count: 0,
                host_count: 0,
                cmds: Vec::new(),
                host: Some(AircraftState::level()),
                feedback_on: true,
                feedback_offset: [0.0; 6],
                feedback_override: None,
                overrun_streak: 0,
                last_arrival: 0,
            }
        }

        fn now(&self) -> u64 {
            1_000_000_000 + self.tick * 2_000_000
        }

        pub(crate) fn run(&mut self, ticks: u64) {
            for _ in 0..ticks {
                let now = self.now();
                if self.feedback_on {
                    self.fb_count += 1;
                    self.last_arrival = now;
                }
                let last = self.cmds.last().copied().unwrap_or(self.engine.lengths_cmd);
                let feedback = (self.fb_count > 0).then(|| FeedbackInput {
                    lengths_m: self
                        .feedback_override
                        .unwrap_or(std::array::from_fn(|i| last[i] + self.feedback_offset[i])),
                    fault_bits: 0,
                    arrival_ns: self.last_arrival,
                    count: self.fb_count,
                });
                if self.tick % 8 == 0 && self.host.is_some() {
                    self.host_count += 1;
                }
                let host = self.host.map(|state| HostInput {
                    state,
                    hold_request: false,
                    arrival_ns: now - (self.tick % 8) * 2_000_000,
                    count: self.host_count,
                    // A native host at 62.5 Hz: its clock runs with its frames.
                    host_time_s: Some(self.host_count as f64 / 62.5),
                    sequence: None,
                });
                let out = self.engine.tick(&TickInput {
                    tick: self.tick,
                    now_ns: now,
                    host,
                    feedback,
                    overrun_streak: self.overrun_streak,
                });
                self.cmds.push(out.command.lengths_m);
                self.tick += 1;
            }
        }

        pub(crate) fn command(&mut self, cmd: Command) -> Result<(), AckError> {
            self.engine
                .handle(ControlMsg {
                    id: 1,
                    request: ControlRequest::Command(cmd),
                })
                .result
        }

        pub(crate) fn assert_limits(&self) {
            let p = self.engine.limiter().params();
            let dt = p.dt_s;
            for w in self.cmds.windows(3) {
                #[allow(clippy::needless_range_loop)] // three rows indexed in step
                for i in 0..6 {
                    let v1 = (w[1][i] - w[0][i]) / dt;
                    let v2 = (w[2][i] - w[1][i]) / dt;
                    assert!(w[2][i] >= p.lo_m - 1e-9 && w[2][i] <= p.hi_m + 1e-9);
                    assert!(v2.abs() <= p.velocity_limit_mps + 1e-6);
                    assert!(((v2 - v1) / dt).abs() <= p.accel_limit_mps2 * (1.0 + 1e-6) + 1e-3);
                }
            }
        }
    }

    /// The felt cue of each tick against the one derived from the commanded lengths alone
    /// (a tight Newton solve of every command, differenced), through engage, a flight of
    /// doublets that brings the washout's limits in, and park: max errors of the specific
    /// force (m/s²) and of the rates (rad/s), and ticks, for the commands the limiter changed
    /// (> 1 µm), nudged (rounding at the envelope's edge) and passed. The tolerances, 1e-6
    /// m/s² and 1e-9 rad/s, are those of differencing a pose known to ~1e-14 m at 500 Hz
    /// (seen: 4e-8 m/s², 2e-11 rad/s); the engine's felt cue of the washout's own poses is
    /// the washout's.
    #[test]
    fn the_felt_cue_is_the_commanded_lengths_cue_whether_limited_or_passed() {
        let mut rig = Rig::new();
        let g = rig.engine.params.geometry.clone();
        let tight = NewtonOptions {
            tolerance_m: 1e-14,
            max_iterations: 50,
            ..NewtonOptions::default()
        };
        let mut reference = PoseMonitor::new(rig.engine.params.dt_s(), Pose::NEUTRAL);
        let mut guess = rig.engine.pose_sent;
        // [limited, nudged, passed]: worst force error, worst rate error, ticks.
        let mut worst = [(0.0f64, 0.0f64, 0u64); 3];
        let mut from_washout = 0u64;
        let mut step = |rig: &mut Rig, host: Option<AircraftState>| {
            rig.host = host;
            let before = rig.engine.limited_ticks();
            rig.run(1);
            let limited = rig.engine.limited_ticks() > before;
            let cmd = *rig.cmds.last().unwrap();
            let target = rig.engine.lengths_target;
            let passed = (0..6).all(|i| (cmd[i] - target[i]).abs() <= PASSED_TOLERANCE_M);
            let pose = kinematics::solve(&g, &cmd, &guess, &tight).unwrap().pose;
            guess = pose;
            let want = reference.step(&pose);
            let got = rig.engine.felt;
            let w = &mut worst[if limited {
                0
            } else if passed {
                2
            } else {
                1
            }];
            for i in 0..3 {
                let df = got.specific_force_mps2[i] - want.specific_force_mps2[i];
                w.0 = w.0.max(df.abs());
                w.1 = w.1.max((got.rates_radps[i] - want.rates_radps[i]).abs());
            }
            w.2 += 1;
            from_washout += u64::from(rig.engine.cue_run >= 3);
        };
        for _ in 0..5 {
            step(&mut rig, Some(AircraftState::level()));
        }
        rig.command(Command::Engage).unwrap();
        for _ in 0..700 {
            step(&mut rig, Some(AircraftState::level()));
        }
        assert_eq!(rig.engine.supervisor().state(), State::Engaged);
        for k in 0..6000 {
            let t = k as f64 / 500.0;
            let sq = |p: f64| if (t / p).fract() < 0.5 { 1.0 } else { -1.0 };
            let mut s = AircraftState::level();
            s.specific_force_mps2.x = 4.0 * sq(3.0);
            s.specific_force_mps2.y = 3.0 * sq(2.0);
            s.specific_force_mps2.z = -G + 3.0 * sq(1.5);
            s.rates_radps.z = 0.4 * sq(4.0);
            step(&mut rig, Some(s));
        }
        rig.command(Command::Park).unwrap();
        for _ in 0..1500 {
            step(&mut rig, Some(AircraftState::level()));
        }
        assert_eq!(rig.engine.supervisor().state(), State::Parked);
        eprintln!("felt cue [limited, nudged, passed]: {worst:?}, washout's {from_washout}");
        assert!(worst.iter().all(|w| w.2 > 100), "{worst:?}");
        assert!(from_washout > 1000, "{from_washout}");
        for w in worst {
            assert!(w.0 < 1e-6 && w.1 < 1e-9, "{worst:?}");
        }
    }

    /// The park from where the 747 turns' in-process demo, cut at 60 s, left the cab (y at
    /// its braking limit, yawed and pitched a little; the pose where the park's coast had
    /// decayed) into the park pose, where every leg is at its lowest command. The pose
    /// blend takes a leg below that on the way (the output limiter shaped 821 ticks of that
    /// park); blended leg by leg, no leg leaves the range of its two ends, and the pose
    /// solved from the lengths gives them back to 1e-12 m.
    #[test]
    fn a_park_blended_leg_by_leg_keeps_every_leg_above_its_lowest_command() {
        let params = test_params();
        let g = &params.geometry;
        let from = Pose {
            x: -0.011805,
            y: 0.555630,
            z: 0.244267,
            psi: 0.052436,
            theta: 0.027615,
            phi: 0.012470,
        };
        let park = params.park_pose();
        let lo = kinematics::lengths(g, &park)
            .iter()
            .fold(f64::INFINITY, |m, &l| m.min(l));
        let (lf, lp) = (kinematics::lengths(g, &from), kinematics::lengths(g, &park));
        let mut pose_blend_lowest = f64::INFINITY;
        let mut guess = from;
        for k in 0..=1000 {
            let s = min_jerk(k as f64 / 1000.0);
            let lerp = crate::coast::lerp_pose(&from, &park, s);
            for l in kinematics::lengths(g, &lerp) {
                pose_blend_lowest = pose_blend_lowest.min(l);
            }
            let (p, l) = leg_blend(g, &from, &park, s, &lerp).unwrap();
            for i in 0..6 {
                let (a, b) = (lf[i].min(lp[i]), lf[i].max(lp[i]));
                assert!(l[i] >= a - 1e-12 && l[i] <= b + 1e-12, "leg {i} at s = {s}");
            }
            let back = kinematics::lengths(g, &p);
            assert!((0..6).all(|i| (back[i] - l[i]).abs() < 1e-12), "s = {s}");
            guess = p;
        }
        assert!(
            pose_blend_lowest < lo - 1e-3,
            "the pose blend dips {} mm below the lowest command",
            (lo - pose_blend_lowest) * 1e3
        );
        let (end, want) = (guess.to_array(), park.to_array());
        assert!(
            (0..6).all(|i| (end[i] - want[i]).abs() < 1e-12),
            "ends at park: {guess:?}"
        );
    }

    /// A move from a pose with a leg past the stroke (a coasting park's end may carry one
    /// there) is still blended leg by leg: the solve accepts the lengths (with the solver's
    /// default 5 mm margin it refused them, and the move switched to the pose blend for
    /// some ticks and back, a 4.3 mm step at the switch).
    #[test]
    fn a_move_from_past_the_stroke_stays_blended_leg_by_leg() {
        let params = test_params();
        let g = &params.geometry;
        let past = |z: f64| {
            let p = Pose { z, ..Pose::NEUTRAL };
            kinematics::lengths(g, &p)
                .iter()
                .fold(f64::MIN, |m, &l| m.max(l))
                - g.l_max()
        };
        // Up (z negative) until the longest leg is 20 mm past l_max.
        let (mut lo, mut hi) = (-2.0, 0.0);
        for _ in 0..60 {
            let mid = 0.5 * (lo + hi);
            if past(mid) > 0.02 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let from = Pose {
            z: lo,
            ..Pose::NEUTRAL
        };
        assert!((past(lo) - 0.02).abs() < 1e-6);
        for k in 0..=10 {
            let s = k as f64 / 10.0;
            let guess = crate::coast::lerp_pose(&from, &Pose::NEUTRAL, s);
            assert!(
                leg_blend(g, &from, &Pose::NEUTRAL, s, &guess).is_some(),
                "s = {s}"
            );
        }
    }

    /// A park during the engage rise starts from the pose commanded (the legs' blend), not
    /// from the supervisor's pose blend, which is up to 21 mm away mid-engage: the park's
    /// first targets change no faster than the engage's own (without the write-back, a
    /// 12.9 mm step in one tick against the ramp's 2.2 mm, left to the limiter).
    #[test]
    fn a_park_during_the_engage_continues_from_the_commanded_pose() {
        let mut rig = Rig::new();
        rig.run(5);
        rig.command(Command::Engage).unwrap();
        let mut targets = Vec::new();
        for _ in 0..300 {
            rig.run(1);
            targets.push(rig.engine.lengths_target);
        }
        rig.command(Command::Park).unwrap();
        for _ in 0..20 {
            rig.run(1);
            targets.push(rig.engine.lengths_target);
        }
        let step =
            |a: &[f64; 6], b: &[f64; 6]| (0..6).fold(0.0f64, |m, i| m.max((a[i] - b[i]).abs()));
        let ramp = step(&targets[299], &targets[298]);
        let worst = targets[299..]
            .windows(2)
            .map(|w| step(&w[1], &w[0]))
            .fold(0.0f64, f64::max);
        assert!(ramp > 1e-3, "mid-engage: {ramp} m a tick");
        assert!(
            worst <= ramp * 1.05,
            "{worst} m in a tick, the engage's {ramp} m"
        );
    }

    #[test]
    fn a_restart_seeds_where_the_moving_base_is_and_moves_it_only_on_park() {
        // The base stands away from park, its legs still moving down at 0.3 m/s (a daemon
        // died mid-flight); its driver follows every command sent, with the servo's lag
        // ignored (a kinematic base), and measures from the first tick.
        let mut e = Engine::new(test_params()).unwrap();
        let p = *e.limiter().params();
        let mut base = [3.30, 3.34, 3.01, 3.30, 3.34, 3.01];
        let mut v = [-0.3; 6];
        let mut sent: Vec<[f64; 6]> = Vec::new();
        let mut first_sent = None;
        for k in 0..600u64 {
            let now = 1_000_000_000 + k * 2_000_000;
            let fb = FeedbackInput {
                lengths_m: base,
                fault_bits: 0,
                arrival_ns: now,
                count: k + 1,
            };
            let out = e.tick(&TickInput {
                tick: k,
                now_ns: now,
                host: None,
                feedback: Some(fb),
                overrun_streak: 0,
            });
            if out.send {
                if first_sent.is_none() {
                    first_sent = Some((k, out.command.lengths_m, base));
                }
                sent.push(out.command.lengths_m);
                // The base follows the command (its velocity is then the command's).
                for i in 0..6 {
                    v[i] = (out.command.lengths_m[i] - base[i]) / p.dt_s;
                }
                base = out.command.lengths_m;
            } else {
                assert!(first_sent.is_none(), "a gap in the commands at tick {k}");
                for i in 0..6 {
                    base[i] += v[i] * p.dt_s;
                }
            }
            if k == 300 {
                assert_eq!(e.supervisor().state(), State::Unparked);
                let snap = e.snapshot(LoopSummary::default(), 0, 0, 0);
                assert!(!snap.parked);
                assert!(e.is_commanding());
            }
        }
        let (k0, cmd0, meas0) = first_sent.expect("never seeded");
        // Seeded after four packets over 6 ms, at the measured lengths (+ one tick of motion).
        assert!(k0 <= 5, "first command at tick {k0}");
        for i in 0..6 {
            assert!(
                (cmd0[i] - meas0[i]).abs() < 2e-3,
                "leg {i}: {} vs {}",
                cmd0[i],
                meas0[i]
            );
        }
        // The velocity was taken over: the first step is the motion's own (no step to rest).
        let v0 = (sent[1][0] - sent[0][0]) / p.dt_s;
        assert!((v0 + 0.3).abs() < 0.05, "first velocity {v0}");
        // Held away from park: nothing moved it there.
        let held = *sent.last().unwrap();
        assert!(held.iter().all(|l| *l > p.lo_m + 0.3));
        let mut rig_cmds = sent.clone();
        // Park, on the operator's command: within the limits down to park, then Parked.
        e.handle(ControlMsg {
            id: 1,
            request: ControlRequest::Command(Command::Park),
        })
        .result
        .unwrap();
        assert_eq!(e.supervisor().state(), State::Parking);
        for k in 600..2000u64 {
            let now = 1_000_000_000 + k * 2_000_000;
            let out = e.tick(&TickInput {
                tick: k,
                now_ns: now,
                host: None,
                feedback: Some(FeedbackInput {
                    lengths_m: base,
                    fault_bits: 0,
                    arrival_ns: now,
                    count: k + 1,
                }),
                overrun_streak: 0,
            });
            assert!(out.send);
            base = out.command.lengths_m;
            rig_cmds.push(base);
        }
        assert_eq!(e.supervisor().state(), State::Parked);
        assert!(base.iter().all(|l| (l - p.lo_m).abs() < 1e-6));
        let mut rig = Rig::new();
        rig.cmds = rig_cmds;
        rig.engine = e;
        rig.assert_limits();
    }

    #[test]
    fn nothing_is_sent_before_feedback_and_a_base_found_at_park_is_parked() {
        let mut rig = Rig::new();
        rig.feedback_on = false;
        let out = rig.engine.tick(&TickInput {
            tick: 0,
            now_ns: 1_000_000_000,
            host: None,
            feedback: None,
            overrun_streak: 0,
        });
        assert!(!out.send);
        assert_eq!(out.command.state, State::Unparked);
        rig.tick = 1;
        rig.feedback_on = true;
        rig.run(20);
        assert_eq!(rig.engine.supervisor().state(), State::Parked);
        let snap = rig.engine.snapshot(LoopSummary::default(), 0, 0, 0);
        assert!(snap.parked);
        // Feedback lost at rest: Unparked, and no command until it is back.
        rig.feedback_on = false;
        rig.run(150);
        assert_eq!(rig.engine.supervisor().state(), State::Unparked);
        assert!(!rig.engine.is_commanding());
        rig.feedback_on = true;
        rig.run(20);
        assert_eq!(rig.engine.supervisor().state(), State::Parked);
    }

    #[test]
    fn park_pose_with_margin_has_every_leg_at_the_lowest_command() {
        let g = Geometry::langley_default();
        let p = park_pose_at(&g, g.l_min() + 0.01);
        for l in kinematics::lengths(&g, &p) {
            assert!((l - (g.l_min() + 0.01)).abs() < 1e-9, "{l}");
        }
    }

    #[test]
    fn engage_fly_host_loss_and_park_stay_inside_the_limits() {
        let mut rig = Rig::new();
        rig.run(10);
        rig.command(Command::Engage).unwrap();
        rig.run(600);
        assert_eq!(rig.engine.supervisor().state(), State::Engaged);
        // A sustained surge tilts the cab; then the host goes silent: fade to neutral.
        let mut s = AircraftState::level();
        s.specific_force_mps2.x = 2.0;
        rig.host = Some(s);
        rig.run(1500);
        let tilted = rig.engine.pose_cmd.theta;
        assert!(tilted > 0.01, "tilt {tilted}");
        rig.host = None;
        rig.run(10);
        assert!(rig.engine.pose_cmd.theta > 0.9 * tilted);
        // The fade-out coasts into a ramp to neutral as long as the legs need from 21° of
        // tilt, where the 0.5 s fade of these settings would turn the cab at up to
        // 1.875 · 0.37 rad / 0.5 s = 80°/s (the limiter shaped that), never the limiter.
        let limited = rig.engine.limited_ticks();
        rig.run(1000);
        assert!(
            rig.engine.pose_cmd.theta > 0.01,
            "{}",
            rig.engine.pose_cmd.theta
        );
        rig.run(1000);
        assert!(rig.engine.pose_cmd.theta.abs() < 1e-9);
        assert_eq!(rig.engine.limited_ticks(), limited);
        assert!(!rig.engine.host_live);
        rig.command(Command::Park).unwrap();
        // 1 s of ramp, then the limiter (0.61 m/s for 0.64 m) catches up.
        rig.run(400);
        assert_eq!(rig.engine.supervisor().state(), State::Parking);
        rig.run(600);
        assert_eq!(rig.engine.supervisor().state(), State::Parked);
        assert!(rig.engine.settled());
        rig.assert_limits();
    }

    /// The status contract the end-to-end test reads (`tests/faults.rs`): a cue gain of zero
    /// comes with a neutral command, exactly, from the first such tick. Before, the gain ran
    /// one tick ahead of the fade-out's ramp, and a status caught on that tick showed a gain
    /// of zero with the cab 1.3e-9 m short of neutral. Also with a fade shorter than the
    /// coast's decay (0.05 s against 0.6 s): the ramp then lasts the decay, so the coast's
    /// stage is gone before its last target.
    #[test]
    fn a_faded_out_cue_commands_neutral_exactly_from_the_first_tick_at_zero_gain() {
        // The short fade on a small manoeuvre: the legs would allow a short ramp too.
        for (fade_s, amp) in [(0.5, 1.0), (0.05, 0.02)] {
            let mut params = test_params();
            params.host_watchdog.fade_s = fade_s;
            let mut rig = Rig::with_engine(Engine::new(params).unwrap());
            rig.run(10);
            rig.command(Command::Engage).unwrap();
            rig.run(600);
            assert_eq!(rig.engine.supervisor().state(), State::Engaged);
            // A manoeuvre, so that the cab moves when the host goes silent.
            for k in 0..1500u32 {
                let t = f64::from(k) / 500.0;
                let mut s = AircraftState::level();
                s.specific_force_mps2.x = amp * 1.5 * (1.3 * t).sin();
                s.specific_force_mps2.y = amp * (0.9 * t).cos();
                s.rates_radps.x = amp * 0.2 * (1.7 * t).sin();
                rig.host = Some(s);
                rig.run(1);
            }
            assert!(rig.engine.pose_cmd.x.abs() + rig.engine.pose_cmd.phi.abs() > amp * 1e-3);
            rig.host = None;
            let limited = rig.engine.limited_ticks();
            let (mut prev, mut at_zero, mut above_zero) = (1.0, 0, 0);
            for _ in 0..4000 {
                rig.run(1);
                let g = rig.engine.fade.gain();
                assert!(
                    g <= prev,
                    "the gain rose from {prev} to {g} (fade {fade_s} s)"
                );
                prev = g;
                if g == 0.0 {
                    at_zero += 1;
                    assert_eq!(
                        rig.engine.pose_cmd.to_array(),
                        Pose::NEUTRAL.to_array(),
                        "tick {at_zero} at zero gain (fade {fade_s} s)"
                    );
                } else {
                    above_zero += 1;
                }
            }
            assert!(at_zero > 1000, "{at_zero} ticks at zero gain");
            // The rig's host is lost at once (no input, no watchdog timeout); the fade-out
            // ran at least its fade and the coast's decay (301 ticks; 75 without that bound
            // on the small manoeuvre).
            assert!(
                above_zero >= 301,
                "{above_zero} ticks faded (fade {fade_s} s)"
            );
            assert_eq!(rig.engine.limited_ticks(), limited, "fade {fade_s} s");
        }
    }

    #[test]
    fn a_leg_offset_raises_a_following_error_and_parks() {
        let mut rig = Rig::new();
        rig.run(5);
        rig.command(Command::Engage).unwrap();
        rig.run(600);
        rig.feedback_offset[2] = 0.08;
        rig.run(120);
        assert_eq!(rig.engine.supervisor().state(), State::Engaged);
        rig.run(20);
        assert_eq!(
            rig.engine.supervisor().fault(),
            Some(FaultCause::FollowingError { leg: 3 })
        );
        rig.run(1000);
        assert!(rig.engine.supervisor().is_parked());
        rig.assert_limits();
        let park = rig.engine.limiter().params().lo_m;
        assert!(rig
            .cmds
            .last()
            .unwrap()
            .iter()
            .all(|l| (l - park).abs() < 1e-6));
    }

    #[test]
    fn lost_feedback_raises_a_timeout_and_engage_needs_feedback() {
        let mut rig = Rig::new();
        rig.feedback_on = false;
        rig.run(5);
        assert_eq!(
            rig.command(Command::Engage),
            Err(AckError::Rejected(crate::Rejection::NoFeedback))
        );
        rig.feedback_on = true;
        rig.run(5);
        rig.command(Command::Engage).unwrap();
        rig.run(300);
        rig.feedback_on = false;
        rig.run(99);
        assert_eq!(rig.engine.supervisor().state(), State::Engaging);
        rig.run(5);
        assert_eq!(
            rig.engine.supervisor().fault(),
            Some(FaultCause::FeedbackTimeout)
        );
        rig.run(700);
        rig.assert_limits();
    }

    #[test]
    fn an_overrun_streak_and_an_inverse_failure_fault_and_park() {
        let mut rig = Rig::new();
        rig.run(5);
        rig.command(Command::Engage).unwrap();
        rig.run(100);
        rig.overrun_streak = 49;
        rig.run(1);
        assert_eq!(rig.engine.supervisor().fault(), None);
        rig.overrun_streak = 50;
        rig.run(1);
        assert_eq!(
            rig.engine.supervisor().fault(),
            Some(FaultCause::OverrunStreak)
        );
        rig.overrun_streak = 0;
        rig.run(1000);
        assert!(rig.engine.settled());
        assert_eq!(
            rig.command(Command::ResetFault),
            Ok(()),
            "the cause has cleared"
        );

        // The Newton iteration converges almost everywhere in the range from a warm start;
        // to make it fail, allow it a single step and jump the feedback far away.
        let g = Geometry::langley_default();
        let bad = [
            g.l_min() + 0.01,
            g.l_max() - 0.01,
            g.l_min() + 0.01,
            g.l_max() - 0.01,
            g.l_min() + 0.01,
            g.l_max() - 0.01,
        ];
        let one_step = NewtonOptions {
            max_iterations: 1,
            ..NewtonOptions::default()
        };
        assert!(kinematics::solve(&g, &bad, &Pose::NEUTRAL, &one_step).is_err());
        rig.engine.meas_tracker = InverseTracker::new(Pose::NEUTRAL, one_step);
        rig.command(Command::Engage).unwrap();
        rig.run(100);
        rig.feedback_override = Some(bad);
        rig.run(1);
        assert_eq!(
            rig.engine.supervisor().fault(),
            Some(FaultCause::InverseFailure)
        );
        assert_eq!(
            rig.command(Command::ResetFault),
            Err(AckError::Rejected(Rejection::CauseActive))
        );
        rig.feedback_override = None;
        rig.run(1000);
        rig.assert_limits();
    }

    #[test]
    fn set_params_only_while_parked_or_in_hold() {
        let mut rig = Rig::new();
        rig.run(5);
        let set = |rig: &mut Rig| {
            rig.engine
                .handle(ControlMsg {
                    id: 7,
                    request: ControlRequest::SetParams(WashoutParams::table_v().into()),
                })
                .result
        };
        assert_eq!(set(&mut rig), Ok(()));
        rig.command(Command::Engage).unwrap();
        rig.run(10);
        assert_eq!(set(&mut rig), Err(AckError::ParamsNotNow(State::Engaging)));
        rig.run(600);
        rig.command(Command::Hold).unwrap();
        assert_eq!(set(&mut rig), Ok(()));
        rig.run(400);
        rig.command(Command::Resume).unwrap();
        rig.run(100);
        rig.assert_limits();
    }
}

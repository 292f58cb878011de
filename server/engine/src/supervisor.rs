//! The safety state machine (supervisor): which pose the base should be at, in which state,
//! and why it changed.
//!
//! ```text
//!   Parked ──engage──▶ Engaging ──(engage_s)──▶ Engaged ◀──hold/resume──▶ Hold
//!     ▲                   │ park                  │ park                   │ park
//!     └──(park_s)── Parking ◀─────────────────────┴────────────────────────┘
//!   any state ──fault──▶ Fault (latched; the base parks under control) ──reset-fault──▶ Parked
//!
//!   Unparked ──feedback: found at park──▶ Parked ──feedback lost──▶ Unparked
//!   Unparked ──engage──▶ Engaging          Unparked ──park──▶ Parking
//! ```
//!
//! The supervisor starts in Unparked: nothing is known of the base until the driver's
//! feedback has seeded the engine (issue 14 item 1, [`crate::seed`]). A base found at park
//! (every measured length within [`PARK_TOLERANCE_M`] of the park lengths) is Parked; one
//! found away from park stays Unparked, at rest where it was found, until the operator's
//! `park` (down to park) or `engage` (up to neutral) moves it — nothing moves it on its own,
//! not even a shutdown. A fault's reset ends in Parked or Unparked by the same rule.
//!
//! Moves between poses (engage rise, park return, the park after a fault) follow the quintic
//! minimum-jerk profile `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`, which starts and ends at rest, so the
//! target itself has no step in position, velocity or acceleration; the engine blends the
//! legs with it between the move's two ends ([`Supervisor::move_ends`]), so no leg leaves
//! their range; the command limiter after it enforces the hard limits in every state anyway.
//!
//! Pure: ticks instead of a clock, no allocation; every transition is kept in a small fixed
//! ring with its reason.

use motiond_core::Pose;

use crate::coast::{lerp_pose, Coast};

/// A base is "at park" when every measured length is within this of its park length, m
/// (the limiter then closes the difference, within its limits).
pub const PARK_TOLERANCE_M: f64 = 3e-3;

/// The supervisor's states: the protocol's [`MotionState`](motiond_protocol::MotionState)
/// (Parked, Engaging, Engaged, Hold, Parking, Fault), so the driver packet, status and log
/// all speak the same enum.
pub use motiond_protocol::MotionState as State;

/// Where a non-finite value was found.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum NonFiniteSource {
    /// The washout output (pose or lengths).
    Cue,
    /// The target pose or its lengths.
    Target,
    /// The measured lengths from the driver.
    Feedback,
    /// The measured pose from the inverse transform.
    MeasuredPose,
}

impl NonFiniteSource {
    /// Short name.
    pub fn name(self) -> &'static str {
        match self {
            NonFiniteSource::Cue => "washout output",
            NonFiniteSource::Target => "target",
            NonFiniteSource::Feedback => "driver feedback",
            NonFiniteSource::MeasuredPose => "measured pose",
        }
    }
}

/// Why a fault was raised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum FaultCause {
    /// No driver feedback for longer than the configured timeout while the base is moving.
    FeedbackTimeout,
    /// A leg's measured length differed from its command by more than the threshold for
    /// longer than the set time (leg 1..=6).
    FollowingError { leg: u8 },
    /// The inverse transform of the measured lengths failed.
    InverseFailure,
    /// A non-finite value appeared.
    NonFinite(NonFiniteSource),
    /// A measured length lies outside the actuator range (leg 1..=6).
    MeasuredOutOfRange { leg: u8 },
    /// Too many consecutive overrun ticks.
    OverrunStreak,
    /// The driver reports a fault (its fault bits, `motiond_protocol::driver::faults`).
    DriverFault { bits: u32 },
    /// The fixed-rate thread stalled longer than `safety.stall_fault_ms` (ms stalled).
    Stall { ms: u32 },
}

impl FaultCause {
    /// Stable machine-readable code (status JSON `fault`).
    pub fn code(self) -> &'static str {
        match self {
            FaultCause::FeedbackTimeout => "feedback_timeout",
            FaultCause::FollowingError { .. } => "following_error",
            FaultCause::InverseFailure => "inverse_failure",
            FaultCause::NonFinite(_) => "non_finite",
            FaultCause::MeasuredOutOfRange { .. } => "measured_out_of_range",
            FaultCause::OverrunStreak => "overrun_streak",
            FaultCause::DriverFault { .. } => "driver_fault",
            FaultCause::Stall { .. } => "stall",
        }
    }
}

impl std::fmt::Display for FaultCause {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            FaultCause::FeedbackTimeout => write!(f, "driver feedback timeout"),
            FaultCause::FollowingError { leg } => write!(f, "following error on leg {leg}"),
            FaultCause::InverseFailure => write!(f, "inverse transform failed"),
            FaultCause::NonFinite(s) => write!(f, "non-finite value in the {}", s.name()),
            FaultCause::MeasuredOutOfRange { leg } => {
                write!(f, "measured length of leg {leg} out of range")
            }
            FaultCause::OverrunStreak => write!(f, "overrun streak"),
            FaultCause::DriverFault { bits } => {
                write!(f, "the driver reports a fault (bits {bits:#x})")
            }
            FaultCause::Stall { ms } => {
                write!(f, "the pipeline thread stalled for {ms} ms")
            }
        }
    }
}

/// An operator (or signal) command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Command {
    Engage,
    Park,
    Hold,
    Resume,
    ResetFault,
    /// SIGTERM/SIGINT: park.
    Shutdown,
}

impl Command {
    /// Name as in the control protocol.
    pub fn name(self) -> &'static str {
        match self {
            Command::Engage => "engage",
            Command::Park => "park",
            Command::Hold => "hold",
            Command::Resume => "resume",
            Command::ResetFault => "reset-fault",
            Command::Shutdown => "shutdown",
        }
    }
}

/// Why a command was refused.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Rejection {
    /// Not allowed in this state.
    WrongState(State),
    /// Engage needs fresh driver feedback.
    NoFeedback,
    /// Reset-fault while the park after the fault is still moving.
    StillMoving,
    /// Reset-fault while the fault's cause is still present.
    CauseActive,
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Rejection::WrongState(s) => write!(f, "not allowed while {}", s.name()),
            Rejection::NoFeedback => write!(f, "no fresh driver feedback"),
            Rejection::StillMoving => write!(f, "the base is still parking"),
            Rejection::CauseActive => write!(f, "the cause of the fault is still present"),
        }
    }
}

/// Why a transition happened.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Reason {
    Command(Command),
    EngageComplete,
    ParkComplete,
    Fault(FaultCause),
    /// The driver's feedback seeded the engine: the base was found at park, or away from it
    /// (the worst leg's distance from its park length, mm).
    Found {
        at_park: bool,
        away_mm: u32,
    },
    /// No fresh feedback while at rest: the engine stopped commanding and waits for the
    /// driver to seed it again.
    FeedbackLost,
}

impl std::fmt::Display for Reason {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Reason::Command(c) => write!(f, "command {}", c.name()),
            Reason::EngageComplete => write!(f, "engage complete"),
            Reason::ParkComplete => write!(f, "park complete"),
            Reason::Fault(c) => write!(f, "fault: {c}"),
            Reason::Found { at_park: true, .. } => {
                write!(f, "driver feedback: the base was found at park")
            }
            Reason::Found { away_mm, .. } => write!(
                f,
                "driver feedback: the base was found {away_mm} mm away from park and stays \
                 there; `park` or `engage` moves it"
            ),
            Reason::FeedbackLost => write!(
                f,
                "driver feedback lost at rest: no command until the driver answers again"
            ),
        }
    }
}

/// One state change.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Transition {
    /// Running number of the transition (1, 2, …).
    pub seq: u64,
    /// Pipeline tick at which it happened.
    pub tick: u64,
    pub from: State,
    pub to: State,
    pub reason: Reason,
}

/// Number of transitions kept for status.
pub const TRANSITION_RING: usize = 16;

/// The last [`TRANSITION_RING`] transitions, newest last.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TransitionLog {
    ring: [Option<Transition>; TRANSITION_RING],
    count: u64,
}

impl Default for TransitionLog {
    fn default() -> Self {
        TransitionLog {
            ring: [None; TRANSITION_RING],
            count: 0,
        }
    }
}

impl TransitionLog {
    fn push(&mut self, tick: u64, from: State, to: State, reason: Reason) {
        self.count += 1;
        let t = Transition {
            seq: self.count,
            tick,
            from,
            to,
            reason,
        };
        self.ring[(self.count as usize - 1) % TRANSITION_RING] = Some(t);
    }

    /// Transitions so far (including those dropped from the ring).
    pub fn count(&self) -> u64 {
        self.count
    }

    /// The kept transitions, oldest first.
    pub fn iter(&self) -> impl DoubleEndedIterator<Item = &Transition> {
        let n = self.count as usize;
        let start = n.saturating_sub(TRANSITION_RING);
        (start..n).filter_map(move |k| self.ring[k % TRANSITION_RING].as_ref())
    }
}

/// Parameters of the supervisor, in ticks where time matters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SupervisorParams {
    /// Park → neutral rise, ticks (≥ 1).
    pub engage_ticks: u64,
    /// Neutral → park return, ticks (≥ 1).
    pub park_ticks: u64,
    /// An operator's park from the cue coasts on at the cue's velocity, decaying with this
    /// time constant, ticks (≥ 1; [`PARK_COAST_S`]).
    pub park_coast_ticks: u64,
    /// The park pose (every leg at the lowest allowed command).
    pub park_pose: Pose,
    /// No feedback for this many ticks while moving → fault.
    pub feedback_timeout_ticks: u64,
    /// Following error threshold, m.
    pub following_error_m: f64,
    /// Following error beyond the threshold for more than this many ticks → fault.
    pub following_error_ticks: u64,
    /// This many consecutive overruns → fault.
    pub overrun_fault_streak: u64,
    /// Physical actuator range `[l_min, l_max]`, m, widened by a tolerance for measurement.
    pub measured_range_m: (f64, f64),
}

/// The monitoring facts of one tick, from the pipeline.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Health {
    /// Ticks since the last driver feedback (`None`: never received).
    pub feedback_age_ticks: Option<u64>,
    /// The measured lengths, when a feedback packet has been received.
    pub measured_lengths_m: Option<[f64; 6]>,
    /// A new feedback packet arrived since the last tick (only new feedback says anything
    /// about the following error; stale feedback is the timeout's business).
    pub feedback_new: bool,
    /// The commanded lengths to compare them with.
    pub commanded_lengths_m: [f64; 6],
    /// The inverse transform of the latest feedback failed.
    pub inverse_failed: bool,
    /// A non-finite value was seen this tick.
    pub non_finite: Option<NonFiniteSource>,
    /// Consecutive overrun ticks up to now.
    pub overrun_streak: u64,
    /// Fault bits of the latest feedback.
    pub driver_fault_bits: u32,
    /// Per-leg following-error thresholds, m (velocity-aware, [`crate::following`]); a
    /// value below `following_error_m` (e.g. the default 0) means `following_error_m`.
    pub following_threshold_m: [f64; 6],
}

/// What the base should do this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Motion {
    /// Hold a pose (parked).
    Still(Pose),
    /// Move between two poses with the minimum-jerk profile.
    Ramp {
        from: Pose,
        to: Pose,
        start_tick: u64,
        ticks: u64,
    },
    /// Follow the (faded) washout cue around neutral.
    Cue,
    /// An operator's park from the cue: the last targets coast on into the minimum-jerk ramp
    /// to the park pose ([`Coast`]). The target's velocity runs on from the cue's, where a
    /// ramp from the frozen last target stopped it in one tick and left that step to the
    /// output limiter (on the bundled flight 8 ticks braked at the 0.6 g leg limit, the first
    /// 16 ms of the park).
    Coast(Coast),
}

/// The time constant of an operator's park coasting on at the cue's velocity, s
/// ([`Motion::Coast`]): the cue's speed decays within about three of them (0.6 s), adding
/// at most 0.2 s of it to the way (≤ 12 cm at the 0.61 m/s leg limit, about the stopping
/// distance the feasibility stage keeps at its planned deceleration), at a deceleration of
/// at most speed/0.2 s (≤ 3 m/s², half the 0.6 g leg limit).
pub const PARK_COAST_S: f64 = 0.2;

/// The most an operator's park coasts on, per pose component: `[x, y, z]` m and `[ψ, θ, φ]`
/// rad (0.2 s at 0.61 m/s, the leg velocity limit, and at 0.5 rad/s, beyond any rate cue).
/// The coast's velocity is the targets' last difference, clamped to this over the time
/// constant: a step in the targets before the park (not a velocity) coasts no farther.
pub const PARK_COAST_MAX_WAY: [f64; 6] = [0.122, 0.122, 0.122, 0.1, 0.1, 0.1];

/// A [`Motion::Ramp`]'s profile value at `tick`.
fn ramp_profile(tick: u64, start_tick: u64, ticks: u64) -> f64 {
    min_jerk(tick.saturating_sub(start_tick) as f64 / ticks as f64)
}

/// The quintic minimum-jerk profile `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵` on `τ ∈ [0, 1]` (clamped).
#[inline]
pub fn min_jerk(tau: f64) -> f64 {
    let t = tau.clamp(0.0, 1.0);
    t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
}

/// The peak speed of a [`min_jerk`] ramp over a way `d` in `T`, as a multiple of `d/T`
/// (`s'(½) = 15/8`).
pub const MIN_JERK_PEAK_SPEED: f64 = 1.875;

/// The shortest [`min_jerk`] ramp over the way `way_m` whose peak speed and acceleration
/// stay within `velocity_mps` and `accel_mps2`, s: speed peaks at 1.875·d/T, acceleration
/// at (10/√3)·d/T² (`s''` at `τ = ½ ∓ √3/6`).
pub fn min_jerk_duration_s(way_m: f64, velocity_mps: f64, accel_mps2: f64) -> f64 {
    (MIN_JERK_PEAK_SPEED * way_m / velocity_mps)
        .max((10.0 / 3f64.sqrt() * way_m / accel_mps2).sqrt())
}

/// The supervisor.
#[derive(Debug, Clone, Copy)]
pub struct Supervisor {
    params: SupervisorParams,
    state: State,
    fault: Option<FaultCause>,
    motion: Motion,
    last_target: Pose,
    /// The target before it (the last target's velocity, for an operator's park).
    prev_target: Pose,
    /// The tick of `last_target`.
    last_tick: u64,
    following_since: Option<u64>,
    log: TransitionLog,
}

impl Supervisor {
    /// A supervisor in Unparked, holding the park pose as a placeholder until the driver's
    /// feedback says where the base is ([`Supervisor::found`]).
    pub fn new(params: SupervisorParams) -> Supervisor {
        Supervisor {
            params,
            state: State::Unparked,
            fault: None,
            motion: Motion::Still(params.park_pose),
            last_target: params.park_pose,
            prev_target: params.park_pose,
            last_tick: 0,
            following_since: None,
            log: TransitionLog::default(),
        }
    }

    /// The current state.
    pub fn state(&self) -> State {
        self.state
    }

    /// The latched fault, if any.
    pub fn fault(&self) -> Option<FaultCause> {
        self.fault
    }

    /// The transitions kept.
    pub fn log(&self) -> &TransitionLog {
        &self.log
    }

    /// Whether the base is at rest on the park pose (parked, or a fault whose park finished).
    pub fn is_parked(&self) -> bool {
        matches!(self.motion, Motion::Still(_))
    }

    /// Whether the base is held (or being brought to rest) on the park pose itself.
    pub fn at_park(&self) -> bool {
        matches!(self.motion, Motion::Still(p) if p == self.params.park_pose)
    }

    /// While at rest (parked, unparked, or a fault whose park finished): hold `pose`, the
    /// pose of the commands now (while the engine brings a seeded, moving base to rest).
    pub fn hold_at(&mut self, pose: Pose) {
        if self.is_parked() {
            self.motion = Motion::Still(pose);
            self.last_target = pose;
            self.prev_target = pose;
        }
    }

    /// The driver's feedback seeded the engine and the base came to rest at `pose`: Parked
    /// when `at_park` (the park pose is then held), otherwise Unparked at `pose`; a fault
    /// stays latched. The finding is logged as a transition (also when the state stays).
    pub fn found(&mut self, tick: u64, pose: Pose, at_park: bool, away_mm: u32) {
        if !self.is_parked() {
            return;
        }
        let hold = if at_park { self.params.park_pose } else { pose };
        self.motion = Motion::Still(hold);
        self.last_target = hold;
        self.prev_target = hold;
        let to = match self.state {
            State::Fault => State::Fault,
            _ if at_park => State::Parked,
            _ => State::Unparked,
        };
        self.log
            .push(tick, self.state, to, Reason::Found { at_park, away_mm });
        self.state = to;
    }

    /// Feedback lost while at rest: Parked becomes Unparked (nothing is known any more); a
    /// fault stays latched.
    pub fn lost(&mut self, tick: u64) {
        let to = match self.state {
            State::Parked => State::Unparked,
            s => s,
        };
        self.log.push(tick, self.state, to, Reason::FeedbackLost);
        self.state = to;
    }

    /// Whether the washout cue is in use (engaged or hold).
    pub fn cue_active(&self) -> bool {
        matches!(self.motion, Motion::Cue)
    }

    fn go(&mut self, tick: u64, to: State, reason: Reason) {
        if to != self.state {
            self.log.push(tick, self.state, to, reason);
            self.state = to;
        }
    }

    fn ramp(&mut self, tick: u64, to: Pose, ticks: u64) {
        self.motion = Motion::Ramp {
            from: self.last_target,
            to,
            start_tick: tick,
            ticks: ticks.max(1),
        };
    }

    /// Apply an operator command at `tick`; `feedback_fresh` says whether the driver
    /// answers (engage needs it).
    pub fn command(
        &mut self,
        tick: u64,
        cmd: Command,
        feedback_fresh: bool,
    ) -> Result<(), Rejection> {
        use State::*;
        let p = self.params;
        match (cmd, self.state) {
            (Command::Engage, Parked | Parking | Unparked) => {
                if !feedback_fresh {
                    return Err(Rejection::NoFeedback);
                }
                self.ramp(tick, Pose::NEUTRAL, p.engage_ticks);
                self.go(tick, Engaging, Reason::Command(cmd));
                Ok(())
            }
            (Command::Engage, Engaging | Engaged | Hold) => Ok(()),
            (Command::Park | Command::Shutdown, Engaging | Engaged | Hold) => {
                if matches!(self.motion, Motion::Cue) {
                    self.motion = Motion::Coast(Coast::out_of(
                        self.last_target,
                        self.prev_target,
                        p.park_pose,
                        // The tick after the last target's, whether this command comes
                        // before or after this tick's target: one step of the coast from it.
                        self.last_tick + 1,
                        p.park_ticks,
                        p.park_coast_ticks,
                    ));
                } else {
                    self.ramp(tick, p.park_pose, p.park_ticks);
                }
                self.go(tick, Parking, Reason::Command(cmd));
                Ok(())
            }
            (Command::Park, Unparked) => {
                if !feedback_fresh {
                    return Err(Rejection::NoFeedback);
                }
                self.ramp(tick, p.park_pose, p.park_ticks);
                self.go(tick, Parking, Reason::Command(cmd));
                Ok(())
            }
            // A base away from park is moved only by the operator's park or engage.
            (Command::Park | Command::Shutdown, Parked | Parking | Fault | Unparked) => Ok(()),
            (Command::Hold, Engaged) => {
                self.go(tick, Hold, Reason::Command(cmd));
                Ok(())
            }
            (Command::Hold, Hold) | (Command::Resume, Engaged) => Ok(()),
            (Command::Resume, Hold) => {
                self.go(tick, Engaged, Reason::Command(cmd));
                Ok(())
            }
            (Command::ResetFault, Fault) => {
                if !self.is_parked() {
                    return Err(Rejection::StillMoving);
                }
                self.fault = None;
                self.following_since = None;
                let to = if self.at_park() { Parked } else { Unparked };
                self.go(tick, to, Reason::Command(cmd));
                Ok(())
            }
            (Command::ResetFault, _) => Ok(()),
            (_, s) => Err(Rejection::WrongState(s)),
        }
    }

    /// Raise a fault (latched; the first cause is kept). The base parks from where its
    /// target is.
    pub fn raise(&mut self, tick: u64, cause: FaultCause) {
        if self.state == State::Fault {
            return;
        }
        self.fault = Some(cause);
        if !self.is_parked() {
            self.ramp(tick, self.params.park_pose, self.params.park_ticks);
        }
        self.go(tick, State::Fault, Reason::Fault(cause));
    }

    /// The fault checks of one tick (see [`FaultCause`]); returns the fault raised, if any.
    pub fn check(&mut self, tick: u64, h: &Health) -> Option<FaultCause> {
        let p = self.params;
        let moving = matches!(
            self.state,
            State::Engaging | State::Engaged | State::Hold | State::Parking
        );
        let mut cause = None;
        if let Some(src) = h.non_finite {
            cause = Some(FaultCause::NonFinite(src));
        }
        if cause.is_none() && h.overrun_streak >= p.overrun_fault_streak {
            cause = Some(FaultCause::OverrunStreak);
        }
        if cause.is_none() && h.driver_fault_bits != 0 {
            cause = Some(FaultCause::DriverFault {
                bits: h.driver_fault_bits,
            });
        }
        if cause.is_none() && moving {
            let stale = h
                .feedback_age_ticks
                .is_none_or(|age| age > p.feedback_timeout_ticks);
            if stale {
                cause = Some(FaultCause::FeedbackTimeout);
            }
        }
        let fresh = h
            .feedback_age_ticks
            .is_some_and(|age| age <= p.feedback_timeout_ticks);
        if cause.is_none() && fresh {
            if let Some(meas) = h.measured_lengths_m {
                let (lo, hi) = p.measured_range_m;
                if let Some(leg) = meas.iter().position(|l| !(lo..=hi).contains(l)) {
                    cause = Some(FaultCause::MeasuredOutOfRange { leg: leg as u8 + 1 });
                }
                if cause.is_none() && h.inverse_failed {
                    cause = Some(FaultCause::InverseFailure);
                }
                if cause.is_none() && h.feedback_new {
                    // The leg furthest beyond its own threshold (velocity-aware).
                    let worst = (0..6)
                        .map(|i| {
                            let limit = h.following_threshold_m[i].max(p.following_error_m);
                            ((meas[i] - h.commanded_lengths_m[i]).abs() - limit, i)
                        })
                        .fold(
                            (f64::NEG_INFINITY, 0usize),
                            |a, b| {
                                if b.0 > a.0 {
                                    b
                                } else {
                                    a
                                }
                            },
                        );
                    if moving && worst.0 > 0.0 {
                        let since = *self.following_since.get_or_insert(tick);
                        if tick.saturating_sub(since) > p.following_error_ticks {
                            cause = Some(FaultCause::FollowingError {
                                leg: worst.1 as u8 + 1,
                            });
                        }
                    } else {
                        self.following_since = None;
                    }
                }
            }
        }
        if let Some(c) = cause {
            self.raise(tick, c);
        }
        cause
    }

    /// The target pose of this tick; `cue` is the faded washout pose around neutral, used
    /// while the motion follows the cue.
    pub fn target(&mut self, tick: u64, cue: &Pose) -> Pose {
        let target = match &self.motion {
            Motion::Still(pose) => *pose,
            Motion::Cue => *cue,
            &Motion::Ramp {
                from,
                to,
                start_tick,
                ticks,
            } => {
                let pose = lerp_pose(&from, &to, ramp_profile(tick, start_tick, ticks));
                if tick.saturating_sub(start_tick) >= ticks {
                    self.finish_ramp(tick, to);
                }
                pose
            }
            &Motion::Coast(coast) => {
                let pose = coast.pose(tick);
                if coast.done(tick) {
                    self.finish_ramp(tick, coast.to());
                }
                pose
            }
        };
        self.prev_target = self.last_target;
        self.last_target = target;
        self.last_tick = tick;
        target
    }

    /// The two ends of this tick's move and the profile's value `s`, where the motion is a
    /// move (a ramp, or a coast into one): [`Supervisor::target`] is `lerp(from, to, s)`
    /// by pose component. The engine blends the legs' lengths between the ends instead
    /// (`engine::leg_blend`). Call it before `target` for the same tick (which may end the
    /// move).
    pub fn move_ends(&self, tick: u64) -> Option<(Pose, Pose, f64)> {
        match &self.motion {
            &Motion::Ramp {
                from,
                to,
                start_tick,
                ticks,
            } => Some((from, to, ramp_profile(tick, start_tick, ticks))),
            Motion::Coast(coast) => Some(coast.ends(tick)),
            Motion::Still(_) | Motion::Cue => None,
        }
    }

    /// Replace this tick's target (after [`Supervisor::target`]) with the pose the engine
    /// commanded for it, so that a move started from here starts where the base was sent:
    /// the engine blends a move's legs ([`Supervisor::move_ends`]), not its pose.
    pub fn set_last_target(&mut self, pose: Pose) {
        self.last_target = pose;
    }

    /// The park is coasting out of the cue ([`Motion::Coast`]).
    pub fn coasting(&self) -> bool {
        matches!(self.motion, Motion::Coast(_))
    }

    /// The last two targets `[last, before]`.
    pub fn last_targets(&self) -> [Pose; 2] {
        [self.last_target, self.prev_target]
    }

    /// Report whether the limited commands have caught up with the target and are at rest;
    /// a finished park becomes Parked only then.
    pub fn settled(&mut self, tick: u64, settled: bool) {
        if settled && self.state == State::Parking && self.is_parked() {
            self.go(tick, State::Parked, Reason::ParkComplete);
        }
    }

    fn finish_ramp(&mut self, tick: u64, to: Pose) {
        match self.state {
            State::Engaging => {
                self.motion = Motion::Cue;
                self.go(tick, State::Engaged, Reason::EngageComplete);
            }
            // Parking ends in [`Supervisor::settled`], once the commands have caught up.
            State::Parking => self.motion = Motion::Still(to),
            _ => self.motion = Motion::Still(to),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params() -> SupervisorParams {
        SupervisorParams {
            engage_ticks: 100,
            park_ticks: 100,
            park_coast_ticks: 100,
            park_pose: Pose {
                z: 0.88,
                ..Pose::NEUTRAL
            },
            feedback_timeout_ticks: 10,
            following_error_m: 0.05,
            following_error_ticks: 5,
            overrun_fault_streak: 50,
            measured_range_m: (2.6, 4.15),
        }
    }

    fn healthy(cmd: [f64; 6]) -> Health {
        Health {
            feedback_age_ticks: Some(0),
            measured_lengths_m: Some(cmd),
            feedback_new: true,
            commanded_lengths_m: cmd,
            ..Health::default()
        }
    }

    #[test]
    fn engage_rises_smoothly_then_follows_the_cue_then_parks() {
        let mut s = Supervisor::new(params());
        assert_eq!(
            s.command(0, Command::Engage, false),
            Err(Rejection::NoFeedback)
        );
        s.command(0, Command::Engage, true).unwrap();
        assert_eq!(s.state(), State::Engaging);
        let cue = Pose {
            x: 0.1,
            ..Pose::NEUTRAL
        };
        let mut prev_z = 0.88;
        for k in 0..=100 {
            let t = s.target(k, &cue);
            assert!(t.z <= prev_z + 1e-12, "rising monotonically");
            prev_z = t.z;
        }
        assert!(prev_z.abs() < 1e-12);
        assert_eq!(s.state(), State::Engaged);
        assert_eq!(s.target(101, &cue), cue);
        s.command(102, Command::Hold, true).unwrap();
        assert_eq!(s.state(), State::Hold);
        s.command(103, Command::Resume, true).unwrap();
        assert_eq!(s.target(103, &cue), cue);
        s.command(104, Command::Park, true).unwrap();
        assert_eq!(s.state(), State::Parking);
        // The park starts from the last target, at rest as the cue was: no step.
        assert_eq!(s.target(104, &cue), cue);
        for k in 105..=204 {
            s.target(k, &cue);
        }
        assert_eq!(
            s.state(),
            State::Parking,
            "the commands have not caught up yet"
        );
        s.settled(204, false);
        assert_eq!(s.state(), State::Parking);
        s.settled(205, true);
        assert_eq!(s.state(), State::Parked);
        assert_eq!(s.target(205, &cue).z, 0.88);
        let reasons: Vec<_> = s.log().iter().map(|t| (t.to, t.reason)).collect();
        assert_eq!(reasons.len(), 6);
        assert_eq!(reasons[1], (State::Engaged, Reason::EngageComplete));
        assert_eq!(reasons[5], (State::Parked, Reason::ParkComplete));
    }

    /// An operator's park from a moving cue coasts out of it: the target's velocity runs on
    /// from the cue's and decays (a ramp from the frozen last target changed it by the cue's
    /// whole speed in one tick), the coast adds at most 0.2 s of the cue's speed to the way,
    /// and the park ends at rest on the park pose. A fault during it parks from the target.
    #[test]
    fn a_park_from_a_moving_cue_coasts_out_of_it_without_a_step() {
        // The default park (5 s) and coast (0.2 s) at 500 Hz.
        let p = SupervisorParams {
            park_ticks: 2500,
            park_coast_ticks: 100,
            ..params()
        };
        // 500 Hz; a cue surging at 2 rad/s, 0.1 m: up to 0.2 m/s, 0.4 m/s².
        let h = 0.002;
        let cue = |k: u64| Pose {
            x: 0.1 * (2.0 * k as f64 * h).sin(),
            ..Pose::NEUTRAL
        };
        // Parked at the cue's fastest (x ≈ 0, ẋ ≈ 0.2 m/s: 1571 ticks is one period).
        let k0 = 1571;
        let park_at = |s: &mut Supervisor| {
            s.command(0, Command::Engage, true).unwrap();
            for k in 0..k0 {
                s.target(k, &cue(k));
            }
            assert_eq!(s.state(), State::Engaged);
            s.command(k0, Command::Park, true).unwrap();
            assert_eq!(s.state(), State::Parking);
            assert!(!s.cue_active(), "the park does not follow the washout");
        };
        let mut s = Supervisor::new(p);
        park_at(&mut s);
        let (mut dv_max, mut az_max, mut x_max) = (0.0f64, 0.0f64, f64::MIN);
        let mut last = [cue(k0 - 1), cue(k0 - 2)];
        let mut v_last = (last[0].x - last[1].x) / h;
        // What the park sees of the washout after it starts is irrelevant: a wild cue.
        let wild = Pose {
            x: 1.0,
            theta: 0.3,
            ..Pose::NEUTRAL
        };
        for k in k0..=k0 + p.park_ticks {
            let t = s.target(k, &wild);
            let v = (t.x - last[0].x) / h;
            dv_max = dv_max.max((v - v_last).abs());
            az_max = az_max.max(((t.z - 2.0 * last[0].z + last[1].z) / (h * h)).abs());
            x_max = x_max.max(t.x);
            v_last = v;
            last = [t, last[0]];
        }
        // A ramp from the frozen last target would change the velocity by the cue's whole
        // 0.2 m/s in one tick; the coast by its deceleration's worth (0.2 m/s / 0.2 s · h).
        let frozen_step = (cue(k0 - 1).x - cue(k0 - 2).x) / h;
        assert!(frozen_step > 0.19, "the cue moves at {frozen_step} m/s");
        assert!(
            dv_max < 0.015 * frozen_step,
            "largest one-tick change of the x velocity {dv_max} m/s (frozen start: {frozen_step})"
        );
        // The coast adds at most 0.2 s of the speed to the way (here ≤ 0.04 m).
        let from = cue(k0 - 1).x;
        assert!(
            x_max - from <= 0.2 * frozen_step + 1e-9,
            "coasted {} m",
            x_max - from
        );
        assert!(x_max - from > 0.02, "coasted only {} m", x_max - from);
        // The z move to park is the min-jerk profile's own (peak 5.77·0.88 m / (5 s)²).
        assert!(
            az_max <= 5.7735 * 0.88 / 25.0 * 1.001,
            "z acceleration {az_max} m/s²"
        );
        // It ends at rest on the park pose.
        assert_eq!(s.target(k0 + p.park_ticks + 1, &wild), p.park_pose);
        s.settled(k0 + p.park_ticks + 1, true);
        assert_eq!(s.state(), State::Parked);

        // A fault half-way parks from the target: no step in position.
        let mut s = Supervisor::new(p);
        park_at(&mut s);
        for k in k0..k0 + 1000 {
            s.target(k, &wild);
        }
        let before = s.last_target;
        s.raise(k0 + 1000, FaultCause::OverrunStreak);
        assert_eq!(s.state(), State::Fault);
        let t = s.target(k0 + 1000, &wild);
        assert!((t.x - before.x).abs() < 1e-12 && (t.z - before.z).abs() < 1e-12);

        // A step in the targets just before the park (0.5 m in one tick: no velocity a
        // washout makes) coasts no farther than the bound.
        let mut s = Supervisor::new(p);
        s.command(0, Command::Engage, true).unwrap();
        for k in 0..=p.engage_ticks + 1 {
            s.target(k, &Pose::NEUTRAL);
        }
        let step = Pose {
            x: 0.5,
            theta: -0.2,
            ..Pose::NEUTRAL
        };
        let k1 = p.engage_ticks + 2;
        s.target(k1, &step);
        s.command(k1 + 1, Command::Park, true).unwrap();
        let (mut x_max, mut th_min) = (f64::MIN, f64::MAX);
        for k in k1 + 1..=k1 + 1 + p.park_ticks {
            let t = s.target(k, &wild);
            x_max = x_max.max(t.x);
            th_min = th_min.min(t.theta);
        }
        assert!(
            x_max <= 0.5 + PARK_COAST_MAX_WAY[0] + 1e-12,
            "x up to {x_max}"
        );
        assert!(
            th_min >= -0.2 - PARK_COAST_MAX_WAY[4] - 1e-12,
            "θ down to {th_min}"
        );
        assert!(
            x_max > 0.5 + 0.5 * PARK_COAST_MAX_WAY[0],
            "the clamped coast: {x_max}"
        );
    }

    /// The ramp's duration meets whichever limit binds, exactly: sampled finely, its peak
    /// speed and acceleration reach the binding limit within 1e-4 and never pass either.
    #[test]
    fn min_jerk_duration_meets_the_binding_limit() {
        for (way, v, a) in [(1.5, 0.488, 4.7), (0.01, 0.488, 0.05), (0.3, 0.2, 0.2)] {
            let t = min_jerk_duration_s(way, v, a);
            let n = 20_000;
            let h = t / n as f64;
            let x: Vec<f64> = (0..=n)
                .map(|k| way * min_jerk(k as f64 / n as f64))
                .collect();
            let vmax = x.windows(2).map(|w| (w[1] - w[0]) / h).fold(0.0, f64::max);
            let amax = x
                .windows(3)
                .map(|w| ((w[2] - 2.0 * w[1] + w[0]) / (h * h)).abs())
                .fold(0.0, f64::max);
            assert!(
                vmax <= v * (1.0 + 1e-4) && amax <= a * (1.0 + 1e-4),
                "{vmax} {amax}"
            );
            let binding = (vmax / v).max(amax / a);
            assert!((binding - 1.0).abs() < 1e-4, "{way} {v} {a}: {vmax} {amax}");
        }
    }

    #[test]
    fn min_jerk_is_a_rest_to_rest_profile() {
        assert_eq!(min_jerk(0.0), 0.0);
        assert_eq!(min_jerk(1.0), 1.0);
        assert!((min_jerk(0.5) - 0.5).abs() < 1e-15);
        let h = 1e-6;
        for tau in [0.0 + h, 1.0 - h] {
            let slope = (min_jerk(tau + h) - min_jerk(tau - h)) / (2.0 * h);
            assert!(slope.abs() < 1e-4, "slope {slope} at {tau}");
        }
        // Peak slope 15/8 at the middle.
        let slope = (min_jerk(0.5 + h) - min_jerk(0.5 - h)) / (2.0 * h);
        assert!((slope - 1.875).abs() < 1e-6);
    }

    #[test]
    fn feedback_timeout_only_faults_while_moving_and_latches() {
        let mut s = Supervisor::new(params());
        let mut h = healthy([3.0; 6]);
        h.feedback_age_ticks = None;
        assert_eq!(s.check(0, &h), None, "parked without a driver is fine");
        s.command(0, Command::Engage, true).unwrap();
        h.feedback_age_ticks = Some(10);
        assert_eq!(s.check(1, &h), None);
        h.feedback_age_ticks = Some(11);
        assert_eq!(s.check(2, &h), Some(FaultCause::FeedbackTimeout));
        assert_eq!(s.state(), State::Fault);
        assert_eq!(s.fault(), Some(FaultCause::FeedbackTimeout));
        // Reset is refused until the park finished.
        assert_eq!(
            s.command(3, Command::ResetFault, true),
            Err(Rejection::StillMoving)
        );
        assert_eq!(
            s.command(3, Command::Engage, true),
            Err(Rejection::WrongState(State::Fault))
        );
        for k in 3..=103 {
            s.target(k, &Pose::NEUTRAL);
        }
        assert!(s.is_parked());
        assert_eq!(s.state(), State::Fault);
        s.command(104, Command::ResetFault, true).unwrap();
        assert_eq!(s.state(), State::Parked);
        assert_eq!(s.fault(), None);
    }

    #[test]
    fn following_error_needs_to_persist() {
        let mut s = Supervisor::new(params());
        s.command(0, Command::Engage, true).unwrap();
        let mut h = healthy([3.0; 6]);
        h.measured_lengths_m = Some([3.0, 3.0, 3.06, 3.0, 3.0, 3.0]);
        for k in 1..=5 {
            assert_eq!(s.check(k, &h), None);
        }
        // A good tick restarts the timer.
        assert_eq!(s.check(6, &healthy([3.0; 6])), None);
        for k in 7..=10 {
            assert_eq!(s.check(k, &h), None);
        }
        // Ticks without new feedback neither count nor reset; time still passes.
        let stale = Health {
            feedback_new: false,
            ..healthy([3.0; 6])
        };
        assert_eq!(s.check(11, &stale), None);
        assert_eq!(s.check(12, &h), None);
        assert_eq!(s.check(13, &h), Some(FaultCause::FollowingError { leg: 3 }));
    }

    #[test]
    fn each_other_fault_class_is_detected() {
        let cases: [(Health, FaultCause); 5] = [
            (
                Health {
                    driver_fault_bits: 1,
                    ..healthy([3.0; 6])
                },
                FaultCause::DriverFault { bits: 1 },
            ),
            (
                Health {
                    non_finite: Some(NonFiniteSource::Feedback),
                    ..healthy([3.0; 6])
                },
                FaultCause::NonFinite(NonFiniteSource::Feedback),
            ),
            (
                Health {
                    measured_lengths_m: Some([3.0, 3.0, 3.0, 3.0, 3.0, 4.2]),
                    ..healthy([3.0; 6])
                },
                FaultCause::MeasuredOutOfRange { leg: 6 },
            ),
            (
                Health {
                    inverse_failed: true,
                    ..healthy([3.0; 6])
                },
                FaultCause::InverseFailure,
            ),
            (
                Health {
                    overrun_streak: 50,
                    ..healthy([3.0; 6])
                },
                FaultCause::OverrunStreak,
            ),
        ];
        for (h, cause) in cases {
            let mut s = Supervisor::new(params());
            s.command(0, Command::Engage, true).unwrap();
            assert_eq!(s.check(1, &healthy([3.0; 6])), None);
            assert_eq!(s.check(2, &h), Some(cause));
            assert_eq!(s.state(), State::Fault);
            // The fault parks from the current target: the target keeps moving smoothly.
            let t = s.target(3, &Pose::NEUTRAL);
            assert!(t.is_finite());
        }
    }

    #[test]
    fn a_base_found_away_stays_unparked_until_park_or_engage() {
        let mut s = Supervisor::new(params());
        assert_eq!(s.state(), State::Unparked);
        assert_eq!(
            s.command(0, Command::Park, false),
            Err(Rejection::NoFeedback)
        );
        assert_eq!(
            s.command(0, Command::Engage, false),
            Err(Rejection::NoFeedback)
        );
        let away = Pose {
            z: 0.4,
            ..Pose::NEUTRAL
        };
        s.found(1, away, false, 300);
        assert_eq!(s.state(), State::Unparked);
        assert_eq!(s.target(2, &Pose::NEUTRAL), away);
        assert!(!s.at_park());
        s.command(3, Command::Shutdown, true).unwrap();
        assert_eq!(s.state(), State::Unparked, "a shutdown does not move it");
        s.command(3, Command::Park, true).unwrap();
        assert_eq!(s.state(), State::Parking);
        // The park starts where the base was found: no step.
        assert_eq!(s.target(3, &Pose::NEUTRAL), away);
        for k in 4..=103 {
            s.target(k, &Pose::NEUTRAL);
        }
        s.settled(104, true);
        assert_eq!(s.state(), State::Parked);
        assert!(s.at_park());
        s.lost(105);
        assert_eq!(s.state(), State::Unparked);
        s.found(106, params().park_pose, true, 0);
        assert_eq!(s.state(), State::Parked);
        let reasons: Vec<_> = s.log().iter().map(|t| t.reason).collect();
        assert!(reasons.contains(&Reason::Found {
            at_park: false,
            away_mm: 300
        }));
        // A fault whose base is then found away resets to Unparked, not Parked.
        s.raise(107, FaultCause::FeedbackTimeout);
        s.found(108, away, false, 300);
        assert_eq!(s.state(), State::Fault);
        s.command(109, Command::ResetFault, true).unwrap();
        assert_eq!(s.state(), State::Unparked);
    }

    #[test]
    fn the_ring_keeps_the_newest_transitions() {
        let mut s = Supervisor::new(params());
        for k in 0..20u64 {
            s.command(k * 300, Command::Engage, true).unwrap();
            s.command(k * 300 + 1, Command::Park, true).unwrap();
        }
        assert_eq!(s.log().count(), 40);
        let kept: Vec<_> = s.log().iter().map(|t| t.seq).collect();
        assert_eq!(kept, (25..=40).collect::<Vec<_>>());
    }
}

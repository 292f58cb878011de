//! The engine of motiond: one pure tick from the newest host sample and driver feedback to
//! one actuator command, the same in the daemon, `motiond replay`, the demo and the
//! benchmarks. No clock, no socket, no thread: time is the tick index on a fixed grid and
//! the caller's `now_ns`.
//!
//! - [`engine`]: [`Engine::tick`], one method per phase (monitoring, fault checks, cue,
//!   command, felt cue);
//! - [`params`]: its settings, taken whole from the configuration's sections;
//! - [`cueing`]: the cueing algorithm the configuration selects (core's [`Cueing`] seam;
//!   the engine is generic over it, [`Selected`] by default);
//! - [`supervisor`]: the state machine that decides where the base should be;
//! - [`fade`]: the cue fade of the host-loss watchdog;
//! - [`host_events`]: a paused host, a reset or a teleport, a replay restart: detected and
//!   faded out with that fade, never cued;
//! - [`intensity`]: the master intensity on the cue input, blended over a second;
//! - [`limiter_activity`]: the limiter's counts, ordinary and after a start or a stall;
//! - [`limiter`]: the actuator command limiter applied to every command in every state;
//! - [`seed`]: the limiter's seed from the driver's feedback (no command before it);
//! - [`following`]: the velocity-aware following-error thresholds;
//! - [`messages`]: what crosses the engine's boundary (all `Copy`, no heap).

pub mod coast;
pub mod cueing;
pub mod engine;
pub mod fade;
pub mod following;
pub mod host_events;
pub mod intensity;
pub mod limiter;
pub mod limiter_activity;
pub mod messages;
pub mod params;
pub mod seed;
pub mod supervisor;

pub use cueing::{
    Algorithm, CueOutput, Cueing, DefaultCueing, LangleyWashout, Selected, SelectedOutput,
    SelectedParams,
};
pub use engine::{Engine, TickInput, TickOutput, TickProbe, PASSED_TOLERANCE_M};
pub use fade::CueFade;
pub use host_events::{HostEvent, HostEventCounts, HostEventParams, HostEvents, JumpKind};
pub use intensity::Intensity;
pub use limiter::{Limiter, LimiterParams};
pub use limiter_activity::{LimiterActivity, LimiterCounts};
pub use messages::{
    Ack, AckError, Buckets, ControlMsg, ControlRequest, DriverCommand, FeedbackInput, HostInput,
    LoopSummary, Quantiles, RecordRow, Snapshot, ACK_RING, HISTOGRAM_BOUNDS_US,
};
pub use params::{park_pose_at, EngineError, EngineParams, MEASURED_TOLERANCE_M};
pub use supervisor::{
    Command, FaultCause, Health, NonFiniteSource, Reason, Rejection, State, Supervisor,
    SupervisorParams, TransitionLog, PARK_TOLERANCE_M,
};

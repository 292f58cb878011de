//! The fixed-rate pipeline: a dedicated thread ([`thread`]) running one [`engine`] tick per
//! period on absolute deadlines, fed through lock-free latest-value [`slot`]s and bounded
//! queues ([`io`]), measuring itself ([`stats`]) on the monotonic [`clock`].
//!
//! Public entry points for the daemon and for `motiond bench`:
//! [`Engine::new`] + [`Pipeline::spawn`], then write [`Shared::host`] / [`Shared::feedback`],
//! send [`ControlMsg`]s, read [`Shared::status`], and [`Pipeline::stop`].

pub mod affinity;
pub mod clock;
pub mod cueing;
pub mod engine;
pub mod io;
pub mod slot;
pub mod stats;
pub mod thread;

pub use clock::{now_ns, Timing};
pub use engine::{Engine, EngineParams};
pub use io::{
    AckError, CommandSink, ControlMsg, ControlRequest, DriverCommand, FeedbackInput, HostInput,
    RecordRow, Snapshot,
};
pub use thread::{Pipeline, Shared, ThreadSettings};

//! # motiond-analysis
//!
//! Offline analyses of the motiond engine. Today: the **Objective Motion Cueing Test**
//! (ICAO 9625, Attachment F, "Frequency-Domain Motion Cueing System Performance Test";
//! Hosman & Advani, *The Aeronautical Journal*, 2016), behind `motiond omct`.
//!
//! ```text
//! AircraftState (one OMCT input, ramped in)
//!   → EngineSystem::step          the daemon's engine (washout, supervisor, output limiter):
//!                                 six commanded actuator lengths
//!   → [servo model]               with --servo: the simulated base's response
//!   → inverse transform           Newton–Raphson, warm-started: the pose
//!   → PoseMonitor                 backward differences, f = Tᵀ(a − g), body rates
//!   → fit of the fundamental      per channel, over whole periods after the transient
//!   → gain and phase              felt / aircraft, 10 tests × 12 frequencies
//! ```
//!
//! | module | job |
//! |---|---|
//! | [`system`] | [`EngineSystem`]: the daemon's engine, engaged, in simulated time |
//! | [`felt`] | the felt cue from the commanded lengths |
//! | [`omct`] | the ten tests, six inputs, twelve frequencies, the amplitudes |
//! | [`fit`] | least-squares fit of the fundamental |
//! | [`limits`] | how much of each limit a run uses |
//! | [`measure`] | one point: ramp, settle, blocks until the gain settles |
//! | [`mod@run`] | the 72 runs in parallel, `Args` and [`run()`](run::run) for `motiond omct` |
//! | [`report`] | the report, text table and JSON |
//! | [`bode`] | Bode plots, PNG and SVG |

pub mod bode;
pub mod error;
pub mod felt;
pub mod fit;
pub mod limits;
pub mod measure;
pub mod omct;
pub mod report;
pub mod run;
pub mod system;

pub use error::OmctError;
pub use measure::Settings;
pub use omct::{frequencies, Amplitudes, Input, Test};
pub use report::{Point, Report};
pub use run::{run, run_points, Args};
pub use system::{EngineSystem, SystemStep};

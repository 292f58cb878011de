//! # motiond-core
//!
//! The mathematics of motiond, after NASA TN D-7350 (Parrish, Dieudonne & Martin, 1973:
//! *Motion software for a synergistic six-degree-of-freedom motion base*), "the seed".
//!
//! Pure and deterministic: no I/O, no clock, no threads, no logging and no allocation per
//! step. Every block is a plain function or a small state struct with
//! `step(&mut self, input) -> output`, so the daemon, `motiond replay`, the demo and the
//! benchmarks compute the same numbers.
//!
//! Conventions (see `shared/docs/seed-notes.md`): SI units; aerospace frames, x forward,
//! y right, z **down**; gravity `(0, 0, +g)` in the inertial frame; Euler angles ψ, θ, φ
//! applied yaw-pitch-roll, `T = Rz(ψ)·Ry(θ)·Rx(φ)` mapping cab vectors into the inertial
//! frame (seed Appendix A, eq. A2).
//!
//! | seed block | module |
//! |---|---|
//! | actuator extension transformation (eq. A1) | [`kinematics`] |
//! | inverse actuator extension transformation (Newton–Raphson) | [`kinematics`] |
//! | predicted position limits (Appendix A) and exact reach (Tables II–IV) | [`limits`] |
//! | the base's joints, stroke and neutral point | [`geometry`] |
//! | the whole washout tick (Figure 4, braking, lead, feasibility, felt cue) | [`pipeline`] |
//!
//! The washout algorithm sits behind one interface, [`cueing::Cueing`] (step, reset, hold,
//! parameters, diagnostics): the Langley washout ([`pipeline::MotionPipeline`]) is its first
//! implementation, and a second algorithm is one new module (see [`cueing`]).

pub mod aircraft;
pub mod centroid;
pub mod cueing;
pub mod derivative;
pub mod geometry;
pub mod kinematics;
pub mod limits;
pub mod monitor;
pub mod pipeline;
pub mod pose;
pub mod rotation;
pub mod servo;
pub mod sincos;
pub mod units;
pub mod washout;

pub use aircraft::{AircraftState, ForceReference};
pub use geometry::{Geometry, GeometryError};
pub use pose::Pose;

/// Standard gravity, m/s² (the seed's `g`).
pub const G: f64 = 9.80665;

//! The cueing seam: a motion-cueing (washout) algorithm behind one interface, [`Cueing`], so
//! that the engine, `motiond replay`, the demo and the tools run any algorithm the same way,
//! and a second algorithm (optimal, MPC, …) is one new module.
//!
//! An algorithm turns the aircraft state at the pilot, one fixed step `h = 1/rate` per call,
//! into the cab pose around the neutral point, its six actuator lengths and the cue felt in
//! the cab, and keeps its own state between calls. The Langley washout of the seed
//! ([`LangleyWashout`], i.e. [`crate::pipeline::MotionPipeline`], module [`langley`]) is the
//! first implementation.
//!
//! # Contract
//! - [`Cueing::step`] neither allocates, blocks, reads a clock nor panics: it runs on the
//!   fixed-rate thread. A non-finite input must not give a non-finite output (the engine
//!   treats a non-finite pose or felt cue as a fault and parks).
//! - [`CueOutput::lengths_m`], when given, are the lengths of [`CueOutput::pose`] on
//!   [`Cueing::geometry`] exactly as [`crate::kinematics::lengths`] computes them (seed eq.
//!   A1), so the engine need not compute them again; an algorithm whose pose was solved from
//!   lengths (to the inverse transform's tolerance) gives none that step.
//! - [`CueOutput::felt`] is the cue of the poses this algorithm commanded, differenced at `h`
//!   (`Tᵀ (Δ²x/h², Δ²y/h², Δ²z/h² − g)` and the body rates of `Δ(ψ, θ, φ)/h`, the seed's
//!   monitoring equations): this step's pose and the two before it since the last
//!   [`Cueing::reset`] (neutral before). The engine uses it when it commanded those same
//!   poses, and computes the cue of what it commanded otherwise.
//! - The lengths stay inside the [`LegEnvelope`] set by [`Cueing::set_leg_envelope`] (the
//!   engine's output limiter's own): the limiter then has nothing to change.
//! - [`Cueing::set_params`] validates first and changes nothing on an error.
//!
//! # Adding a cueing algorithm
//! Write one module (here, e.g. `cueing/optimal.rs`): its parameters (a `Copy` type with a
//! validation returning a `thiserror` error), its output (a `Copy` type holding whatever
//! diagnostics it has, implementing [`CueOutput`]) and `impl Cueing`. Then register it: one
//! variant in [`select`] (the configuration name in [`Algorithm`], the implementation in
//! [`select::Implementation`], its parameters and output) and its configuration section.
//! The daemon, the fixed-rate thread, replay, the demo and the tools build the algorithm
//! there ([`Selected::new`], chosen by `[cueing] algorithm`); the supervisor, the limiter,
//! the fade and the monitoring are the same. A test-only second algorithm, flown through
//! engage, flight and park by the real engine (`Engine::with_cueing`), is in
//! `server/engine/src/cueing/tilt_only.rs`.

pub mod langley;
pub mod select;

use std::fmt::Debug;

use crate::aircraft::AircraftState;
use crate::geometry::Geometry;
use crate::limits::LegEnvelope;
use crate::monitor::FeltCue;
use crate::pose::Pose;

pub use langley::LangleyWashout;
pub use select::{Algorithm, Selected, SelectedOutput, SelectedParams, SelectedParamsError, Setup};

/// What every cueing algorithm reports about one step (its own flags may say more).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct CueFlags {
    /// A limit of the algorithm acted on the command (the output is not its linear response).
    pub limited: bool,
    /// The input was not finite; the algorithm used the last good input.
    pub input_rejected: bool,
    /// An input value was saturated.
    pub input_saturated: bool,
    /// The step ran in hold mode.
    pub hold: bool,
    /// Hold mode: the algorithm has settled on the input (e.g. the seed's trim converged),
    /// so releasing the hold steps nothing.
    pub hold_settled: bool,
}

/// The output of one step as the engine reads it. The implementing type carries the
/// algorithm's own diagnostics besides (an offline run sees all of it through the engine's
/// probe).
pub trait CueOutput: Copy + Debug {
    /// The cab pose around the neutral point commanded this step.
    fn pose(&self) -> &Pose;
    /// The six actuator lengths of [`CueOutput::pose`] (seed eq. A1, as
    /// [`crate::kinematics::lengths`] computes them), m; `None` when the algorithm has no
    /// such lengths this step (the engine then computes them).
    fn lengths_m(&self) -> Option<&[f64; 6]>;
    /// The cue felt in the cab from the commanded poses (see the module's contract).
    fn felt(&self) -> &FeltCue;
    /// The flags every algorithm reports.
    fn flags(&self) -> CueFlags;
}

/// A motion-cueing algorithm at a fixed rate (see the module's contract).
pub trait Cueing {
    /// Its parameters, as `set-params` and the status carry them (by value: no heap).
    type Params: Copy + Debug + PartialEq;
    /// Why parameters were refused.
    type ParamsError: std::error::Error + Send + Sync + 'static;
    /// Everything one step computed: the common view ([`CueOutput`]) and the diagnostics.
    type Output: CueOutput;

    /// One fixed step on `input`, the aircraft state at the pilot.
    fn step(&mut self, input: &AircraftState) -> Self::Output;

    /// Back to rest at the neutral point: every filter, integrator and command, and the
    /// history of the felt cue.
    fn reset(&mut self);

    /// Enter (`true`) or leave the hold mode (the seed's trim option for the Langley washout:
    /// the cab tilts to the sustained input and nothing else moves).
    fn set_hold(&mut self, hold: bool);

    /// Whether the hold mode is on.
    fn hold(&self) -> bool;

    /// The parameters in use.
    fn params(&self) -> &Self::Params;

    /// New parameters, keeping the state; fails, changing nothing, if they are invalid (at
    /// this rate).
    fn set_params(&mut self, params: Self::Params) -> Result<(), Self::ParamsError>;

    /// The fixed rate, Hz (the engine's must be the same).
    fn rate_hz(&self) -> f64;

    /// The base the lengths are for (the engine's must be the same).
    fn geometry(&self) -> &Geometry;

    /// The leg envelope the lengths are kept inside.
    fn leg_envelope(&self) -> LegEnvelope;

    /// Keep the lengths inside `legs` (the engine gives its output limiter's envelope; its
    /// step is the algorithm's own).
    fn set_leg_envelope(&mut self, legs: LegEnvelope);
}

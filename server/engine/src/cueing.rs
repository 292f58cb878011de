//! The cueing algorithm the engine runs: the selection point of the cueing seam.
//!
//! The seam itself is core's [`Cueing`] trait (step, reset, hold, parameters, diagnostics,
//! rate, geometry, leg envelope; see [`motiond_core::cueing`]). The engine is generic over
//! it (`Engine<C: Cueing = LangleyWashout>`, static dispatch: no box, no allocation per
//! tick); [`crate::Engine::new`] runs [`DefaultCueing`] built by [`from_params`] from the
//! settings, [`crate::Engine::with_cueing`] any other algorithm.
//!
//! # Adding a cueing algorithm
//! One new module implementing [`Cueing`] (its parameters, their typed error, its output
//! implementing [`CueOutput`]), then `Engine::with_cueing(params, algorithm)`; the supervisor,
//! fade, limiter, monitoring and control path are the same (`set-params` carries the
//! algorithm's own parameters: `ControlRequest<C::Params>`). The test module `tilt_only`
//! here is such a second algorithm, flown by the real engine through engage, flight and
//! park. Choosing it from the configuration would add one match here.

pub use motiond_core::cueing::{CueFlags, CueOutput, Cueing, LangleyWashout};
use motiond_core::washout::ParamsError;

use crate::params::EngineParams;

/// The algorithm [`crate::Engine::new`] runs: the Langley washout of the seed.
pub type DefaultCueing = LangleyWashout;

/// The default algorithm for `params`: the Langley washout of `params.washout` with the
/// centroid offsets, on the engine's base and at its rate.
pub fn from_params(params: &EngineParams) -> Result<DefaultCueing, ParamsError> {
    LangleyWashout::new(
        params.geometry.clone(),
        params.washout,
        params.offsets,
        params.rate_hz,
    )
}

#[cfg(test)]
mod tilt_only;

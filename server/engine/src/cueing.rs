//! The cueing algorithm the engine runs: the configuration's choice, built at core's one
//! registration point.
//!
//! The seam itself is core's [`Cueing`] trait (step, reset, hold, parameters, diagnostics,
//! rate, geometry, leg envelope; see [`motiond_core::cueing`]). The engine is generic over
//! it (`Engine<C: Cueing = Selected>`, static dispatch: no box, no allocation per tick);
//! [`crate::Engine::new`] runs [`Selected`], the algorithm named by `[cueing] algorithm`
//! ([`EngineParams::cueing`]) built by [`from_params`], [`crate::Engine::with_cueing`] any
//! other implementation.
//!
//! # Adding a cueing algorithm
//! One new module implementing [`Cueing`] (its parameters, their typed error, its output
//! implementing [`CueOutput`]), one variant in `motiond_core::cueing::select` and its
//! configuration section; nothing here changes. The supervisor, fade, limiter, monitoring
//! and control path are the same (`set-params` carries the algorithm's own parameters:
//! `ControlRequest<C::Params>`). The test module `tilt_only` here is such a second
//! algorithm, flown by the real engine through engage, flight and park.

pub use motiond_core::cueing::{
    Algorithm, CueFlags, CueOutput, Cueing, LangleyWashout, Selected, SelectedOutput,
    SelectedParams, SelectedParamsError, Setup,
};

use crate::params::EngineParams;

/// The algorithm [`crate::Engine::new`] runs: the one the configuration selects.
pub type DefaultCueing = Selected;

/// The algorithm of `params.cueing`, at rest, from its section (the Langley washout:
/// `params.washout` with the centroid offsets), on the engine's base and at its rate.
pub fn from_params(params: &EngineParams) -> Result<Selected, SelectedParamsError> {
    Selected::new(
        params.cueing,
        &Setup {
            geometry: &params.geometry,
            rate_hz: params.rate_hz,
            offsets: params.offsets,
            washout: params.washout,
        },
    )
}

#[cfg(test)]
mod tilt_only;

//! How far the base can go.
//!
//! - [`predicted`]: the seed's predicted translational position limits (Appendix A), from the
//!   longest and the shortest actuator at the current pose, used by braking.
//! - [`standard`]: the standard (hardware) limits of Table I.
//! - [`mod@reach`]: the exact single-degree-of-freedom reach that Tables II–IV tabulate, and a
//!   reachability check; [`reach::translation_limits`], the exact (all-leg) counterpart of
//!   the Appendix A prediction.

pub mod envelope;
pub mod predicted;
pub mod reach;
pub mod standard;

pub use envelope::{stopping_speed, LegEnvelope};
pub use predicted::{predict, predict_both, predict_both_with, PredictedLimits};
pub use reach::{
    reach, reach_all, reachable, translation_limits, DofReach, ReachError, ReachLimit, StrokeEnd,
};
pub use standard::StandardLimits;

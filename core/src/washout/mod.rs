//! The Langley-adapted Schmidt–Conrad coordinated washout (seed Appendix B, Figure 4).
//!
//! One module per block of Figure 4, named after it; [`params`] holds every parameter with
//! Table V as the default. [`crate::pipeline::MotionPipeline`] runs them in this order:
//!
//! | Figure 4 block (Appendix B) | module |
//! |---|---|
//! | centroid transformation | [`crate::centroid`] |
//! | variation about 1 g; high-pass filter (z) | [`vertical_high_pass`] |
//! | low-pass filter (x, y) | [`low_pass`] |
//! | body to inertial transformation, high- and low-frequency; sum | [`body_to_inertial`] |
//! | signal-shaping network; artificial yaw signal `f''_i,z = −gψ` | [`signal_shaping`] |
//! | (departure, opt-in) the shaping network's error with the rotation cue lagged | [`tilt_decoupling`] |
//! | inertial to body transformation (tilt rates) | [`tilt_rates`] |
//! | scale airplane angular rates; sum of airplane and tilt rates | [`rate_scaling`] |
//! | transformation to Euler rates; integration to ψ, θ, φ | [`euler_rates`] |
//! | translational washout | [`translational_washout`] |
//! | braking (with Appendix A's predicted limits) | [`braking`] |
//! | angular and translational lead compensation | [`lead`] |
//! | (departure) final feasibility stage: the leg envelope, Table I | [`feasibility`] |
//! | trim option (initial conditions, hold-mode iteration) | [`trim`] |
//! | monitoring (felt specific force and rates) | [`crate::monitor`] |

pub mod body_to_inertial;
pub mod braking;
pub mod euler_rates;
pub mod feasibility;
pub mod lead;
pub mod low_pass;
pub mod optional_limit;
pub mod params;
pub mod projection;
pub mod rate_scaling;
pub mod signal_shaping;
pub mod tilt_decoupling;
pub mod tilt_rates;
pub mod translational_washout;
pub mod trim;
pub mod vertical_high_pass;

pub use params::{LimitPrediction, ParamsError, Preset, TranslationalHighPass, WashoutParams};

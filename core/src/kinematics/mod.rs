//! Kinematics of the synergistic base.
//!
//! - [`extension`]: the actuator extension transformation, pose → six lengths (seed
//!   Appendix A, eq. A1), and its Jacobian.
//! - [`inverse`]: the inverse actuator extension transformation, six measured lengths → pose,
//!   by Newton–Raphson (seed ref. 1), used to monitor where the base really is.

pub mod extension;
pub mod inverse;

pub use extension::{
    condition_number, jacobian, leg_vectors_with, legs, lengths, lengths_with, Legs,
};
pub use inverse::{solve, InverseError, InverseSolution, InverseTracker, NewtonOptions};

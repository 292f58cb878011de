//! Why an OMCT run fails.

use motiond_core::kinematics::InverseError;
use motiond_core::servo::ServoError;
use motiond_core::washout::ParamsError;

/// The typed error of every fallible function of this crate.
#[derive(Debug, thiserror::Error)]
pub enum OmctError {
    /// The configuration file could not be loaded or is invalid.
    #[error("configuration: {0}")]
    Config(#[from] motiond_config::ConfigError),
    /// The washout parameters are rejected by the pipeline.
    #[error("washout parameters: {0}")]
    Params(#[from] ParamsError),
    /// The servo model of `--servo` rejects its parameters at the system's rate.
    #[error("servo model: {0}")]
    Servo(#[from] ServoError),
    /// The system factory failed.
    #[error("building the motion system: {0}")]
    System(Box<dyn std::error::Error + Send + Sync + 'static>),
    /// The system's rate is not a positive finite number.
    #[error("the motion system's rate {rate_hz} Hz is not a positive finite number")]
    BadRate { rate_hz: f64 },
    /// The inverse transform found no pose for the commanded (or servo) lengths.
    #[error("{test} at {omega_radps:.3} rad/s, step {step}: inverse transform: {source}")]
    Inverse {
        test: &'static str,
        omega_radps: f64,
        step: u64,
        source: InverseError,
    },
    /// The system commanded a non-finite actuator length.
    #[error("{test} at {omega_radps:.3} rad/s, step {step}: non-finite actuator length")]
    NonFiniteLength {
        test: &'static str,
        omega_radps: f64,
        step: u64,
    },
    /// The least-squares fit is singular (too few samples in the window).
    #[error("the fit over {samples} samples at {omega_radps} rad/s is singular")]
    SingularFit { omega_radps: f64, samples: u64 },
    /// Invalid run settings.
    #[error("invalid OMCT settings: {what}")]
    Settings { what: &'static str },
    /// Writing an output file failed.
    #[error("{path}: {source}")]
    Io {
        path: String,
        source: std::io::Error,
    },
    /// Serialising the report failed.
    #[error("JSON: {0}")]
    Json(#[from] serde_json::Error),
    /// Drawing a Bode plot failed.
    #[error("plot: {0}")]
    Plot(String),
    /// A worker thread panicked (a defect; reported rather than propagated).
    #[error("an OMCT worker thread panicked")]
    WorkerPanicked,
}

impl From<motiond_tools::plot::PlotError> for OmctError {
    fn from(e: motiond_tools::plot::PlotError) -> OmctError {
        match e {
            motiond_tools::plot::PlotError::Io { path, source } => OmctError::Io { path, source },
            other => OmctError::Plot(other.to_string()),
        }
    }
}

//! Recorded flights and replay records as CSV files.
//!
//! - [`reader`]: [`read_flight`] reads a flight in the columns of
//!   `data/jsbsim-737-doublets.csv` (used by `motiond replay`, `motiond send`, the demo).
//! - [`writer`]: [`RecordWriter`] writes one row per pipeline step (used by `motiond replay`
//!   and the recorder).
//! - [`recorded`]: [`Flight`], a flight laid out for streaming and sample-and-hold (used by
//!   `motiond send`, the demo and the benchmarks), and the bundled sample flight.
//! - [`fidelity`]: the `--summary` statistics (input at the centroid vs felt cue).
//! - [`drive`]: the step times of a flight at a fixed rate, the samples held (replay and
//!   `motiond tune` step the engine on them).
//! - [`params`]: washout parameter files (`replay --params`, `tune --from`, tune's output).

pub mod drive;
pub mod fidelity;
pub mod params;
pub mod reader;
pub mod recorded;
pub mod writer;

pub use reader::{parse_flight, read_flight, FlightError, FlightSample};
pub use recorded::{Flight, SAMPLE_FLIGHT_CSV};
pub use writer::{Columns, RecordWriter, RECORD_COLUMNS};

//! Recorded flights and replay records as CSV files.
//!
//! - [`reader`]: [`read_flight`] reads a flight in the columns of
//!   `data/jsbsim-737-doublets.csv` (used by `motiond replay`, `motiond send`, the demo).
//! - [`writer`]: [`RecordWriter`] writes one row per pipeline step (used by `motiond replay`
//!   and the recorder).
//! - [`fidelity`]: the `--summary` statistics (input at the centroid vs felt cue).

pub mod fidelity;
pub mod reader;
pub mod writer;

#[allow(unused_imports)]
pub use reader::{parse_flight, read_flight, FlightError, FlightSample};
#[allow(unused_imports)]
pub use writer::{Columns, RecordWriter, RECORD_COLUMNS};

//! The offline tools of motiond, each a library the thin `motiond` binary calls:
//!
//! - [`flight`]: recorded flights and replay records as CSV files;
//! - [`replay`]: `motiond replay`, the daemon's engine over a recorded flight;
//! - [`plot`]: the figures of `motiond plot` and the demo (PNG and SVG);
//! - [`demo`]: the sample flight flown without hardware (in-process or through the daemon);
//! - [`mod@bench`]: the loop-timing benchmark and the allocation check.

pub mod bench;
pub mod demo;
pub mod flight;
pub mod plot;
pub mod replay;

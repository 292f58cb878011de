//! The one error type of every decoder in this crate.

use crate::codec::CodecError;

/// Why a packet was refused. Every decoder returns either a fully validated value or one of
/// these; none allocates, so a flood of bad packets costs no memory.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum DecodeError {
    /// The packet does not have the format's size.
    #[error("{format}: packet is {got} bytes, expected {expected}")]
    WrongSize {
        /// Format name (`native`, `fgfs`, `xplane`, `driver-command`, …).
        format: &'static str,
        /// Bytes received.
        got: usize,
        /// Bytes the format has.
        expected: usize,
    },
    /// The packet length is not one the format can have (X-Plane: `5 + 36·n`, n ≥ 1).
    #[error("{format}: a packet of {got} bytes is not a valid length")]
    BadLength {
        /// Format name.
        format: &'static str,
        /// Bytes received.
        got: usize,
    },
    /// The magic bytes (or X-Plane's `DATA` header) are wrong.
    #[error("{format}: wrong magic bytes")]
    BadMagic {
        /// Format name.
        format: &'static str,
    },
    /// The version field names a version this build does not speak.
    #[error("{format}: unsupported version {version}")]
    UnsupportedVersion {
        /// Format name.
        format: &'static str,
        /// The version found.
        version: u32,
    },
    /// Flag bits that version 1 does not define are set.
    #[error("{format}: undefined flag bits {bits:#06x} set")]
    UnknownFlags {
        /// Format name.
        format: &'static str,
        /// The undefined bits.
        bits: u32,
    },
    /// A value is NaN or infinite.
    #[error("non-finite value in {field}")]
    NonFinite {
        /// Which field.
        field: &'static str,
    },
    /// The specific force exceeds 30 g (component or magnitude).
    #[error("specific force {magnitude_mps2:.1} m/s² exceeds 30 g")]
    ForceTooLarge {
        /// The offending magnitude, m/s².
        magnitude_mps2: f64,
    },
    /// The angular rate exceeds 20 rad/s (component or magnitude).
    #[error("angular rate {magnitude_radps:.2} rad/s exceeds 20 rad/s")]
    RateTooLarge {
        /// The offending magnitude, rad/s.
        magnitude_radps: f64,
    },
    /// Another value is outside its physically possible range.
    #[error("{field} = {value} is out of range")]
    OutOfRange {
        /// Which field.
        field: &'static str,
        /// The value found.
        value: f64,
    },
    /// Near-level flight with the vertical specific force ≈ +g: the stream's sign convention is
    /// inverted (motiond expects z down, level flight `f_z ≈ −g`). Disable with
    /// `gravity_check = false` if the stream is right and the check is wrong.
    #[error(
        "{format}: vertical specific force {f_z_mps2:+.2} m/s² in near-level flight; expected ≈ −9.81 \
         (z down): the sender's sign convention looks inverted (set gravity_check = false to accept)"
    )]
    GravitySign {
        /// Format name.
        format: &'static str,
        /// The vertical specific force as decoded, m/s² (z down).
        f_z_mps2: f64,
    },
    /// A record the adapter needs is absent (X-Plane `DATA`: enable the row in Data Output;
    /// `RREF`: the dataref of that index has not been answered yet).
    #[error(
        "{format}: record {index} is missing (enable it in the sender's data output; for \
         xplane-rref: that dataref has not been answered yet)"
    )]
    MissingRecord {
        /// Format name.
        format: &'static str,
        /// The missing record index.
        index: i32,
    },
    /// `HostFormat::Auto` could not recognise the packet by size and magic.
    #[error("unrecognised host packet of {len} bytes")]
    Unrecognized {
        /// Bytes received.
        len: usize,
    },
    /// The binary codec refused the bytes.
    #[error("codec: {0}")]
    Codec(#[from] CodecError),
}

impl DecodeError {
    /// A short stable name for counters and logs (`"size"`, `"magic"`, `"non_finite"`, …).
    pub fn kind(&self) -> &'static str {
        match self {
            DecodeError::WrongSize { .. } | DecodeError::BadLength { .. } => "size",
            DecodeError::BadMagic { .. } => "magic",
            DecodeError::UnsupportedVersion { .. } => "version",
            DecodeError::UnknownFlags { .. } => "flags",
            DecodeError::NonFinite { .. } => "non_finite",
            DecodeError::ForceTooLarge { .. } => "force_range",
            DecodeError::RateTooLarge { .. } => "rate_range",
            DecodeError::OutOfRange { .. } => "out_of_range",
            DecodeError::GravitySign { .. } => "gravity_sign",
            DecodeError::MissingRecord { .. } => "missing_record",
            DecodeError::Unrecognized { .. } => "unrecognized",
            DecodeError::Codec(_) => "codec",
        }
    }
}

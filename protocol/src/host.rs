//! The one result every host adapter decodes to, the adapter options, and format recognition.

use std::fmt;
use std::str::FromStr;

use motiond_core::AircraftState;
use serde::{Deserialize, Deserializer, Serialize, Serializer};

use crate::{fgfs, native, xplane, xplane_rref, DecodeError};

/// One validated host sample: SI, body axes, every value finite and plausible.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HostSample {
    /// Sender's sequence number, when the format has one (native only).
    pub sequence: Option<u32>,
    /// Sender's clock, s, when the format has one (native only).
    pub host_time_s: Option<f64>,
    /// The motion.
    pub state: AircraftState,
    /// The sender asks for hold (native flag; never set by FlightGear or X-Plane).
    pub hold_request: bool,
}

impl From<native::HostPacket> for HostSample {
    fn from(p: native::HostPacket) -> HostSample {
        HostSample {
            sequence: Some(p.sequence),
            host_time_s: Some(p.host_time_s),
            state: p.state(),
            hold_request: p.hold_request,
        }
    }
}

/// Wire format of a host listener (serde: `"native"`, `"fgfs"`, `"xplane"`, `"xplane-rref"`,
/// `"auto"`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum HostFormat {
    /// motiond's native packet ([`native`]).
    #[default]
    Native,
    /// FlightGear / JSBSim `FGNetFDM` v24/v25 ([`fgfs`]).
    Fgfs,
    /// X-Plane UDP `DATA` ([`xplane`]).
    Xplane,
    /// X-Plane UDP `RREF` answers to motiond's dataref subscription ([`xplane_rref`]). The
    /// listener sends the subscription; [`recognize`] never guesses it (`auto` subscribes to
    /// nothing).
    #[serde(rename = "xplane-rref")]
    XplaneRref,
    /// Recognised per packet by size and magic ([`recognize`]).
    Auto,
}

impl HostFormat {
    /// The name used in configuration and on the command line.
    pub fn name(self) -> &'static str {
        match self {
            HostFormat::Native => "native",
            HostFormat::Fgfs => "fgfs",
            HostFormat::Xplane => "xplane",
            HostFormat::XplaneRref => "xplane-rref",
            HostFormat::Auto => "auto",
        }
    }
}

impl fmt::Display for HostFormat {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Error of [`HostFormat::from_str`].
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("unknown host format {0:?} (expected native, fgfs, xplane, xplane-rref or auto)")]
pub struct UnknownFormat(pub String);

impl FromStr for HostFormat {
    type Err = UnknownFormat;
    fn from_str(s: &str) -> Result<HostFormat, UnknownFormat> {
        match s {
            "native" => Ok(HostFormat::Native),
            "fgfs" => Ok(HostFormat::Fgfs),
            "xplane" => Ok(HostFormat::Xplane),
            "xplane-rref" => Ok(HostFormat::XplaneRref),
            "auto" => Ok(HostFormat::Auto),
            _ => Err(UnknownFormat(s.to_owned())),
        }
    }
}

/// Which X-Plane sends the `DATA` packets: row 16 differs (11: `Q, P, R` rad/s; 12: `P, Q, R`
/// deg/s). Serde: the number `11` or `12` (strings `"11"`, `"12"`, `"xp11"`, `"xp12"` too).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Default)]
pub enum XplaneVersion {
    /// X-Plane 11 (and 10).
    V11,
    /// X-Plane 12.
    #[default]
    V12,
}

impl XplaneVersion {
    /// 11 or 12.
    pub fn number(self) -> u32 {
        match self {
            XplaneVersion::V11 => 11,
            XplaneVersion::V12 => 12,
        }
    }

    /// From 10/11 (→ V11) or 12; `None` otherwise.
    pub fn from_number(n: u32) -> Option<XplaneVersion> {
        match n {
            10 | 11 => Some(XplaneVersion::V11),
            12 => Some(XplaneVersion::V12),
            _ => None,
        }
    }
}

impl TryFrom<u32> for XplaneVersion {
    type Error = u32;
    fn try_from(n: u32) -> Result<XplaneVersion, u32> {
        XplaneVersion::from_number(n).ok_or(n)
    }
}

impl Serialize for XplaneVersion {
    fn serialize<S: Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_u32(self.number())
    }
}

impl<'de> Deserialize<'de> for XplaneVersion {
    fn deserialize<D: Deserializer<'de>>(d: D) -> Result<XplaneVersion, D::Error> {
        struct V;
        impl serde::de::Visitor<'_> for V {
            type Value = XplaneVersion;
            fn expecting(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
                f.write_str("the X-Plane version 11 or 12")
            }
            fn visit_u64<E: serde::de::Error>(self, n: u64) -> Result<XplaneVersion, E> {
                u32::try_from(n)
                    .ok()
                    .and_then(XplaneVersion::from_number)
                    .ok_or_else(|| E::custom(format!("X-Plane version {n}: expected 11 or 12")))
            }
            fn visit_i64<E: serde::de::Error>(self, n: i64) -> Result<XplaneVersion, E> {
                u64::try_from(n)
                    .map_err(|_| E::custom(format!("X-Plane version {n}: expected 11 or 12")))
                    .and_then(|n| self.visit_u64(n))
            }
            fn visit_str<E: serde::de::Error>(self, s: &str) -> Result<XplaneVersion, E> {
                match s.trim_start_matches("xp") {
                    "10" | "11" => Ok(XplaneVersion::V11),
                    "12" => Ok(XplaneVersion::V12),
                    _ => Err(E::custom(format!(
                        "X-Plane version {s:?}: expected 11 or 12"
                    ))),
                }
            }
        }
        d.deserialize_any(V)
    }
}

/// Options of the host adapters (one set per listener).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HostOptions {
    /// Row-16 convention of X-Plane packets.
    pub xplane_version: XplaneVersion,
    /// Refuse FlightGear / X-Plane samples whose vertical specific force is ≈ +g in
    /// near-level flight (an inverted sign convention). Default on.
    pub gravity_check: bool,
}

impl Default for HostOptions {
    fn default() -> HostOptions {
        HostOptions {
            xplane_version: XplaneVersion::V12,
            gravity_check: true,
        }
    }
}

/// Recognises a host packet by size and magic: native (120 bytes, `"MOTN"`), FGNetFDM (408
/// bytes with big-endian version 24, or 552 with 25), X-Plane (`"DATA"`, `5 + 36·n` bytes).
/// The three are disjoint (their magics differ and 408, 552, 120 are not `5 + 36·n`).
pub fn recognize(bytes: &[u8]) -> Option<HostFormat> {
    let head = bytes.get(..4)?;
    if bytes.len() == native::SIZE && head == native::MAGIC {
        return Some(HostFormat::Native);
    }
    if head == xplane::MAGIC {
        return Some(HostFormat::Xplane);
    }
    let v = u32::from_be_bytes([head[0], head[1], head[2], head[3]]);
    match (bytes.len(), v) {
        (fgfs::SIZE_V24, 24) | (fgfs::SIZE_V25, 25) => Some(HostFormat::Fgfs),
        _ => None,
    }
}

/// Decodes one host datagram in `format` (or, with [`HostFormat::Auto`], the format
/// [`recognize`] finds). Total: any bytes → `Ok` with finite, plausible values, or a typed
/// error. [`HostFormat::XplaneRref`] is decoded on its own here (a fresh
/// [`xplane_rref::RrefDecoder`]): only an answer carrying every dataref gives a sample; a
/// listener keeps one decoder and accumulates answers (see [`rref_incomplete`]).
pub fn decode_host(
    format: HostFormat,
    opts: &HostOptions,
    bytes: &[u8],
) -> Result<HostSample, DecodeError> {
    decode_host_detect(format, opts, bytes).map(|(_, s)| s)
}

/// [`decode_host`], also returning the concrete format decoded (never `Auto`).
pub fn decode_host_detect(
    format: HostFormat,
    opts: &HostOptions,
    bytes: &[u8],
) -> Result<(HostFormat, HostSample), DecodeError> {
    let format = match format {
        HostFormat::Auto => {
            recognize(bytes).ok_or(DecodeError::Unrecognized { len: bytes.len() })?
        }
        f => f,
    };
    let sample = match format {
        HostFormat::Native => native::decode(bytes).map(HostSample::from),
        HostFormat::Fgfs => fgfs::decode(bytes, opts),
        HostFormat::Xplane => xplane::decode(bytes, opts),
        HostFormat::XplaneRref => {
            let mut decoder = xplane_rref::RrefDecoder::new();
            decoder
                .decode(bytes, opts)
                .and_then(|s| s.ok_or_else(|| rref_incomplete(&decoder)))
        }
        HostFormat::Auto => Err(DecodeError::Unrecognized { len: bytes.len() }),
    }?;
    Ok((format, sample))
}

/// The refusal of an `RREF` answer that was applied but leaves `decoder` without a value of
/// some dataref yet (`MissingRecord`, index = the first dataref still awaited).
pub fn rref_incomplete(decoder: &xplane_rref::RrefDecoder) -> DecodeError {
    DecodeError::MissingRecord {
        format: HostFormat::XplaneRref.name(),
        index: decoder.missing().next().map_or(-1, |d| d.index()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn serde_names() {
        assert_eq!(
            serde_json::to_string(&HostFormat::Xplane).unwrap(),
            "\"xplane\""
        );
        let f: HostFormat = serde_json::from_str("\"auto\"").unwrap();
        assert_eq!(f, HostFormat::Auto);
        assert_eq!("fgfs".parse::<HostFormat>(), Ok(HostFormat::Fgfs));
        assert!("FGFS".parse::<HostFormat>().is_err());
        assert_eq!(
            serde_json::to_string(&HostFormat::XplaneRref).unwrap(),
            "\"xplane-rref\""
        );
        assert_eq!(
            "xplane-rref".parse::<HostFormat>(),
            Ok(HostFormat::XplaneRref)
        );
        assert_eq!(HostFormat::XplaneRref.to_string(), "xplane-rref");
        let o: HostOptions =
            serde_json::from_str(r#"{"xplane_version": 11, "gravity_check": false}"#).unwrap();
        assert_eq!(o.xplane_version, XplaneVersion::V11);
        assert!(!o.gravity_check);
        let o: HostOptions = serde_json::from_str(r#"{"xplane_version": "xp12"}"#).unwrap();
        assert_eq!(o, HostOptions::default());
        assert!(serde_json::from_str::<HostOptions>(r#"{"xplane_version": 9}"#).is_err());
        assert_eq!(serde_json::to_string(&XplaneVersion::V11).unwrap(), "11");
    }

    #[test]
    fn rref_decodes_a_whole_answer_and_names_the_first_missing_dataref() {
        use xplane_rref::{encode_answer, write_answer, Dataref, RrefFrame};
        let o = HostOptions::default();
        let whole = encode_answer(&RrefFrame::LEVEL);
        let s = decode_host(HostFormat::XplaneRref, &o, &whole).unwrap();
        assert!((s.state.specific_force_mps2.z + motiond_core::G).abs() < 1e-6);
        // Only g_axil and g_side: g_nrml (index 2) is the first one missing.
        let mut part = [0u8; 64];
        let n = write_answer(&mut part, &[(0, 0.0), (1, 0.0)]).unwrap();
        assert_eq!(
            decode_host(HostFormat::XplaneRref, &o, &part[..n]),
            Err(DecodeError::MissingRecord {
                format: "xplane-rref",
                index: Dataref::GNrml.index()
            })
        );
        // `auto` never takes an RREF answer for a format it could subscribe to.
        assert_eq!(recognize(&whole), None);
    }

    #[test]
    fn auto_recognition() {
        let s = AircraftState::level();
        let n = native::encode(&native::HostPacket::from_state(3, 0.5, &s, false));
        let f24 = fgfs::encode(&fgfs::FgfsFrame::from_state(&s, fgfs::FgfsVersion::V24));
        let f25 = fgfs::encode(&fgfs::FgfsFrame::from_state(&s, fgfs::FgfsVersion::V25));
        let x = xplane::encode(&xplane::XplaneFrame::from_state(&s, XplaneVersion::V12));
        assert_eq!(recognize(&n), Some(HostFormat::Native));
        assert_eq!(recognize(&f24), Some(HostFormat::Fgfs));
        assert_eq!(recognize(&f25), Some(HostFormat::Fgfs));
        assert_eq!(recognize(&x), Some(HostFormat::Xplane));
        assert_eq!(recognize(&[0u8; 408]), None);
        assert_eq!(recognize(&[1, 2]), None);
        let o = HostOptions::default();
        for b in [&n[..], &f24[..], &f25[..], &x[..]] {
            let d = decode_host(HostFormat::Auto, &o, b).unwrap();
            assert!((d.state.specific_force_mps2.z + motiond_core::G).abs() < 1e-5);
        }
        assert_eq!(
            decode_host(HostFormat::Auto, &o, &[0u8; 7]),
            Err(DecodeError::Unrecognized { len: 7 })
        );
        assert_eq!(
            decode_host(HostFormat::Auto, &o, &n).unwrap().sequence,
            Some(3)
        );
        // A configured format does not guess.
        assert!(decode_host(HostFormat::Fgfs, &o, &n).is_err());
    }
}

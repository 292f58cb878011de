//! X-Plane UDP `RREF`: motiond subscribes to the datarefs it needs and X-Plane streams their
//! values back, so nothing has to be ticked on X-Plane's Data Output screen.
//!
//! # Layout
//!
//! From X-Plane's own UDP reference ("Exchanging Data with X-Plane.rtfd" / "Sending Data to
//! X-Plane.rtfd", in `Instructions/X-Plane SPECS from Austin/`), section "SEND ME ALL THE
//! DATAREFS I WANT: RREF" (quoted on questions.x-plane.com/6880): "Send in the 5 chars RREF
//! (null-terminated!) plus this struct: `struct dref_struct_in { xint dref_freq; xint
//! dref_sen_index; xchr dref_string[400]; }`"; XPPython3's UDP guide
//! (xppython3.readthedocs.io, `development/udp/rref.html`) gives the same request as Python
//! `struct.pack("<4sxii400s", b"RREF", freq, index, path)`, "to stop subscription, request
//! with freq=0", and the answer as `"RREF"` + one byte + `<index, value>` pairs, "a single
//! floating point value regardless of which dataref you're requesting". All little-endian.
//!
//! Request, client → X-Plane's receive port ([`XPLANE_PORT`], 49000), [`REQUEST_LEN`] = 413
//! bytes:
//!
//! | offset | size | type | field |
//! |---:|---:|---|---|
//! | 0 | 5 | `[u8; 5]` | `"RREF\0"` (`52 52 45 46 00`) |
//! | 5 | 4 | `i32` | `dref_freq`: answers per second; 0 stops the subscription |
//! | 9 | 4 | `i32` | `dref_sen_index`: the client's number for this dataref, echoed in answers |
//! | 13 | 400 | `[u8; 400]` | dataref path, ASCII, NUL-terminated and NUL-padded (≤ 399 characters) |
//!
//! Answer, X-Plane → the address and port the request came from, `5 + 8·n` bytes, n ≥ 1:
//!
//! | offset | size | type | field |
//! |---:|---:|---|---|
//! | 0 | 4 | `[u8; 4]` | `"RREF"` |
//! | 4 | 1 | `u8` | X-Plane 11 and 12 write `','` (X-Plane 10 `'O'`); any value but NUL is accepted |
//! | 5 + 8k | 4 | `i32` | index of pair k |
//! | 9 + 8k | 4 | `f32` | value of pair k, in the dataref's own unit |
//!
//! The `','` / `'O'` header byte and the 1472-byte ceiling of one answer datagram (so at most
//! 183 pairs) are from the widely used `XPlaneUdp.py` (github.com/charlylima/XPlaneUDP). PX4's
//! X-Plane bridge (`SimulatorXPlane.cpp`, `send_rref_subscribe`: `"RREF\0"(5) + rate(4) +
//! code(4) + name(400) = 413`) builds the same request.
//!
//! # The datarefs motiond subscribes to
//!
//! Index = position in [`Dataref::ALL`]. Units and descriptions from X-Plane's
//! `Resources/plugins/DataRefs.txt`; the same paths in X-Plane 11 and 12.
//!
//! | index | dataref | unit | motiond | conversion |
//! |---:|---|---|---|---|
//! | 0 | `sim/flightmodel/forces/g_axil` | g | `f_x` (forward) | `f_x = −g_axil · g` |
//! | 1 | `sim/flightmodel/forces/g_side` | g | `f_y` (right) | `f_y = +g_side · g` |
//! | 2 | `sim/flightmodel/forces/g_nrml` | g (+1 in level flight) | `f_z` (down) | `f_z = −g_nrml · g` |
//! | 3 | `sim/flightmodel/position/Prad` | rad/s | `p` (roll rate, right wing down +) | as is |
//! | 4 | `sim/flightmodel/position/Qrad` | rad/s | `q` (pitch rate, nose up +) | as is |
//! | 5 | `sim/flightmodel/position/Rrad` | rad/s | `r` (yaw rate, nose right +) | as is |
//! | 6 | `sim/flightmodel/position/phi` | deg | `φ` (roll) | × π/180 |
//! | 7 | `sim/flightmodel/position/theta` | deg | `θ` (pitch) | × π/180 |
//! | 8 | `sim/flightmodel/position/psi` | deg, true heading 0…360 | `ψ` (yaw) | × π/180 |
//!
//! with g = 9.80665 m/s²; specific force at the c.g. ([`ForceReference::CenterOfGravity`]),
//! body axes x forward, y right, z down, level flight `f = (0, 0, −g)`.
//!
//! - **Force signs.** X-Plane's g-load datarefs are the specific force in X-Plane's aircraft
//!   axes (x right, y up, z aft), in g: `g_nrml` along y (up, the load factor, +1 in level
//!   flight), `g_side` along x (right), `g_axil` along z (**aft**). Hence the minus sign on
//!   `g_axil`: forward acceleration (pushed back into the seat) reads `g_axil < 0`. Evidence:
//!   the px4xplane bridge (github.com/alireza787b/px4xplane, `JOURNEY_LOG.md`, "v3.4.3 sensor
//!   contract") fitted `xacc = −g_axil·g`, `yacc = +g_side·g`, `zacc = −g_nrml·g` (FRD
//!   accelerometer) against finite-differenced X-Plane 11 and 12 velocities in three captures
//!   (fixed-wing, helicopter, VTOL); PX4's `SimulatorXPlane.cpp` `handle_rref` uses the same
//!   signs. Three more users agree: INAV's X-Plane SITL (`src/main/target/SITL/sim/xplane.c`,
//!   an RREF client: accelerometer x forward = −g_axil, z up = +g_nrml), MatrixPilot's
//!   HILSIM plugin (UDB axes, gravity − acceleration: y forward = +g_axil, x left =
//!   +g_side, z down = +g_nrml) and the Mdx motion-platform telemetry ("axil = surge = x
//!   (invert)", ROS axes). `tests/xplane_rref.rs` pins them.
//! - **Rates.** `Prad/Qrad/Rrad` ("the roll/pitch/yaw rotation rates (relative to the
//!   flight)", rad/s) rather than `P/Q/R` (the same in deg/s): no conversion, and PX4's bridge
//!   feeds them to its gyro unchanged.
//! - **Attitude.** `phi`, `theta`, `psi` (deg; `psi` is the true heading), always
//!   subscribed, so the gravity-sign check always runs (unless `gravity_check = false`).
//! - No angular accelerations (the pipeline derives them), no sequence number, no host time.
//!
//! # Decoding
//!
//! [`RrefDecoder`] keeps the newest value of each dataref and which have arrived. Each
//! datagram is applied whole or not at all: framing (`BadLength`; `BadMagic`, also for a NUL
//! fifth byte, which marks a request: a 413-byte request has an answer's length), a non-finite
//! value of a subscribed dataref (`NonFinite`, the field named by its path), or a state out of
//! the bounds of [`validate`] refuses the datagram and keeps the previous values. Once every
//! dataref has arrived at least once, each accepted datagram yields a [`HostSample`]. Pairs
//! with an index not in the table are skipped and counted
//! ([`RrefDecoder::unknown_pairs`]); a datagram with no known index at all is refused
//! (`OutOfRange { field: "rref_index" }`). Skipping, not refusing, because X-Plane keeps a
//! subscription until it is stopped: a stale one left by an older motiond on the same port
//! must not silence the stream. If X-Plane splits the values over several datagrams, a sample
//! mixes the newest value of each (at most one X-Plane frame apart).
//!
//! # Renewal
//!
//! X-Plane forgets subscriptions when it restarts, and a request can be lost. The daemon
//! sends [`subscribe_all`] when [`subscription_due`] says so (never sent; or no answer for
//! more than [`RENEW_AFTER_SILENCE`], at most once per [`RENEW_INTERVAL`]) and
//! [`unsubscribe_all`] when it stops. Re-sending the same request is expected to be
//! idempotent (XPPython3 stops a subscription by sending the same request with frequency 0,
//! so a request addresses the existing subscription rather than adding one); not yet checked
//! against a live X-Plane.
//!
//! # Fake X-Plane
//!
//! For tests and `motiond send --format xplane-rref`: [`decode_request`] reads a request,
//! [`Subscriptions`] remembers what a client asked for, [`Subscriptions::write_answer`],
//! [`encode_answer`] and [`write_answer`] build answers, [`RrefFrame::from_state`] is the
//! inverse mapping.

use std::time::Duration;

use motiond_core::{AircraftState, ForceReference, G};
use nalgebra::Vector3;

use crate::host::{HostOptions, HostSample};
use crate::{validate, DecodeError};

/// X-Plane's default UDP receive port, where requests go.
pub const XPLANE_PORT: u16 = 49000;
/// `"RREF"`, the first four bytes of requests and answers.
pub const MAGIC: [u8; 4] = *b"RREF";
/// A request's first five bytes: `"RREF"` and its NUL terminator.
pub const REQUEST_HEADER: [u8; 5] = *b"RREF\0";
/// The byte X-Plane 11 and 12 write after `"RREF"` in answers (and [`encode_answer`] writes).
pub const ANSWER_TAG: u8 = b',';
/// Header length of both requests and answers.
pub const HEADER_LEN: usize = 5;
/// One answer pair: `i32` index + `f32` value.
pub const PAIR_LEN: usize = 8;
/// The path field of a request.
pub const PATH_LEN: usize = 400;
/// Longest path a request can carry (one byte stays for the NUL terminator).
pub const MAX_PATH_LEN: usize = PATH_LEN - 1;
/// Size of a request: header, `i32` frequency, `i32` index, path.
pub const REQUEST_LEN: usize = HEADER_LEN + 4 + 4 + PATH_LEN;
/// Number of datarefs motiond subscribes to.
pub const COUNT: usize = 9;
/// Size of the answer [`encode_answer`] writes (every dataref once).
pub const ANSWER_LEN: usize = HEADER_LEN + COUNT * PAIR_LEN;
/// Largest answer X-Plane sends (Ethernet MTU − IP and UDP headers).
pub const MAX_ANSWER_LEN: usize = 1472;
/// Answers per second motiond asks for. X-Plane sends at most one per frame, so asking above
/// the frame rate gets every frame.
pub const DEFAULT_FREQ_HZ: u16 = 100;
/// Re-send the subscription once no answer has arrived for longer than this.
pub const RENEW_AFTER_SILENCE: Duration = Duration::from_secs(1);
/// …and then at most once per this interval.
pub const RENEW_INTERVAL: Duration = Duration::from_secs(1);

const FORMAT: &str = "xplane-rref";
const REQUEST_FORMAT: &str = "xplane-rref-request";

/// One dataref motiond subscribes to; its index on the wire is its position in [`Dataref::ALL`].
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum Dataref {
    /// `sim/flightmodel/forces/g_axil`, g, specific force along X-Plane's aft axis.
    GAxil,
    /// `sim/flightmodel/forces/g_side`, g, specific force to the right.
    GSide,
    /// `sim/flightmodel/forces/g_nrml`, g, specific force upwards (load factor).
    GNrml,
    /// `sim/flightmodel/position/Prad`, rad/s, roll rate.
    Prad,
    /// `sim/flightmodel/position/Qrad`, rad/s, pitch rate.
    Qrad,
    /// `sim/flightmodel/position/Rrad`, rad/s, yaw rate.
    Rrad,
    /// `sim/flightmodel/position/phi`, deg, roll.
    Phi,
    /// `sim/flightmodel/position/theta`, deg, pitch.
    Theta,
    /// `sim/flightmodel/position/psi`, deg, true heading.
    Psi,
}

impl Dataref {
    /// Every dataref, in index order.
    pub const ALL: [Dataref; COUNT] = [
        Dataref::GAxil,
        Dataref::GSide,
        Dataref::GNrml,
        Dataref::Prad,
        Dataref::Qrad,
        Dataref::Rrad,
        Dataref::Phi,
        Dataref::Theta,
        Dataref::Psi,
    ];

    /// The index motiond sends and X-Plane echoes.
    pub const fn index(self) -> i32 {
        self as i32
    }

    /// The dataref of an index, `None` if the index is not in the table.
    pub fn from_index(index: i32) -> Option<Dataref> {
        usize::try_from(index)
            .ok()
            .and_then(|i| Dataref::ALL.get(i))
            .copied()
    }

    /// The dataref whose path is `path` (exact bytes).
    pub fn from_path(path: &[u8]) -> Option<Dataref> {
        Dataref::ALL
            .into_iter()
            .find(|d| d.path().as_bytes() == path)
    }

    /// X-Plane's path.
    pub const fn path(self) -> &'static str {
        match self {
            Dataref::GAxil => "sim/flightmodel/forces/g_axil",
            Dataref::GSide => "sim/flightmodel/forces/g_side",
            Dataref::GNrml => "sim/flightmodel/forces/g_nrml",
            Dataref::Prad => "sim/flightmodel/position/Prad",
            Dataref::Qrad => "sim/flightmodel/position/Qrad",
            Dataref::Rrad => "sim/flightmodel/position/Rrad",
            Dataref::Phi => "sim/flightmodel/position/phi",
            Dataref::Theta => "sim/flightmodel/position/theta",
            Dataref::Psi => "sim/flightmodel/position/psi",
        }
    }

    /// X-Plane's unit (as in `DataRefs.txt`).
    pub const fn unit(self) -> &'static str {
        match self {
            Dataref::GAxil | Dataref::GSide | Dataref::GNrml => "g",
            Dataref::Prad | Dataref::Qrad | Dataref::Rrad => "rad/s",
            Dataref::Phi | Dataref::Theta | Dataref::Psi => "deg",
        }
    }

    const fn bit(self) -> u16 {
        1 << (self as u16)
    }
}

/// Every bit of [`Dataref::bit`].
const ALL_BITS: u16 = (1 << COUNT) - 1;

/// One value per dataref, in X-Plane's units, indexed by [`Dataref::index`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RrefFrame {
    /// `values[d.index()]` is the value of `d`.
    pub values: [f64; COUNT],
}

impl Default for RrefFrame {
    fn default() -> RrefFrame {
        RrefFrame::LEVEL
    }
}

impl RrefFrame {
    /// Straight and level, wings level, heading north: `g_nrml = 1`, everything else 0.
    pub const LEVEL: RrefFrame = {
        let mut values = [0.0; COUNT];
        values[Dataref::GNrml as usize] = 1.0;
        RrefFrame { values }
    };

    /// The value of `d`.
    pub fn get(&self, d: Dataref) -> f64 {
        self.values[d as usize]
    }

    /// Sets the value of `d`.
    pub fn set(&mut self, d: Dataref, v: f64) {
        self.values[d as usize] = v;
    }

    /// What X-Plane would send for `state` (the inverse of [`RrefFrame::to_state`]). Without
    /// an attitude, φ = θ = ψ = 0; ψ is written as a heading in 0…360°.
    pub fn from_state(state: &AircraftState) -> RrefFrame {
        let f = state.specific_force_mps2 / G;
        let w = state.rates_radps;
        let a = state.attitude_rad.unwrap_or_else(Vector3::zeros);
        let mut fr = RrefFrame {
            values: [0.0; COUNT],
        };
        fr.set(Dataref::GAxil, -f.x);
        fr.set(Dataref::GSide, f.y);
        fr.set(Dataref::GNrml, -f.z);
        fr.set(Dataref::Prad, w.x);
        fr.set(Dataref::Qrad, w.y);
        fr.set(Dataref::Rrad, w.z);
        fr.set(Dataref::Phi, a.x.to_degrees());
        fr.set(Dataref::Theta, a.y.to_degrees());
        fr.set(Dataref::Psi, a.z.to_degrees().rem_euclid(360.0));
        fr
    }

    /// SI body-axis motion at the c.g. (the mapping of the module table; not validated).
    pub fn to_state(&self) -> AircraftState {
        let v = |d| self.get(d);
        AircraftState {
            specific_force_mps2: Vector3::new(
                -v(Dataref::GAxil) * G,
                v(Dataref::GSide) * G,
                -v(Dataref::GNrml) * G,
            ),
            rates_radps: Vector3::new(v(Dataref::Prad), v(Dataref::Qrad), v(Dataref::Rrad)),
            rate_derivs_radps2: None,
            attitude_rad: Some(Vector3::new(
                v(Dataref::Phi).to_radians(),
                v(Dataref::Theta).to_radians(),
                v(Dataref::Psi).to_radians(),
            )),
            force_reference: ForceReference::CenterOfGravity,
        }
    }
}

// ---------------------------------------------------------------- requests

/// Why [`encode_request`] refused its arguments.
#[derive(Debug, Clone, Copy, PartialEq, Eq, thiserror::Error)]
pub enum RequestError {
    /// The frequency is negative (0 stops a subscription).
    #[error("RREF frequency {0} is negative")]
    NegativeFrequency(i32),
    /// The path is empty.
    #[error("RREF dataref path is empty")]
    EmptyPath,
    /// The path does not fit the 400-byte field with its NUL terminator.
    #[error("RREF dataref path is {len} bytes, at most 399 fit")]
    PathTooLong {
        /// Bytes in the path.
        len: usize,
    },
    /// The path contains a NUL byte.
    #[error("RREF dataref path contains a NUL byte")]
    PathHasNul,
}

/// Writes a request without checks; `path` must be ≤ 399 bytes without NUL (longer paths are
/// cut, never a panic).
fn request_bytes(freq_hz: i32, index: i32, path: &[u8]) -> [u8; REQUEST_LEN] {
    let mut b = [0u8; REQUEST_LEN];
    b[..HEADER_LEN].copy_from_slice(&REQUEST_HEADER);
    b[5..9].copy_from_slice(&freq_hz.to_le_bytes());
    b[9..13].copy_from_slice(&index.to_le_bytes());
    for (dst, src) in b[13..13 + MAX_PATH_LEN].iter_mut().zip(path) {
        *dst = *src;
    }
    b
}

/// A request for any dataref path (`freq_hz = 0` stops the subscription of `index`).
pub fn encode_request(
    freq_hz: i32,
    index: i32,
    path: &str,
) -> Result<[u8; REQUEST_LEN], RequestError> {
    let p = path.as_bytes();
    if freq_hz < 0 {
        return Err(RequestError::NegativeFrequency(freq_hz));
    }
    if p.is_empty() {
        return Err(RequestError::EmptyPath);
    }
    if p.len() > MAX_PATH_LEN {
        return Err(RequestError::PathTooLong { len: p.len() });
    }
    if p.contains(&0) {
        return Err(RequestError::PathHasNul);
    }
    Ok(request_bytes(freq_hz, index, p))
}

/// The request subscribing to `d` at `freq_hz` answers per second (0 unsubscribes).
pub fn encode_subscribe(d: Dataref, freq_hz: u16) -> [u8; REQUEST_LEN] {
    request_bytes(i32::from(freq_hz), d.index(), d.path().as_bytes())
}

/// The request stopping the subscription to `d` (frequency 0).
pub fn encode_unsubscribe(d: Dataref) -> [u8; REQUEST_LEN] {
    encode_subscribe(d, 0)
}

/// One subscription request per dataref, in index order (send each as its own datagram).
pub fn subscribe_all(freq_hz: u16) -> [[u8; REQUEST_LEN]; COUNT] {
    Dataref::ALL.map(|d| encode_subscribe(d, freq_hz))
}

/// One unsubscribe request per dataref.
pub fn unsubscribe_all() -> [[u8; REQUEST_LEN]; COUNT] {
    subscribe_all(0)
}

/// A decoded request (what a fake X-Plane reads).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Request<'a> {
    /// Answers per second; 0 (or less) stops.
    pub freq_hz: i32,
    /// The client's index, to be echoed in the answers.
    pub index: i32,
    /// The path bytes up to the first NUL (all 400 if there is none).
    pub path: &'a [u8],
}

impl Request<'_> {
    /// The path as text, if it is UTF-8.
    pub fn path_str(&self) -> Option<&str> {
        std::str::from_utf8(self.path).ok()
    }

    /// The motiond dataref this request names, if any (whatever index the client chose).
    pub fn dataref(&self) -> Option<Dataref> {
        Dataref::from_path(self.path)
    }

    /// Whether the request stops a subscription.
    pub fn is_stop(&self) -> bool {
        self.freq_hz <= 0
    }
}

#[inline]
fn i32_at(b: &[u8], at: usize) -> i32 {
    b.get(at..at + 4)
        .and_then(|s| <[u8; 4]>::try_from(s).ok())
        .map_or(0, i32::from_le_bytes)
}

/// Reads a request: exactly [`REQUEST_LEN`] bytes starting `"RREF"` (the fifth byte, the
/// terminator, is not checked).
pub fn decode_request(bytes: &[u8]) -> Result<Request<'_>, DecodeError> {
    if bytes.len() != REQUEST_LEN {
        return Err(DecodeError::WrongSize {
            format: REQUEST_FORMAT,
            got: bytes.len(),
            expected: REQUEST_LEN,
        });
    }
    if bytes[..4] != MAGIC {
        return Err(DecodeError::BadMagic {
            format: REQUEST_FORMAT,
        });
    }
    let field = &bytes[13..];
    let end = field.iter().position(|&c| c == 0).unwrap_or(field.len());
    Ok(Request {
        freq_hz: i32_at(bytes, 5),
        index: i32_at(bytes, 9),
        path: &field[..end],
    })
}

// ---------------------------------------------------------------- renewal

/// Whether to (re-)send the subscription now. `since_answer`: time since the last answer
/// [`RrefDecoder::decode`] accepted (`None`: none yet); `since_request`: time since the
/// subscription was last sent (`None`: never). Due when never sent, or when the stream has
/// been silent for more than [`RENEW_AFTER_SILENCE`] and the last request is at least
/// [`RENEW_INTERVAL`] old. Pure: the caller owns the clock.
pub fn subscription_due(since_answer: Option<Duration>, since_request: Option<Duration>) -> bool {
    let silent = since_answer.is_none_or(|t| t > RENEW_AFTER_SILENCE);
    let may_send = since_request.is_none_or(|t| t >= RENEW_INTERVAL);
    silent && may_send
}

// ---------------------------------------------------------------- answers

/// Checks the framing of an answer (`5 + 8·n` bytes, n ≥ 1, `"RREF"` and a fifth byte that is
/// not NUL) and returns its `(index, value)` pairs (no validation).
pub fn pairs(bytes: &[u8]) -> Result<impl Iterator<Item = (i32, f32)> + '_, DecodeError> {
    if bytes.len() < HEADER_LEN + PAIR_LEN || (bytes.len() - HEADER_LEN) % PAIR_LEN != 0 {
        return Err(DecodeError::BadLength {
            format: FORMAT,
            got: bytes.len(),
        });
    }
    // A NUL fifth byte marks a request ("RREF\0"); 413 = 5 + 8·51, so a request echoed back
    // (motiond pointed at itself) would otherwise decode as pairs.
    if bytes[..4] != MAGIC || bytes[4] == 0 {
        return Err(DecodeError::BadMagic { format: FORMAT });
    }
    Ok(bytes[HEADER_LEN..].chunks_exact(PAIR_LEN).map(|p| {
        (
            i32::from_le_bytes([p[0], p[1], p[2], p[3]]),
            f32::from_le_bytes([p[4], p[5], p[6], p[7]]),
        )
    }))
}

/// The accumulating decoder of answers (one per X-Plane listener; see the module comment).
#[derive(Debug, Clone, PartialEq)]
pub struct RrefDecoder {
    frame: RrefFrame,
    arrived: u16,
    unknown_pairs: u64,
    last_unknown_index: Option<i32>,
}

impl Default for RrefDecoder {
    fn default() -> RrefDecoder {
        RrefDecoder::new()
    }
}

impl RrefDecoder {
    /// Nothing arrived yet.
    pub fn new() -> RrefDecoder {
        RrefDecoder {
            frame: RrefFrame::LEVEL,
            arrived: 0,
            unknown_pairs: 0,
            last_unknown_index: None,
        }
    }

    /// Applies one answer datagram. `Ok(Some(sample))` once every dataref has arrived,
    /// `Ok(None)` before; an error leaves the decoder's values as they were.
    pub fn decode(
        &mut self,
        bytes: &[u8],
        opts: &HostOptions,
    ) -> Result<Option<HostSample>, DecodeError> {
        let mut frame = self.frame;
        let mut arrived = self.arrived;
        let mut known = 0usize;
        let mut unknown = 0u64;
        let mut first_unknown = None;
        let mut outcome = Ok(());
        for (index, value) in pairs(bytes)? {
            let Some(d) = Dataref::from_index(index) else {
                unknown += 1;
                first_unknown.get_or_insert(index);
                continue;
            };
            let v = f64::from(value);
            if !v.is_finite() {
                outcome = Err(DecodeError::NonFinite { field: d.path() });
                break;
            }
            frame.set(d, v);
            arrived |= d.bit();
            known += 1;
        }
        self.unknown_pairs = self.unknown_pairs.saturating_add(unknown);
        if first_unknown.is_some() {
            self.last_unknown_index = first_unknown;
        }
        outcome?;
        if known == 0 {
            return Err(DecodeError::OutOfRange {
                field: "rref_index",
                value: f64::from(first_unknown.unwrap_or(-1)),
            });
        }
        // Missing values stay at their level-flight defaults, so the bounds check covers the
        // values that did arrive; the gravity check needs the real attitude.
        let state = frame.to_state();
        validate::aircraft_state(&state)?;
        let complete = arrived == ALL_BITS;
        if complete && opts.gravity_check {
            if let Some(a) = state.attitude_rad {
                validate::gravity_sign(FORMAT, state.specific_force_mps2.z, a.x, a.y)?;
            }
        }
        self.frame = frame;
        self.arrived = arrived;
        Ok(complete.then_some(HostSample {
            sequence: None,
            host_time_s: None,
            state,
            hold_request: false,
        }))
    }

    /// Whether every dataref has arrived at least once.
    pub fn is_complete(&self) -> bool {
        self.arrived == ALL_BITS
    }

    /// Whether `d` has arrived at least once.
    pub fn has_arrived(&self, d: Dataref) -> bool {
        self.arrived & d.bit() != 0
    }

    /// The datarefs still awaited, in index order.
    pub fn missing(&self) -> impl Iterator<Item = Dataref> + '_ {
        Dataref::ALL
            .into_iter()
            .filter(move |d| !self.has_arrived(*d))
    }

    /// The newest values, once complete.
    pub fn frame(&self) -> Option<&RrefFrame> {
        self.is_complete().then_some(&self.frame)
    }

    /// Pairs skipped so far because their index is not in the table.
    pub fn unknown_pairs(&self) -> u64 {
        self.unknown_pairs
    }

    /// The first unknown index of the latest datagram that had one (for a log line).
    pub fn last_unknown_index(&self) -> Option<i32> {
        self.last_unknown_index
    }

    /// Forgets the values (e.g. after a new subscription to another X-Plane); keeps the
    /// counters.
    pub fn reset(&mut self) {
        self.frame = RrefFrame::LEVEL;
        self.arrived = 0;
    }
}

/// Writes an answer with `pairs` into `out` (header `"RREF,"`); the length written, or `None`
/// if `out` is too small. Values are rounded to `f32` as X-Plane sends them.
pub fn write_answer(out: &mut [u8], pairs: &[(i32, f32)]) -> Option<usize> {
    let len = HEADER_LEN + PAIR_LEN * pairs.len();
    let dst = out.get_mut(..len)?;
    dst[..4].copy_from_slice(&MAGIC);
    dst[4] = ANSWER_TAG;
    for (p, (index, value)) in dst[HEADER_LEN..].chunks_exact_mut(PAIR_LEN).zip(pairs) {
        p[..4].copy_from_slice(&index.to_le_bytes());
        p[4..].copy_from_slice(&value.to_le_bytes());
    }
    Some(len)
}

/// The answer X-Plane sends for motiond's own subscription: every dataref, in index order.
pub fn encode_answer(frame: &RrefFrame) -> [u8; ANSWER_LEN] {
    let mut b = [0u8; ANSWER_LEN];
    let pairs = Dataref::ALL.map(|d| (d.index(), frame.get(d) as f32));
    // ANSWER_LEN is exactly 5 + 8 · COUNT, so this always fits.
    let _ = write_answer(&mut b, &pairs);
    b
}

/// A fake X-Plane's record of one client's subscriptions: for each motiond dataref, the index
/// and frequency the client asked for.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Subscriptions {
    entries: [Option<(i32, i32)>; COUNT],
}

impl Subscriptions {
    /// Applies a request: subscribes (or, with frequency ≤ 0, unsubscribes) its dataref.
    /// Returns the dataref, or `None` if the path is not one motiond knows (ignored).
    pub fn apply(&mut self, req: &Request<'_>) -> Option<Dataref> {
        let d = req.dataref()?;
        self.entries[d as usize] = (!req.is_stop()).then_some((req.index, req.freq_hz));
        Some(d)
    }

    /// The client's index and frequency for `d`, if subscribed.
    pub fn get(&self, d: Dataref) -> Option<(i32, i32)> {
        self.entries[d as usize]
    }

    /// Whether nothing is subscribed.
    pub fn is_empty(&self) -> bool {
        self.entries.iter().all(Option::is_none)
    }

    /// The highest subscribed frequency (the rate to send at), if any.
    pub fn max_freq_hz(&self) -> Option<i32> {
        self.entries.iter().flatten().map(|&(_, f)| f).max()
    }

    /// Writes the answer for `frame` with the client's indices, subscribed datarefs only, into
    /// `out`; the length written, `None` if nothing is subscribed.
    pub fn write_answer(&self, frame: &RrefFrame, out: &mut [u8; ANSWER_LEN]) -> Option<usize> {
        let mut pairs = [(0i32, 0f32); COUNT];
        let mut n = 0;
        for d in Dataref::ALL {
            if let Some((index, _)) = self.get(d) {
                pairs[n] = (index, frame.get(d) as f32);
                n += 1;
            }
        }
        if n == 0 {
            return None;
        }
        write_answer(out, &pairs[..n])
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paths_fit_and_indices_are_positions() {
        for (k, d) in Dataref::ALL.iter().enumerate() {
            assert_eq!(d.index(), k as i32);
            assert_eq!(Dataref::from_index(k as i32), Some(*d));
            assert!(d.path().len() <= MAX_PATH_LEN && !d.path().contains('\0'));
            assert_eq!(Dataref::from_path(d.path().as_bytes()), Some(*d));
            assert_eq!(
                encode_request(7, d.index(), d.path()).unwrap(),
                encode_subscribe(*d, 7)
            );
        }
        assert_eq!(Dataref::from_index(-1), None);
        assert_eq!(Dataref::from_index(COUNT as i32), None);
        assert_eq!(ANSWER_LEN, 77);
        assert_eq!(REQUEST_LEN, 413);
    }

    #[test]
    fn request_errors() {
        assert_eq!(
            encode_request(-1, 0, "a"),
            Err(RequestError::NegativeFrequency(-1))
        );
        assert_eq!(encode_request(1, 0, ""), Err(RequestError::EmptyPath));
        assert_eq!(
            encode_request(1, 0, &"x".repeat(400)),
            Err(RequestError::PathTooLong { len: 400 })
        );
        assert_eq!(encode_request(1, 0, "a\0b"), Err(RequestError::PathHasNul));
        let r = encode_request(1, 0, &"x".repeat(399)).unwrap();
        assert_eq!(r[REQUEST_LEN - 1], 0);
        assert_eq!(decode_request(&r).unwrap().path.len(), 399);
    }

    #[test]
    fn renewal_policy() {
        let s = Duration::from_secs_f64;
        assert!(subscription_due(None, None), "first request");
        assert!(
            !subscription_due(None, Some(s(0.5))),
            "waiting for the first answer"
        );
        assert!(subscription_due(None, Some(s(1.0))), "no answer after 1 s");
        assert!(
            !subscription_due(Some(s(0.01)), Some(s(120.0))),
            "streaming"
        );
        assert!(
            !subscription_due(Some(s(1.0)), Some(s(120.0))),
            "1 s is not > 1 s"
        );
        assert!(
            subscription_due(Some(s(1.01)), Some(s(120.0))),
            "stream stopped"
        );
        assert!(
            !subscription_due(Some(s(1.5)), Some(s(0.4))),
            "just re-sent"
        );
    }

    #[test]
    fn level_frame_decodes_to_level_flight() {
        let mut d = RrefDecoder::new();
        let s = d
            .decode(&encode_answer(&RrefFrame::LEVEL), &HostOptions::default())
            .unwrap()
            .unwrap();
        assert!((s.state.specific_force_mps2 - Vector3::new(0.0, 0.0, -G)).norm() < 1e-12);
        assert_eq!(s.state.attitude_rad, Some(Vector3::zeros()));
    }
}

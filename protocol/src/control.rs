//! Control-socket messages: newline-delimited JSON (one object per line, UTF-8, `\n`
//! terminated, at most [`MAX_LINE_BYTES`]), protocol version [`PROTOCOL_VERSION`].
//!
//! Request: `{"v":1, "id":7, "token":"…", "cmd":"status"}`; `id` (optional, u64) is echoed in
//! the response; `cmd` is one of `hello`, `status`, `engage`, `park`, `hold`, `resume`,
//! `reset-fault`, `get-params`, `set-params` (with `"params": {…}`), `subscribe` (with
//! `"rate_hz": x`), `unsubscribe`, `reset-stats`, `intensity` (with `"value": x`, 0 ≤ x ≤ 1).
//!
//! Response: `{"v":1, "id":7, "ok":true, "result":{…}}` or
//! `{"v":1, "id":7, "ok":false, "error":{"code":"not_allowed_in_state", "message":"…"}}`.
//! Telemetry pushed after `subscribe`: `{"v":1, "event":"telemetry", "seq":n, "status":{…}}`.
//!
//! Authentication: when the daemon has a token configured, the first request of every
//! connection must carry `"token"` (a `hello` or any command); a missing or wrong token is
//! answered `unauthorized` and the connection is closed. Later requests on an authenticated
//! connection may omit it. Compare with [`token_matches`] (constant time).
//!
//! Validation of `set-params` contents is the daemon's (the washout parameter struct); this
//! module only checks the message shape. Examples: `protocol/README.md`.

use motiond_core::Pose;
use serde::{Deserialize, Serialize};
use serde_json::{Map, Value};

use crate::host::HostFormat;
use crate::MotionState;

/// The control protocol version (`"v"` of every message).
pub const PROTOCOL_VERSION: u32 = 1;
/// Longest accepted request line, bytes, newline excluded.
pub const MAX_LINE_BYTES: usize = 64 * 1024;
/// Highest telemetry rate a client may subscribe to, Hz.
pub const MAX_SUBSCRIBE_HZ: f64 = 100.0;

/// Every command name, as on the wire.
pub const COMMANDS: [&str; 13] = [
    "hello",
    "status",
    "engage",
    "park",
    "hold",
    "resume",
    "reset-fault",
    "get-params",
    "set-params",
    "subscribe",
    "unsubscribe",
    "reset-stats",
    "intensity",
];

/// One request line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Request {
    /// Protocol version, must be [`PROTOCOL_VERSION`].
    pub v: u32,
    /// Client's request id, echoed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<u64>,
    /// Authentication token (see the module comment).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub token: Option<String>,
    /// The command and its arguments.
    #[serde(flatten)]
    pub command: Command,
}

impl Request {
    /// A version-1 request without id or token.
    pub fn new(command: Command) -> Request {
        Request {
            v: PROTOCOL_VERSION,
            id: None,
            token: None,
            command,
        }
    }
}

/// The commands (`"cmd"`, kebab-case).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(tag = "cmd", rename_all = "kebab-case")]
pub enum Command {
    /// Greeting, optionally naming the client; answered with [`HelloResult`].
    Hello {
        /// Free-form client name.
        #[serde(default, skip_serializing_if = "Option::is_none")]
        client: Option<String>,
    },
    /// Answered with [`Status`].
    Status,
    /// Parked → Engaging. Answered with [`StateResult`].
    Engage,
    /// Any state except Fault → Parking.
    Park,
    /// Engaged → Hold (the seed's trim mode).
    Hold,
    /// Hold → Engaged.
    Resume,
    /// Fault → Parked, once the cause has cleared.
    ResetFault,
    /// Answered with [`ParamsResult`].
    GetParams,
    /// Replace washout parameter fields (a partial object of `WashoutParams` fields);
    /// answered with [`ParamsResult`] or `invalid_params` / `not_allowed_in_state`.
    SetParams {
        /// The fields to set.
        params: Map<String, Value>,
    },
    /// Push [`Event`]s at `rate_hz` (0 < rate ≤ [`MAX_SUBSCRIBE_HZ`]); answered with
    /// [`SubscribeResult`].
    Subscribe {
        /// Telemetry rate, Hz.
        rate_hz: f64,
    },
    /// Stop the pushes; answered with [`SubscribeResult`] `{"rate_hz": 0}`.
    Unsubscribe,
    /// Forget the loop statistics (the `loop` histograms and counters and `latency_us`;
    /// the packet counters are kept), e.g. after a benchmark's warm-up. Answered with
    /// [`ResetStatsResult`] once the pipeline thread has reset them.
    ResetStats,
    /// The master intensity: the whole motion scaled by `value` in `[0, 1]`, blended in over
    /// one second, in any state (engaged included). Answered with [`IntensityResult`].
    Intensity {
        /// The new intensity.
        value: f64,
    },
}

impl Command {
    /// The wire name.
    pub fn name(&self) -> &'static str {
        match self {
            Command::Hello { .. } => "hello",
            Command::Status => "status",
            Command::Engage => "engage",
            Command::Park => "park",
            Command::Hold => "hold",
            Command::Resume => "resume",
            Command::ResetFault => "reset-fault",
            Command::GetParams => "get-params",
            Command::SetParams { .. } => "set-params",
            Command::Subscribe { .. } => "subscribe",
            Command::Unsubscribe => "unsubscribe",
            Command::ResetStats => "reset-stats",
            Command::Intensity { .. } => "intensity",
        }
    }
}

/// Error codes of error responses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ErrorCode {
    /// Not JSON, not an object, a missing or mistyped field.
    BadRequest,
    /// `cmd` names no command.
    UnknownCommand,
    /// The command is not possible in the current state (e.g. `engage` while in fault).
    NotAllowedInState,
    /// `set-params` values (or `subscribe` rate) refused; the message names the field.
    InvalidParams,
    /// Missing or wrong token.
    Unauthorized,
    /// The line exceeds [`MAX_LINE_BYTES`]; the server closes the connection.
    LineTooLong,
    /// `v` is not a version this server speaks.
    UnsupportedVersion,
    /// The server has `control.max_connections` clients already; the connection is closed.
    TooManyConnections,
    /// The server failed (should not happen; logged).
    Internal,
}

/// The `error` object of a failed response.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct ErrorBody {
    /// Machine-readable code.
    pub code: ErrorCode,
    /// Human-readable explanation.
    pub message: String,
}

/// A request that could not be parsed: what to answer.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{code:?}: {message}")]
pub struct RequestError {
    /// The request's id, if it could be read.
    pub id: Option<u64>,
    /// Error code.
    pub code: ErrorCode,
    /// Explanation.
    pub message: String,
}

impl RequestError {
    fn new(id: Option<u64>, code: ErrorCode, message: impl Into<String>) -> RequestError {
        RequestError {
            id,
            code,
            message: message.into(),
        }
    }

    /// The error response to send.
    pub fn to_response(&self) -> Response {
        Response::error(self.id, self.code, self.message.clone())
    }
}

/// Parses one request line (a trailing `\n` or `\r\n` is allowed). Total: any bytes give a
/// request or a [`RequestError`] with the code to answer.
pub fn parse_request(line: &[u8]) -> Result<Request, RequestError> {
    let line = line.strip_suffix(b"\n").unwrap_or(line);
    let line = line.strip_suffix(b"\r").unwrap_or(line);
    if line.len() > MAX_LINE_BYTES {
        return Err(RequestError::new(
            None,
            ErrorCode::LineTooLong,
            format!("line of {} bytes exceeds {MAX_LINE_BYTES}", line.len()),
        ));
    }
    let value: Value = serde_json::from_slice(line).map_err(|e| {
        RequestError::new(None, ErrorCode::BadRequest, format!("invalid JSON: {e}"))
    })?;
    let Some(obj) = value.as_object() else {
        return Err(RequestError::new(
            None,
            ErrorCode::BadRequest,
            "a request is a JSON object",
        ));
    };
    let id = obj.get("id").and_then(Value::as_u64);
    match obj.get("v") {
        None => {
            return Err(RequestError::new(
                id,
                ErrorCode::BadRequest,
                "missing protocol version \"v\"",
            ))
        }
        Some(v) if v.as_u64() != Some(u64::from(PROTOCOL_VERSION)) => {
            return Err(RequestError::new(
                id,
                ErrorCode::UnsupportedVersion,
                format!(
                    "protocol version {v} not supported (this server speaks {PROTOCOL_VERSION})"
                ),
            ))
        }
        Some(_) => {}
    }
    match obj.get("cmd") {
        None => {
            return Err(RequestError::new(
                id,
                ErrorCode::BadRequest,
                "missing \"cmd\"",
            ))
        }
        Some(Value::String(c)) if COMMANDS.contains(&c.as_str()) => {}
        Some(c) => {
            return Err(RequestError::new(
                id,
                ErrorCode::UnknownCommand,
                format!("unknown command {c} (known: {})", COMMANDS.join(", ")),
            ))
        }
    }
    if let Some(t) = obj.get("token") {
        if !t.is_string() && !t.is_null() {
            return Err(RequestError::new(
                id,
                ErrorCode::BadRequest,
                "\"token\" must be a string",
            ));
        }
    }
    if obj.get("id").is_some_and(|v| !v.is_null() && !v.is_u64()) {
        return Err(RequestError::new(
            None,
            ErrorCode::BadRequest,
            "\"id\" must be a non-negative integer",
        ));
    }
    let req: Request = serde_json::from_value(value)
        .map_err(|e| RequestError::new(id, ErrorCode::BadRequest, e.to_string()))?;
    if let Command::Intensity { value } = req.command {
        if !(value.is_finite() && (0.0..=1.0).contains(&value)) {
            return Err(RequestError::new(
                id,
                ErrorCode::InvalidParams,
                format!("value = {value}: expected 0 ≤ value ≤ 1"),
            ));
        }
    }
    if let Command::Subscribe { rate_hz } = req.command {
        if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= MAX_SUBSCRIBE_HZ) {
            return Err(RequestError::new(
                id,
                ErrorCode::InvalidParams,
                format!("rate_hz = {rate_hz}: expected 0 < rate_hz ≤ {MAX_SUBSCRIBE_HZ}"),
            ));
        }
    }
    Ok(req)
}

/// Whether `given` equals `expected`, in time independent of where they differ.
pub fn token_matches(expected: &str, given: Option<&str>) -> bool {
    let Some(given) = given else {
        return false;
    };
    let (a, b) = (expected.as_bytes(), given.as_bytes());
    let mut diff = a.len() ^ b.len();
    for i in 0..a.len().max(b.len()) {
        let x = a.get(i).copied().unwrap_or(0);
        let y = b.get(i).copied().unwrap_or(0);
        diff |= usize::from(x ^ y);
    }
    diff == 0
}

/// One response line.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Response {
    /// Protocol version.
    pub v: u32,
    /// The request's id.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub id: Option<u64>,
    /// Success.
    pub ok: bool,
    /// The result, on success.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub result: Option<Value>,
    /// The error, on failure.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub error: Option<ErrorBody>,
}

impl Response {
    /// A success carrying `result` (one of the `*Result` structs or [`Status`]).
    pub fn ok<T: Serialize>(id: Option<u64>, result: &T) -> Response {
        match serde_json::to_value(result) {
            Ok(v) => Response {
                v: PROTOCOL_VERSION,
                id,
                ok: true,
                result: Some(v),
                error: None,
            },
            Err(e) => Response::error(id, ErrorCode::Internal, format!("result encoding: {e}")),
        }
    }

    /// A failure.
    pub fn error(id: Option<u64>, code: ErrorCode, message: impl Into<String>) -> Response {
        Response {
            v: PROTOCOL_VERSION,
            id,
            ok: false,
            result: None,
            error: Some(ErrorBody {
                code,
                message: message.into(),
            }),
        }
    }

    /// The result as a typed value (client side).
    pub fn result_as<T: serde::de::DeserializeOwned>(&self) -> Option<T> {
        self.result
            .as_ref()
            .and_then(|v| serde_json::from_value(v.clone()).ok())
    }
}

/// The kind of a pushed event.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum EventKind {
    /// A status snapshot, at the subscribed rate.
    Telemetry,
}

/// A pushed line after `subscribe`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Event {
    /// Protocol version.
    pub v: u32,
    /// Kind.
    pub event: EventKind,
    /// Counts the events of this subscription from 0 (a gap means the client was too slow
    /// and events were dropped rather than queued).
    pub seq: u64,
    /// The snapshot.
    pub status: Status,
}

/// Any line a server sends (client side).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(untagged)]
pub enum ServerMessage {
    /// A telemetry push.
    Event(Box<Event>),
    /// A response to a request.
    Response(Response),
}

/// Parses one server line (client side).
pub fn parse_server_line(line: &[u8]) -> Result<ServerMessage, serde_json::Error> {
    serde_json::from_slice(line)
}

/// Serializes a message as one line, `\n` included. Non-finite floats become `null`.
pub fn to_line<T: Serialize>(msg: &T) -> String {
    match serde_json::to_string(msg) {
        Ok(mut s) => {
            s.push('\n');
            s
        }
        Err(e) => {
            let r = Response::error(None, ErrorCode::Internal, format!("encoding: {e}"));
            let mut s = serde_json::to_string(&r).unwrap_or_default();
            s.push('\n');
            s
        }
    }
}

/// Result of `hello`.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct HelloResult {
    /// `"motiond"`.
    pub server: String,
    /// The daemon's version (Cargo package version).
    pub version: String,
    /// [`PROTOCOL_VERSION`].
    pub protocol: u32,
    /// Whether this server requires a token.
    pub auth_required: bool,
}

/// Result of `engage`, `park`, `hold`, `resume`, `reset-fault`: the state after the command.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct StateResult {
    /// The state before.
    pub from: MotionState,
    /// The state entered (e.g. `engaging` after `engage`).
    pub state: MotionState,
}

/// Result of `get-params` and `set-params`: the effective parameters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ParamsResult {
    /// The whole washout parameter object.
    pub params: Value,
    /// `set-params` only: the new values are being blended in (not yet fully effective).
    #[serde(default)]
    pub blending: bool,
}

/// Result of `intensity`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct IntensityResult {
    /// The intensity being blended to.
    pub target: f64,
    /// The intensity in use when the request was taken (it reaches `target` within 1 s).
    pub current: f64,
}

/// Result of `reset-stats`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct ResetStatsResult {
    /// `loop.ticks` before the reset, as of the last status summary (refreshed at 10 Hz);
    /// the status counts from 0 after it.
    pub ticks_before: u64,
}

/// Result of `subscribe`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SubscribeResult {
    /// The rate granted, Hz.
    pub rate_hz: f64,
}

/// Three order statistics of a histogram.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 99th percentile.
    pub p99: f64,
    /// Maximum.
    pub max: f64,
    /// 99.9th percentile, if kept.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p999: Option<f64>,
}

/// A latched fault.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct FaultInfo {
    /// Fault class (e.g. `"feedback_timeout"`, `"following_error"`, `"non_finite"`).
    pub kind: String,
    /// Explanation with the numbers.
    pub message: String,
    /// Daemon uptime when latched, s.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub at_s: Option<f64>,
}

/// Host input counters.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct HostStatus {
    /// Packets accepted (decoded and newest).
    pub accepted: u64,
    /// Packets refused (decode errors, allow-list, duplicates, late).
    pub rejected: u64,
    /// Age of the newest accepted sample, ms (`null` before the first).
    pub last_age_ms: Option<f64>,
    /// Refusals by [`crate::DecodeError::kind`] (and `"duplicate"`, `"late"`, `"source"`).
    #[serde(default, skip_serializing_if = "std::collections::BTreeMap::is_empty")]
    pub rejected_by_kind: std::collections::BTreeMap<String, u64>,
    /// Packets skipped in sequence (gaps).
    #[serde(default)]
    pub skipped: u64,
    /// Whether the host-loss watchdog is active (cues fading to neutral).
    #[serde(default)]
    pub lost: bool,
    /// Format of the newest accepted packet.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub format: Option<HostFormat>,
}

/// Pipeline-thread timing.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct LoopStatus {
    /// Configured rate, Hz.
    pub rate_hz: f64,
    /// Wake-up lateness, µs.
    pub lateness_us: Percentiles,
    /// Ticks whose compute finished after the next deadline.
    pub overruns: u64,
    /// Compute time per tick, µs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub compute_us: Option<Percentiles>,
    /// Ticks run.
    #[serde(default)]
    pub ticks: u64,
    /// Ticks skipped after a stall (counted, not run).
    #[serde(default)]
    pub skipped_ticks: u64,
}

/// Driver link.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct DriverStatus {
    /// Age of the newest feedback, ms.
    pub feedback_age_ms: Option<f64>,
    /// Newest status bits ([`crate::driver::status`]).
    pub status_bits: u32,
    /// Newest fault bits ([`crate::driver::faults`]).
    pub fault_bits: u32,
    /// Newest sequence echo.
    #[serde(default)]
    pub sequence_echo: Option<u32>,
    /// Feedback packets refused.
    #[serde(default)]
    pub rejected: u64,
}

/// What the pilot is given versus what the aircraft does.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct FeltCue {
    /// Aircraft specific force at the pilot, body axes, m/s².
    pub aircraft_specific_force_mps2: [f64; 3],
    /// Specific force felt in the cab, cab axes, m/s².
    pub cab_specific_force_mps2: [f64; 3],
    /// Aircraft body rates, rad/s.
    pub aircraft_rates_radps: [f64; 3],
    /// Cab body rates, rad/s.
    pub cab_rates_radps: [f64; 3],
}

/// One state transition.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Transition {
    /// Daemon uptime, s.
    pub at_s: f64,
    /// State left.
    pub from: MotionState,
    /// State entered.
    pub to: MotionState,
    /// Why (command, fault message, …).
    pub reason: String,
}

/// The `status` result and telemetry snapshot. The fields named in issue 5 are always
/// present; the rest are optional, and `extra` keeps any further field (a newer daemon's)
/// on a round trip.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Status {
    /// Safety state.
    pub state: MotionState,
    /// The latched fault (`null` when none).
    pub fault: Option<FaultInfo>,
    /// Host input.
    pub host: HostStatus,
    /// Pipeline timing.
    #[serde(rename = "loop")]
    pub loop_: LoopStatus,
    /// Commanded cab pose `{x, y, z, psi, theta, phi}` (m, rad).
    pub pose_cmd: Pose,
    /// Measured pose from the inverse transform (`null` without feedback).
    pub pose_meas: Option<Pose>,
    /// Commanded lengths, m.
    pub lengths_cmd: [f64; 6],
    /// Measured lengths, m (`null` without feedback).
    pub lengths_meas: Option<[f64; 6]>,
    /// Driver link.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub driver: Option<DriverStatus>,
    /// Host-packet arrival → driver-command send, µs.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub latency_us: Option<Percentiles>,
    /// Felt cue versus aircraft.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub felt_cue: Option<FeltCue>,
    /// Recent transitions, oldest first.
    #[serde(default)]
    pub transitions: Vec<Transition>,
    /// Daemon uptime, s.
    #[serde(default)]
    pub uptime_s: f64,
    /// Any other field.
    #[serde(flatten)]
    pub extra: Map<String, Value>,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn code(line: &str) -> ErrorCode {
        parse_request(line.as_bytes()).unwrap_err().code
    }

    #[test]
    fn requests_parse() {
        let r = parse_request(br#"{"v":1,"id":7,"cmd":"status"}"#).unwrap();
        assert_eq!((r.id, r.command), (Some(7), Command::Status));
        let r = parse_request(b"{\"v\":1,\"cmd\":\"reset-fault\",\"token\":\"s3\"}\r\n").unwrap();
        assert_eq!(r.command, Command::ResetFault);
        assert_eq!(r.token.as_deref(), Some("s3"));
        let r = parse_request(br#"{"v":1,"cmd":"set-params","params":{"rate_scale":[1,1,1]}}"#)
            .unwrap();
        match r.command {
            Command::SetParams { params } => assert!(params.contains_key("rate_scale")),
            c => panic!("{c:?}"),
        }
        // Unknown extra fields are ignored (forward compatibility); a null token is none.
        let r = parse_request(br#"{"v":1,"cmd":"status","since":3,"token":null}"#).unwrap();
        assert_eq!((r.command, r.token), (Command::Status, None));
        let r = parse_request(br#"{"v":1,"cmd":"subscribe","rate_hz":10}"#).unwrap();
        assert_eq!(r.command, Command::Subscribe { rate_hz: 10.0 });
        // Round trip of every command through the serializer.
        for c in [
            Command::Hello {
                client: Some("ctl".into()),
            },
            Command::Engage,
            Command::Park,
            Command::Hold,
            Command::Resume,
            Command::GetParams,
            Command::Unsubscribe,
            Command::ResetStats,
            Command::Intensity { value: 0.6 },
        ] {
            let line = to_line(&Request::new(c.clone()));
            assert!(line.ends_with('\n'));
            assert_eq!(parse_request(line.as_bytes()).unwrap().command, c);
        }
    }

    #[test]
    fn error_codes() {
        assert_eq!(code("not json"), ErrorCode::BadRequest);
        assert_eq!(code("[1,2]"), ErrorCode::BadRequest);
        assert_eq!(code(r#"{"cmd":"status"}"#), ErrorCode::BadRequest);
        assert_eq!(
            code(r#"{"v":2,"cmd":"status"}"#),
            ErrorCode::UnsupportedVersion
        );
        assert_eq!(code(r#"{"v":1,"cmd":"fly"}"#), ErrorCode::UnknownCommand);
        assert_eq!(code(r#"{"v":1,"cmd":5}"#), ErrorCode::UnknownCommand);
        assert_eq!(code(r#"{"v":1,"cmd":"set-params"}"#), ErrorCode::BadRequest);
        assert_eq!(
            code(r#"{"v":1,"cmd":"set-params","params":[1]}"#),
            ErrorCode::BadRequest
        );
        assert_eq!(
            code(r#"{"v":1,"cmd":"subscribe","rate_hz":0}"#),
            ErrorCode::InvalidParams
        );
        assert_eq!(
            code(r#"{"v":1,"cmd":"subscribe","rate_hz":1000}"#),
            ErrorCode::InvalidParams
        );
        assert_eq!(
            code(r#"{"v":1,"cmd":"intensity","value":1.5}"#),
            ErrorCode::InvalidParams
        );
        assert_eq!(
            code(r#"{"v":1,"cmd":"intensity","value":-0.1}"#),
            ErrorCode::InvalidParams
        );
        assert_eq!(code(r#"{"v":1,"cmd":"intensity"}"#), ErrorCode::BadRequest);
        assert_eq!(
            code(r#"{"v":1,"cmd":"status","token":3}"#),
            ErrorCode::BadRequest
        );
        let long = format!(
            r#"{{"v":1,"cmd":"status","pad":"{}"}}"#,
            "x".repeat(MAX_LINE_BYTES)
        );
        assert_eq!(code(&long), ErrorCode::LineTooLong);
        // The id is echoed when it could be read.
        let e = parse_request(br#"{"v":1,"id":42,"cmd":"nope"}"#).unwrap_err();
        assert_eq!(e.id, Some(42));
        let line = to_line(&e.to_response());
        assert!(line.contains(r#""code":"unknown_command""#), "{line}");
        assert!(line.contains(r#""id":42"#));
    }

    #[test]
    fn tokens() {
        assert!(token_matches("abc", Some("abc")));
        assert!(!token_matches("abc", Some("abd")));
        assert!(!token_matches("abc", Some("abcd")));
        assert!(!token_matches("abc", None));
    }

    #[test]
    fn status_shape() {
        let s = Status {
            state: MotionState::Engaged,
            host: HostStatus {
                accepted: 10,
                rejected: 2,
                last_age_ms: Some(3.5),
                ..HostStatus::default()
            },
            loop_: LoopStatus {
                rate_hz: 500.0,
                lateness_us: Percentiles {
                    p50: 40.0,
                    p99: 120.0,
                    max: 900.0,
                    p999: None,
                },
                overruns: 1,
                ..LoopStatus::default()
            },
            lengths_cmd: [1.0; 6],
            ..Status::default()
        };
        let v: Value = serde_json::to_value(&s).unwrap();
        for k in [
            "state",
            "fault",
            "host",
            "loop",
            "pose_cmd",
            "pose_meas",
            "lengths_cmd",
            "lengths_meas",
        ] {
            assert!(v.get(k).is_some(), "missing {k}");
        }
        assert_eq!(v["state"], "engaged");
        assert!(v["fault"].is_null());
        assert_eq!(v["host"]["accepted"], 10);
        assert_eq!(v["host"]["last_age_ms"], 3.5);
        assert_eq!(v["loop"]["lateness_us"]["p99"], 120.0);
        assert_eq!(v["loop"]["overruns"], 1);
        for k in ["x", "y", "z", "psi", "theta", "phi"] {
            assert!(v["pose_cmd"].get(k).is_some(), "pose_cmd.{k}");
        }
        assert_eq!(v["lengths_cmd"].as_array().map(Vec::len), Some(6));
        // Unknown fields survive a round trip; a telemetry event parses as an event.
        let mut v2 = v.clone();
        v2["future_field"] = Value::from(1);
        let back: Status = serde_json::from_value(v2).unwrap();
        assert_eq!(back.extra.get("future_field"), Some(&Value::from(1)));
        let ev = Event {
            v: 1,
            event: EventKind::Telemetry,
            seq: 4,
            status: s.clone(),
        };
        match parse_server_line(to_line(&ev).as_bytes()).unwrap() {
            ServerMessage::Event(e) => assert_eq!(e.status, s),
            m => panic!("{m:?}"),
        }
        let ok = Response::ok(Some(1), &s);
        match parse_server_line(to_line(&ok).as_bytes()).unwrap() {
            ServerMessage::Response(r) => assert_eq!(r.result_as::<Status>(), Some(s)),
            m => panic!("{m:?}"),
        }
    }
}

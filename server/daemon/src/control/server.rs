//! The TCP control server: newline-delimited JSON of `motiond_protocol::control`.
//!
//! Bounds, so that no client can hurt the daemon: at most `max_connections` at once (the
//! next one gets an error line and is closed), request lines at most `max_line_bytes` (a
//! longer one is answered `line_too_long` and the connection closed, without buffering it),
//! `idle_timeout_s` without a request closes the connection, and every write has a timeout
//! (a client that never reads is dropped instead of growing a queue). With a token
//! configured, the first request of every connection must carry it.
//!
//! State commands go to the pipeline over its bounded queue and are answered from the
//! acknowledgement the pipeline publishes in its snapshot.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{SyncSender, TrySendError};
use std::sync::Arc;
use std::time::{Duration, Instant};

use motiond_config::ControlSection;
use motiond_protocol::control::{
    parse_request, to_line, token_matches, Command, ErrorCode, Event, EventKind, HelloResult,
    IntensityResult, ParamsResult, ResetStatsResult, Response, StateResult, SubscribeResult,
    MAX_SUBSCRIBE_HZ, PROTOCOL_VERSION,
};
use serde_json::{Map, Value};
use tokio::io::{AsyncBufReadExt, AsyncWriteExt, BufReader};
use tokio::net::TcpListener;
use tokio::sync::Semaphore;

use super::status;
use motiond_engine as engine;
use motiond_engine::{AckError, ControlMsg, ControlRequest, Snapshot};

use crate::telemetry::Telemetry;

/// How long a state command waits for the pipeline's acknowledgement.
const ACK_TIMEOUT: Duration = Duration::from_secs(2);
/// How many 1 ms polls `reset-stats` waits for the pipeline thread to take the reset (it
/// does at its next wake-up: ≤ 33 ms at the slowest rate, 30 Hz).
const RESET_WAIT_POLLS: u32 = 500;
/// How long one write to a client may take.
const WRITE_TIMEOUT: Duration = Duration::from_secs(2);

/// Everything a connection needs.
pub struct ControlContext {
    pub telemetry: Arc<Telemetry>,
    pub commands: SyncSender<ControlMsg>,
    pub settings: ControlSection,
    next_id: AtomicU64,
}

impl ControlContext {
    /// A context.
    pub fn new(
        telemetry: Arc<Telemetry>,
        commands: SyncSender<ControlMsg>,
        settings: ControlSection,
    ) -> ControlContext {
        ControlContext {
            telemetry,
            commands,
            settings,
            next_id: AtomicU64::new(1),
        }
    }

    fn snapshot(&self) -> Option<Snapshot> {
        self.telemetry.snapshot()
    }

    /// The current status.
    pub fn status(&self) -> Option<motiond_protocol::control::Status> {
        self.telemetry.read().map(|r| status::build(&r))
    }

    /// Send a request to the pipeline and wait for its acknowledgement.
    pub async fn request(&self, request: ControlRequest) -> Result<Result<(), AckError>, String> {
        let id = self.next_id.fetch_add(1, Ordering::Relaxed);
        match self.commands.try_send(ControlMsg { id, request }) {
            Ok(()) => {}
            Err(TrySendError::Full(_)) => return Err("the pipeline's queue is full".into()),
            Err(TrySendError::Disconnected(_)) => return Err("the pipeline is not running".into()),
        }
        let deadline = Instant::now() + ACK_TIMEOUT;
        while Instant::now() < deadline {
            if let Some(snap) = self.snapshot() {
                if let Some(ack) = snap.acks.iter().flatten().find(|a| a.id == id) {
                    return Ok(ack.result);
                }
            }
            tokio::time::sleep(Duration::from_millis(2)).await;
        }
        Err("no acknowledgement from the pipeline".into())
    }

    /// Send a state command (used by the signal handler too).
    pub async fn command(&self, cmd: engine::Command) -> Result<Result<(), AckError>, String> {
        self.request(ControlRequest::Command(cmd)).await
    }
}

/// Serve until the task is dropped.
pub async fn serve(listener: TcpListener, ctx: Arc<ControlContext>) {
    let slots = Arc::new(Semaphore::new(ctx.settings.max_connections.max(1) as usize));
    loop {
        let (stream, peer) = match listener.accept().await {
            Ok(x) => x,
            Err(e) => {
                tracing::warn!(error = %e, "control accept failed");
                tokio::time::sleep(Duration::from_millis(50)).await;
                continue;
            }
        };
        let Ok(permit) = Arc::clone(&slots).try_acquire_owned() else {
            tokio::spawn(async move {
                let mut stream = stream;
                let line = to_line(&Response::error(
                    None,
                    ErrorCode::TooManyConnections,
                    "too many control connections",
                ));
                let _ =
                    tokio::time::timeout(WRITE_TIMEOUT, stream.write_all(line.as_bytes())).await;
            });
            continue;
        };
        let ctx = Arc::clone(&ctx);
        tokio::spawn(async move {
            let client = Client::Tcp(peer);
            if let Err(e) = connection(stream, &client, &ctx).await {
                tracing::debug!(%peer, error = %e, "control connection closed");
            }
            drop(permit);
        });
    }
}

enum Line {
    Ok(Vec<u8>),
    TooLong,
    Eof,
}

/// Read one line of at most `max` bytes (newline excluded) without buffering more.
///
/// Cancel-safe (issue 14 item 10): the part of a line read so far is kept in `line`, owned
/// by the caller, so a `select!` that drops this future (a telemetry tick) loses nothing; the
/// next call goes on where this one stopped. `line` is empty again after a complete line.
async fn read_line<R: AsyncBufReadExt + Unpin>(
    r: &mut R,
    line: &mut Vec<u8>,
    max: usize,
) -> std::io::Result<Line> {
    loop {
        let buf = r.fill_buf().await?;
        if buf.is_empty() {
            return Ok(if line.is_empty() {
                Line::Eof
            } else {
                Line::Ok(std::mem::take(line))
            });
        }
        match buf.iter().position(|&b| b == b'\n') {
            Some(i) => {
                if line.len() + i > max {
                    return Ok(Line::TooLong);
                }
                line.extend_from_slice(&buf[..i]);
                r.consume(i + 1);
                return Ok(Line::Ok(std::mem::take(line)));
            }
            None => {
                let n = buf.len();
                if line.len() + n > max {
                    return Ok(Line::TooLong);
                }
                line.extend_from_slice(buf);
                r.consume(n);
            }
        }
    }
}

async fn write<W: AsyncWriteExt + Unpin>(w: &mut W, line: &str) -> std::io::Result<()> {
    match tokio::time::timeout(WRITE_TIMEOUT, w.write_all(line.as_bytes())).await {
        Ok(r) => r,
        Err(_) => Err(std::io::Error::new(
            std::io::ErrorKind::TimedOut,
            "client does not read",
        )),
    }
}

/// A telemetry subscription: its interval and the next event's sequence number.
type Subscription = (tokio::time::Interval, u64);

/// What one request line asks of the connection.
enum Step {
    /// Answer and go on.
    Reply(Response),
    /// Answer, then close the connection.
    Close(Response),
    /// Nothing to answer (a blank line).
    Skip,
}

/// Who is on the other end of a control connection (for the log and the audit trail).
#[derive(Debug, Clone)]
pub enum Client {
    /// A TCP client: the token rules and the connection cap apply.
    Tcp(SocketAddr),
    /// A Unix-socket client whose credentials (`SO_PEERCRED`) were accepted.
    Unix { uid: u32, pid: Option<i32> },
}

impl std::fmt::Display for Client {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Client::Tcp(a) => write!(f, "tcp:{a}"),
            Client::Unix { uid, pid: Some(p) } => write!(f, "unix:uid={uid},pid={p}"),
            Client::Unix { uid, pid: None } => write!(f, "unix:uid={uid}"),
        }
    }
}

/// Whether a command changes the daemon's state (and is written to the audit trail).
fn changes_state(c: &Command) -> bool {
    state_command(c).is_some()
        || matches!(
            c,
            Command::SetParams { .. } | Command::ResetStats | Command::Intensity { .. }
        )
}

pub(crate) async fn connection<S>(
    stream: S,
    peer: &Client,
    ctx: &ControlContext,
) -> std::io::Result<()>
where
    S: tokio::io::AsyncRead + tokio::io::AsyncWrite,
{
    let (reader, mut writer) = tokio::io::split(stream);
    let mut reader = BufReader::with_capacity(8192, reader);
    let max = ctx.settings.max_line_bytes.max(64);
    let idle = ctx.settings.idle_timeout();
    // A Unix-socket peer was checked by its credentials; a TCP one by the token, if any.
    let trusted = matches!(peer, Client::Unix { .. });
    let mut authenticated = trusted || ctx.settings.token().is_none();
    // Until its first valid, authenticated request a TCP connection has
    // `control.auth_timeout_s`: silent or blank-line clients cannot hold a slot (issue 14
    // item 5). Blank lines and refused requests do not extend it.
    let mut greeted = trusted;
    let auth_deadline = tokio::time::Instant::now() + ctx.settings.auth_timeout();
    let mut subscription: Option<Subscription> = None;
    let mut last_request = Instant::now();
    // The request line being read, kept across `select!` wake-ups (see `read_line`).
    let mut pending = Vec::new();
    loop {
        let line = tokio::select! {
            _ = tokio::time::sleep_until(auth_deadline), if !greeted => {
                tracing::info!(%peer, "control connection closed: no valid request within control.auth_timeout_s");
                return Ok(());
            }
            r = read_line(&mut reader, &mut pending, max) => r?,
            _ = async {
                match subscription.as_mut() {
                    Some((interval, _)) => { interval.tick().await; }
                    None => std::future::pending::<()>().await,
                }
            } => {
                publish(ctx, &mut subscription, &mut writer).await?;
                if last_request.elapsed() > idle && subscription.is_none() {
                    return Ok(());
                }
                continue;
            }
            _ = tokio::time::sleep(idle), if subscription.is_none() => {
                return Ok(());
            }
        };
        last_request = Instant::now();
        let step = match line {
            Line::Eof => return Ok(()),
            Line::TooLong => Step::Close(Response::error(
                None,
                ErrorCode::LineTooLong,
                format!("request line longer than {max} bytes"),
            )),
            Line::Ok(l) => {
                let auth = Auth {
                    authenticated: &mut authenticated,
                    greeted: &mut greeted,
                };
                request(ctx, peer, &l, auth, &mut subscription).await
            }
        };
        match step {
            Step::Reply(r) => write(&mut writer, &to_line(&r)).await?,
            Step::Close(r) => {
                write(&mut writer, &to_line(&r)).await?;
                return Ok(());
            }
            Step::Skip => {}
        }
    }
}

/// One telemetry event of a subscription.
async fn publish<W: AsyncWriteExt + Unpin>(
    ctx: &ControlContext,
    subscription: &mut Option<Subscription>,
    writer: &mut W,
) -> std::io::Result<()> {
    if let (Some((_, seq)), Some(status)) = (subscription.as_mut(), ctx.status()) {
        let event = Event {
            v: PROTOCOL_VERSION,
            event: EventKind::Telemetry,
            seq: *seq,
            status,
        };
        *seq += 1;
        write(writer, &to_line(&event)).await?;
    }
    Ok(())
}

/// A connection's authentication: the token accepted (or none needed), and a first valid
/// request seen (which ends the `auth_timeout_s` deadline).
struct Auth<'a> {
    authenticated: &'a mut bool,
    greeted: &'a mut bool,
}

/// One request line: parsed, authenticated (the first request carries the token when one is
/// set), then answered; state changes written to the audit trail with their client.
async fn request(
    ctx: &ControlContext,
    peer: &Client,
    line: &[u8],
    auth: Auth<'_>,
    subscription: &mut Option<Subscription>,
) -> Step {
    let authenticated = auth.authenticated;
    if line.iter().all(|b| b.is_ascii_whitespace()) {
        return Step::Skip;
    }
    let request = match parse_request(line) {
        Ok(r) => r,
        Err(e) if *authenticated => return Step::Reply(e.to_response()),
        Err(e) => return Step::Close(e.to_response()),
    };
    if !*authenticated {
        let expected = ctx.settings.token().unwrap_or_default();
        if !token_matches(expected, request.token.as_deref()) {
            tracing::warn!(%peer, command = request.command.name(), "control connection with a missing or wrong token");
            return Step::Close(Response::error(
                request.id,
                ErrorCode::Unauthorized,
                "missing or wrong token",
            ));
        }
        *authenticated = true;
    }
    *auth.greeted = true;
    let id = request.id;
    let audit = changes_state(&request.command).then(|| request.command.name());
    let response = match request.command {
        Command::Subscribe { rate_hz } => subscribe(id, rate_hz, subscription),
        Command::Unsubscribe => {
            *subscription = None;
            Response::ok(id, &Value::Null)
        }
        other => handle(ctx, id, other).await,
    };
    if let Some(command) = audit {
        // The audit trail: every state-changing command with its client and outcome.
        match &response.error {
            None => tracing::info!(%peer, command, "control command accepted"),
            Some(e) => {
                tracing::warn!(%peer, command, code = ?e.code, reason = %e.message, "control command refused")
            }
        }
    }
    Step::Reply(response)
}

fn subscribe(id: Option<u64>, rate_hz: f64, subscription: &mut Option<Subscription>) -> Response {
    match subscribe_period(rate_hz) {
        Some(period) => {
            let mut interval = tokio::time::interval(period);
            interval.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
            *subscription = Some((interval, 0));
            Response::ok(id, &SubscribeResult { rate_hz })
        }
        None => Response::error(
            id,
            ErrorCode::InvalidParams,
            format!("rate_hz: {rate_hz} is outside [{MIN_SUBSCRIBE_HZ}, {MAX_SUBSCRIBE_HZ}]"),
        ),
    }
}

/// Slowest telemetry subscription, Hz (one event a minute; issue 14 item 11: a rate of
/// 1e-300 Hz made a period `Duration` cannot hold and panicked the connection task).
pub const MIN_SUBSCRIBE_HZ: f64 = 1.0 / 60.0;

/// The event period of a `subscribe` rate, if the rate is within
/// `[MIN_SUBSCRIBE_HZ, MAX_SUBSCRIBE_HZ]` (NaN and infinities are not).
fn subscribe_period(rate_hz: f64) -> Option<Duration> {
    if !(MIN_SUBSCRIBE_HZ..=MAX_SUBSCRIBE_HZ).contains(&rate_hz) {
        return None;
    }
    Duration::try_from_secs_f64(1.0 / rate_hz).ok()
}

fn state_command(c: &Command) -> Option<engine::Command> {
    Some(match c {
        Command::Engage => engine::Command::Engage,
        Command::Park => engine::Command::Park,
        Command::Hold => engine::Command::Hold,
        Command::Resume => engine::Command::Resume,
        Command::ResetFault => engine::Command::ResetFault,
        _ => return None,
    })
}

fn ack_error(id: Option<u64>, e: AckError) -> Response {
    let code = match e {
        AckError::BadParams | AckError::BadIntensity => ErrorCode::InvalidParams,
        _ => ErrorCode::NotAllowedInState,
    };
    Response::error(id, code, e.to_string())
}

/// Overlay `patch` onto `base` (objects merged key by key, anything else replaced).
fn merge(base: &mut Value, patch: &Map<String, Value>) {
    if let Value::Object(b) = base {
        for (k, v) in patch {
            match (b.get_mut(k), v) {
                (Some(existing @ Value::Object(_)), Value::Object(p)) => merge(existing, p),
                _ => {
                    b.insert(k.clone(), v.clone());
                }
            }
        }
    }
}

async fn handle(ctx: &ControlContext, id: Option<u64>, cmd: Command) -> Response {
    let Some(snap) = ctx.snapshot() else {
        return Response::error(id, ErrorCode::Internal, "no status from the pipeline");
    };
    if let Some(state_cmd) = state_command(&cmd) {
        let from = snap.state;
        return match ctx.command(state_cmd).await {
            Ok(Ok(())) => {
                let state = ctx.snapshot().map_or(from, |s| s.state);
                Response::ok(id, &StateResult { from, state })
            }
            Ok(Err(e)) => ack_error(id, e),
            Err(msg) => Response::error(id, ErrorCode::Internal, msg),
        };
    }
    match cmd {
        Command::Hello { .. } => Response::ok(
            id,
            &HelloResult {
                server: "motiond".into(),
                version: env!("CARGO_PKG_VERSION").into(),
                protocol: PROTOCOL_VERSION,
                auth_required: ctx.settings.token().is_some(),
            },
        ),
        Command::Status => match ctx.status() {
            Some(s) => Response::ok(id, &s),
            None => Response::error(id, ErrorCode::Internal, "no status from the pipeline"),
        },
        Command::ResetStats => reset_stats(ctx, id, &snap).await,
        Command::GetParams => Response::ok(
            id,
            &ParamsResult {
                params: serde_json::to_value(snap.params).unwrap_or(Value::Null),
                blending: false,
            },
        ),
        Command::SetParams { params } => set_params(ctx, id, &snap, &params).await,
        Command::Intensity { value } => {
            match ctx.request(ControlRequest::SetIntensity(value)).await {
                Ok(Ok(())) => Response::ok(
                    id,
                    &IntensityResult {
                        target: value,
                        current: ctx.snapshot().map_or(snap.intensity, |s| s.intensity),
                    },
                ),
                Ok(Err(e)) => ack_error(id, e),
                Err(msg) => Response::error(id, ErrorCode::Internal, msg),
            }
        }
        other => Response::error(
            id,
            ErrorCode::UnknownCommand,
            format!("{} is not handled here", other.name()),
        ),
    }
}

/// `reset-stats`: the thread takes it at its next wake-up (≤ one tick).
async fn reset_stats(ctx: &ControlContext, id: Option<u64>, snap: &Snapshot) -> Response {
    let ticks_before = snap.stats.ticks;
    ctx.telemetry.rt.request_stats_reset();
    for _ in 0..RESET_WAIT_POLLS {
        if !ctx.telemetry.rt.stats_reset_pending() {
            return Response::ok(id, &ResetStatsResult { ticks_before });
        }
        tokio::time::sleep(Duration::from_millis(1)).await;
    }
    Response::error(
        id,
        ErrorCode::Internal,
        "the pipeline did not take the reset",
    )
}

/// `set-params`: the patch over the parameters in use, validated, then sent to the engine.
async fn set_params(
    ctx: &ControlContext,
    id: Option<u64>,
    snap: &Snapshot,
    params: &Map<String, Value>,
) -> Response {
    let mut value = serde_json::to_value(snap.params).unwrap_or(Value::Null);
    merge(&mut value, params);
    // The running algorithm's parameters (it is chosen at start, by `[cueing] algorithm`).
    let new = match snap.params.same_algorithm_from(value) {
        Ok(p) => p,
        Err(e) => return Response::error(id, ErrorCode::InvalidParams, e.to_string()),
    };
    if let Err(e) = new.validate() {
        return Response::error(id, ErrorCode::InvalidParams, e.to_string());
    }
    match ctx.request(ControlRequest::SetParams(new)).await {
        Ok(Ok(())) => Response::ok(
            id,
            &ParamsResult {
                params: serde_json::to_value(new).unwrap_or(Value::Null),
                blending: snap.state == engine::State::Hold,
            },
        ),
        Ok(Err(e)) => ack_error(id, e),
        Err(msg) => Response::error(id, ErrorCode::Internal, msg),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn lines_are_bounded_without_buffering_them() {
        let data: &[u8] = b"{\"a\":1}\n0123456789abcdef\nshort";
        let mut r = BufReader::with_capacity(4, data);
        let mut line = Vec::new();
        assert!(
            matches!(read_line(&mut r, &mut line, 10).await.unwrap(), Line::Ok(l) if l == b"{\"a\":1}")
        );
        assert!(matches!(
            read_line(&mut r, &mut line, 10).await.unwrap(),
            Line::TooLong
        ));
    }

    #[tokio::test]
    async fn a_line_interrupted_between_its_halves_is_read_whole() {
        let (mut tx, rx) = tokio::io::duplex(64);
        let mut r = BufReader::new(rx);
        let mut line = Vec::new();
        tx.write_all(b"{\"v\":1,").await.unwrap();
        // The first half arrives, then the read is cancelled (a telemetry tick).
        let cut =
            tokio::time::timeout(Duration::from_millis(20), read_line(&mut r, &mut line, 100))
                .await;
        assert!(cut.is_err());
        tx.write_all(b"\"cmd\":\"status\"}\n").await.unwrap();
        let got = read_line(&mut r, &mut line, 100).await.unwrap();
        assert!(matches!(got, Line::Ok(l) if l == b"{\"v\":1,\"cmd\":\"status\"}"));
        assert!(line.is_empty());
    }

    #[test]
    fn subscribe_rates_outside_the_range_have_no_period() {
        for bad in [1e-300, 0.0, -1.0, f64::NAN, f64::INFINITY, 1e300, 0.01] {
            assert_eq!(subscribe_period(bad), None, "{bad}");
        }
        assert_eq!(subscribe_period(50.0), Some(Duration::from_millis(20)));
        assert!(subscribe_period(MIN_SUBSCRIBE_HZ).is_some());
        assert!(subscribe_period(MAX_SUBSCRIBE_HZ).is_some());
    }

    #[test]
    fn params_patches_merge_objects_key_by_key() {
        let mut base = serde_json::json!({"a": {"x": 1, "y": 2}, "b": 3});
        let patch = serde_json::json!({"a": {"y": 5}, "b": [1]});
        merge(&mut base, patch.as_object().unwrap());
        assert_eq!(base, serde_json::json!({"a": {"x": 1, "y": 5}, "b": [1]}));
    }
}

//! Prometheus metrics at `GET /metrics` (`[metrics]`, off by default): one telemetry
//! [`Reading`] per scrape, encoded by `prometheus-client` in the OpenMetrics text format,
//! served by `hyper` on the daemon's tokio runtime.
//!
//! Why these crates: `prometheus-client` is the Prometheus project's own Rust client; a
//! [`Collector`] encodes the reading at scrape time, so nothing is registered or updated on
//! the fixed-rate thread. `hyper` (HTTP/1 only) is the tokio project's HTTP implementation:
//! the same runtime as every other socket, no thread of its own (`tiny_http` would bring
//! blocking threads), no router (`axum`) for a single path.
//!
//! Access: the endpoint binds loopback by default; another bind needs `control.token`
//! (the control socket's rule, checked by the configuration), and when a token is set every
//! scrape must carry it (`Authorization: Bearer TOKEN`, as Prometheus' `authorization`
//! setting sends it); a wrong or missing one is answered 401.
//!
//! | metric | type | from |
//! |---|---|---|
//! | `motiond_state{state}` | gauge (1 for the current state) | engine snapshot |
//! | `motiond_fault{kind}` | gauge (1 for the latched fault) | engine snapshot |
//! | `motiond_host_live` | gauge | engine snapshot |
//! | `motiond_host_packets_accepted` / `_skipped` | counter | host counters |
//! | `motiond_host_packets_rejected{kind}` | counter | host counters |
//! | `motiond_driver_feedback_received` / `_rejected` | counter | driver counters |
//! | `motiond_driver_fault_bits` | gauge | driver counters |
//! | `motiond_driver_send_failures` | counter | engine snapshot |
//! | `motiond_loop_ticks` / `_overruns` / `_skipped_ticks` / `_caught_up_ticks` | counter | loop statistics |
//! | `motiond_loop_lateness_seconds`, `motiond_loop_compute_seconds`, `motiond_host_to_command_latency_seconds` | histogram | loop statistics |
//! | `motiond_limited_ticks` | counter | engine snapshot |
//! | `motiond_limiter_acted_ticks` / `_acted_after_stall_or_start_ticks` | counter | engine snapshot |
//! | `motiond_intensity` / `motiond_intensity_target` | gauge | engine snapshot |
//! | `motiond_host_events{kind}` (pause, jump, restart) | counter | engine snapshot |
//! | `motiond_host_event_active` | gauge (1 while the cue is faded out for an event) | engine snapshot |
//! | `motiond_record_dropped` | counter | engine snapshot |
//! | `motiond_uptime_seconds` | gauge | telemetry |
//!
//! The loop statistics (and so the histograms and loop counters) restart from zero on
//! `motiond ctl reset-stats`; Prometheus reads that as a counter reset.

use std::collections::HashMap;
use std::convert::Infallible;
use std::fmt;
use std::net::SocketAddr;
use std::sync::Arc;

use http_body_util::Full;
use hyper::body::{Bytes, Incoming};
use hyper::header::{HeaderValue, AUTHORIZATION, CONTENT_TYPE};
use hyper::service::service_fn;
use hyper::{Method, Request, Response, StatusCode};
use hyper_util::rt::TokioIo;
use motiond_config::MetricsSection;
use motiond_engine::{Buckets, State, HISTOGRAM_BOUNDS_US};
use motiond_protocol::control::token_matches;
use prometheus_client::collector::Collector;
use prometheus_client::encoding::{DescriptorEncoder, NoLabelSet};
use prometheus_client::metrics::exemplar::Exemplar;
use prometheus_client::metrics::MetricType;
use prometheus_client::registry::Registry;
use tokio::net::TcpListener;

use crate::telemetry::{Reading, Telemetry};

/// The OpenMetrics text format's content type.
const CONTENT: &str = "application/openmetrics-text; version=1.0.0; charset=utf-8";

/// Every state, for the `motiond_state` gauge (one series each).
const STATES: [State; 7] = State::ALL;

/// The collector: reads the telemetry on each scrape.
#[derive(Clone)]
struct TelemetryCollector {
    telemetry: Arc<Telemetry>,
}

impl fmt::Debug for TelemetryCollector {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str("TelemetryCollector")
    }
}

fn counter(enc: &mut DescriptorEncoder, name: &str, help: &str, v: u64) -> fmt::Result {
    enc.encode_descriptor(name, help, None, MetricType::Counter)?
        .encode_counter::<NoLabelSet, u64, f64>(&v, None)
}

fn gauge(enc: &mut DescriptorEncoder, name: &str, help: &str, v: f64) -> fmt::Result {
    enc.encode_descriptor(name, help, None, MetricType::Gauge)?
        .encode_gauge(&v)
}

fn histogram(enc: &mut DescriptorEncoder, name: &str, help: &str, b: &Buckets) -> fmt::Result {
    let n = HISTOGRAM_BOUNDS_US.len();
    let buckets: [(f64, u64); HISTOGRAM_BOUNDS_US.len() + 1] = std::array::from_fn(|i| {
        let bound = HISTOGRAM_BOUNDS_US
            .get(i)
            .map_or(f64::INFINITY, |us| us / 1e6);
        (bound, b.counts[i.min(n)])
    });
    let none: Option<&HashMap<usize, Exemplar<NoLabelSet, f64>>> = None;
    enc.encode_descriptor(name, help, None, MetricType::Histogram)?
        .encode_histogram(b.sum_us / 1e6, b.count, &buckets, none)
}

impl TelemetryCollector {
    fn engine(r: &Reading, enc: &mut DescriptorEncoder) -> fmt::Result {
        let s = &r.snapshot;
        let mut m = enc.encode_descriptor(
            "motiond_state",
            "The engine's state (1 for the current one).",
            None,
            MetricType::Gauge,
        )?;
        for state in STATES {
            let v = if s.state == state { 1i64 } else { 0 };
            m.encode_family(&[("state", state.name())])?
                .encode_gauge(&v)?;
        }
        let mut m = enc.encode_descriptor(
            "motiond_fault",
            "The latched fault (1), by kind; no series when none.",
            None,
            MetricType::Gauge,
        )?;
        if let Some(f) = s.fault {
            m.encode_family(&[("kind", f.code())])?
                .encode_gauge(&1i64)?;
        }
        gauge(
            enc,
            "motiond_host_live",
            "Valid host packets arrive (1) or not (0).",
            f64::from(u8::from(s.host_live)),
        )?;
        counter(
            enc,
            "motiond_limited_ticks",
            "Ticks in which the command limiter changed at least one leg.",
            s.limited_ticks,
        )?;
        counter(
            enc,
            "motiond_driver_send_failures",
            "Commands that could not be sent.",
            s.send_failures,
        )?;
        counter(
            enc,
            "motiond_record_dropped",
            "Record rows dropped because the recorder was behind.",
            s.record_dropped,
        )?;
        gauge(
            enc,
            "motiond_uptime_seconds",
            "Seconds since the daemon started.",
            r.uptime_s,
        )
    }

    /// The limiter's split counts, the master intensity, the host events (issue 12).
    fn cue(r: &Reading, enc: &mut DescriptorEncoder) -> fmt::Result {
        let s = &r.snapshot;
        counter(
            enc,
            "motiond_limiter_acted_ticks",
            "Ticks the limiter changed a command outside the window after a start or a stall.",
            s.limiter.acted_ticks,
        )?;
        counter(
            enc,
            "motiond_limiter_acted_after_stall_or_start_ticks",
            "Ticks the limiter changed a command inside the window after a start or a stall.",
            s.limiter.acted_after_stall_or_start_ticks,
        )?;
        gauge(
            enc,
            "motiond_intensity",
            "The master intensity in use (0..1).",
            s.intensity,
        )?;
        gauge(
            enc,
            "motiond_intensity_target",
            "The master intensity blended to (0..1).",
            s.intensity_target,
        )?;
        let e = &s.host_events;
        let mut m = enc.encode_descriptor(
            "motiond_host_events",
            "Host events detected (faded out, never cued), by kind.",
            None,
            MetricType::Counter,
        )?;
        for (kind, n) in [
            ("pause", e.pauses),
            ("jump", e.jumps),
            ("restart", e.restarts),
        ] {
            m.encode_family(&[("kind", kind)])?
                .encode_counter::<NoLabelSet, u64, f64>(&n, None)?;
        }
        gauge(
            enc,
            "motiond_host_event_active",
            "The cue is faded out for a host event (1) or not (0).",
            f64::from(u8::from(s.host_event.is_some())),
        )
    }

    fn links(r: &Reading, enc: &mut DescriptorEncoder) -> fmt::Result {
        let h = &r.host;
        counter(
            enc,
            "motiond_host_packets_accepted",
            "Host datagrams accepted.",
            h.accepted,
        )?;
        counter(
            enc,
            "motiond_host_packets_skipped",
            "Host packets missing in sequence (gaps).",
            h.skipped,
        )?;
        let mut m = enc.encode_descriptor(
            "motiond_host_packets_rejected",
            "Host datagrams refused, by kind.",
            None,
            MetricType::Counter,
        )?;
        for (kind, n) in &h.rejected_by_kind {
            m.encode_family(&[("kind", kind.as_str())])?
                .encode_counter::<NoLabelSet, u64, f64>(n, None)?;
        }
        let d = &r.driver;
        counter(
            enc,
            "motiond_driver_feedback_received",
            "Driver feedback packets received.",
            d.received,
        )?;
        counter(
            enc,
            "motiond_driver_feedback_rejected",
            "Driver feedback packets refused.",
            d.rejected,
        )?;
        gauge(
            enc,
            "motiond_driver_fault_bits",
            "The driver's newest fault word.",
            f64::from(d.fault_bits),
        )
    }

    fn loop_stats(r: &Reading, enc: &mut DescriptorEncoder) -> fmt::Result {
        let l = &r.snapshot.stats;
        counter(enc, "motiond_loop_ticks", "Ticks computed.", l.ticks)?;
        counter(
            enc,
            "motiond_loop_overruns",
            "Wake-ups that ended after the next deadline.",
            l.overruns,
        )?;
        counter(
            enc,
            "motiond_loop_skipped_ticks",
            "Ticks skipped after a stall.",
            l.skipped,
        )?;
        counter(
            enc,
            "motiond_loop_caught_up_ticks",
            "Ticks computed late, back-to-back after a stall.",
            l.caught_up,
        )?;
        histogram(
            enc,
            "motiond_loop_lateness_seconds",
            "Wake-up lateness behind the deadline.",
            &l.lateness_buckets,
        )?;
        histogram(
            enc,
            "motiond_loop_compute_seconds",
            "Compute time of each wake-up.",
            &l.compute_buckets,
        )?;
        histogram(
            enc,
            "motiond_host_to_command_latency_seconds",
            "Host packet arrival to driver command send.",
            &l.latency_buckets,
        )
    }
}

impl Collector for TelemetryCollector {
    fn encode(&self, mut enc: DescriptorEncoder) -> fmt::Result {
        let Some(r) = self.telemetry.read() else {
            return Ok(());
        };
        Self::engine(&r, &mut enc)?;
        Self::cue(&r, &mut enc)?;
        Self::links(&r, &mut enc)?;
        Self::loop_stats(&r, &mut enc)
    }
}

/// The exposition of one scrape.
pub fn render(telemetry: &Arc<Telemetry>) -> Result<String, fmt::Error> {
    let mut registry = Registry::default();
    registry.register_collector(Box::new(TelemetryCollector {
        telemetry: Arc::clone(telemetry),
    }));
    let mut out = String::new();
    prometheus_client::encoding::text::encode(&mut out, &registry)?;
    Ok(out)
}

/// The bound endpoint.
pub struct MetricsServer {
    listener: TcpListener,
    token: Option<String>,
}

impl MetricsServer {
    /// Bind `[metrics]`; `token` is `control.token` (required for a non-loopback bind by the
    /// configuration's validation).
    pub async fn bind(
        section: &MetricsSection,
        token: Option<&str>,
    ) -> std::io::Result<MetricsServer> {
        Ok(MetricsServer {
            listener: TcpListener::bind(section.bind).await?,
            token: token.map(str::to_owned),
        })
    }

    /// The bound address.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.listener.local_addr()
    }

    /// Serve until the task is dropped.
    pub async fn run(self, telemetry: Arc<Telemetry>) {
        let token: Arc<Option<String>> = Arc::new(self.token);
        loop {
            let (stream, peer) = match self.listener.accept().await {
                Ok(x) => x,
                Err(e) => {
                    tracing::warn!(error = %e, "metrics accept failed");
                    tokio::time::sleep(std::time::Duration::from_millis(50)).await;
                    continue;
                }
            };
            let (telemetry, token) = (Arc::clone(&telemetry), Arc::clone(&token));
            tokio::spawn(async move {
                let service = service_fn(move |req| {
                    let (telemetry, token) = (Arc::clone(&telemetry), Arc::clone(&token));
                    async move { Ok::<_, Infallible>(answer(&req, &telemetry, token.as_deref())) }
                });
                let conn = hyper::server::conn::http1::Builder::new()
                    .serve_connection(TokioIo::new(stream), service);
                if let Err(e) = conn.await {
                    tracing::debug!(%peer, error = %e, "metrics connection closed");
                }
            });
        }
    }
}

fn plain(status: StatusCode, text: &'static str) -> Response<Full<Bytes>> {
    let mut r = Response::new(Full::new(Bytes::from_static(text.as_bytes())));
    *r.status_mut() = status;
    r
}

/// The answer to one request.
fn answer(
    req: &Request<Incoming>,
    telemetry: &Arc<Telemetry>,
    token: Option<&str>,
) -> Response<Full<Bytes>> {
    if req.uri().path() != "/metrics" {
        return plain(
            StatusCode::NOT_FOUND,
            "not found; the metrics are at /metrics\n",
        );
    }
    if req.method() != Method::GET && req.method() != Method::HEAD {
        return plain(StatusCode::METHOD_NOT_ALLOWED, "GET /metrics only\n");
    }
    if let Some(expected) = token {
        let given = req
            .headers()
            .get(AUTHORIZATION)
            .and_then(|v| v.to_str().ok())
            .and_then(|v| v.strip_prefix("Bearer "));
        if !token_matches(expected, given) {
            return plain(StatusCode::UNAUTHORIZED, "missing or wrong bearer token\n");
        }
    }
    match render(telemetry) {
        Ok(text) => {
            let mut r = Response::new(Full::new(Bytes::from(text)));
            r.headers_mut()
                .insert(CONTENT_TYPE, HeaderValue::from_static(CONTENT));
            r
        }
        Err(_) => plain(
            StatusCode::INTERNAL_SERVER_ERROR,
            "cannot encode the metrics\n",
        ),
    }
}

//! Host UDP listeners: one tokio task per `[[host]]` table, each around its
//! [`HostAdapter`] and with its optional allow-list of source addresses.
//!
//! A datagram is refused (and counted by kind) when its source is not allowed, when it does
//! not decode, or when its sequence number says it is a duplicate or late (reordered) —
//! newest sample wins. An accepted sample is written to the engine's latest-value slot with
//! its arrival time; the engine holds it between frames. An adapter's subscription is kept
//! alive by [`KeepAlive`]: sent at start, renewed by its policy while the adapter decodes
//! nothing, cancelled when the listener stops.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use motiond_config::HostSection;
use motiond_engine::HostInput;
use motiond_protocol::{SequenceEvent, SequenceTracker};
use motiond_rt::now_ns;
use tokio::net::UdpSocket;

use super::adapter::{adapter_for, Decoded, HostAdapter};
use super::keepalive::KeepAlive;
use super::stream::{Gravity, GravityJudge, RefusalLog, Source, SourceLock};
use crate::telemetry::Telemetry;
use motiond_protocol::HostFormat;

/// Largest datagram read; longer ones are truncated and then refused by size.
const MAX_DATAGRAM: usize = 4096;
/// How often a subscription's renewal is considered.
const RENEW_CHECK: Duration = Duration::from_millis(100);

/// A bound host listener, ready to run.
pub struct HostListener {
    socket: UdpSocket,
    section: HostSection,
    adapter: Box<dyn HostAdapter>,
    lock: SourceLock,
    gravity: GravityJudge,
    refusals: RefusalLog,
    /// When the adapter last decoded a datagram (from an allowed source).
    last_answer: Option<Instant>,
}

impl HostListener {
    /// Bind the socket of one `[[host]]` table.
    pub async fn bind(section: &HostSection) -> std::io::Result<HostListener> {
        let socket = UdpSocket::bind(section.bind).await?;
        Ok(HostListener {
            socket,
            adapter: adapter_for(section),
            section: section.clone(),
            lock: SourceLock::new(Duration::from_millis(250)),
            gravity: GravityJudge::default(),
            refusals: RefusalLog::default(),
            last_answer: None,
        })
    }

    /// Follow another source only after the locked one was silent for `timeout` (the host
    /// watchdog's; 250 ms by default).
    pub fn switching_sources_after(mut self, timeout: Duration) -> HostListener {
        self.lock = SourceLock::new(timeout);
        self
    }

    /// Count a refusal of `kind`; log it (with `detail`) at most once a second.
    fn refuse(
        &mut self,
        telemetry: &Telemetry,
        kind: &'static str,
        src: SocketAddr,
        detail: impl FnOnce() -> String,
    ) {
        telemetry.host.reject(kind);
        if let Some(refused) = self.refusals.due(Instant::now()) {
            tracing::warn!(
                listener = %self.section.bind,
                %src,
                kind,
                refused,
                "host datagrams refused: {}",
                detail()
            );
        }
    }

    /// The bound address.
    pub fn local_addr(&self) -> std::io::Result<SocketAddr> {
        self.socket.local_addr()
    }

    /// Receive until the task is dropped. `seq` numbers the samples of every listener.
    pub async fn run(mut self, telemetry: Arc<Telemetry>, seq: Arc<AtomicU64>) {
        let mut buf = vec![0u8; MAX_DATAGRAM];
        let mut tracker = SequenceTracker::new();
        let mut keep_alive = self
            .adapter
            .subscription()
            .map(|s| KeepAlive::new(s, &self.socket));
        let mut renew = tokio::time::interval(RENEW_CHECK);
        loop {
            let received = tokio::select! {
                r = self.socket.recv_from(&mut buf) => r,
                _ = renew.tick(), if keep_alive.is_some() => {
                    if let Some(k) = keep_alive.as_mut() {
                        k.check(&self.socket, self.last_answer).await;
                    }
                    continue;
                }
            };
            let (n, src) = match received {
                Ok(x) => x,
                Err(e) => {
                    // ICMP errors surface here on some kernels; keep listening.
                    tracing::debug!(error = %e, "host socket receive error");
                    continue;
                }
            };
            let arrival_ns = now_ns();
            let answered_before = self.last_answer;
            let accepted = self.accept(&buf[..n], src, &telemetry, &mut tracker, arrival_ns);
            if let Some(k) = keep_alive
                .as_mut()
                .filter(|_| self.last_answer != answered_before)
            {
                k.answered();
            }
            if let Some(d) = accepted {
                let count = seq.fetch_add(1, Ordering::Relaxed) + 1;
                telemetry.rt.host.write(Some(HostInput {
                    state: d.sample.state,
                    hold_request: d.sample.hold_request,
                    arrival_ns,
                    count,
                    host_time_s: d.sample.host_time_s,
                    sequence: d.sample.sequence,
                }));
            }
        }
    }

    /// The decoded sample of an allowed, decodable, in-order datagram; a refusal is counted.
    fn accept(
        &mut self,
        bytes: &[u8],
        src: SocketAddr,
        telemetry: &Telemetry,
        tracker: &mut SequenceTracker,
        arrival_ns: u64,
    ) -> Option<Decoded> {
        let counters = &telemetry.host;
        if !self.section.allows(src.ip()) {
            self.refuse(telemetry, "source", src, || {
                "source not in the listener's allow list".into()
            });
            return None;
        }
        let decoded = match self.adapter.decode(bytes) {
            Ok(d) => {
                self.last_answer = Some(Instant::now());
                d
            }
            Err(e) => {
                self.refuse(telemetry, e.kind(), src, || e.to_string());
                return None;
            }
        };
        // One source at a time (issue 14 item 6).
        match self.lock.observe(src, Instant::now()) {
            Source::Locked => {}
            Source::Other { locked } => {
                self.refuse(telemetry, "other_source", src, || {
                    format!("another source than the one followed ({locked}) while it is live")
                });
                return None;
            }
            Source::Switched { from } => {
                tracing::info!(listener = %self.section.bind, %src, from = ?from, "host stream: following this source");
                *tracker = SequenceTracker::new();
                self.gravity.reset();
            }
        }
        if !self.gravity_ok(&decoded, src, telemetry, arrival_ns) {
            return None;
        }
        if let Some(s) = decoded.sample.sequence {
            let event = tracker.observe(s);
            if !event.is_accepted() {
                counters.reject(match event {
                    SequenceEvent::Duplicate => "duplicate",
                    _ => "late",
                });
                return None;
            }
            if let SequenceEvent::Gap(missing) = event {
                counters
                    .skipped
                    .fetch_add(u64::from(missing), Ordering::Relaxed);
            }
        }
        counters.accept(decoded.format);
        Some(decoded)
    }

    /// The gravity sign, judged on the stream (issue 14 item 7): whether the sample may pass.
    fn gravity_ok(
        &mut self,
        decoded: &Decoded,
        src: SocketAddr,
        telemetry: &Telemetry,
        arrival_ns: u64,
    ) -> bool {
        let judged = matches!(decoded.format, HostFormat::Fgfs | HostFormat::XplaneRref);
        if self.section.gravity_check && judged {
            let s = &decoded.sample.state;
            let attitude = s.attitude_rad.map(|a| (a.x, a.y));
            match self
                .gravity
                .observe(s.specific_force_mps2.z, attitude, arrival_ns)
            {
                Gravity::Upright => {}
                Gravity::Pending => {
                    self.refuse(telemetry, "gravity_pending", src, || {
                        "held back while the stream's gravity sign is judged (its first second)"
                            .into()
                    });
                    return false;
                }
                Gravity::Inverted { mean_g } => {
                    self.refuse(telemetry, "gravity_sign", src, || {
                        format!(
                            "the stream's vertical specific force averages {mean_g:+.2} g over its \
                             first second (level flight is -1 g, z down): its sign convention is \
                             inverted (set gravity_check = false to accept it)"
                        )
                    });
                    return false;
                }
            }
        }
        true
    }
}

//! Who may report feedback (issue 14 item 4): a datagram on the feedback socket counts only
//! when it comes from the configured driver address (`driver.feedback_from`, by default the
//! address commands go to) and, once commands have been sent, when its `sequence_echo` is one
//! of the recently sent sequence numbers (the last `window` ticks: an older echo is stale
//! feedback, a newer one was never sent). Before the first command only the source check
//! applies. Everything refused is counted by reason and logged at most once a second.
//!
//! Threat model (deploy/README.md): this keeps out a local or driver-network process that
//! sends from another address or that cannot see the command stream; a process that can
//! bind the driver's own address and port, or read the commands, is out of its reach.

use std::net::SocketAddr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// The newest command sequence sent (written by the fixed-rate thread: one relaxed store per
/// tick, no lock), read by the feedback listener.
#[derive(Debug, Default)]
pub struct SentSequences {
    /// Newest sequence + 1; 0 = nothing sent yet.
    newest: AtomicU64,
}

impl SentSequences {
    /// Note that `sequence` is being sent (called before the datagram leaves, so that a quick
    /// driver's echo never arrives before the note).
    pub fn note(&self, sequence: u32) {
        self.newest
            .store(u64::from(sequence) + 1, Ordering::Relaxed);
    }

    /// The newest sequence sent, if any.
    pub fn newest(&self) -> Option<u32> {
        match self.newest.load(Ordering::Relaxed) {
            0 => None,
            n => Some((n - 1) as u32),
        }
    }
}

/// Why a feedback datagram was not accepted.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Refusal {
    /// Not from `driver.feedback_from`.
    Source,
    /// `sequence_echo` is not among the recently sent sequences.
    Sequence,
}

/// The checks, with their counters' rate-limited log.
#[derive(Debug)]
pub struct FeedbackGuard {
    from: SocketAddr,
    window: u32,
    last_log: Option<Instant>,
    unlogged: u64,
}

/// Refusals are logged at most this often.
const LOG_EVERY: Duration = Duration::from_secs(1);

impl FeedbackGuard {
    /// Feedback from `from` only, echoes within `window` ticks of the newest command.
    pub fn new(from: SocketAddr, window: u32) -> FeedbackGuard {
        FeedbackGuard {
            from,
            window: window.max(2),
            last_log: None,
            unlogged: 0,
        }
    }

    /// The accepted source address.
    pub fn from(&self) -> SocketAddr {
        self.from
    }

    /// Accept or refuse a datagram from `source` (the echo checked when it decoded).
    pub fn check(
        &self,
        source: SocketAddr,
        echo: Option<u32>,
        sent: &SentSequences,
    ) -> Result<(), Refusal> {
        if !same_peer(source, self.from) {
            return Err(Refusal::Source);
        }
        match (echo, sent.newest()) {
            (Some(echo), Some(newest)) if newest.wrapping_sub(echo) >= self.window => {
                Err(Refusal::Sequence)
            }
            _ => Ok(()),
        }
    }

    /// Log a refusal, at most once per `LOG_EVERY` (with the count since the last line).
    pub fn log(
        &mut self,
        why: Refusal,
        source: SocketAddr,
        echo: Option<u32>,
        sent: &SentSequences,
    ) {
        self.unlogged += 1;
        let now = Instant::now();
        if self
            .last_log
            .is_some_and(|t| now.duration_since(t) < LOG_EVERY)
        {
            return;
        }
        let refused = std::mem::take(&mut self.unlogged);
        self.last_log = Some(now);
        match why {
            Refusal::Source => tracing::warn!(
                %source,
                expected = %self.from,
                refused,
                "driver feedback from an unexpected address refused (driver.feedback_from)"
            ),
            Refusal::Sequence => tracing::warn!(
                %source,
                echo,
                newest_sent = sent.newest(),
                window = self.window,
                refused,
                "driver feedback with a sequence echo that was not recently sent refused (stale or forged)"
            ),
        }
    }
}

/// The same address and port; an IPv4 address and its IPv4-mapped IPv6 form are the same.
fn same_peer(a: SocketAddr, b: SocketAddr) -> bool {
    let canon = |s: SocketAddr| match s {
        SocketAddr::V6(v6) => match v6.ip().to_ipv4_mapped() {
            Some(v4) => SocketAddr::from((v4, v6.port())),
            None => s,
        },
        s => s,
    };
    canon(a) == canon(b)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn addr(s: &str) -> SocketAddr {
        s.parse().unwrap()
    }

    #[test]
    fn only_the_configured_source_and_recent_echoes_are_accepted() {
        let g = FeedbackGuard::new(addr("127.0.0.1:47200"), 100);
        let sent = SentSequences::default();
        // Before any command: the source check only.
        assert_eq!(g.check(addr("127.0.0.1:47200"), Some(12345), &sent), Ok(()));
        assert_eq!(
            g.check(addr("127.0.0.1:47999"), Some(0), &sent),
            Err(Refusal::Source)
        );
        assert_eq!(
            g.check(addr("127.0.0.2:47200"), None, &sent),
            Err(Refusal::Source)
        );
        assert_eq!(
            g.check(addr("[::ffff:127.0.0.1]:47200"), None, &sent),
            Ok(())
        );
        sent.note(1000);
        assert_eq!(g.check(addr("127.0.0.1:47200"), Some(1000), &sent), Ok(()));
        assert_eq!(g.check(addr("127.0.0.1:47200"), Some(901), &sent), Ok(()));
        assert_eq!(
            g.check(addr("127.0.0.1:47200"), Some(900), &sent),
            Err(Refusal::Sequence),
            "100 ticks old"
        );
        assert_eq!(
            g.check(addr("127.0.0.1:47200"), Some(1001), &sent),
            Err(Refusal::Sequence),
            "never sent"
        );
        assert_eq!(
            g.check(addr("127.0.0.1:47200"), Some(0), &sent),
            Err(Refusal::Sequence)
        );
        // Across the u32 wrap.
        sent.note(3);
        assert_eq!(
            g.check(addr("127.0.0.1:47200"), Some(u32::MAX - 5), &sent),
            Ok(())
        );
    }
}

//! Keeping an adapter's [`Subscription`] alive: its requests sent from the listener's socket
//! when its policy says so (at start, and again while the stream is silent), its
//! cancellation sent once when the listener stops — also when the listener's task is aborted
//! at shutdown, from `Drop`, on a duplicate of the socket (non-blocking, so the drop never
//! waits).

use std::net::{SocketAddr, UdpSocket as StdUdpSocket};
use std::os::fd::AsFd;
use std::time::Instant;

use tokio::net::UdpSocket;

use super::adapter::Subscription;

/// One listener's subscription and when it was last sent.
pub struct KeepAlive {
    subscription: Subscription,
    last_request: Option<Instant>,
    sent: u64,
    /// Whether the current silence was logged already.
    silence_logged: bool,
    cancel: Option<StdUdpSocket>,
}

impl KeepAlive {
    /// Keep `subscription` alive from `socket` (the listener's).
    pub fn new(subscription: Subscription, socket: &UdpSocket) -> KeepAlive {
        let cancel = socket
            .as_fd()
            .try_clone_to_owned()
            .map(StdUdpSocket::from)
            .map_err(|e| tracing::warn!(error = %e, "host subscription: no cancellation on exit"))
            .ok();
        KeepAlive {
            subscription,
            last_request: None,
            sent: 0,
            silence_logged: false,
            cancel,
        }
    }

    /// Where the requests go.
    pub fn to(&self) -> SocketAddr {
        self.subscription.to
    }

    /// A datagram was decoded: the stream is live.
    pub fn answered(&mut self) {
        self.silence_logged = false;
    }

    /// Send the requests if the policy says so; `last_answer`: when the adapter last decoded a
    /// datagram.
    pub async fn check(&mut self, socket: &UdpSocket, last_answer: Option<Instant>) {
        let since_answer = last_answer.map(|t| t.elapsed());
        let since_request = self.last_request.map(|t| t.elapsed());
        if !(self.subscription.due)(since_answer, since_request) {
            return;
        }
        let to = self.subscription.to;
        for r in &self.subscription.requests {
            if let Err(e) = socket.send_to(r, to).await {
                tracing::debug!(%to, error = %e, "host subscription request not sent");
            }
        }
        self.sent += 1;
        if self.last_request.is_none() {
            tracing::info!(%to, requests = self.subscription.requests.len(), "host subscription sent");
        } else if !self.silence_logged {
            tracing::info!(
                %to,
                "host stream silent: subscription renewed (again while no answer arrives)"
            );
            self.silence_logged = true;
        }
        self.last_request = Some(Instant::now());
    }
}

impl Drop for KeepAlive {
    fn drop(&mut self) {
        let (Some(socket), false) = (&self.cancel, self.subscription.cancel.is_empty()) else {
            return;
        };
        if self.sent == 0 {
            return;
        }
        let to = self.subscription.to;
        let sent = self
            .subscription
            .cancel
            .iter()
            .filter(|c| socket.send_to(c, to).is_ok())
            .count();
        tracing::info!(%to, sent, "host subscription cancelled");
    }
}

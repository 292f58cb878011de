//! `motiond send --format xplane-rref`: a fake X-Plane for testing without X-Plane. It listens
//! on `--listen` (X-Plane's receive port, 127.0.0.1:49000 by default) for `RREF` subscription
//! requests, remembers per client which of motiond's datarefs it asked for, with which index
//! and rate, and streams the flight to each subscribed client as `RREF` answers (the client's
//! indices, subscribed datarefs only, at the highest rate it asked for, capped by `--rate`,
//! X-Plane's frame rate) from the listening socket, as X-Plane answers from its port. A
//! request with frequency 0 unsubscribes; a client with nothing subscribed gets nothing.
//!
//! The flight clock starts at the first subscription: `--lead-in` seconds of the first sample,
//! then the flight (`--speed`, `--loop`); `--duration` counts from the start of the command.
//! Without `--loop` it ends with the flight. On exit it prints what it served:
//! `send: xplane-rref on ADDR: A answers to C clients; requests: S subscribe, U unsubscribe,
//! N not understood; F s of flight in W s`.

use std::net::{SocketAddr, UdpSocket};
use std::time::{Duration, Instant};

use anyhow::Context;
use motiond_protocol::xplane_rref::{decode_request, RrefFrame, Subscriptions, ANSWER_LEN};
use motiond_tools::flight::Flight;

use super::Args;

/// Most clients served at once (X-Plane serves a handful; more requests are ignored).
const MAX_CLIENTS: usize = 16;
/// The longest wait for a request while nothing is due.
const IDLE_WAIT: Duration = Duration::from_millis(50);

/// One client and its answers' schedule.
struct Client {
    addr: SocketAddr,
    subs: Subscriptions,
    next_due: Instant,
}

/// What was served.
#[derive(Debug, Default)]
struct Served {
    answers: u64,
    subscribe: u64,
    unsubscribe: u64,
    not_understood: u64,
    clients: usize,
}

/// The flight as the fake X-Plane flies it.
struct Clock<'a> {
    flight: &'a Flight,
    args: &'a Args,
    start: Option<Instant>,
    lap_s: f64,
}

impl Clock<'_> {
    /// The flight time now (s since its first sample, lead-in excluded), `None` once the
    /// flight is over without `--loop`; 0 before the first subscription.
    fn flight_s(&self, now: Instant) -> Option<f64> {
        let Some(start) = self.start else {
            return Some(0.0);
        };
        let t = (now.duration_since(start).as_secs_f64() - self.args.lead_in).max(0.0)
            * self.args.speed;
        if t <= self.flight.duration() {
            Some(t)
        } else if self.args.repeat && self.lap_s > 0.0 {
            Some(t.rem_euclid(self.lap_s).min(self.flight.duration()))
        } else {
            None
        }
    }

    /// X-Plane's values at flight time `t`.
    fn frame(&self, t: f64) -> RrefFrame {
        let k = self.flight.index_at(t).min(self.flight.states.len() - 1);
        RrefFrame::from_state(&self.flight.states[k])
    }
}

/// Serve until `--duration`, or the end of the flight (without `--loop`).
pub fn serve(flight: &Flight, args: &Args) -> anyhow::Result<()> {
    let socket = UdpSocket::bind(args.listen)
        .with_context(|| format!("--listen {}: cannot bind", args.listen))?;
    let gap = if flight.rate_hz() > 0.0 {
        1.0 / flight.rate_hz()
    } else {
        0.0
    };
    let mut clock = Clock {
        flight,
        args,
        start: None,
        lap_s: flight.duration() + gap,
    };
    let begin = Instant::now();
    let mut clients: Vec<Client> = Vec::new();
    let mut served = Served::default();
    let mut flight_s = 0.0;
    if !args.quiet {
        eprintln!(
            "send: fake X-Plane on {}, waiting for RREF subscriptions",
            args.listen
        );
    }
    loop {
        let now = Instant::now();
        if args
            .duration
            .is_some_and(|d| now.duration_since(begin).as_secs_f64() >= d)
        {
            break;
        }
        let Some(t) = clock.flight_s(now) else { break };
        flight_s = t;
        answer_due(&socket, &mut clients, &clock, t, args, &mut served);
        receive(&socket, &mut clients, &mut clock, args, &mut served)?;
    }
    if !args.quiet || served.clients > 0 {
        eprintln!(
            "send: xplane-rref on {}: {} answers to {} clients; requests: {} subscribe, {} \
             unsubscribe, {} not understood; {:.1} s of flight in {:.1} s",
            args.listen,
            served.answers,
            served.clients,
            served.subscribe,
            served.unsubscribe,
            served.not_understood,
            flight_s,
            begin.elapsed().as_secs_f64()
        );
    }
    Ok(())
}

/// The period a client asked for (its highest rate), capped by `--rate`.
fn period(subs: &Subscriptions, args: &Args) -> Option<Duration> {
    let hz = f64::from(subs.max_freq_hz()?.max(1));
    let hz = args.rate.map_or(hz, |cap| hz.min(cap));
    Some(Duration::from_secs_f64(1.0 / hz))
}

/// Send every answer that is due; a client that fell behind (a stall) is not sent a burst.
fn answer_due(
    socket: &UdpSocket,
    clients: &mut [Client],
    clock: &Clock<'_>,
    t: f64,
    args: &Args,
    served: &mut Served,
) {
    let now = Instant::now();
    let mut frame = None;
    let mut buf = [0u8; ANSWER_LEN];
    for c in clients.iter_mut() {
        let Some(p) = period(&c.subs, args) else {
            continue;
        };
        if c.next_due > now {
            continue;
        }
        let frame = frame.get_or_insert_with(|| clock.frame(t));
        if let Some(n) = c.subs.write_answer(frame, &mut buf) {
            // X-Plane keeps sending when nobody listens; so does this.
            if socket.send_to(&buf[..n], c.addr).is_ok() {
                served.answers += 1;
            }
        }
        c.next_due = (c.next_due + p).max(now);
    }
}

/// Wait for one request until the next answer is due (at most [`IDLE_WAIT`]) and apply it.
fn receive(
    socket: &UdpSocket,
    clients: &mut Vec<Client>,
    clock: &mut Clock<'_>,
    args: &Args,
    served: &mut Served,
) -> anyhow::Result<()> {
    let now = Instant::now();
    let wait = clients
        .iter()
        .filter(|c| !c.subs.is_empty())
        .map(|c| c.next_due.saturating_duration_since(now))
        .min()
        .unwrap_or(IDLE_WAIT)
        .clamp(Duration::from_micros(100), IDLE_WAIT);
    socket
        .set_read_timeout(Some(wait))
        .context("setting the receive timeout")?;
    let mut buf = [0u8; 2048];
    let Ok((n, from)) = socket.recv_from(&mut buf) else {
        return Ok(()); // timeout (or an ICMP error from a client gone)
    };
    let Ok(req) = decode_request(&buf[..n]) else {
        served.not_understood += 1;
        return Ok(());
    };
    let k = match clients.iter().position(|c| c.addr == from) {
        Some(k) => k,
        None if clients.len() < MAX_CLIENTS => {
            clients.push(Client {
                addr: from,
                subs: Subscriptions::default(),
                next_due: now,
            });
            served.clients += 1;
            clients.len() - 1
        }
        None => {
            served.not_understood += 1;
            return Ok(());
        }
    };
    let c = &mut clients[k];
    let was_empty = c.subs.is_empty();
    if c.subs.apply(&req).is_none() {
        served.not_understood += 1;
        return Ok(());
    }
    if req.is_stop() {
        served.unsubscribe += 1;
    } else {
        served.subscribe += 1;
        clock.start.get_or_insert(now);
    }
    if !args.quiet && was_empty != c.subs.is_empty() {
        let what = if was_empty {
            "subscribed"
        } else {
            "unsubscribed"
        };
        eprintln!("send: {from} {what}");
    }
    if was_empty {
        // X-Plane answers on its next frame, by when the rest of a batch of requests is in.
        c.next_due = now + period(&c.subs, args).unwrap_or(IDLE_WAIT);
    }
    Ok(())
}

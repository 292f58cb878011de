//! What the host does that is not flight (issue 12 item 4): a paused host, a reset or a
//! teleport, a replay restart. Each is detected on the host samples as the engine receives
//! them and closes the cue gate: the cue fades to neutral with the host-loss watchdog's own
//! fade ([`crate::CueFade`]), the washout fed the last sample judged normal (so the event
//! itself never reaches the washout), and reset once the fade is at zero; it fades back in
//! only after the fade reached zero *and* the host has sent normal samples for
//! `resume_after_ms`. The event is never cued.
//!
//! Detectors (thresholds: `[host_watchdog]` keys, [`HostEventParams`]):
//!
//! - **pause** (`freeze_ms`, 250 ms): new samples keep arriving but the host's clock
//!   (native `host_time`, once it has been seen advancing) has not advanced for
//!   `freeze_ms`; without a running clock (FlightGear, X-Plane), their motion (specific
//!   force and body rates) has not changed at all for `freeze_ms`. A live flight never
//!   repeats a sample exactly: the bundled flights have no two equal consecutive samples.
//!   With a running clock a steady synthetic input is flight, not a pause. Detected
//!   `freeze_ms` after the last change, at the next sample.
//! - **jump** (a reset or a teleport):
//!   - attitude (`attitude_jump_deg`, 20°): the rotation between two consecutive attitudes,
//!     less what the body rates explain over the interval (`|ω̄|·Δt`, a lower bound of the
//!     unexplained rotation by the triangle inequality), exceeds the threshold. The angle
//!     between the two rotation matrices is used, not differences of Euler angles, so
//!     wrapping through ±π and the Euler singularity at θ = ±90° (a loop) are no jumps;
//!   - force (`force_spike_g`, 10 g): `|f|` beyond any flight's (the F-16 flight peaks at
//!     4.4 g; 10 g is past a fighter's structural limit);
//!   - rate (`rate_spike_radps`, 8 rad/s): `|ω|` beyond any flight's (the F-16 flight's
//!     360° roll peaks at 2.1 rad/s, fighters roll at up to 5 rad/s).
//!
//!   The host's position is not decoded by any adapter (FGNetFDM sends it, the native
//!   packet does not), so a teleport that keeps attitude and forces continuous is no event:
//!   it is nothing the pilot could feel either.
//! - **restart** (`time_jump_s`, 1 s): the host's clock goes backwards, or forwards by more
//!   than `time_jump_s` beyond the arrival interval (a replay seek); or its sequence number
//!   falls behind the previous one (the listener accepts a far-behind number as a sender
//!   restart).
//!
//! A sample after a silence of the host-loss watchdog's timeout starts a new stream: the
//! watchdog has faded the cue out, and the stream is compared with nothing before it.
//!
//! Pure: nanosecond arrival times from the caller, no clock, no allocation, `Copy`.

use motiond_config::HostWatchdogSection;
use motiond_core::rotation::body_to_inertial;
use motiond_core::{AircraftState, G};

use crate::messages::HostInput;

/// The detectors' thresholds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HostEventParams {
    /// Motion or host clock unchanged for this long while samples arrive → pause, ns.
    pub freeze_ns: u64,
    /// Unexplained attitude change between two samples → jump, rad.
    pub attitude_jump_rad: f64,
    /// `|f|` beyond this → jump, m/s².
    pub force_spike_mps2: f64,
    /// `|ω|` beyond this → jump, rad/s.
    pub rate_spike_radps: f64,
    /// Host clock forwards by more than this beyond the arrival interval → restart, s.
    pub time_jump_s: f64,
    /// Normal samples for this long after an event before the cue fades back in, ns.
    pub resume_after_ns: u64,
    /// A sample after a silence this long starts a new stream (the host-loss watchdog's
    /// timeout: the watchdog has faded the cue out already), ns.
    pub new_stream_after_ns: u64,
}

impl HostEventParams {
    /// The thresholds of a `[host_watchdog]` section (validated by the configuration).
    pub fn from_section(w: &HostWatchdogSection) -> HostEventParams {
        HostEventParams {
            freeze_ns: w.freeze_ms.saturating_mul(1_000_000),
            attitude_jump_rad: w.attitude_jump_deg.to_radians(),
            force_spike_mps2: w.force_spike_g * G,
            rate_spike_radps: w.rate_spike_radps,
            time_jump_s: w.time_jump_s,
            resume_after_ns: w.resume_after_ms.saturating_mul(1_000_000),
            new_stream_after_ns: w.timeout_ms.saturating_mul(1_000_000),
        }
    }
}

impl Default for HostEventParams {
    fn default() -> HostEventParams {
        HostEventParams::from_section(&HostWatchdogSection::default())
    }
}

/// What was detected.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum HostEvent {
    /// Frozen samples or a host clock that does not advance.
    Pause,
    /// A reset or a teleport.
    Jump(JumpKind),
    /// The host's clock or sequence went back (or far forward).
    Restart,
}

/// Which jump detector fired.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum JumpKind {
    Attitude,
    Force,
    Rate,
}

impl HostEvent {
    /// Stable name (status JSON, log).
    pub fn name(self) -> &'static str {
        match self {
            HostEvent::Pause => "pause",
            HostEvent::Jump(JumpKind::Attitude) => "attitude_jump",
            HostEvent::Jump(JumpKind::Force) => "force_spike",
            HostEvent::Jump(JumpKind::Rate) => "rate_spike",
            HostEvent::Restart => "restart",
        }
    }
}

/// Events detected so far.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct HostEventCounts {
    pub pauses: u64,
    pub jumps: u64,
    pub restarts: u64,
}

impl HostEventCounts {
    /// All events.
    pub fn total(&self) -> u64 {
        self.pauses + self.jumps + self.restarts
    }
}

/// What the washout is fed this tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Gate {
    /// The live sample.
    Open,
    /// Fade out on this sample (the last one judged normal).
    Closed(AircraftState),
}

/// The newest sample as the detectors remember it.
#[derive(Debug, Clone, Copy)]
struct Seen {
    state: AircraftState,
    arrival_ns: u64,
    host_time_s: Option<f64>,
    sequence: Option<u32>,
}

/// The detectors and the cue gate.
#[derive(Debug, Clone, Copy)]
pub struct HostEvents {
    params: HostEventParams,
    /// `‖f‖² > force_spike_sq` is `‖f‖ > force_spike_mps2`, bit for bit
    /// ([`sqrt_threshold`]).
    force_spike_sq: f64,
    /// The same for `rate_spike_radps`.
    rate_spike_sq: f64,
    last: Option<Seen>,
    /// Arrival of the last sample whose motion changed.
    motion_changed_ns: u64,
    /// Arrival of the last sample whose host clock advanced.
    clock_changed_ns: u64,
    /// The host clock has been seen advancing.
    clock_runs: bool,
    /// The last sample judged normal (held while the gate is closed).
    good: Option<AircraftState>,
    /// The host is frozen now.
    paused: bool,
    /// The gate is closed (an event, until the fade is at zero and the host is normal).
    closed: bool,
    /// Arrival of the first normal sample after the newest event.
    normal_since_ns: Option<u64>,
    resumable: bool,
    latest: Option<HostEvent>,
    counts: HostEventCounts,
}

impl HostEvents {
    /// Detectors that have seen nothing, gate open.
    pub fn new(params: HostEventParams) -> HostEvents {
        HostEvents {
            force_spike_sq: sqrt_threshold(params.force_spike_mps2),
            rate_spike_sq: sqrt_threshold(params.rate_spike_radps),
            params,
            last: None,
            motion_changed_ns: 0,
            clock_changed_ns: 0,
            clock_runs: false,
            good: None,
            paused: false,
            closed: false,
            normal_since_ns: None,
            resumable: false,
            latest: None,
            counts: HostEventCounts::default(),
        }
    }

    /// Events so far.
    pub fn counts(&self) -> HostEventCounts {
        self.counts
    }

    /// The newest event, while the gate is closed for it.
    pub fn active(&self) -> Option<HostEvent> {
        self.latest.filter(|_| self.closed)
    }

    /// A new host sample (its count changed); the event it shows, if a new one. `hold`:
    /// the engine is in the hold (trim) mode, where a frozen host is expected (a host asks
    /// for hold while it freezes): no pause then, and the freeze timers start again after.
    pub fn observe(&mut self, h: &HostInput, hold: bool) -> Option<HostEvent> {
        let now = h.arrival_ns;
        if hold {
            self.motion_changed_ns = now;
            self.clock_changed_ns = now;
        }
        // After a silence the watchdog has faded the cue out: a new stream (a host started
        // again after a loss is no restart to detect), compared with nothing.
        let prev = self
            .last
            .filter(|p| now.saturating_sub(p.arrival_ns) < self.params.new_stream_after_ns);
        let Some(prev) = prev else {
            self.motion_changed_ns = now;
            self.clock_changed_ns = now;
            self.remember(h);
            return self.judged(self.spike(&h.state), now, &h.state);
        };
        let moved = motion_differs(&prev.state, &h.state);
        let ticked = matches!((prev.host_time_s, h.host_time_s), (Some(a), Some(b)) if a != b);
        if ticked {
            self.clock_changed_ns = now;
            self.clock_runs = true;
        }
        let event = self
            .restart(&prev, h)
            .or_else(|| self.spike(&h.state))
            .or_else(|| moved.then(|| self.attitude_jump(&prev, h)).flatten());
        if moved {
            self.motion_changed_ns = now;
        }
        self.remember(h);
        // A running host clock decides (a native sender's steady synthetic input is
        // flight); without one (FlightGear, X-Plane, a sender that leaves it at 0), the
        // motion.
        let since = if self.clock_runs {
            self.clock_changed_ns
        } else {
            self.motion_changed_ns
        };
        let frozen = now.saturating_sub(since) >= self.params.freeze_ns;
        if event.is_none() && frozen {
            let new = !self.paused;
            self.paused = true;
            self.close();
            return new.then(|| self.count(HostEvent::Pause));
        }
        self.paused = frozen;
        self.judged(event, now, &h.state)
    }

    /// The gate for this tick; `faded_out`: the cue fade is at zero (the washout reset).
    pub fn gate(&mut self, faded_out: bool) -> Gate {
        if self.closed && faded_out && self.resumable {
            self.closed = false;
        }
        match (self.closed, self.good) {
            (true, Some(held)) => Gate::Closed(held),
            (true, None) => Gate::Closed(AircraftState::level()),
            (false, _) => Gate::Open,
        }
    }

    fn remember(&mut self, h: &HostInput) {
        self.last = Some(Seen {
            state: h.state,
            arrival_ns: h.arrival_ns,
            host_time_s: h.host_time_s,
            sequence: h.sequence,
        });
    }

    /// Book `event` (or a normal sample) at `now`.
    fn judged(
        &mut self,
        event: Option<HostEvent>,
        now: u64,
        s: &AircraftState,
    ) -> Option<HostEvent> {
        match event {
            Some(e) => {
                self.close();
                Some(self.count(e))
            }
            None => {
                // While the gate is closed the washout keeps the sample it fades out on
                // (a step to the live one would be cued at the fade's gain); it restarts
                // from rest on live samples once the gate opens.
                if !self.closed {
                    self.good = Some(*s);
                }
                let since = *self.normal_since_ns.get_or_insert(now);
                self.resumable = now.saturating_sub(since) >= self.params.resume_after_ns;
                None
            }
        }
    }

    fn close(&mut self) {
        self.closed = true;
        self.normal_since_ns = None;
        self.resumable = false;
    }

    fn count(&mut self, e: HostEvent) -> HostEvent {
        match e {
            HostEvent::Pause => self.counts.pauses += 1,
            HostEvent::Jump(_) => self.counts.jumps += 1,
            HostEvent::Restart => self.counts.restarts += 1,
        }
        self.latest = Some(e);
        e
    }

    fn spike(&self, s: &AircraftState) -> Option<HostEvent> {
        // `‖v‖ > limit` without the square root (every sample is judged).
        if s.specific_force_mps2.norm_squared() > self.force_spike_sq {
            Some(HostEvent::Jump(JumpKind::Force))
        } else if s.rates_radps.norm_squared() > self.rate_spike_sq {
            Some(HostEvent::Jump(JumpKind::Rate))
        } else {
            None
        }
    }

    fn restart(&self, prev: &Seen, h: &HostInput) -> Option<HostEvent> {
        if let (Some(a), Some(b)) = (prev.sequence, h.sequence) {
            // Behind by more than half the counter: not newer (the listener drops late
            // packets, so an accepted one behind is a restart).
            if a != b && b.wrapping_sub(a) > u32::MAX / 2 {
                return Some(HostEvent::Restart);
            }
        }
        let (a, b) = (prev.host_time_s?, h.host_time_s?);
        let arrival_s = h.arrival_ns.saturating_sub(prev.arrival_ns) as f64 * 1e-9;
        (b < a || b - a > self.params.time_jump_s + arrival_s).then_some(HostEvent::Restart)
    }

    /// The rotation between the two attitudes less what the body rates explain.
    fn attitude_jump(&self, prev: &Seen, h: &HostInput) -> Option<HostEvent> {
        let (a, b) = (prev.state.attitude_rad?, h.state.attitude_rad?);
        let dt_s = match (prev.host_time_s, h.host_time_s) {
            (Some(t0), Some(t1)) if t1 > t0 => t1 - t0,
            // Between motion changes (a caller that repeats a sample between host frames
            // gives the frame interval here, not its own tick).
            _ => h.arrival_ns.saturating_sub(self.motion_changed_ns) as f64 * 1e-9,
        };
        // Attitude (φ, θ, ψ) → T = Rz(ψ)·Ry(θ)·Rx(φ) (seed eq. A2).
        let ta = body_to_inertial(a.z, a.y, a.x);
        let tb = body_to_inertial(b.z, b.y, b.x);
        let cos = (((ta.transpose() * tb).trace() - 1.0) * 0.5).clamp(-1.0, 1.0);
        let rotated = cos.acos();
        let explained = 0.5 * (prev.state.rates_radps + h.state.rates_radps).norm() * dt_s;
        (rotated - explained > self.params.attitude_jump_rad)
            .then_some(HostEvent::Jump(JumpKind::Attitude))
    }
}

/// The largest `t` whose square root is at most `limit` as computed: `f64::sqrt` is
/// correctly rounded, so non-decreasing, and for every `q`, `q.sqrt() > limit` exactly when
/// `q > t` (what `nalgebra`'s `norm` is: the square root of `norm_squared`). Found from
/// `limit²` one unit in the last place at a time (a step or two) and so checked, not
/// assumed. NaN for a NaN limit (no comparison passes, as with the root), −1 below zero
/// (every norm passes), infinite for an infinite one (none does).
fn sqrt_threshold(limit: f64) -> f64 {
    if limit.is_nan() {
        return f64::NAN;
    }
    if limit < 0.0 {
        return -1.0;
    }
    if limit == f64::INFINITY {
        return f64::INFINITY;
    }
    // Neighbours of a finite t ≥ 0 (its bits are ordered as its values).
    let up = |t: f64| f64::from_bits(t.to_bits() + 1);
    let down = |t: f64| f64::from_bits(t.to_bits() - 1);
    let mut t = (limit * limit).min(f64::MAX);
    while t > 0.0 && t.sqrt() > limit {
        t = down(t);
    }
    while t < f64::MAX && up(t).sqrt() <= limit {
        t = up(t);
    }
    t
}

/// Whether the motion (specific force, body rates) of two samples differs at all.
fn motion_differs(a: &AircraftState, b: &AircraftState) -> bool {
    a.specific_force_mps2 != b.specific_force_mps2 || a.rates_radps != b.rates_radps
}

#[cfg(test)]
mod tests;

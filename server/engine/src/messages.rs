//! What crosses the pipeline thread's boundary. Every type here is `Copy` (no heap), so the
//! latest-value slots and the bounded queues move them without allocating.
//!
//! | direction | carrier | type |
//! |---|---|---|
//! | host listeners → pipeline | latest-value `motiond_rt::Slot` | [`HostInput`] |
//! | feedback listener → pipeline | latest-value slot | [`FeedbackInput`] |
//! | control server → pipeline | bounded `sync_channel`, `try_send` / `try_recv` | [`ControlMsg`] |
//! | pipeline → driver | `motiond_rt::CommandSink` (non-blocking UDP send) | [`DriverCommand`] |
//! | pipeline → status | latest-value slot | [`Snapshot`] |
//! | pipeline → recorder | bounded `sync_channel`, `try_send` (full → counted) | [`RecordRow`] |

use motiond_core::cueing::SelectedParams;
use motiond_core::{AircraftState, Pose};

use crate::host_events::{HostEvent, HostEventCounts};
use crate::limiter_activity::LimiterCounts;
use crate::supervisor::{Command, FaultCause, Rejection, State, TransitionLog};

/// The newest accepted host sample.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HostInput {
    /// The aircraft state (finite: the protocol decoders guarantee it).
    pub state: AircraftState,
    /// The host asks for the hold (trim) mode.
    pub hold_request: bool,
    /// Arrival time, `motiond_rt::now_ns`.
    pub arrival_ns: u64,
    /// Running count of accepted samples (changes with every new sample).
    pub count: u64,
    /// The sender's clock, s, when the format has one (native): the host-event detectors
    /// read it (a clock that stops is a pause, one that goes back a restart).
    pub host_time_s: Option<f64>,
    /// The sender's sequence number, when the format has one (native).
    pub sequence: Option<u32>,
}

/// The newest driver feedback.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FeedbackInput {
    /// Measured actuator lengths, m (may be non-finite if the driver sent garbage: the
    /// pipeline raises a fault on it).
    pub lengths_m: [f64; 6],
    /// The driver's fault bits (`motiond_protocol::driver::faults`); non-zero is a fault.
    pub fault_bits: u32,
    /// Arrival time, `motiond_rt::now_ns`.
    pub arrival_ns: u64,
    /// Running count of feedback packets.
    pub count: u64,
}

/// What the control server asks of the pipeline; `P` is the cueing algorithm's parameters
/// ([`motiond_core::cueing::Cueing::Params`], the configured algorithm's by default).
///
/// The parameters travel by value (about 600 bytes through a 32-slot queue): boxing them
/// would make the pipeline thread free heap memory.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControlRequest<P = SelectedParams> {
    /// A state-machine command.
    Command(Command),
    /// New washout parameters (accepted only while parked or in hold).
    SetParams(P),
    /// A new master intensity in `[0, 1]`, blended in over a second (in any state).
    SetIntensity(f64),
}

/// A request with the id its acknowledgement carries.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ControlMsg<P = SelectedParams> {
    pub id: u64,
    pub request: ControlRequest<P>,
}

/// Why the pipeline refused a request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum AckError {
    Rejected(Rejection),
    /// set-params outside parked / hold.
    ParamsNotNow(State),
    /// set-params with parameters the washout refuses.
    BadParams,
    /// An intensity outside `[0, 1]`.
    BadIntensity,
}

impl std::fmt::Display for AckError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            AckError::Rejected(r) => write!(f, "{r}"),
            AckError::ParamsNotNow(s) => {
                write!(
                    f,
                    "parameters can change only while parked or in hold, not {}",
                    s.name()
                )
            }
            AckError::BadParams => write!(f, "the washout refused the parameters"),
            AckError::BadIntensity => write!(f, "the intensity must be within [0, 1]"),
        }
    }
}

/// Acknowledgements kept in the snapshot (several clients may command at once).
pub const ACK_RING: usize = 8;

/// The acknowledgement of one request.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Ack {
    pub id: u64,
    pub result: Result<(), AckError>,
}

/// One actuator command.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DriverCommand {
    /// Tick on the fixed time grid (increments by one per tick; jumps over skipped ticks).
    pub tick: u64,
    /// Commanded lengths, m (always finite, inside the limiter's range).
    pub lengths_m: [f64; 6],
    /// The state the daemon is in.
    pub state: State,
}

/// Everything status reports, published by the pipeline every tick; `P` is the cueing
/// algorithm's parameters (the configured algorithm's by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Snapshot<P = SelectedParams> {
    /// Last tick computed.
    pub tick: u64,
    /// Fixed rate, Hz.
    pub rate_hz: f64,
    pub state: State,
    /// At rest on the park pose (parked, or a fault whose park has finished).
    pub parked: bool,
    pub fault: Option<FaultCause>,
    pub transitions: TransitionLog,
    /// Target pose of the last tick (before the limiter).
    pub pose_cmd: Pose,
    /// Measured pose (inverse transform of the latest feedback).
    pub pose_meas: Option<Pose>,
    /// Commanded lengths (after the limiter), m.
    pub lengths_cmd: [f64; 6],
    /// Latest measured lengths, m.
    pub lengths_meas: Option<[f64; 6]>,
    /// Felt specific force, m/s² (cab axes).
    pub felt_mps2: [f64; 3],
    /// Cab angular rates, rad/s (cab axes).
    pub cab_rates_radps: [f64; 3],
    /// Aircraft specific force of the sample in use, m/s² (body axes).
    pub aircraft_force_mps2: [f64; 3],
    /// Aircraft body rates of the sample in use, rad/s.
    pub aircraft_rates_radps: [f64; 3],
    /// Gain of the cue fade, 0..=1.
    pub cue_gain: f64,
    /// The host-loss watchdog sees valid packets.
    pub host_live: bool,
    /// Age of the newest host sample at the last tick, ms.
    pub host_age_ms: Option<f64>,
    /// Age of the newest feedback at the last tick, ms.
    pub feedback_age_ms: Option<f64>,
    /// Loop statistics (refreshed a few times per second).
    pub stats: LoopSummary,
    /// Ticks in which the limiter changed at least one leg (the sum of the two below).
    pub limited_ticks: u64,
    /// Of those: outside and inside the window after a start or a stall.
    pub limiter: LimiterCounts,
    /// The master intensity: the value in use and the one blended to.
    pub intensity: f64,
    pub intensity_target: f64,
    /// Host events detected so far, and the one the cue is faded out for.
    pub host_events: HostEventCounts,
    pub host_event: Option<HostEvent>,
    /// Commands that could not be sent.
    pub send_failures: u64,
    /// Record rows dropped because the recorder was behind.
    pub record_dropped: u64,
    /// Acknowledgements of the last [`ACK_RING`] control requests.
    pub acks: [Option<Ack>; ACK_RING],
    /// Washout parameters in use.
    pub params: P,
    /// Wall-clock-free health beat: `motiond_rt::now_ns` of the last tick.
    pub beat_ns: u64,
}

/// One recorded tick.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RecordRow {
    pub tick: u64,
    /// Seconds since the pipeline started, on the tick grid.
    pub t_s: f64,
    pub state: State,
    /// The aircraft state used this tick (`None` before the first sample).
    pub input: Option<AircraftState>,
    pub cue_gain: f64,
    pub pose_cmd: Pose,
    pub lengths_cmd: [f64; 6],
    pub lengths_meas: Option<[f64; 6]>,
    pub felt_mps2: [f64; 3],
}

/// p50 / p99 / p99.9 / max of one histogram, µs.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Quantiles {
    pub p50_us: f64,
    pub p99_us: f64,
    pub p999_us: f64,
    pub max_us: f64,
    /// Samples recorded.
    pub count: u64,
}

/// Upper bounds of the buckets of the loop histograms, µs (the `le` of `/metrics`, in
/// seconds there): 5 µs … 1 s; a last bucket takes everything above.
pub const HISTOGRAM_BOUNDS_US: [f64; 16] = [
    5.0, 10.0, 20.0, 50.0, 100.0, 200.0, 500.0, 1e3, 2e3, 5e3, 1e4, 2e4, 5e4, 1e5, 5e5, 1e6,
];

/// One loop histogram in fixed buckets, `Copy` so it travels in the status snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Buckets {
    /// `counts[i]`: values in `(bound[i−1], bound[i]]` of [`HISTOGRAM_BOUNDS_US`]; the last
    /// one: above every bound.
    pub counts: [u64; HISTOGRAM_BOUNDS_US.len() + 1],
    /// Sum of the values, µs.
    pub sum_us: f64,
    /// Values recorded.
    pub count: u64,
}

impl Buckets {
    /// Record one value, ns (a binary search over 16 bounds: no allocation, no walk).
    #[inline]
    pub fn record(&mut self, ns: u64) {
        let us = ns as f64 / 1000.0;
        let i = HISTOGRAM_BOUNDS_US.partition_point(|&b| b < us);
        self.counts[i] += 1;
        self.sum_us += us;
        self.count += 1;
    }
}

/// Summary of the loop statistics, `Copy` so it travels in the status snapshot.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct LoopSummary {
    /// Lateness of each wake-up behind its deadline.
    pub lateness: Quantiles,
    /// Compute time of each wake-up (all ticks run in it, including the command send).
    pub compute: Quantiles,
    /// Host-packet arrival → command send, for each new host sample.
    pub latency: Quantiles,
    /// The same three in fixed buckets (for `/metrics`).
    pub lateness_buckets: Buckets,
    pub compute_buckets: Buckets,
    pub latency_buckets: Buckets,
    /// Ticks computed.
    pub ticks: u64,
    /// Wake-ups that ended after the next deadline.
    pub overruns: u64,
    /// Ticks computed late, back-to-back after a stall.
    pub caught_up: u64,
    /// Ticks skipped (more missed than `max_catch_up_ticks`).
    pub skipped: u64,
}

//! The configuration schema: one struct per section of the TOML file, defaults from
//! `notes/config-schema.md` (the seed's Table V for the washout, the Langley base, loopback
//! ports of `motiond sim-base`).
//!
//! Units are in the field names (`_ms`, `_s`, `_m`, `_mps`, `_hz`) or their doc comments.
//! Every section is `#[serde(default)]`, so a file needs only the keys it changes; every
//! struct is `#[serde(deny_unknown_fields)]`, so a misspelt key is an error, not ignored.

use std::net::{IpAddr, SocketAddr};
use std::path::{Path, PathBuf};
use std::time::Duration;

use motiond_core::centroid::CentroidOffsets;
use motiond_core::cueing::Algorithm;
use motiond_core::washout::WashoutParams;
use serde::{Deserialize, Serialize};

/// Default native host listener (47100/udp).
pub const DEFAULT_NATIVE_BIND: &str = "127.0.0.1:47100";
/// Default FlightGear/JSBSim host listener (47101/udp).
pub const DEFAULT_FGFS_BIND: &str = "127.0.0.1:47101";
/// X-Plane listener used by the example configurations (47102/udp; not a default).
pub const EXAMPLE_XPLANE_BIND: &str = "127.0.0.1:47102";
/// X-Plane `RREF` listener used by the example configurations (47103/udp; not a default).
pub const EXAMPLE_XPLANE_RREF_BIND: &str = "127.0.0.1:47103";
/// Default address of X-Plane's UDP receive port, where `RREF` subscriptions go (49000/udp).
pub const DEFAULT_XPLANE_ADDRESS: &str = "127.0.0.1:49000";
/// Default destination of actuator commands: `motiond sim-base`'s listener (47200/udp).
pub const DEFAULT_DRIVER_COMMAND_TO: &str = "127.0.0.1:47200";
/// Default driver feedback listener (47201/udp).
pub const DEFAULT_DRIVER_FEEDBACK_BIND: &str = "127.0.0.1:47201";
/// Default control socket (47300/tcp).
pub const DEFAULT_CONTROL_BIND: &str = "127.0.0.1:47300";
/// Default administrative Unix socket (the unit's `RuntimeDirectory=motiond`).
pub const DEFAULT_CONTROL_SOCKET: &str = "/run/motiond/control.sock";
/// Default address of the Prometheus metrics endpoint (loopback only).
pub const DEFAULT_METRICS_BIND: &str = "127.0.0.1:47301";

fn addr(s: &str) -> SocketAddr {
    // The defaults above are literals checked by the tests of this module; the fallback
    // keeps this total (loopback, port 0) without a panic path.
    s.parse().unwrap_or(SocketAddr::from(([127, 0, 0, 1], 0)))
}

/// The whole configuration of `motiond run`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// `[geometry]`: the base's joints, stroke and neutral point.
    pub geometry: GeometrySection,
    /// `[cueing]`: which cueing algorithm runs.
    pub cueing: CueingSection,
    /// `[washout]`: the coordinated washout parameters (seed Table V defaults), embedded whole:
    /// the Langley washout's (`cueing.algorithm = "langley"`).
    pub washout: WashoutParams,
    /// `[centroid]`: lever arms of the centroid transformation (seed Appendix B), embedded
    /// whole.
    pub centroid: CentroidOffsets,
    /// `[pipeline]`: the fixed-rate pipeline thread.
    pub pipeline: PipelineSection,
    /// `[[host]]`: one UDP listener per table. Default: native on 47100, fgfs on 47101.
    pub host: Vec<HostSection>,
    /// `[host_watchdog]`: host-loss detection and the fade to neutral.
    pub host_watchdog: HostWatchdogSection,
    /// `[driver]`: the link to the base driver (or `motiond sim-base`).
    pub driver: DriverSection,
    /// `[safety]`: the output limiter and the fault thresholds.
    pub safety: SafetySection,
    /// `[control]`: the TCP control socket.
    pub control: ControlSection,
    /// `[metrics]`: the Prometheus endpoint (off by default).
    pub metrics: MetricsSection,
    /// `[log]`: tracing output.
    pub log: LogSection,
    /// `[record]`: optional per-tick CSV recording.
    pub record: RecordSection,
    /// `[shutdown]`: SIGTERM/SIGINT handling.
    pub shutdown: ShutdownSection,
}

impl Default for Config {
    fn default() -> Config {
        Config {
            geometry: GeometrySection::default(),
            cueing: CueingSection::default(),
            washout: WashoutParams::default(),
            centroid: CentroidOffsets::default(),
            pipeline: PipelineSection::default(),
            host: HostSection::defaults(),
            host_watchdog: HostWatchdogSection::default(),
            driver: DriverSection::default(),
            safety: SafetySection::default(),
            control: ControlSection::default(),
            metrics: MetricsSection::default(),
            log: LogSection::default(),
            record: RecordSection::default(),
            shutdown: ShutdownSection::default(),
        }
    }
}

impl Config {
    /// A copy with `control.token` replaced by `"<redacted>"` (if set), for printing.
    pub fn redacted(&self) -> Config {
        let mut c = self.clone();
        if !c.control.token.is_empty() {
            c.control.token = REDACTED.to_owned();
        }
        c
    }

    /// The configuration as a TOML document (loads back to the same `Config`).
    pub fn to_toml(&self) -> Result<String, toml::ser::Error> {
        toml::to_string(self)
    }
}

/// What [`Config::redacted`] puts in place of a secret.
pub const REDACTED: &str = "<redacted>";

/// `[cueing]`: the cueing (washout) algorithm, by name; its parameters are its own section
/// (`[washout]` for `"langley"`).
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CueingSection {
    /// `"langley"` (the default): the seed's coordinated washout.
    pub algorithm: Algorithm,
}

/// Where the base geometry comes from.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BaseKind {
    /// The built-in NASA Langley base (`motiond_core::Geometry::langley`).
    Langley,
    /// Joints and stroke read from `geometry.file` (the `data/langley-geometry.toml` format).
    File,
}

/// `[geometry]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct GeometrySection {
    /// `"langley"` (built in) or `"file"`.
    pub base: BaseKind,
    /// With `base = "file"`: a TOML file with `[actuator] l_min, l_max` (m) and six
    /// `[[joints]]` with `D` (cab frame, m) and `F_floor` (floor frame, m). Its
    /// `[neutral]` table, if any, is ignored: the neutral point is `z_neut_m`.
    pub file: PathBuf,
    /// Neutral extension `z_neut` beyond `l_min` at the zero pose, m (Table V: 0.6487).
    pub z_neut_m: f64,
}

impl Default for GeometrySection {
    fn default() -> GeometrySection {
        GeometrySection {
            base: BaseKind::Langley,
            file: PathBuf::new(),
            z_neut_m: motiond_core::geometry::LANGLEY_Z_NEUT_TABLE_V,
        }
    }
}

/// How the pipeline thread waits for its next deadline.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Timing {
    /// Sleep to the deadline (low CPU, wake-up lateness of the OS timer).
    Sleep,
    /// Sleep until `spin_us` before the deadline, then spin (one busy core, tight timing).
    Spin,
}

/// `[pipeline]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PipelineSection {
    /// Tick rate, Hz, 30..=2000.
    pub rate_hz: u32,
    /// `"sleep"` or `"spin"`.
    pub timing: Timing,
    /// With `timing = "spin"`: spin for this long before each deadline, µs.
    pub spin_us: u64,
    /// SCHED_FIFO priority 1..=99; 0 = normal scheduling.
    pub realtime_priority: u32,
    /// Reserve this CPU for the pipeline thread: it is pinned there and the daemon's other
    /// threads are kept off it; -1 = no pinning.
    pub cpu: i32,
    /// Hold `/dev/cpu_dma_latency` at 0 while engaged.
    pub cpu_dma_latency: bool,
    /// Consecutive overrun ticks that raise a fault (must span ≥ 20 ms at `rate_hz`).
    pub overrun_fault_streak: u32,
    /// Missed ticks computed after a stall; the rest are skipped and counted.
    pub max_catch_up_ticks: u32,
}

impl Default for PipelineSection {
    fn default() -> PipelineSection {
        PipelineSection {
            rate_hz: 500,
            timing: Timing::Sleep,
            spin_us: 200,
            realtime_priority: 0,
            cpu: -1,
            cpu_dma_latency: false,
            overrun_fault_streak: 50,
            max_catch_up_ticks: 10,
        }
    }
}

impl PipelineSection {
    /// The fixed step `1 / rate_hz`.
    pub fn period(&self) -> Duration {
        Duration::from_secs_f64(1.0 / f64::from(self.rate_hz.max(1)))
    }

    /// The CPU to pin to, if any.
    pub fn cpu(&self) -> Option<usize> {
        usize::try_from(self.cpu).ok()
    }

    /// The SCHED_FIFO priority, if real-time scheduling is asked for.
    pub fn realtime_priority(&self) -> Option<u32> {
        (self.realtime_priority > 0).then_some(self.realtime_priority)
    }
}

/// Wire format of a host listener: the protocol's one definition (serde: `"native"`,
/// `"fgfs"`, `"xplane"`, `"xplane-rref"`, `"auto"`).
pub use motiond_protocol::HostFormat;

/// One `[[host]]` table: a UDP listener for host-simulation packets.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HostSection {
    /// Listen address, `ip:port`.
    pub bind: SocketAddr,
    /// `"native"`, `"fgfs"`, `"xplane"`, `"xplane-rref"` or `"auto"`.
    pub format: HostFormat,
    /// Source IPs accepted; empty = any.
    pub allow: Vec<IpAddr>,
    /// With `format = "xplane"` (or `"auto"`): 11 (Q, P, R in rad/s) or 12 (P, Q, R in deg/s).
    pub xplane_version: u32,
    /// With `format = "fgfs"` or `"xplane-rref"` (or `"auto"`): refuse streams whose vertical
    /// specific force has the wrong sign.
    pub gravity_check: bool,
    /// With `format = "xplane-rref"`: X-Plane's UDP receive port, `ip:port`, where the
    /// listener sends its `RREF` subscription (from `bind`, so the answers come back to it).
    pub xplane_address: SocketAddr,
}

impl Default for HostSection {
    fn default() -> HostSection {
        HostSection {
            bind: addr(DEFAULT_NATIVE_BIND),
            format: HostFormat::Native,
            allow: Vec::new(),
            xplane_version: 12,
            gravity_check: true,
            xplane_address: addr(DEFAULT_XPLANE_ADDRESS),
        }
    }
}

impl HostSection {
    /// The default listeners: native on 47100/udp and FlightGear/JSBSim on 47101/udp.
    pub fn defaults() -> Vec<HostSection> {
        vec![
            HostSection::default(),
            HostSection {
                bind: addr(DEFAULT_FGFS_BIND),
                format: HostFormat::Fgfs,
                ..HostSection::default()
            },
        ]
    }

    /// Whether a packet from `source` is accepted by the allow-list.
    pub fn allows(&self, source: IpAddr) -> bool {
        self.allow.is_empty() || self.allow.contains(&source)
    }
}

/// `[host_watchdog]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct HostWatchdogSection {
    /// No valid packet for this long → fade to neutral, ms (≥ 20).
    pub timeout_ms: u64,
    /// Duration of the fade back in (on the washout's input) and of the fade to neutral (a
    /// coast into a ramp, longer where the legs' limits need it from far out, and at least
    /// the coast's 0.6 s), s.
    pub fade_s: f64,
    /// Host events (issue 12 item 4, `motiond_engine::host_events`): samples still arriving
    /// whose motion (or host clock) has not changed for this long are a paused host, ms
    /// (≥ 50).
    pub freeze_ms: u64,
    /// An attitude change between two samples, beyond what the body rates explain, larger
    /// than this is a reset or a teleport, degrees (0 < x ≤ 180).
    pub attitude_jump_deg: f64,
    /// A specific force above this is a reset or a teleport, g (2 ≤ x ≤ 30).
    pub force_spike_g: f64,
    /// A body rate above this is a reset or a teleport, rad/s (0 < x ≤ 20).
    pub rate_spike_radps: f64,
    /// The host clock jumping forward by more than this beyond the arrival interval (or
    /// going back at all) is a replay restart, s (> 0).
    pub time_jump_s: f64,
    /// After a host event the cue fades back in once it has faded out and the host has sent
    /// normal samples for this long, ms.
    pub resume_after_ms: u64,
}

impl Default for HostWatchdogSection {
    fn default() -> HostWatchdogSection {
        HostWatchdogSection {
            timeout_ms: 250,
            fade_s: 2.0,
            freeze_ms: 250,
            attitude_jump_deg: 20.0,
            force_spike_g: 10.0,
            rate_spike_radps: 8.0,
            time_jump_s: 1.0,
            resume_after_ms: 1000,
        }
    }
}

impl HostWatchdogSection {
    /// `timeout_ms` as a duration.
    pub fn timeout(&self) -> Duration {
        Duration::from_millis(self.timeout_ms)
    }
}

/// `[driver]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DriverSection {
    /// Where actuator commands are sent (UDP).
    pub command_to: SocketAddr,
    /// Where driver feedback arrives (UDP).
    pub feedback_bind: SocketAddr,
    /// No feedback for this long while moving → fault, ms (≥ 20).
    pub feedback_timeout_ms: u64,
    /// Feedback is accepted only from this address and port; unset = `command_to` (a driver
    /// answering from the socket it receives commands on).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub feedback_from: Option<SocketAddr>,
}

impl Default for DriverSection {
    fn default() -> DriverSection {
        DriverSection {
            command_to: addr(DEFAULT_DRIVER_COMMAND_TO),
            feedback_bind: addr(DEFAULT_DRIVER_FEEDBACK_BIND),
            feedback_timeout_ms: 200,
            feedback_from: None,
        }
    }
}

impl DriverSection {
    /// `feedback_timeout_ms` as a duration.
    pub fn feedback_timeout(&self) -> Duration {
        Duration::from_millis(self.feedback_timeout_ms)
    }

    /// The only address feedback is accepted from: `feedback_from`, else `command_to`.
    pub fn feedback_from(&self) -> SocketAddr {
        self.feedback_from.unwrap_or(self.command_to)
    }

    /// How many ticks back a feedback packet's sequence echo may be at `rate_hz`: the
    /// feedback timeout's worth (an echo older than that is stale feedback), at least 2.
    pub fn echo_window_ticks(&self, rate_hz: f64) -> u32 {
        let ticks = (self.feedback_timeout_ms as f64 * rate_hz / 1000.0).ceil();
        if ticks.is_finite() {
            ticks.clamp(2.0, f64::from(u32::MAX / 2)) as u32
        } else {
            2
        }
    }
}

/// `[safety]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SafetySection {
    /// Commands are kept inside `[l_min + margin, l_max − margin]`, m.
    pub length_margin_m: f64,
    /// Actuator velocity limit, m/s (Table I: 0.61).
    pub velocity_limit_mps: f64,
    /// Actuator acceleration limit, m/s² (Table I: 0.6 g).
    pub accel_limit_mps2: f64,
    /// Commanded vs measured leg length beyond this ... (m)
    pub following_error_m: f64,
    /// ... for longer than this → fault, ms (≥ 20).
    pub following_error_ms: u64,
    /// The servo's velocity lag, s: the following-error threshold of a leg is
    /// `following_error_m + following_lag_s · |v|`, `|v|` the leg's commanded speed (held
    /// with this time constant as it falls), so that a servo lagging a fast command is no
    /// fault and a leg that stops following still is (0: a fixed threshold; 0..=1).
    pub following_lag_s: f64,
    /// Park → neutral rise time, s.
    pub engage_s: f64,
    /// Neutral → park return time, s.
    pub park_s: f64,
    /// A stall of the fixed-rate thread longer than this (measured on the monotonic clock
    /// between two wake-ups) is a fault with a controlled park, ms (≥ 20).
    pub stall_fault_ms: u64,
}

impl Default for SafetySection {
    fn default() -> SafetySection {
        SafetySection {
            length_margin_m: 0.01,
            velocity_limit_mps: 0.61,
            accel_limit_mps2: 0.6 * motiond_core::G,
            following_error_m: 0.05,
            following_error_ms: 250,
            following_lag_s: 0.1,
            engage_s: 5.0,
            park_s: 5.0,
            stall_fault_ms: 100,
        }
    }
}

impl SafetySection {
    /// `following_error_ms` as a duration.
    pub fn following_error_time(&self) -> Duration {
        Duration::from_millis(self.following_error_ms)
    }
}

/// `[control]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ControlSection {
    /// TCP listen address.
    pub bind: SocketAddr,
    /// Shared secret; required (non-empty) for a non-loopback bind.
    pub token: String,
    /// Simultaneous connections accepted.
    pub max_connections: u32,
    /// Longest request line, bytes.
    pub max_line_bytes: usize,
    /// Idle connections are closed after this long, s.
    pub idle_timeout_s: u64,
    /// A TCP connection whose first valid (and, with a token, authenticated) request has not
    /// arrived within this is closed; blank lines do not extend it, s (1..=60).
    pub auth_timeout_s: u64,
    /// The administrative Unix-domain socket (`motiond ctl`'s default): only root and the
    /// daemon's own user are served (checked with `SO_PEERCRED`), no token, no connection
    /// cap a hostile local client could fill; empty = off.
    pub socket: PathBuf,
}

impl Default for ControlSection {
    fn default() -> ControlSection {
        ControlSection {
            bind: addr(DEFAULT_CONTROL_BIND),
            token: String::new(),
            max_connections: 16,
            max_line_bytes: 65536,
            idle_timeout_s: 600,
            auth_timeout_s: 5,
            socket: PathBuf::from(DEFAULT_CONTROL_SOCKET),
        }
    }
}

impl ControlSection {
    /// The token, if one is configured.
    pub fn token(&self) -> Option<&str> {
        (!self.token.is_empty()).then_some(self.token.as_str())
    }

    /// `idle_timeout_s` as a duration.
    pub fn idle_timeout(&self) -> Duration {
        Duration::from_secs(self.idle_timeout_s)
    }

    /// `auth_timeout_s` as a duration.
    pub fn auth_timeout(&self) -> Duration {
        Duration::from_secs(self.auth_timeout_s)
    }

    /// The administrative Unix socket, if configured.
    pub fn socket(&self) -> Option<&Path> {
        (!self.socket.as_os_str().is_empty()).then_some(self.socket.as_path())
    }
}

/// `[metrics]`: Prometheus metrics over HTTP at `/metrics` (OpenMetrics text format).
///
/// Off by default: it opens a listening socket, which an installation should choose to do.
/// A bind other than loopback needs `control.token`, and with a token set every scrape must
/// send it as `Authorization: Bearer TOKEN` (the control socket's rule).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct MetricsSection {
    /// Serve the endpoint.
    pub enabled: bool,
    /// Address to listen on (loopback by default).
    pub bind: SocketAddr,
}

impl Default for MetricsSection {
    fn default() -> MetricsSection {
        MetricsSection {
            enabled: false,
            bind: addr(DEFAULT_METRICS_BIND),
        }
    }
}

/// Log output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LogFormat {
    /// One human-readable line per event.
    Human,
    /// One JSON object per line.
    Json,
}

/// `[log]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct LogSection {
    /// `"human"` or `"json"`.
    pub format: LogFormat,
    /// tracing env-filter directives (e.g. `"info,motiond=debug"`); `RUST_LOG` overrides.
    pub filter: String,
}

impl Default for LogSection {
    fn default() -> LogSection {
        LogSection {
            format: LogFormat::Human,
            filter: "info".to_owned(),
        }
    }
}

/// `[record]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct RecordSection {
    /// CSV of inputs and outputs per tick (readable by `motiond replay`); empty = off.
    /// Never overwritten: every run writes a new file next to it, named
    /// `<stem>-<UTC time>.<ext>` (`motiond-record-20261217T201500Z.csv`).
    pub path: PathBuf,
    /// Recordings of `path` kept, the new one included; the oldest are deleted (≥ 1).
    pub keep: u32,
    /// The recordings of `path` together, older ones deleted beyond this, MB; 0 = no limit.
    pub max_total_mb: u64,
}

impl Default for RecordSection {
    fn default() -> RecordSection {
        RecordSection {
            path: PathBuf::new(),
            keep: 10,
            max_total_mb: 0,
        }
    }
}

impl RecordSection {
    /// The recording path, if recording is on.
    pub fn path(&self) -> Option<&Path> {
        (!self.path.as_os_str().is_empty()).then_some(self.path.as_path())
    }
}

/// `[shutdown]`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct ShutdownSection {
    /// SIGTERM/SIGINT: park and exit 0 within this; after it, a safe stop, s.
    pub park_timeout_s: f64,
}

impl Default for ShutdownSection {
    fn default() -> ShutdownSection {
        ShutdownSection {
            park_timeout_s: 10.0,
        }
    }
}

impl ShutdownSection {
    /// `park_timeout_s` as a duration (zero if not a finite positive number; `validate`
    /// rejects those).
    pub fn park_timeout(&self) -> Duration {
        Duration::try_from_secs_f64(self.park_timeout_s).unwrap_or(Duration::ZERO)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn default_addresses_parse_to_the_agreed_ports() {
        let ports: Vec<u16> = [
            DEFAULT_NATIVE_BIND,
            DEFAULT_FGFS_BIND,
            EXAMPLE_XPLANE_BIND,
            EXAMPLE_XPLANE_RREF_BIND,
            DEFAULT_XPLANE_ADDRESS,
            DEFAULT_DRIVER_COMMAND_TO,
            DEFAULT_DRIVER_FEEDBACK_BIND,
            DEFAULT_CONTROL_BIND,
        ]
        .iter()
        .map(|s| s.parse::<SocketAddr>().unwrap().port())
        .collect();
        assert_eq!(
            ports,
            [47100, 47101, 47102, 47103, 49000, 47200, 47201, 47300]
        );
        let c = Config::default();
        assert_eq!(c.host.len(), 2);
        assert_eq!(c.host[1].bind.port(), 47101);
        assert_eq!(c.host[1].format, HostFormat::Fgfs);
        assert!((c.safety.accel_limit_mps2 - 5.88399).abs() < 1e-5);
        assert_eq!(c.pipeline.period(), Duration::from_millis(2));
    }
}

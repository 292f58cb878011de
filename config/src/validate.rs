//! Validation: every value checked against its range, every problem collected (not just the
//! first), each message naming its key, e.g. `pipeline.rate_hz: 5000 is outside 30..=2000`.
//!
//! No watchdog or fault threshold may be tighter than [`MIN_FAULT_THRESHOLD_MS`]: the
//! hypervisor of the development VMs stalls threads for several milliseconds now and then,
//! and a threshold below that would turn a stall into a fault with a person on the base.

use std::net::SocketAddr;
use std::ops::RangeInclusive;

use motiond_core::geometry::Geometry;
use motiond_core::washout::WashoutParams;

use crate::error::{ConfigError, Problem};
use crate::geometry_file::{geometry_error_key, read_geometry_file};
use crate::schema::{BaseKind, Config, HostFormat, HostSection};

/// Accepted pipeline rates, Hz.
pub const RATE_HZ_RANGE: RangeInclusive<u32> = 30..=2000;

/// Smallest acceptable watchdog / fault threshold, ms.
pub const MIN_FAULT_THRESHOLD_MS: u64 = 20;

/// Accumulates problems.
#[derive(Default)]
struct Problems(Vec<Problem>);

impl Problems {
    fn push(&mut self, key: impl Into<String>, message: impl Into<String>) {
        self.0.push(Problem {
            key: key.into(),
            message: message.into(),
        });
    }

    fn finite(&mut self, key: &str, v: f64) -> bool {
        if v.is_finite() {
            true
        } else {
            self.push(key, format!("{v} is not a finite number"));
            false
        }
    }

    /// Finite and > 0.
    fn positive(&mut self, key: &str, v: f64) {
        if self.finite(key, v) && v <= 0.0 {
            self.push(key, format!("{v} must be positive"));
        }
    }

    /// Finite and ≥ 0.
    fn non_negative(&mut self, key: &str, v: f64) {
        if self.finite(key, v) && v < 0.0 {
            self.push(key, format!("{v} must not be negative"));
        }
    }

    /// Finite, above `lo` (exclusive when `lo` is 0) and at most `hi`.
    fn within(&mut self, key: &str, v: f64, lo: f64, hi: f64) {
        let above = if lo == 0.0 { v > lo } else { v >= lo };
        if self.finite(key, v) && !(above && v <= hi) {
            let open = if lo == 0.0 { "(" } else { "[" };
            self.push(key, format!("{v} is outside {open}{lo}, {hi}]"));
        }
    }

    fn threshold_ms(&mut self, key: &str, ms: u64) {
        if ms < MIN_FAULT_THRESHOLD_MS {
            self.push(
                key,
                format!(
                    "{ms} ms is below the {MIN_FAULT_THRESHOLD_MS} ms minimum \
                     (thread stalls of several ms must not trip a watchdog)"
                ),
            );
        }
    }
}

impl Config {
    /// Check every value; all problems are returned in one [`ConfigError::Invalid`].
    /// Also builds the geometry (reading `geometry.file` with `base = "file"`).
    pub fn validate(&self) -> Result<(), ConfigError> {
        let mut p = Problems::default();
        let geometry = self.check_geometry(&mut p);
        check_washout(&mut p, &self.washout, self.pipeline.rate_hz);
        self.check_centroid(&mut p);
        self.check_pipeline(&mut p);
        self.check_hosts(&mut p);
        self.check_driver(&mut p);
        self.check_safety(&mut p, geometry.as_ref());
        self.check_control(&mut p);
        self.check_metrics(&mut p);
        self.check_log(&mut p);
        self.check_record(&mut p);
        self.check_shutdown(&mut p);
        if p.0.is_empty() {
            Ok(())
        } else {
            Err(ConfigError::Invalid { problems: p.0 })
        }
    }

    /// The base geometry at `geometry.z_neut_m`: the built-in Langley base, or the joints of
    /// `geometry.file`.
    pub fn geometry(&self) -> Result<Geometry, ConfigError> {
        let g = &self.geometry;
        match g.base {
            BaseKind::Langley => Geometry::langley(g.z_neut_m).map_err(|e| {
                let key = geometry_error_key(&e, "geometry.base");
                ConfigError::invalid(
                    key,
                    format!("{} does not fit the Langley base: {e}", g.z_neut_m),
                )
            }),
            BaseKind::File => {
                if g.file.as_os_str().is_empty() {
                    return Err(ConfigError::invalid(
                        "geometry.file",
                        "is empty, but base = \"file\" needs a geometry file",
                    ));
                }
                read_geometry_file(&g.file, g.z_neut_m)
            }
        }
    }

    fn check_geometry(&self, p: &mut Problems) -> Option<Geometry> {
        if !p.finite("geometry.z_neut_m", self.geometry.z_neut_m) {
            return None;
        }
        if self.geometry.base == BaseKind::Langley && !self.geometry.file.as_os_str().is_empty() {
            p.push(
                "geometry.file",
                format!(
                    "{} is set but base = \"langley\" ignores it (set base = \"file\")",
                    self.geometry.file.display()
                ),
            );
        }
        match self.geometry() {
            Ok(g) => Some(g),
            Err(e) => {
                p.0.extend(e.problems().iter().cloned());
                None
            }
        }
    }

    fn check_centroid(&self, p: &mut Problems) {
        for (i, v) in self.centroid.pilot_from_cg_m.iter().enumerate() {
            p.finite(&format!("centroid.pilot_from_cg_m[{i}]"), *v);
        }
        for (i, v) in self.centroid.centroid_from_pilot_m.iter().enumerate() {
            p.finite(&format!("centroid.centroid_from_pilot_m[{i}]"), *v);
        }
    }

    fn check_pipeline(&self, p: &mut Problems) {
        let c = &self.pipeline;
        if !RATE_HZ_RANGE.contains(&c.rate_hz) {
            p.push(
                "pipeline.rate_hz",
                format!(
                    "{} is outside {}..={}",
                    c.rate_hz,
                    RATE_HZ_RANGE.start(),
                    RATE_HZ_RANGE.end()
                ),
            );
            return;
        }
        let period_us = 1e6 / f64::from(c.rate_hz);
        if c.spin_us as f64 >= period_us {
            p.push(
                "pipeline.spin_us",
                format!(
                    "{} µs is not shorter than the {period_us:.0} µs period at {} Hz",
                    c.spin_us, c.rate_hz
                ),
            );
        }
        if c.realtime_priority > 99 {
            p.push(
                "pipeline.realtime_priority",
                format!(
                    "{} is outside 0..=99 (0 = normal scheduling)",
                    c.realtime_priority
                ),
            );
        }
        if c.cpu < -1 {
            p.push(
                "pipeline.cpu",
                format!("{} is not a CPU number (-1 = no pinning)", c.cpu),
            );
        }
        let streak_ms = f64::from(c.overrun_fault_streak) * 1e3 / f64::from(c.rate_hz);
        if streak_ms < MIN_FAULT_THRESHOLD_MS as f64 {
            p.push(
                "pipeline.overrun_fault_streak",
                format!(
                    "{} ticks at {} Hz is {streak_ms:.1} ms, below the {MIN_FAULT_THRESHOLD_MS} ms minimum \
                     (thread stalls of several ms must not trip a fault)",
                    c.overrun_fault_streak, c.rate_hz
                ),
            );
        }
        if c.max_catch_up_ticks > c.rate_hz {
            p.push(
                "pipeline.max_catch_up_ticks",
                format!(
                    "{} is more than one second of ticks at {} Hz",
                    c.max_catch_up_ticks, c.rate_hz
                ),
            );
        }
    }

    fn check_hosts(&self, p: &mut Problems) {
        if self.host.is_empty() {
            p.push(
                "host",
                "no [[host]] listener configured: at least one is needed",
            );
        }
        let mut udp_binds: Vec<(String, SocketAddr)> = Vec::new();
        for (i, h) in self.host.iter().enumerate() {
            let key = format!("host[{i}]");
            if !matches!(h.xplane_version, 11 | 12) {
                p.push(
                    format!("{key}.xplane_version"),
                    format!("{} is neither 11 nor 12", h.xplane_version),
                );
            }
            check_xplane_address(p, &key, h);
            udp_binds.push((format!("{key}.bind"), h.bind));
        }
        udp_binds.push(("driver.feedback_bind".to_owned(), self.driver.feedback_bind));
        for (i, (key, a)) in udp_binds.iter().enumerate() {
            if a.port() == 0 {
                continue; // an ephemeral port never clashes
            }
            if let Some((other, _)) = udp_binds[..i].iter().find(|(_, b)| b == a) {
                p.push(key.clone(), format!("{a} is also used by {other}"));
            }
        }
        let w = &self.host_watchdog;
        p.threshold_ms("host_watchdog.timeout_ms", w.timeout_ms);
        p.positive("host_watchdog.fade_s", w.fade_s);
        if w.freeze_ms < 50 {
            p.push(
                "host_watchdog.freeze_ms",
                format!(
                    "{} ms is below 50 ms (three frames of a 60 Hz host)",
                    w.freeze_ms
                ),
            );
        }
        p.within(
            "host_watchdog.attitude_jump_deg",
            w.attitude_jump_deg,
            0.0,
            180.0,
        );
        p.within("host_watchdog.force_spike_g", w.force_spike_g, 2.0, 30.0);
        p.within(
            "host_watchdog.rate_spike_radps",
            w.rate_spike_radps,
            0.0,
            20.0,
        );
        p.positive("host_watchdog.time_jump_s", w.time_jump_s);
    }

    fn check_driver(&self, p: &mut Problems) {
        let d = &self.driver;
        if d.command_to.ip().is_unspecified() || d.command_to.port() == 0 {
            p.push(
                "driver.command_to",
                format!("{} is not a destination address", d.command_to),
            );
        }
        p.threshold_ms("driver.feedback_timeout_ms", d.feedback_timeout_ms);
        if let Some(from) = d.feedback_from {
            if from.ip().is_unspecified() || from.port() == 0 {
                p.push(
                    "driver.feedback_from",
                    format!("{from} is not one driver address (an address and a port)"),
                );
            }
        }
    }

    fn check_safety(&self, p: &mut Problems, geometry: Option<&Geometry>) {
        let s = &self.safety;
        p.non_negative("safety.length_margin_m", s.length_margin_m);
        if let Some(g) = geometry {
            if s.length_margin_m.is_finite() && 2.0 * s.length_margin_m >= g.stroke() {
                p.push(
                    "safety.length_margin_m",
                    format!(
                        "{} m on each end leaves no stroke of the {:.4} m available",
                        s.length_margin_m,
                        g.stroke()
                    ),
                );
            } else if s.length_margin_m.is_finite() {
                let z = g.z_neut();
                let lo = s.length_margin_m;
                let hi = g.stroke() - s.length_margin_m;
                if !(lo..=hi).contains(&z) {
                    p.push(
                        "geometry.z_neut_m",
                        format!(
                            "{z} m is outside the usable stroke [{lo}, {hi:.4}] m left by \
                             safety.length_margin_m = {lo} m"
                        ),
                    );
                }
            }
        }
        p.positive("safety.velocity_limit_mps", s.velocity_limit_mps);
        p.positive("safety.accel_limit_mps2", s.accel_limit_mps2);
        p.positive("safety.following_error_m", s.following_error_m);
        p.threshold_ms("safety.following_error_ms", s.following_error_ms);
        p.non_negative("safety.following_lag_s", s.following_lag_s);
        if s.following_lag_s > 1.0 {
            p.push(
                "safety.following_lag_s",
                format!(
                    "{} s is above 1 s (no servo lags that much)",
                    s.following_lag_s
                ),
            );
        }
        p.threshold_ms("safety.stall_fault_ms", s.stall_fault_ms);
        p.positive("safety.engage_s", s.engage_s);
        p.positive("safety.park_s", s.park_s);
    }

    fn check_control(&self, p: &mut Problems) {
        let c = &self.control;
        if !c.bind.ip().is_loopback() && c.token.is_empty() {
            p.push(
                "control.token",
                format!(
                    "must be set (non-empty) because control.bind = {} is not a loopback address",
                    c.bind
                ),
            );
        }
        if c.token
            .chars()
            .any(|ch| ch.is_whitespace() || ch.is_control())
        {
            p.push(
                "control.token",
                "must not contain whitespace or control characters",
            );
        }
        if c.max_connections == 0 {
            p.push("control.max_connections", "0 would refuse every client");
        }
        if !(256..=16 << 20).contains(&c.max_line_bytes) {
            p.push(
                "control.max_line_bytes",
                format!("{} is outside 256..=16777216", c.max_line_bytes),
            );
        }
        if c.idle_timeout_s == 0 {
            p.push("control.idle_timeout_s", "must be at least 1 s");
        }
        if !(1..=60).contains(&c.auth_timeout_s) {
            p.push(
                "control.auth_timeout_s",
                format!(
                    "{} s is outside 1..=60 (a connection that has not authenticated holds a slot that long)",
                    c.auth_timeout_s
                ),
            );
        }
    }

    fn check_metrics(&self, p: &mut Problems) {
        let m = &self.metrics;
        if m.enabled && !m.bind.ip().is_loopback() && self.control.token.is_empty() {
            p.push(
                "control.token",
                format!(
                    "must be set (non-empty) because metrics.bind = {} is not a loopback address",
                    m.bind
                ),
            );
        }
        if m.enabled && m.bind == self.control.bind {
            p.push("metrics.bind", "must differ from control.bind");
        }
    }

    fn check_log(&self, p: &mut Problems) {
        if let Err(e) = tracing_subscriber::EnvFilter::builder().parse(&self.log.filter) {
            p.push(
                "log.filter",
                format!("{:?} is not a tracing filter: {e}", self.log.filter),
            );
        }
    }

    fn check_record(&self, p: &mut Problems) {
        if self.record.keep == 0 {
            p.push(
                "record.keep",
                "0 would delete the recording being written (at least 1)",
            );
        }
        if let Some(path) = self.record.path() {
            if path.is_dir() {
                p.push(
                    "record.path",
                    format!("{} is a directory, not a file", path.display()),
                );
            } else if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
                if !dir.is_dir() {
                    p.push(
                        "record.path",
                        format!("directory {} does not exist", dir.display()),
                    );
                }
            }
        }
    }

    fn check_shutdown(&self, p: &mut Problems) {
        let t = self.shutdown.park_timeout_s;
        p.positive("shutdown.park_timeout_s", t);
        let park = self.safety.park_s;
        if t.is_finite() && park.is_finite() && t > 0.0 && t < park {
            p.push(
                "shutdown.park_timeout_s",
                format!(
                    "{t} s is shorter than safety.park_s = {park} s: the base could not park in time"
                ),
            );
        }
    }
}

/// The washout parameters: finiteness and signs per key here (so that every bad key is
/// named with its full path), then `WashoutParams::validate_for_rate` (filter and tilt-loop
/// stability, step size at `pipeline.rate_hz`) if those pass.
fn check_washout(p: &mut Problems, w: &WashoutParams, rate_hz: u32) {
    let before = p.0.len();
    check_washout_values(p, w);
    if p.0.len() > before {
        return;
    }
    let result = if RATE_HZ_RANGE.contains(&rate_hz) {
        w.validate_for_rate(f64::from(rate_hz))
    } else {
        w.validate()
    };
    if let Err(e) = result {
        p.push("washout", e.to_string());
    }
}

fn check_washout_values(p: &mut Problems, w: &WashoutParams) {
    let v = &w.vertical_high_pass;
    p.non_negative("washout.vertical_high_pass.k_z1", v.k_z1);
    p.positive("washout.vertical_high_pass.k_z2", v.k_z2);
    p.non_negative("washout.vertical_high_pass.xi_z1", v.xi_z1);
    p.positive(
        "washout.vertical_high_pass.omega_n_z1_radps",
        v.omega_n_z1_radps,
    );
    for (name, lp) in [("low_pass_x", &w.low_pass_x), ("low_pass_y", &w.low_pass_y)] {
        p.non_negative(&format!("washout.{name}.k1"), lp.k1);
        p.finite(&format!("washout.{name}.k2"), lp.k2);
        p.non_negative(&format!("washout.{name}.xi"), lp.xi);
        p.positive(&format!("washout.{name}.omega_n_radps"), lp.omega_n_radps);
    }
    for (name, s) in [
        ("shaping_pitch", &w.shaping_pitch),
        ("shaping_roll", &w.shaping_roll),
        ("shaping_yaw", &w.shaping_yaw),
    ] {
        p.non_negative(&format!("washout.{name}.k1"), s.k1);
        p.non_negative(&format!("washout.{name}.k2_s"), s.k2_s);
        p.non_negative(&format!("washout.{name}.k3_per_s"), s.k3_per_s);
    }
    let arrays: [(&str, &[f64; 3], bool); 9] = [
        ("rate_scale", &w.rate_scale, false),
        ("washout_a_per_s", &w.washout_a_per_s, false),
        ("washout_b_per_s2", &w.washout_b_per_s2, false),
        ("brake_accel_limit_mps2", &w.brake_accel_limit_mps2, true),
        ("brake_gain_per_s", &w.brake_gain_per_s, true),
        ("limit_factor", &w.limit_factor, true),
        ("lead_accel_s2", &w.lead_accel_s2, false),
        ("lead_velocity_s", &w.lead_velocity_s, false),
        ("lead_angle_s", &w.lead_angle_s, false),
    ];
    for (name, values, strictly_positive) in arrays {
        for (i, &x) in values.iter().enumerate() {
            let key = format!("washout.{name}[{i}]");
            if strictly_positive {
                p.positive(&key, x);
            } else {
                p.non_negative(&key, x);
            }
        }
    }
    p.positive(
        "washout.brake_velocity_limit_mps",
        w.brake_velocity_limit_mps,
    );
    p.non_negative("washout.brake_band_mps", w.brake_band_mps);
    p.non_negative("washout.rotation_decoupling_s", w.rotation_decoupling_s);
    p.non_negative(
        "washout.brake_boundary_accel_mps2",
        w.brake_boundary_accel_mps2,
    );
    p.positive("washout.trim_tau_mps", w.trim_tau_mps);
    p.positive("washout.trim_tolerance_mps2", w.trim_tolerance_mps2);
    p.positive("washout.rate_derivative_tau_s", w.rate_derivative_tau_s);
}

/// `host[i].xplane_address`: a concrete address (a subscription cannot go to port 0 or to
/// "any"); with `format = "xplane-rref"` also one the listener's socket can send to (the
/// requests leave from `bind`, so the answers come back to it).
fn check_xplane_address(p: &mut Problems, key: &str, h: &HostSection) {
    let (to, bind) = (h.xplane_address, h.bind);
    let name = format!("{key}.xplane_address");
    if to.port() == 0 || to.ip().is_unspecified() {
        p.push(
            name,
            format!("{to} is not an address X-Plane can listen on (port 0 or an unspecified IP)"),
        );
        return;
    }
    if h.format != HostFormat::XplaneRref {
        return;
    }
    if to.is_ipv4() != bind.is_ipv4() {
        p.push(
            name,
            format!("{to} and {key}.bind {bind} are not of the same IP version"),
        );
    } else if bind.ip().is_loopback() && !to.ip().is_loopback() {
        p.push(
            name,
            format!(
                "{to} cannot be reached from the loopback bind {bind}: bind {key}.bind to an \
                 address of the interface that reaches X-Plane (or 0.0.0.0)"
            ),
        );
    }
}

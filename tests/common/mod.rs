//! Shared harness of the end-to-end tests: the real `motiond run` on unique free loopback
//! ports with a temp configuration, the real `motiond sim-base` as the driver, and between
//! the two a recording tap that keeps every actuator command the daemon sent.
//!
//! ```text
//! host sender ──UDP──▶ motiond run ──commands──▶ tap (records) ──▶ sim-base
//!                          ▲                     │   ▲                  │
//!                          └──── feedback ───────┘   └──── feedback ────┘
//! test ──TCP (control socket, newline JSON)──▶ motiond run
//! test ──UDP text (fault SPEC / clear)──▶ sim-base --control
//! ```
//!
//! [`check_commands`] is the check every end-to-end test ends with: every recorded command
//! finite, inside the limiter's length range, and its differenced velocity and acceleration
//! inside the limits.

#![allow(dead_code)] // each test file uses a part of the harness

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{SocketAddr, TcpStream, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU32, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use motiond_core::geometry::{LANGLEY_L_MAX_M, LANGLEY_L_MIN_M};
use motiond_core::{AircraftState, ForceReference};
use motiond_protocol::control::{parse_server_line, ServerMessage, PROTOCOL_VERSION};
use motiond_protocol::driver::{decode_command, decode_feedback, encode_feedback};
use motiond_protocol::native::{encode, HostPacket};
use nalgebra::Vector3;
use serde_json::Value;

/// The binary under test.
pub const BIN: &str = env!("CARGO_BIN_EXE_motiond");

/// A UDP port on the loopback that was free a moment ago.
pub fn free_udp() -> u16 {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .map(|a| a.port())
        .expect("no free UDP port")
}

/// A TCP port on the loopback that was free a moment ago.
pub fn free_tcp() -> u16 {
    std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .map(|a| a.port())
        .expect("no free TCP port")
}

/// A fresh temp directory for one test.
pub fn temp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("motiond-faults-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).expect("temp dir");
    dir
}

/// The limits every command must respect (the configuration's safety section).
#[derive(Debug, Clone, Copy)]
pub struct Limits {
    pub rate_hz: f64,
    pub lo_m: f64,
    pub hi_m: f64,
    pub v_max: f64,
    pub a_max: f64,
}

impl Limits {
    /// The Langley base with the default safety settings at `rate_hz`.
    pub fn langley(rate_hz: f64) -> Limits {
        Limits {
            rate_hz,
            lo_m: LANGLEY_L_MIN_M + 0.01,
            hi_m: LANGLEY_L_MAX_M - 0.01,
            v_max: 0.61,
            a_max: 5.88399,
        }
    }
}

/// One command as the driver received it.
#[derive(Debug, Clone, Copy)]
pub struct Recorded {
    pub sequence: u32,
    pub state: u8,
    pub lengths_m: [f64; 6],
    pub at: Instant,
    /// The lengths of the newest feedback packet the driver had sent before this command
    /// reached it (proxy only), m.
    pub measured_m: Option<[f64; 6]>,
}

/// What [`check_commands`] found.
#[derive(Debug, Clone, Copy, Default)]
pub struct CommandCheck {
    pub commands: usize,
    /// Triples of consecutive sequence numbers whose velocity and acceleration were checked.
    pub differenced: usize,
    pub max_velocity_mps: f64,
    pub max_accel_mps2: f64,
}

/// Tolerances of the differencing check: the limiter works on the same grid (`dt = 1/rate`)
/// in f64, so the only slack needed is rounding — 1e-6 relative on the velocity and on the
/// acceleration (a second difference of lengths ≈ 3 m divided by dt² ≈ 4e-6 s² amplifies the
/// 1e-16 relative rounding of the lengths to ≈ 1e-4 m/s², hence the 1e-3 m/s² absolute term).
pub const V_TOL_REL: f64 = 1e-6;
pub const A_TOL_REL: f64 = 1e-6;
pub const A_TOL_ABS: f64 = 1e-3;

/// Every command finite, inside `[lo, hi]`, velocity and acceleration (differenced over
/// consecutive sequence numbers only: a skipped tick or a lost datagram interrupts the
/// differencing) inside the limits. Panics with the first violation.
pub fn check_commands(cmds: &[Recorded], lim: &Limits) -> CommandCheck {
    assert!(!cmds.is_empty(), "the driver received no command");
    let dt = 1.0 / lim.rate_hz;
    let mut out = CommandCheck {
        commands: cmds.len(),
        ..CommandCheck::default()
    };
    for c in cmds {
        for (leg, &x) in c.lengths_m.iter().enumerate() {
            assert!(
                x.is_finite(),
                "non-finite command {x} leg {leg} at seq {}",
                c.sequence
            );
            assert!(
                x >= lim.lo_m - 1e-9 && x <= lim.hi_m + 1e-9,
                "command {x} m leg {leg} outside [{}, {}] at seq {}",
                lim.lo_m,
                lim.hi_m,
                c.sequence
            );
        }
    }
    for w in cmds.windows(2) {
        if w[1].sequence != w[0].sequence.wrapping_add(1) {
            continue;
        }
        for i in 0..6 {
            let v = (w[1].lengths_m[i] - w[0].lengths_m[i]) / dt;
            out.max_velocity_mps = out.max_velocity_mps.max(v.abs());
            assert!(
                v.abs() <= lim.v_max * (1.0 + V_TOL_REL),
                "velocity {v} m/s leg {i} at seq {}",
                w[1].sequence
            );
        }
    }
    for w in cmds.windows(3) {
        let consecutive = w[1].sequence == w[0].sequence.wrapping_add(1)
            && w[2].sequence == w[1].sequence.wrapping_add(1);
        if !consecutive {
            continue;
        }
        for i in 0..6 {
            let v1 = (w[1].lengths_m[i] - w[0].lengths_m[i]) / dt;
            let v2 = (w[2].lengths_m[i] - w[1].lengths_m[i]) / dt;
            let a = (v2 - v1) / dt;
            out.max_accel_mps2 = out.max_accel_mps2.max(a.abs());
            assert!(
                a.abs() <= lim.a_max * (1.0 + A_TOL_REL) + A_TOL_ABS,
                "acceleration {a} m/s² leg {i} at seq {}",
                w[2].sequence
            );
        }
        out.differenced += 1;
    }
    out
}

/// The recording tap between the daemon and the driver: receives every command, records it,
/// forwards it to the simulated base.
pub struct DriverTap {
    stop: Arc<AtomicBool>,
    /// Proxy only: the sequence echo forced into every feedback packet + 1 (0 = as sent).
    echo: Arc<AtomicU64>,
    /// Proxy only: fault bits to set in the next feedback packet only (0 = none).
    fault_once: Arc<AtomicU32>,
    commands: Arc<Mutex<Vec<Recorded>>>,
    undecodable: Arc<AtomicU64>,
    join: Option<JoinHandle<()>>,
    pub port: u16,
}

impl DriverTap {
    /// Listen on `port`, forward to `forward_to` (if any).
    pub fn start(port: u16, forward_to: Option<SocketAddr>) -> DriverTap {
        DriverTap::spawn(port, forward_to, None)
    }

    /// A transparent proxy on `port`: commands recorded and forwarded to the simulated base
    /// at `sim`, its feedback (sent to `port`) forwarded to the daemon's `feedback` port, so
    /// that, as with a real driver, feedback comes from the address commands go to.
    pub fn proxy(port: u16, sim: SocketAddr, feedback: u16) -> DriverTap {
        DriverTap::spawn(port, Some(sim), Some(([127, 0, 0, 1], feedback).into()))
    }

    fn spawn(port: u16, forward_to: Option<SocketAddr>, feedback: Option<SocketAddr>) -> DriverTap {
        let sock = UdpSocket::bind(("127.0.0.1", port)).expect("tap bind");
        sock.set_read_timeout(Some(Duration::from_millis(20)))
            .expect("timeout");
        let stop = Arc::new(AtomicBool::new(false));
        let echo = Arc::new(AtomicU64::new(0));
        let fault_once = Arc::new(AtomicU32::new(0));
        let (e, f1) = (Arc::clone(&echo), Arc::clone(&fault_once));
        let commands = Arc::new(Mutex::new(Vec::with_capacity(32 * 1024)));
        let undecodable = Arc::new(AtomicU64::new(0));
        let (s, c, u) = (
            Arc::clone(&stop),
            Arc::clone(&commands),
            Arc::clone(&undecodable),
        );
        let join = std::thread::spawn(move || {
            let mut buf = [0u8; 2048];
            let mut measured = None;
            while !s.load(Ordering::Relaxed) {
                let Ok((n, from)) = sock.recv_from(&mut buf) else {
                    continue;
                };
                if let (Some(fb), true) = (feedback, Some(from) == forward_to) {
                    if let Ok(p) = decode_feedback(&buf[..n]) {
                        measured = Some(p.lengths_m);
                    }
                    let forced = e.load(Ordering::Relaxed);
                    let bits = f1.swap(0, Ordering::Relaxed);
                    match decode_feedback(&buf[..n]) {
                        Ok(mut p) if forced > 0 || bits != 0 => {
                            if forced > 0 {
                                p.sequence_echo = (forced - 1) as u32;
                            }
                            p.faults |= bits;
                            let _ = sock.send_to(&encode_feedback(&p), fb);
                        }
                        _ => {
                            let _ = sock.send_to(&buf[..n], fb);
                        }
                    }
                    continue;
                }
                let at = Instant::now();
                if let Some(to) = forward_to {
                    let _ = sock.send_to(&buf[..n], to);
                }
                match decode_command(&buf[..n]) {
                    Ok(cmd) => c.lock().unwrap().push(Recorded {
                        sequence: cmd.sequence,
                        state: cmd.state,
                        lengths_m: cmd.lengths_m,
                        at,
                        measured_m: measured,
                    }),
                    Err(_) => {
                        u.fetch_add(1, Ordering::Relaxed);
                    }
                }
            }
        });
        DriverTap {
            stop,
            echo,
            fault_once,
            commands,
            undecodable,
            join: Some(join),
            port,
        }
    }

    /// Proxy only: force the sequence echo of every feedback packet (`None`: as sent).
    pub fn rewrite_echo(&self, echo: Option<u32>) {
        self.echo
            .store(echo.map_or(0, |e| u64::from(e) + 1), Ordering::Relaxed);
    }

    /// Proxy only: set `bits` in the fault word of the next feedback packet only.
    pub fn fault_bits_once(&self, bits: u32) {
        self.fault_once.store(bits, Ordering::Relaxed);
    }

    /// Whether the one-packet fault bits have gone out.
    pub fn fault_bits_sent(&self) -> bool {
        self.fault_once.load(Ordering::Relaxed) == 0
    }

    /// Every command so far.
    pub fn commands(&self) -> Vec<Recorded> {
        self.commands.lock().unwrap().clone()
    }

    /// Commands so far.
    pub fn count(&self) -> usize {
        self.commands.lock().unwrap().len()
    }

    /// Datagrams that were not a valid command.
    pub fn undecodable(&self) -> u64 {
        self.undecodable.load(Ordering::Relaxed)
    }

    /// The newest command.
    pub fn last(&self) -> Option<Recorded> {
        self.commands.lock().unwrap().last().copied()
    }

    /// Whether the newest command has every leg at the park length `lim.lo_m`.
    pub fn at_park(&self, lim: &Limits) -> bool {
        self.last()
            .is_some_and(|c| c.lengths_m.iter().all(|x| (x - lim.lo_m).abs() < 1e-6))
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

impl Drop for DriverTap {
    fn drop(&mut self) {
        self.halt();
    }
}

/// `motiond sim-base` as a child, with its UDP text control socket for fault injection.
pub struct SimBase {
    child: Child,
    control: SocketAddr,
}

impl SimBase {
    /// Listen for commands on `listen`, send feedback to `feedback_to`.
    pub fn start(listen: u16, feedback_to: u16, rate_hz: f64) -> SimBase {
        let control: SocketAddr = ([127, 0, 0, 1], free_udp()).into();
        let child = Command::new(BIN)
            .args(["sim-base", "--listen"])
            .arg(format!("127.0.0.1:{listen}"))
            .arg("--feedback-to")
            .arg(format!("127.0.0.1:{feedback_to}"))
            .arg("--rate")
            .arg(rate_hz.to_string())
            .arg("--control")
            .arg(control.to_string())
            .args(["--no-stdin", "--quiet", "--duration", "600"])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .expect("spawn sim-base");
        let sim = SimBase { child, control };
        // Answers once its control socket is up.
        let t0 = Instant::now();
        while sim.request("status").is_none() {
            assert!(
                t0.elapsed() < Duration::from_secs(10),
                "sim-base did not start"
            );
        }
        sim
    }

    /// One control line; the reply.
    pub fn request(&self, line: &str) -> Option<String> {
        let sock = UdpSocket::bind("127.0.0.1:0").ok()?;
        sock.set_read_timeout(Some(Duration::from_millis(300)))
            .ok()?;
        let mut buf = [0u8; 2048];
        for _ in 0..3 {
            sock.send_to(line.as_bytes(), self.control).ok()?;
            if let Ok(n) = sock.recv(&mut buf) {
                return Some(String::from_utf8_lossy(&buf[..n]).into_owned());
            }
        }
        None
    }

    /// Inject a fault (`drop`, `freeze`, `offset=LEG:M`, `nan=LEG`, …).
    pub fn fault(&self, spec: &str) {
        let r = self.request(&format!("fault {spec}"));
        assert!(
            r.as_deref().is_some_and(|r| r.starts_with("ok")),
            "sim-base refused `fault {spec}`: {r:?}"
        );
    }

    /// Clear every fault.
    pub fn clear(&self) {
        let r = self.request("clear");
        assert!(r.as_deref().is_some_and(|r| r.starts_with("ok")), "{r:?}");
    }
}

impl Drop for SimBase {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

/// Settings of a daemon under test (rendered into its temp configuration file).
#[derive(Debug, Clone)]
pub struct Settings {
    pub rate_hz: u32,
    pub timing: &'static str,
    pub realtime_priority: u32,
    /// `pipeline.cpu` (-1 = no pinning).
    pub cpu: i32,
    pub fade_s: f64,
    pub host_timeout_ms: u32,
    pub feedback_timeout_ms: u32,
    pub engage_s: f64,
    pub park_s: f64,
    pub following_error_ms: u32,
    pub max_connections: u32,
    pub max_line_bytes: u32,
    /// Extra TOML appended (sections not in the template only).
    pub extra: String,
    /// Extra keys of the template's `[control]` section.
    pub control_extra: String,
    /// `control.token` (empty = none); the harness's requests carry it.
    pub token: String,
    /// `safety.stall_fault_ms`: looser than the 100 ms default, so that a busy machine's
    /// stalls do not fault tests that are not about stalls.
    pub stall_fault_ms: u32,
    /// Extra keys of the template's `[safety]` section.
    pub safety_extra: String,
}

impl Default for Settings {
    fn default() -> Settings {
        Settings {
            rate_hz: 500,
            timing: "sleep",
            realtime_priority: 0,
            cpu: -1,
            fade_s: 1.0,
            host_timeout_ms: 250,
            // Generous: this 2-core VM runs several builds at once (load average ≈ 9 seen);
            // the lost-feedback test does not depend on the value.
            feedback_timeout_ms: 1500,
            // The simulated base's servo (5 Hz, ζ 0.7, 1/32 s delay) lags ≈ 0.08 s: a rise
            // or return of ≈ 0.6 m in 2 s (peak ≈ 0.56 m/s) exceeds the 5 cm following-error
            // threshold; 3 s (≈ 0.38 m/s, ≈ 3 cm) stays inside it.
            engage_s: 3.0,
            park_s: 3.0,
            // Generous for the same reason; the following-error tests hold their offset
            // for seconds.
            following_error_ms: 1000,
            max_connections: 16,
            max_line_bytes: 65536,
            extra: String::new(),
            control_extra: String::new(),
            token: String::new(),
            stall_fault_ms: 2000,
            safety_extra: String::new(),
        }
    }
}

impl Settings {
    /// These settings with `keys` (TOML lines) added to the `[safety]` section.
    pub fn with_safety(mut self, keys: &str) -> Settings {
        self.safety_extra = keys.to_string();
        self
    }
}

/// The ports of one daemon under test.
#[derive(Debug, Clone, Copy)]
pub struct Ports {
    pub host: u16,
    pub command: u16,
    pub feedback: u16,
    pub control: u16,
}

impl Ports {
    pub fn fresh() -> Ports {
        Ports {
            host: free_udp(),
            command: free_udp(),
            feedback: free_udp(),
            control: free_tcp(),
        }
    }

    /// The daemon's administrative Unix socket (unique by the control port).
    pub fn socket_path(&self) -> PathBuf {
        std::env::temp_dir().join(format!("motiond-ctl-{}.sock", self.control))
    }
}

/// The configuration file text of `s` on `p`.
pub fn config_text(s: &Settings, p: &Ports) -> String {
    format!(
        r#"
[pipeline]
rate_hz = {rate}
timing = "{timing}"
realtime_priority = {prio}
cpu = {cpu}

[[host]]
bind = "127.0.0.1:{host}"
format = "native"

[host_watchdog]
timeout_ms = {hto}
fade_s = {fade:?}

[driver]
command_to = "127.0.0.1:{cmd}"
feedback_bind = "127.0.0.1:{fb}"
feedback_timeout_ms = {fbto}

[safety]
engage_s = {engage:?}
park_s = {park:?}
following_error_ms = {fem}
stall_fault_ms = {stall}
{safety_extra}

[control]
bind = "127.0.0.1:{control}"
max_connections = {maxc}
max_line_bytes = {maxl}
socket = {socket:?}
token = {token:?}
{control_extra}

[shutdown]
park_timeout_s = 10.0
{extra}
"#,
        rate = s.rate_hz,
        timing = s.timing,
        prio = s.realtime_priority,
        cpu = s.cpu,
        stall = s.stall_fault_ms,
        host = p.host,
        hto = s.host_timeout_ms,
        fade = s.fade_s,
        cmd = p.command,
        fb = p.feedback,
        fbto = s.feedback_timeout_ms,
        engage = s.engage_s,
        park = s.park_s,
        fem = s.following_error_ms,
        control = p.control,
        maxc = s.max_connections,
        maxl = s.max_line_bytes,
        socket = p.socket_path().display().to_string(),
        control_extra = s.control_extra,
        safety_extra = s.safety_extra,
        token = s.token,
        extra = s.extra,
    )
}

/// A daemon under test with its tap and simulated base.
pub struct Daemon {
    child: Option<Child>,
    config: PathBuf,
    pub ports: Ports,
    pub limits: Limits,
    pub tap: DriverTap,
    pub sim: SimBase,
    dir: PathBuf,
    token: String,
}

impl Daemon {
    /// Start sim-base, the tap and `motiond run`; wait until it is parked with feedback.
    pub fn start(name: &str, settings: &Settings) -> Daemon {
        let dir = temp_dir(name);
        let ports = Ports::fresh();
        let sim_listen = free_udp();
        // sim-base answers the tap, which forwards its feedback from `driver.command_to`.
        let sim = SimBase::start(sim_listen, ports.command, 500.0);
        let tap = DriverTap::proxy(
            ports.command,
            ([127, 0, 0, 1], sim_listen).into(),
            ports.feedback,
        );
        let path = dir.join("motiond.toml");
        std::fs::write(&path, config_text(settings, &ports)).expect("write config");
        let child = spawn_run(&path, &dir);
        let d = Daemon {
            child: Some(child),
            config: path,
            ports,
            limits: Limits::langley(f64::from(settings.rate_hz)),
            tap,
            sim,
            dir,
            token: settings.token.clone(),
        };
        d.wait_for(Duration::from_secs(20), "parked with feedback", |s| {
            s["state"] == "parked" && s["lengths_meas"].is_array()
        });
        d
    }

    /// SIGKILL: a crash (no park, no safe stop); waits for the exit.
    pub fn kill(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }

    /// A new `motiond run` on the same configuration, ports, tap and simulated base, as
    /// systemd's `Restart=on-failure` starts one after a crash (its log is appended to the
    /// first one's); returns once its control socket answers.
    pub fn respawn(&mut self) {
        assert!(self.child.is_none(), "the daemon is still running");
        self.child = Some(spawn_run(&self.config, &self.dir));
        let t0 = Instant::now();
        while self.status().is_none() {
            assert!(
                t0.elapsed() < Duration::from_secs(20),
                "the new daemon does not answer\n{}",
                self.log()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// Stop the daemon (SIGSTOP) for `d`, then let it go on (SIGCONT).
    pub fn stall(&self, d: Duration) {
        // SAFETY: signals to our own child, by its pid.
        unsafe { libc::kill(self.pid() as i32, libc::SIGSTOP) };
        std::thread::sleep(d);
        unsafe { libc::kill(self.pid() as i32, libc::SIGCONT) };
    }

    /// The daemon's process id.
    pub fn pid(&self) -> u32 {
        self.child.as_ref().map_or(0, Child::id)
    }

    /// Its log so far.
    pub fn log(&self) -> String {
        std::fs::read_to_string(self.dir.join("daemon.log")).unwrap_or_default()
    }

    /// Resident set size, kB (`VmRSS` of /proc/PID/status).
    pub fn rss_kb(&self) -> u64 {
        rss_kb(self.pid()).unwrap_or(0)
    }

    /// One request (`cmd` plus extra fields) on a fresh connection: the result or the error.
    pub fn call_with(&self, cmd: &str, extra: Value) -> Result<Value, Value> {
        let mut req = serde_json::json!({"v": PROTOCOL_VERSION, "id": 7, "cmd": cmd});
        if !self.token.is_empty() {
            req["token"] = Value::from(self.token.clone());
        }
        if let (Value::Object(r), Value::Object(e)) = (&mut req, extra) {
            r.extend(e);
        }
        let mut s = TcpStream::connect(("127.0.0.1", self.ports.control))
            .map_err(|e| Value::from(e.to_string()))?;
        s.set_read_timeout(Some(Duration::from_secs(5))).ok();
        s.write_all(format!("{req}\n").as_bytes())
            .map_err(|e| Value::from(e.to_string()))?;
        let mut line = Vec::new();
        BufReader::new(&s)
            .read_until(b'\n', &mut line)
            .map_err(|e| Value::from(e.to_string()))?;
        reply(&line)
    }

    /// One request without arguments.
    pub fn call(&self, cmd: &str) -> Result<Value, Value> {
        self.call_with(cmd, Value::Null)
    }

    /// The status, if the daemon answers.
    pub fn status(&self) -> Option<Value> {
        self.call("status").ok()
    }

    /// The status, retried for up to 20 s (a loaded 2-core machine can make one call time
    /// out; the daemon answering at all is what the tests assert, not how fast).
    pub fn status_retry(&self) -> Value {
        let t0 = Instant::now();
        loop {
            match self.call("status") {
                Ok(s) => return s,
                Err(e) if t0.elapsed() > Duration::from_secs(20) => {
                    panic!("status did not answer for 20 s: {e}\nlog:\n{}", self.log())
                }
                Err(_) => std::thread::sleep(Duration::from_millis(50)),
            }
        }
    }

    /// `reset-fault`, retried for up to `timeout`: it is refused while any check fails at
    /// that tick (an overrun on a busy machine is "the cause still present"), and until the
    /// driver's feedback has seeded the engine again after a loss.
    pub fn reset_fault(&self, timeout: Duration) {
        let t0 = Instant::now();
        while let Err(e) = self.call("reset-fault") {
            assert!(
                t0.elapsed() < timeout,
                "reset-fault refused: {e}\n{}",
                self.log()
            );
            std::thread::sleep(Duration::from_millis(100));
        }
    }

    /// Poll the status until `f` holds; panics after `timeout` with the last status and log.
    pub fn wait_for(&self, timeout: Duration, what: &str, f: impl Fn(&Value) -> bool) -> Value {
        let t0 = Instant::now();
        let mut last = None;
        while t0.elapsed() < timeout {
            if let Some(s) = self.status() {
                if f(&s) {
                    return s;
                }
                last = Some(s);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        panic!(
            "timed out waiting for {what}; last status {last:#?}\nlog:\n{}",
            self.log()
        );
    }

    /// Engage and wait for `engaged`.
    pub fn engage(&self) {
        self.call("engage").expect("engage refused");
        self.wait_for(Duration::from_secs(15), "engaged", |s| {
            s["state"] == "engaged"
        });
    }

    /// Wait until the newest command is on the park lengths.
    pub fn wait_parked_commands(&self, timeout: Duration) {
        let t0 = Instant::now();
        while !self.tap.at_park(&self.limits) {
            assert!(
                t0.elapsed() < timeout,
                "commands not at park after {timeout:?}; last {:?}",
                self.tap.last()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// SIGTERM; the exit code (panics if it does not exit within 15 s).
    pub fn terminate(&mut self) -> i32 {
        let Some(mut child) = self.child.take() else {
            return -1;
        };
        // SAFETY: a signal to our own child, by its pid.
        unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
        let t0 = Instant::now();
        loop {
            if let Some(st) = child.try_wait().expect("wait") {
                // Let the tap take the last datagrams in.
                std::thread::sleep(Duration::from_millis(50));
                return st.code().unwrap_or(-1);
            }
            if t0.elapsed() > Duration::from_secs(15) {
                let _ = child.kill();
                let _ = child.wait();
                panic!("no exit within 15 s of SIGTERM\n{}", self.log());
            }
            std::thread::sleep(Duration::from_millis(10));
        }
    }

    /// SIGTERM, expect exit 0, check every command; the check's figures.
    pub fn finish(mut self) -> CommandCheck {
        let code = self.terminate();
        assert_eq!(code, 0, "exit status after SIGTERM\n{}", self.log());
        assert_eq!(self.tap.undecodable(), 0, "undecodable commands");
        let check = check_commands(&self.tap.commands(), &self.limits);
        assert!(
            check.differenced > check.commands / 2,
            "too few consecutive commands: {check:?}"
        );
        let _ = std::fs::remove_dir_all(&self.dir);
        check
    }
}

/// `motiond run --config PATH`, its log appended to `dir/daemon.log`.
fn spawn_run(path: &Path, dir: &Path) -> Child {
    let log = std::fs::OpenOptions::new()
        .create(true)
        .append(true)
        .open(dir.join("daemon.log"))
        .expect("log file");
    Command::new(BIN)
        .args(["run", "--config"])
        .arg(path)
        .env("RUST_LOG", "info")
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(log)
        .spawn()
        .expect("spawn motiond run")
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Read until EOF (or an error: a reset); `true` if the server closed `s` within `timeout`.
pub fn closed_within(s: &mut TcpStream, timeout: Duration) -> bool {
    s.set_read_timeout(Some(Duration::from_millis(100)))
        .unwrap();
    let t0 = Instant::now();
    let mut buf = vec![0u8; 1 << 16];
    while t0.elapsed() < timeout {
        match s.read(&mut buf) {
            Ok(0) => return true,
            Ok(_) => {}
            Err(e)
                if matches!(
                    e.kind(),
                    std::io::ErrorKind::WouldBlock | std::io::ErrorKind::TimedOut
                ) => {}
            Err(_) => return true,
        }
    }
    false
}

/// The result of a control reply line.
pub fn reply(line: &[u8]) -> Result<Value, Value> {
    match parse_server_line(line) {
        Ok(ServerMessage::Response(r)) if r.ok => Ok(r.result.unwrap_or(Value::Null)),
        Ok(ServerMessage::Response(r)) => Err(serde_json::to_value(r.error).unwrap_or_default()),
        other => Err(Value::from(format!(
            "unexpected reply {other:?} to {:?}",
            String::from_utf8_lossy(line)
        ))),
    }
}

/// `VmRSS` of a process, kB.
pub fn rss_kb(pid: u32) -> Option<u64> {
    let text = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    text.lines()
        .find_map(|l| l.strip_prefix("VmRSS:"))
        .and_then(|v| v.split_whitespace().next()?.parse().ok())
}

/// Receive-buffer drops of the UDP socket bound to `port` on the loopback (/proc/net/udp).
pub fn udp_drops(port: u16) -> Option<u64> {
    let text = std::fs::read_to_string("/proc/net/udp").ok()?;
    let want = format!("0100007F:{port:04X}");
    text.lines()
        .find(|l| l.split_whitespace().nth(1) == Some(want.as_str()))
        .and_then(|l| l.split_whitespace().last()?.parse().ok())
}

/// The bundled flight CSV (the JSBSim 737 doublets at 60 Hz).
pub fn flight_csv() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/jsbsim-737-doublets.csv")
}

/// `DIR/NAME`: the header and `rows` samples of the bundled flight from data row
/// `first_row` (a short flight for the offline commands).
pub fn flight_slice(dir: &Path, name: &str, first_row: usize, rows: usize) -> PathBuf {
    let text = std::fs::read_to_string(flight_csv()).expect("flight CSV");
    let header = text.lines().take(1);
    let body = text.lines().skip(1 + first_row).take(rows);
    let lines: Vec<&str> = header.chain(body).collect();
    let path = dir.join(name);
    std::fs::write(&path, lines.join("\n") + "\n").expect("write the slice");
    path
}

/// The recorded flight, as host states (pilot-station forces).
pub fn flight() -> Vec<AircraftState> {
    let text = std::fs::read_to_string(flight_csv()).expect("flight CSV");
    text.lines()
        .skip(1)
        .filter_map(|l| {
            let v: Vec<f64> = l
                .split(',')
                .enumerate()
                .filter(|(i, _)| *i != 1)
                .map(|(_, x)| x.parse().ok())
                .collect::<Option<_>>()?;
            (v.len() == 13).then(|| AircraftState {
                specific_force_mps2: Vector3::new(v[1], v[2], v[3]),
                rates_radps: Vector3::new(v[4], v[5], v[6]),
                rate_derivs_radps2: Some(Vector3::new(v[7], v[8], v[9])),
                attitude_rad: Some(Vector3::new(v[10], v[11], v[12])),
                force_reference: ForceReference::PilotStation,
            })
        })
        .collect()
}

/// One native packet of `state` with sequence `seq`.
pub fn packet(seq: u32, state: &AircraftState) -> [u8; motiond_protocol::native::SIZE] {
    encode(&HostPacket::from_state(
        seq,
        f64::from(seq) / 120.0,
        state,
        false,
    ))
}

/// A host simulation streaming the recorded flight (looping) at a fixed rate from a thread.
pub struct HostSender {
    stop: Arc<AtomicBool>,
    next_seq: Arc<AtomicU32>,
    sent: Arc<AtomicU64>,
    join: Option<JoinHandle<()>>,
}

impl HostSender {
    /// Stream to `port` at `hz`, sequence numbers from `seq0`, flight rows from `row0`.
    pub fn start(port: u16, hz: f64, seq0: u32, row0: usize) -> HostSender {
        let states = flight();
        let stop = Arc::new(AtomicBool::new(false));
        let next_seq = Arc::new(AtomicU32::new(seq0));
        let sent = Arc::new(AtomicU64::new(0));
        let (s, n, c) = (Arc::clone(&stop), Arc::clone(&next_seq), Arc::clone(&sent));
        let join = std::thread::spawn(move || {
            let sock = UdpSocket::bind("127.0.0.1:0").expect("bind");
            let t0 = Instant::now();
            let mut k = 0u64;
            while !s.load(Ordering::Relaxed) {
                let due = t0 + Duration::from_secs_f64(k as f64 / hz);
                if let Some(w) = due.checked_duration_since(Instant::now()) {
                    std::thread::sleep(w);
                }
                let seq = n.fetch_add(1, Ordering::Relaxed);
                let st = &states[(row0 + k as usize) % states.len()];
                if sock.send_to(&packet(seq, st), ("127.0.0.1", port)).is_ok() {
                    c.fetch_add(1, Ordering::Relaxed);
                }
                k += 1;
            }
        });
        HostSender {
            stop,
            next_seq,
            sent,
            join: Some(join),
        }
    }

    /// Stop; the number of packets sent.
    pub fn stop(mut self) -> u64 {
        self.halt();
        self.sent.load(Ordering::Relaxed)
    }

    /// The next sequence number it would have used.
    pub fn next_seq(&self) -> u32 {
        self.next_seq.load(Ordering::Relaxed)
    }

    fn halt(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

impl Drop for HostSender {
    fn drop(&mut self) {
        self.halt();
    }
}

/// Send `states` once as native packets at `hz`, sequence numbers from `seq0`.
pub fn fly(port: u16, states: &[AircraftState], hz: f64, seq0: u32) {
    let sock = UdpSocket::bind("127.0.0.1:0").expect("bind");
    let t0 = Instant::now();
    for (k, s) in states.iter().enumerate() {
        let due = t0 + Duration::from_secs_f64(k as f64 / hz);
        if let Some(w) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(w);
        }
        sock.send_to(&packet(seq0 + k as u32, s), ("127.0.0.1", port))
            .expect("send");
    }
}

//! End-to-end tests of `motiond run`: the real binary on loopback, unique free ports, a temp
//! configuration with short engage/park times, a stub driver inside the test (a UDP socket
//! that echoes the commanded lengths back as feedback, and reports its lengths every 2 ms
//! when no command comes, with fault injection), host packets
//! sent with the protocol crate's native encoder, the control socket spoken with the
//! protocol crate's messages.
//!
//! Every test checks every command the stub received: finite, inside the length range, and
//! its differenced velocity and acceleration inside the limits (consecutive sequence numbers
//! only: a lost datagram or a skipped tick interrupts the differencing).

use std::io::{BufRead, BufReader, Write};
use std::net::{SocketAddr, TcpStream, UdpSocket};
use std::path::PathBuf;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU8, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use motiond_core::geometry::{LANGLEY_L_MAX_M, LANGLEY_L_MIN_M};
use motiond_core::AircraftState;
use motiond_protocol::control::{self, to_line, Request};
use motiond_protocol::driver::{decode_command, encode_feedback, FeedbackPacket};
use motiond_protocol::native::{encode, HostPacket};
use serde_json::Value;

mod common;

use common::{free_tcp, free_udp};

const RATE_HZ: f64 = 500.0;
const MARGIN_M: f64 = 0.01;
const V_MAX: f64 = 0.61;
const A_MAX: f64 = 5.88399;

/// What the stub driver does with its feedback.
#[derive(Clone, Copy, PartialEq, Eq, Debug)]
#[repr(u8)]
enum Mode {
    Echo = 0,
    Silent = 1,
    OffsetLeg3 = 2,
    NaN = 3,
    OutOfRange = 4,
    Estop = 5,
}

/// One received command: sequence, state code, lengths.
type Received = (u32, u8, [f64; 6]);

/// The stub driver: records every command, answers with feedback per [`Mode`].
struct Stub {
    mode: Arc<AtomicU8>,
    stop: Arc<AtomicBool>,
    commands: Arc<Mutex<Vec<Received>>>,
    join: Option<JoinHandle<()>>,
}

impl Stub {
    fn start(listen: u16, feedback_to: u16) -> Stub {
        let sock = UdpSocket::bind(("127.0.0.1", listen)).unwrap();
        sock.set_read_timeout(Some(Duration::from_millis(2)))
            .unwrap();
        let to: SocketAddr = ([127, 0, 0, 1], feedback_to).into();
        let mode = Arc::new(AtomicU8::new(Mode::Echo as u8));
        let stop = Arc::new(AtomicBool::new(false));
        let commands = Arc::new(Mutex::new(Vec::new()));
        let (m, s, c) = (Arc::clone(&mode), Arc::clone(&stop), Arc::clone(&commands));
        let join = std::thread::spawn(move || {
            let mut buf = [0u8; 1024];
            // Where the stub's legs are: at the daemon's park lengths until commanded. Like a
            // real driver it reports them also when no command comes (every 2 ms): the
            // daemon sends nothing before its first feedback (issue 14 item 1).
            let mut at = [LANGLEY_L_MIN_M + MARGIN_M; 6];
            let mut echo = 0u32;
            while !s.load(Ordering::Relaxed) {
                if let Ok((n, _)) = sock.recv_from(&mut buf) {
                    let cmd = decode_command(&buf[..n]).expect("the daemon sent a bad command");
                    c.lock()
                        .unwrap()
                        .push((cmd.sequence, cmd.state, cmd.lengths_m));
                    at = cmd.lengths_m;
                    echo = cmd.sequence;
                }
                let cmd = motiond_protocol::driver::CommandPacket {
                    sequence: echo,
                    timestamp_us: 0,
                    state: 0,
                    lengths_m: at,
                    velocities_mps: [0.0; 6],
                };
                let mut lengths = cmd.lengths_m;
                match m.load(Ordering::Relaxed) {
                    x if x == Mode::Silent as u8 => continue,
                    x if x == Mode::OffsetLeg3 as u8 => lengths[2] += 0.08,
                    x if x == Mode::NaN as u8 => lengths[4] = f64::NAN,
                    x if x == Mode::OutOfRange as u8 => lengths[1] = LANGLEY_L_MAX_M + 0.1,
                    _ => {}
                }
                let estop = m.load(Ordering::Relaxed) == Mode::Estop as u8;
                let fb = FeedbackPacket {
                    sequence_echo: cmd.sequence,
                    lengths_m: lengths,
                    status: 0,
                    faults: if estop {
                        motiond_protocol::driver::faults::ESTOP
                    } else {
                        0
                    },
                };
                let _ = sock.send_to(&encode_feedback(&fb), to);
            }
        });
        Stub {
            mode,
            stop,
            commands,
            join: Some(join),
        }
    }

    /// A stub that does nothing (placeholder after [`Daemon::terminate`]).
    fn idle() -> Stub {
        Stub {
            mode: Arc::new(AtomicU8::new(0)),
            stop: Arc::new(AtomicBool::new(true)),
            commands: Arc::new(Mutex::new(Vec::new())),
            join: None,
        }
    }

    fn set(&self, mode: Mode) {
        self.mode.store(mode as u8, Ordering::Relaxed);
    }

    fn commands(&self) -> Vec<Received> {
        self.commands.lock().unwrap().clone()
    }

    /// Every command finite, inside the range, velocity and acceleration inside the limits.
    fn check_commands(&self) -> usize {
        let cmds = self.commands();
        assert!(!cmds.is_empty(), "the stub received no command");
        let dt = 1.0 / RATE_HZ;
        let (lo, hi) = (LANGLEY_L_MIN_M + MARGIN_M, LANGLEY_L_MAX_M - MARGIN_M);
        for (seq, _, l) in &cmds {
            for &x in l {
                assert!(x.is_finite(), "non-finite command at {seq}");
                assert!(
                    x >= lo - 1e-9 && x <= hi + 1e-9,
                    "command {x} m outside [{lo}, {hi}] at {seq}"
                );
            }
        }
        let mut checked = 0;
        for w in cmds.windows(3) {
            let consecutive = w[1].0 == w[0].0.wrapping_add(1) && w[2].0 == w[1].0.wrapping_add(1);
            if !consecutive {
                continue;
            }
            for i in 0..6 {
                let v1 = (w[1].2[i] - w[0].2[i]) / dt;
                let v2 = (w[2].2[i] - w[1].2[i]) / dt;
                assert!(v2.abs() <= V_MAX + 1e-6, "velocity {v2} at {}", w[2].0);
                let a = (v2 - v1) / dt;
                assert!(
                    a.abs() <= A_MAX * (1.0 + 1e-6) + 1e-3,
                    "acceleration {a} at {}",
                    w[2].0
                );
            }
            checked += 1;
        }
        assert!(
            checked > cmds.len() / 2,
            "too few consecutive commands: {checked}"
        );
        cmds.len()
    }
}

impl Drop for Stub {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

/// A daemon under test with its stub driver.
struct Daemon {
    child: Option<Child>,
    token: Option<String>,
    control: u16,
    host: u16,
    stub: Stub,
    dir: PathBuf,
}

impl Daemon {
    fn start(name: &str, extra_toml: &str) -> Daemon {
        Daemon::start_with(name, extra_toml, &[], None)
    }

    fn start_with(
        name: &str,
        extra_toml: &str,
        envs: &[(&str, &std::ffi::OsStr)],
        token: Option<&str>,
    ) -> Daemon {
        let dir = std::env::temp_dir().join(format!("motiond-e2e-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (host, cmd, fb, control) = (free_udp(), free_udp(), free_udp(), free_tcp());
        let stub = Stub::start(cmd, fb);
        let token_line = token.map_or(String::new(), |t| format!("token = {t:?}"));
        let config = format!(
            r#"
[pipeline]
rate_hz = {RATE_HZ}

[[host]]
bind = "127.0.0.1:{host}"
format = "native"

[host_watchdog]
timeout_ms = 250
fade_s = 0.5

[driver]
command_to = "127.0.0.1:{cmd}"
feedback_bind = "127.0.0.1:{fb}"
feedback_timeout_ms = 500

[safety]
engage_s = 1.0
park_s = 1.0
# Looser than the 100 ms default: these tests are not about stalls.
stall_fault_ms = 2000

[control]
bind = "127.0.0.1:{control}"
{token_line}

[shutdown]
park_timeout_s = 10.0
{extra_toml}
"#
        );
        let path = dir.join("motiond.toml");
        std::fs::write(&path, config).unwrap();
        let log = std::fs::File::create(dir.join("daemon.log")).unwrap();
        let child = Command::new(env!("CARGO_BIN_EXE_motiond"))
            .args(["run", "--config"])
            .arg(&path)
            .env("RUST_LOG", "info")
            .envs(envs.iter().copied())
            .stdout(Stdio::null())
            .stderr(log)
            .spawn()
            .unwrap();
        let d = Daemon {
            child: Some(child),
            token: token.map(str::to_owned),
            control,
            host,
            stub,
            dir,
        };
        d.wait_for(
            Duration::from_secs(20),
            "the control socket and feedback",
            |s| s["state"] == "parked" && s["lengths_meas"].is_array(),
        );
        d
    }

    fn log(&self) -> String {
        std::fs::read_to_string(self.dir.join("daemon.log")).unwrap_or_default()
    }

    /// One request; the result (or the error object).
    fn call(&self, cmd: &str) -> Result<Value, Value> {
        self.call_as(cmd, self.token.as_deref())
    }

    /// One request with the given token.
    fn call_as(&self, cmd: &str, token: Option<&str>) -> Result<Value, Value> {
        let mut req: Value =
            serde_json::json!({"v": control::PROTOCOL_VERSION, "id": 1, "cmd": cmd});
        if let Some(t) = token {
            req["token"] = Value::from(t);
        }
        let req: Request = serde_json::from_value(req).unwrap();
        let mut s = TcpStream::connect(("127.0.0.1", self.control))
            .map_err(|e| Value::from(e.to_string()))?;
        s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        s.write_all(to_line(&req).as_bytes()).unwrap();
        let mut line = Vec::new();
        BufReader::new(&s)
            .read_until(b'\n', &mut line)
            .map_err(|e| Value::from(e.to_string()))?;
        common::reply(&line)
    }

    fn addr(&self) -> String {
        format!("127.0.0.1:{}", self.control)
    }

    /// `motiond ctl ARGS… --addr A`: exit status and stdout.
    fn ctl(&self, args: &[&str]) -> (i32, String) {
        let out = Command::new(env!("CARGO_BIN_EXE_motiond"))
            .arg("ctl")
            .args(args)
            .args(["--addr", &self.addr()])
            .args(self.token.iter().flat_map(|t| ["--token", t.as_str()]))
            .output()
            .unwrap();
        (
            out.status.code().unwrap_or(-1),
            String::from_utf8_lossy(&out.stdout).into_owned(),
        )
    }

    fn status(&self) -> Option<Value> {
        self.call("status").ok()
    }

    fn wait_for(&self, timeout: Duration, what: &str, f: impl Fn(&Value) -> bool) -> Value {
        let t0 = Instant::now();
        let mut last = None;
        while t0.elapsed() < timeout {
            if let Some(s) = self.status() {
                if f(&s) {
                    return s;
                }
                last = Some(s);
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        panic!(
            "timed out waiting for {what}; last status {last:#?}\nlog:\n{}",
            self.log()
        );
    }

    fn engage(&self) {
        self.call("engage").expect("engage refused");
        self.wait_for(Duration::from_secs(10), "engaged", |s| {
            s["state"] == "engaged"
        });
    }

    fn terminate(self) -> (i32, Stub) {
        self.signal(libc::SIGTERM)
    }

    /// Send `sig`, wait for the exit; the exit status and the stub.
    fn signal(mut self, sig: libc::c_int) -> (i32, Stub) {
        let mut child = self.child.take().unwrap();
        // SAFETY: sending a signal to our own child.
        unsafe { libc::kill(child.id() as i32, sig) };
        let t0 = Instant::now();
        let code = loop {
            if let Some(st) = child.try_wait().unwrap() {
                break st.code().unwrap_or(-1);
            }
            assert!(
                t0.elapsed() < Duration::from_secs(15),
                "no exit after SIGTERM\n{}",
                self.log()
            );
            std::thread::sleep(Duration::from_millis(20));
        };
        let _ = std::fs::remove_dir_all(&self.dir);
        // Keep the stub (and its record of every command) beyond the daemon.
        let stub = std::mem::replace(&mut self.stub, Stub::idle());
        (code, stub)
    }
}

impl Drop for Daemon {
    fn drop(&mut self) {
        if let Some(mut c) = self.child.take() {
            let _ = c.kill();
            let _ = c.wait();
        }
    }
}

/// Rows of the recorded flight as host states (pilot-station forces).
fn flight(rows: std::ops::Range<usize>) -> Vec<AircraftState> {
    common::flight()[rows].to_vec()
}

/// Send `states` as native packets at `hz`, starting at sequence `seq0`.
fn fly(port: u16, states: &[AircraftState], hz: f64, seq0: u32) {
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let t0 = Instant::now();
    for (k, s) in states.iter().enumerate() {
        let due = t0 + Duration::from_secs_f64(k as f64 / hz);
        if let Some(wait) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(wait);
        }
        let p = HostPacket::from_state(seq0 + k as u32, k as f64 / hz, s, false);
        sock.send_to(&encode(&p), ("127.0.0.1", port)).unwrap();
    }
}

fn park_lengths_reached(stub: &Stub) -> bool {
    stub.commands().last().is_some_and(|(_, _, l)| {
        l.iter()
            .all(|x| (x - (LANGLEY_L_MIN_M + MARGIN_M)).abs() < 1e-6)
    })
}

#[test]
fn engage_fly_park_and_sigterm_exits_zero() {
    let d = Daemon::start("flight", "");
    let s = d.status().unwrap();
    for key in [
        "state",
        "fault",
        "host",
        "loop",
        "pose_cmd",
        "pose_meas",
        "lengths_cmd",
        "lengths_meas",
    ] {
        assert!(s.get(key).is_some(), "status lacks {key}: {s:#}");
    }
    assert_eq!(s["loop"]["rate_hz"], RATE_HZ);
    for k in ["p50", "p99", "max"] {
        assert!(s["loop"]["lateness_us"][k].is_number());
    }
    d.engage();
    let states = flight(280..520);
    fly(d.host, &states, 120.0, 1);
    let s = d.wait_for(Duration::from_secs(5), "the flight counted", |s| {
        s["host"]["accepted"].as_u64() == Some(states.len() as u64)
    });
    assert_eq!(s["state"], "engaged");
    assert_eq!(s["fault"], Value::Null);
    assert_eq!(s["host"]["rejected"], 0);
    assert!(s["latency_us"]["p99"].as_f64().unwrap() > 0.0);
    assert!(s["pose_meas"].is_object(), "{s:#}");
    // Replayed duplicates are refused and counted.
    fly(d.host, &states[230..240], 200.0, 231);
    d.wait_for(Duration::from_secs(5), "duplicates counted", |s| {
        s["host"]["rejected"] == 10
    });
    // The elevator doublet moved the cab in pitch; the commanded pose is finite.
    let theta = s["pose_cmd"]["theta"].as_f64().unwrap();
    assert!(theta.is_finite());
    d.call("park").expect("park refused");
    let s = d.wait_for(Duration::from_secs(10), "parked", |s| {
        s["state"] == "parked"
    });
    let reasons: Vec<&str> = s["transitions"]
        .as_array()
        .unwrap()
        .iter()
        .map(|t| t["reason"].as_str().unwrap())
        .collect();
    assert_eq!(
        reasons,
        [
            "driver feedback: the base was found at park",
            "command engage",
            "engage complete",
            "command park",
            "park complete"
        ]
    );
    // "parked" is reported once the commands are at the park lengths and at rest.
    assert!(park_lengths_reached(&d.stub));
    let (code, stub) = d.terminate();
    assert_eq!(code, 0, "exit status after SIGTERM");
    let n = stub.check_commands();
    // ≥ 3 s of commands at 500 Hz.
    assert!(n > 1500, "{n} commands");
}

#[test]
fn sigterm_while_engaged_parks_then_exits_zero() {
    let d = Daemon::start("sigterm", "");
    d.engage();
    fly(d.host, &flight(300..360), 120.0, 1);
    let (code, stub) = d.terminate();
    assert_eq!(code, 0);
    assert!(park_lengths_reached(&stub), "not parked before exit");
    stub.check_commands();
}

/// Inject one fault class while flying; it must latch and park the base under control.
fn fault_case(name: &str, mode: Mode, kind: &str) {
    let d = Daemon::start(name, "");
    d.engage();
    let states = flight(300..420);
    fly(d.host, &states[..60], 120.0, 1);
    d.stub.set(mode);
    fly(d.host, &states[60..], 120.0, 61);
    let s = d.wait_for(Duration::from_secs(10), "the fault", |s| {
        s["state"] == "fault"
    });
    assert_eq!(s["fault"]["kind"], kind, "{s:#}");
    // The fault parks the base; the fault stays latched.
    d.wait_for(Duration::from_secs(10), "park under fault", |_| {
        park_lengths_reached(&d.stub)
    });
    assert_eq!(d.status().unwrap()["state"], "fault");
    assert!(d.call("engage").is_err(), "engage accepted while in fault");
    let e = d.call("reset-fault").unwrap_err();
    assert_eq!(
        e["code"], "not_allowed_in_state",
        "reset with the cause present: {e}"
    );
    d.stub.set(Mode::Echo);
    d.wait_for(Duration::from_secs(5), "clean feedback", |s| {
        s["lengths_meas"].as_array().is_some_and(|m| {
            m.iter()
                .all(|l| l.as_f64().is_some_and(|l| l < LANGLEY_L_MAX_M))
        })
    });
    // The cause has cleared: the reset is accepted (retried over a few ticks of stale
    // feedback still in flight).
    let t0 = Instant::now();
    while let Err(e) = d.call("reset-fault") {
        assert!(
            t0.elapsed() < Duration::from_secs(3),
            "reset-fault refused: {e}"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    d.wait_for(Duration::from_secs(5), "parked after reset", |s| {
        s["state"] == "parked" && s["fault"].is_null()
    });
    let (code, stub) = d.terminate();
    assert_eq!(code, 0);
    stub.check_commands();
}

#[test]
fn lost_feedback_faults_and_parks() {
    fault_case("feedback", Mode::Silent, "feedback_timeout");
}

#[test]
fn a_leg_that_does_not_follow_faults_and_parks() {
    fault_case("following", Mode::OffsetLeg3, "following_error");
}

#[test]
fn nan_in_feedback_faults_and_parks() {
    fault_case("nan", Mode::NaN, "non_finite");
}

#[test]
fn a_measured_length_out_of_range_faults_and_parks() {
    fault_case("range", Mode::OutOfRange, "measured_out_of_range");
}

#[test]
fn a_driver_reporting_a_fault_faults_and_parks() {
    fault_case("estop", Mode::Estop, "driver_fault");
}

#[test]
fn host_loss_fades_to_neutral_and_resumes() {
    let d = Daemon::start("hostloss", "");
    d.engage();
    let states = flight(300..420);
    fly(d.host, &states, 120.0, 1);
    let s = d.wait_for(Duration::from_secs(5), "host lost", |s| {
        s["host"]["lost"] == true
    });
    assert_eq!(s["state"], "engaged");
    // The cue gain reaches zero first; the command (status `pose_cmd` is the pose of the
    // limited command actually sent) then settles on neutral.
    let s = d.wait_for(Duration::from_secs(5), "faded to neutral", |s| {
        s["cue_gain"].as_f64() == Some(0.0)
            && ["x", "y", "z", "psi", "theta", "phi"]
                .iter()
                .all(|k| s["pose_cmd"][k].as_f64().is_some_and(|v| v.abs() < 1e-9))
    });
    for k in ["x", "y", "z", "psi", "theta", "phi"] {
        assert!(
            s["pose_cmd"][k].as_f64().unwrap().abs() < 1e-9,
            "{k}: {s:#}"
        );
    }
    fly(d.host, &states, 120.0, 1000);
    d.wait_for(Duration::from_secs(5), "resumed", |s| {
        s["host"]["lost"] == false && s["cue_gain"].as_f64().unwrap() > 0.0
    });
    let (code, stub) = d.terminate();
    assert_eq!(code, 0);
    stub.check_commands();
}

#[test]
fn engage_without_a_driver_is_refused() {
    let d = Daemon::start("nodriver", "");
    d.stub.set(Mode::Silent);
    std::thread::sleep(Duration::from_millis(700));
    let e = d.call("engage").unwrap_err();
    assert_eq!(e["code"], "not_allowed_in_state", "{e}");
    // Without a driver the park cannot be measured: exit 1 (issue 14 item 12).
    let (code, _) = d.terminate();
    assert_eq!(code, 1);
}

#[test]
fn hold_set_params_resume_watch_and_record_through_ctl() {
    let record =
        std::env::temp_dir().join(format!("motiond-e2e-record-{}.csv", std::process::id()));
    let _ = std::fs::remove_file(&record);
    let d = Daemon::start(
        "ctl",
        &format!("[record]\npath = {:?}\n", record.display().to_string()),
    );
    // `ctl status --json` carries the keys of issue 5.
    let (code, out) = d.ctl(&["status", "--json"]);
    assert_eq!(code, 0);
    let s: Value = serde_json::from_str(&out).unwrap();
    for key in [
        "state",
        "fault",
        "host",
        "loop",
        "pose_cmd",
        "pose_meas",
        "lengths_cmd",
        "lengths_meas",
    ] {
        assert!(s.get(key).is_some(), "ctl status --json lacks {key}");
    }
    for key in ["accepted", "rejected", "last_age_ms"] {
        assert!(s["host"].get(key).is_some(), "host.{key}");
    }
    let (code, _) = d.ctl(&["engage"]);
    assert_eq!(code, 0);
    d.wait_for(Duration::from_secs(10), "engaged", |s| {
        s["state"] == "engaged"
    });
    fly(d.host, &flight(300..360), 120.0, 1);
    // Parameters are refused while engaged, accepted in hold.
    let (code, _) = d.ctl(&["params", "--set", "rate_scale=[0.5,0.5,0.5]"]);
    assert_eq!(code, 1, "set-params accepted while engaged");
    assert_eq!(d.ctl(&["hold"]).0, 0);
    d.wait_for(Duration::from_secs(2), "hold", |s| s["state"] == "hold");
    let (code, out) = d.ctl(&["params", "--json", "--set", "rate_scale=[0.5,0.5,0.5]"]);
    assert_eq!(code, 0, "{out}");
    let (code, out) = d.ctl(&["params", "--json"]);
    assert_eq!(code, 0);
    let p: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(
        p["params"]["rate_scale"],
        serde_json::json!([0.5, 0.5, 0.5])
    );
    let (code, _) = d.ctl(&["params", "--set", "rate_scale=\"fast\""]);
    assert_eq!(code, 1, "a mistyped parameter was accepted");
    assert_eq!(d.ctl(&["resume"]).0, 0);
    d.wait_for(Duration::from_secs(2), "engaged", |s| {
        s["state"] == "engaged"
    });
    // `watch` streams telemetry events.
    let (code, out) = d.ctl(&["watch", "--json", "--count", "3", "--rate", "20"]);
    assert_eq!(code, 0);
    let events: Vec<Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(events.len(), 3);
    assert_eq!(events[2]["seq"], 2);
    assert_eq!(events[0]["status"]["state"], "engaged");
    assert_eq!(d.ctl(&["park"]).0, 0);
    d.wait_for(Duration::from_secs(10), "parked", |s| {
        s["state"] == "parked"
    });
    let (code, stub) = d.terminate();
    assert_eq!(code, 0);
    stub.check_commands();
    // The recording: one row per tick from the first host sample on, in flight columns.
    // (A new file next to `record.path` at every start: see `record_files`.)
    let newest = motiond_config::record_files::newest(&record).expect("a recording");
    let text = std::fs::read_to_string(&newest).unwrap();
    let mut lines = text.lines();
    let header = lines.next().unwrap();
    assert!(
        header.starts_with("t_s,phase,fx_pilot_mps2,fy_pilot_mps2,fz_pilot_mps2,p_rad_s"),
        "{header}"
    );
    let n_cols = header.split(',').count();
    let rows: Vec<&str> = lines.collect();
    // At least the park after the first sample: ≥ 1 s at 500 Hz.
    assert!(rows.len() > 500, "{} rows", rows.len());
    assert!(rows.iter().all(|r| r.split(',').count() == n_cols));
    assert!(rows.iter().any(|r| r.contains(",hold,")));
    // `motiond replay` reads the recording back as a flight.
    let replayed = record.with_extension("replay.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_motiond"))
        .args(["replay", "--input"])
        .arg(&newest)
        .arg("--output")
        .arg(&replayed)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "replay: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let replay_rows = std::fs::read_to_string(&replayed).unwrap().lines().count();
    assert!(replay_rows > 100, "{replay_rows} replay rows");
    let _ = std::fs::remove_file(&newest);
    let _ = std::fs::remove_file(&replayed);
}

#[test]
fn notify_ready_watchdog_and_stopping() {
    use std::os::unix::net::UnixDatagram;
    let path = std::env::temp_dir().join(format!("motiond-e2e-notify-{}.sock", std::process::id()));
    let _ = std::fs::remove_file(&path);
    let sock = UnixDatagram::bind(&path).unwrap();
    sock.set_read_timeout(Some(Duration::from_secs(10)))
        .unwrap();
    let d = Daemon::start_with(
        "notify",
        "",
        &[
            ("NOTIFY_SOCKET", path.as_os_str()),
            ("WATCHDOG_USEC", std::ffi::OsStr::new("200000")),
        ],
        None,
    );
    let mut buf = [0u8; 256];
    let mut recv = || {
        let n = sock.recv(&mut buf).expect("no notification");
        String::from_utf8_lossy(&buf[..n]).into_owned()
    };
    assert_eq!(recv(), "READY=1");
    // WATCHDOG=1 every 100 ms while the pipeline ticks.
    let t0 = Instant::now();
    let mut beats = 0;
    while beats < 3 {
        if recv() == "WATCHDOG=1" {
            beats += 1;
        }
        assert!(t0.elapsed() < Duration::from_secs(5));
    }
    let (code, _) = d.terminate();
    assert_eq!(code, 0);
    let mut rest = Vec::new();
    sock.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    while let Ok(n) = sock.recv(&mut buf) {
        rest.push(String::from_utf8_lossy(&buf[..n]).into_owned());
    }
    assert!(rest.iter().any(|m| m == "STOPPING=1"), "{rest:?}");
    let _ = std::fs::remove_file(&path);
}

#[test]
fn allow_list_and_token_are_enforced() {
    let other = free_udp();
    let d = Daemon::start_with(
        "auth",
        &format!(
            "[[host]]\nbind = \"127.0.0.1:{other}\"\nformat = \"auto\"\nallow = [\"10.1.2.3\"]\n"
        ),
        &[],
        Some("s3cret"),
    );
    // A packet from a source outside the allow-list is refused and counted as such.
    fly(other, &flight(0..5), 200.0, 1);
    // Without the token, or with a wrong one: unauthorized.
    let e = d.call_as("status", None).unwrap_err();
    assert_eq!(e["code"], "unauthorized");
    let e = d.call_as("status", Some("s3cre")).unwrap_err();
    assert_eq!(e["code"], "unauthorized");
    let (code, out) = d.ctl(&["status", "--json"]);
    assert_eq!(code, 0);
    let s: Value = serde_json::from_str(&out).unwrap();
    assert_eq!(s["host"]["rejected_by_kind"]["source"], 5, "{s:#}");
    assert_eq!(s["host"]["accepted"], 0);
}

#[test]
fn a_non_loopback_control_socket_without_token_refuses_to_start() {
    let dir = std::env::temp_dir().join(format!("motiond-e2e-bind-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("motiond.toml");
    std::fs::write(
        &path,
        format!(
            "[[host]]\nbind = \"127.0.0.1:{}\"\n[driver]\ncommand_to = \"127.0.0.1:{}\"\n\
             feedback_bind = \"127.0.0.1:{}\"\n[control]\nbind = \"0.0.0.0:{}\"\n",
            free_udp(),
            free_udp(),
            free_udp(),
            free_tcp()
        ),
    )
    .unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_motiond"))
        .args(["run", "--config"])
        .arg(&path)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("control.token"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn control_socket_bounds_connections_line_length_and_idle_time() {
    use std::io::Read;
    let d = Daemon::start_with(
        "bounds",
        "",
        &[
            (
                "MOTIOND_CONTROL__MAX_CONNECTIONS",
                std::ffi::OsStr::new("3"),
            ),
            (
                "MOTIOND_CONTROL__MAX_LINE_BYTES",
                std::ffi::OsStr::new("1024"),
            ),
            ("MOTIOND_CONTROL__IDLE_TIMEOUT_S", std::ffi::OsStr::new("3")),
        ],
        None,
    );
    let connect = || {
        let s = TcpStream::connect(("127.0.0.1", d.control)).unwrap();
        s.set_read_timeout(Some(Duration::from_secs(10))).unwrap();
        s
    };
    let read_all = |mut s: TcpStream| {
        let mut out = String::new();
        let _ = s.read_to_string(&mut out);
        out
    };
    // Three idle connections fill the slots; a further one is told so and closed. (Under
    // load a slot may still be held for a moment by the status connection of `start`, or
    // an accept may lag: allow one extra connection to be let in first.)
    let mut held: Vec<TcpStream> = (0..3).map(|_| connect()).collect();
    let mut refused = String::new();
    for _ in 0..2 {
        let c = connect();
        c.set_read_timeout(Some(Duration::from_millis(700)))
            .unwrap();
        let mut r = BufReader::new(c.try_clone().unwrap());
        let mut line = String::new();
        let _ = r.read_line(&mut line);
        if line.contains("too many control connections") {
            refused = line;
            break;
        }
        held.push(c);
    }
    assert!(
        refused.contains("too many control connections"),
        "no refusal with {} connections held",
        held.len()
    );
    assert!(
        refused.contains(r#""code":"too_many_connections""#),
        "{refused}"
    );
    drop(held);
    // Slots are free again once the daemon has seen the connections close.
    std::thread::sleep(Duration::from_millis(300));
    assert!(d.status().is_some());
    // An over-long line is answered line_too_long and the connection closed.
    let mut s = connect();
    let long = format!(
        "{{\"v\":1,\"cmd\":\"status\",\"pad\":\"{}\"}}\n",
        "x".repeat(2000)
    );
    s.write_all(long.as_bytes()).unwrap();
    let reply = read_all(s);
    assert!(reply.contains("line_too_long"), "{reply:?}");
    // An idle connection is closed by the daemon.
    let t0 = Instant::now();
    let idle = read_all(connect());
    assert!(idle.is_empty());
    let waited = t0.elapsed();
    assert!(
        waited >= Duration::from_millis(2900) && waited < Duration::from_secs(8),
        "{waited:?}"
    );
    // Garbage is answered, the connection stays usable.
    let mut s = connect();
    s.write_all(b"not json\n{\"v\":1,\"id\":5,\"cmd\":\"status\"}\n")
        .unwrap();
    let mut r = BufReader::new(s);
    let mut line = String::new();
    r.read_line(&mut line).unwrap();
    assert!(line.contains("bad_request"), "{line}");
    line.clear();
    r.read_line(&mut line).unwrap();
    assert!(
        line.contains("\"ok\":true") && line.contains("\"id\":5"),
        "{line}"
    );
    let (code, _) = d.terminate();
    assert_eq!(code, 0);
}

#[test]
fn sigint_with_a_short_park_timeout_makes_a_safe_stop_and_exits_one() {
    let d = Daemon::start_with(
        "safestop",
        "",
        // park_s = 1 s, but 0.64 m at ≤ 0.61 m/s takes more than 1.05 s: the limited park
        // cannot finish within a 1 s timeout.
        &[(
            "MOTIOND_SHUTDOWN__PARK_TIMEOUT_S",
            std::ffi::OsStr::new("1.0"),
        )],
        None,
    );
    d.engage();
    let t0 = Instant::now();
    let (code, stub) = d.signal(libc::SIGINT);
    assert_eq!(code, 1, "a park that did not finish must not exit 0");
    let waited = t0.elapsed();
    assert!(
        waited >= Duration::from_millis(950) && waited < Duration::from_secs(5),
        "{waited:?}"
    );
    // The legs were brought to rest by the limiter (the safe stop).
    let cmds = stub.commands();
    let last: Vec<_> = cmds.iter().rev().take(2).collect();
    for i in 0..6 {
        assert!((last[0].2[i] - last[1].2[i]).abs() < 1e-9, "not at rest");
    }
    stub.check_commands();
}

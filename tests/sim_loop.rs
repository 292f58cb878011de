//! End-to-end tests of the hardware-free loop, with the real binary on loopback:
//! `motiond demo`, `motiond sim-base` (following, fault injection) and `motiond send`.

use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::process::{Child, Command, Output, Stdio};
use std::time::{Duration, Instant};

use motiond_protocol::driver::{self, CommandPacket};
use motiond_protocol::{fgfs, native, xplane};

const BIN: &str = env!("CARGO_BIN_EXE_motiond");
/// The Langley base's shortest actuator (103 in), m: where sim-base starts.
const L_MIN: f64 = 103.0 * 0.0254;
/// Where sim-base rests: the daemon's park length, `l_min` + the default 10 mm margin.
const PARK: f64 = L_MIN + 0.01;

/// Kills the child when the test ends, however it ends.
struct Guard(Child);

impl Drop for Guard {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn tmp_dir(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("motiond-sim-loop-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

/// A receiving socket on a free loopback port.
fn receiver() -> (UdpSocket, SocketAddr) {
    let s = UdpSocket::bind("127.0.0.1:0").unwrap();
    s.set_read_timeout(Some(Duration::from_millis(200)))
        .unwrap();
    let a = s.local_addr().unwrap();
    (s, a)
}

/// A loopback port that was free a moment ago.
fn free_port() -> SocketAddr {
    UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
}

/// Run to completion with a deadline; the child is killed if it overruns.
fn run_with_timeout(cmd: &mut Command, timeout: Duration) -> Output {
    let child = cmd
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let id = child.id();
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let _ = tx.send(child.wait_with_output());
    });
    match rx.recv_timeout(timeout) {
        Ok(out) => out.unwrap(),
        Err(_) => {
            // Kill the overrunning child (ours, by its pid).
            let _ = Command::new("kill").arg("-9").arg(id.to_string()).status();
            panic!("{cmd:?} did not finish within {timeout:?}");
        }
    }
}

fn sim_base(extra: &[&str]) -> (Guard, UdpSocket, SocketAddr) {
    let (fb, fb_addr) = receiver();
    let listen = free_port();
    let child = Command::new(BIN)
        .args([
            "sim-base",
            "--listen",
            &listen.to_string(),
            "--feedback-to",
            &fb_addr.to_string(),
            "--rate",
            "500",
            "--no-stdin",
            "--quiet",
            "--duration",
            "20",
        ])
        .args(extra)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    (Guard(child), fb, listen)
}

/// Feedback datagrams received within `window`.
fn collect(sock: &UdpSocket, window: Duration) -> Vec<Vec<u8>> {
    let mut out = Vec::new();
    let mut buf = [0u8; 256];
    let end = Instant::now() + window;
    while Instant::now() < end {
        if let Ok(n) = sock.recv(&mut buf) {
            out.push(buf[..n].to_vec());
        }
    }
    out
}

/// The first feedback datagram, waiting up to 5 s for the simulator to start.
fn first(sock: &UdpSocket) -> Vec<u8> {
    let mut buf = [0u8; 256];
    let end = Instant::now() + Duration::from_secs(5);
    while Instant::now() < end {
        if let Ok(n) = sock.recv(&mut buf) {
            return buf[..n].to_vec();
        }
    }
    panic!("no feedback within 5 s");
}

fn raw_length(bytes: &[u8], leg: usize) -> f64 {
    let at = 24 + 8 * leg;
    f64::from_le_bytes(bytes[at..at + 8].try_into().unwrap())
}

/// Run `motiond demo` with `args` into a fresh directory; check the common promises: exit 0,
/// no violation, no fault, six fidelity lines, non-empty PNG and SVG plots.
///
/// `--out` is given relative to the working directory, as the README's default
/// `motiond-demo` is: the daemon reads relative paths in its configuration file against the
/// file's directory, so the demo must not hand it a path relative to its own.
fn demo(name: &str, args: &[&str]) -> (PathBuf, String) {
    let out = tmp_dir(name);
    let relative = out.file_name().expect("a directory name");
    let result = run_with_timeout(
        Command::new(BIN)
            .arg("demo")
            .args(args)
            .arg("--out")
            .arg(relative)
            .current_dir(std::env::temp_dir()),
        Duration::from_secs(180),
    );
    let stdout = String::from_utf8_lossy(&result.stdout).into_owned();
    assert!(
        result.status.success(),
        "demo failed: {}\n{stdout}\n{}",
        result.status,
        String::from_utf8_lossy(&result.stderr)
    );
    assert!(stdout.contains("violations: none"), "{stdout}");
    assert!(stdout.contains("faults: none"), "{stdout}");
    assert!(stdout.contains("result: OK"), "{stdout}");
    for ch in ["f_x", "f_y", "f_z", "p ", "q ", "r "] {
        assert!(
            stdout.contains(&format!("\n  {ch}")),
            "no fidelity line for {ch}: {stdout}"
        );
    }
    for name in ["fig5_cues", "fig6_pose", "actuator_lengths"] {
        let png = std::fs::read(out.join(format!("{name}.png"))).unwrap();
        assert!(png.len() > 20_000, "{name}.png is only {} bytes", png.len());
        assert_eq!(&png[1..4], b"PNG");
        let svg = std::fs::read_to_string(out.join(format!("{name}.svg"))).unwrap();
        assert!(svg.contains("t (s)"), "{name}.svg has no axis label");
    }
    (out, stdout)
}

#[test]
fn demo_through_the_daemon_flies_without_fault_or_violation() {
    // Not a test of stalls: a looser bound than the 100 ms default, so that a busy machine's
    // thread stall does not fault the demo (issue 14 item 2).
    let cfg = std::env::temp_dir().join(format!("motiond-demo-stall-{}.toml", std::process::id()));
    std::fs::write(&cfg, "[safety]\nstall_fault_ms = 2000\n").unwrap();
    let cfg_arg = cfg.display().to_string();
    let (out, stdout) = demo(
        "daemon",
        &["--speed", "20", "--quiet", "--config", &cfg_arg],
    );
    let _ = std::fs::remove_file(&cfg);
    assert!(
        stdout.contains("motiond run + motiond sim-base"),
        "{stdout}"
    );
    // The daemon recorded engage, flight and park at 500 Hz (≥ 5 + 3.75 + 5 s).
    // (`record.path` names a new `daemon-record-<UTC time>.csv` per start: issue 14 item 8.)
    let record = motiond_config::record_files::newest(&out.join("daemon-record.csv"))
        .expect("the daemon's recording");
    let rec = std::fs::read_to_string(&record).unwrap();
    assert!(rec.lines().count() > 6_000, "{} rows", rec.lines().count());
    // `motiond plot` reads a daemon recording directly.
    let plots = tmp_dir("plot-daemon");
    let p = run_with_timeout(
        Command::new(BIN)
            .args(["plot", "--input"])
            .arg(&record)
            .arg("--out")
            .arg(&plots),
        Duration::from_secs(60),
    );
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    assert!(
        std::fs::metadata(plots.join("fig6_pose.png"))
            .unwrap()
            .len()
            > 20_000
    );
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&plots);
}

#[test]
fn demo_in_process_flies_without_fault_or_violation() {
    let (out, stdout) = demo(
        "inproc",
        &["--speed", "20", "--quiet", "--mode", "in-process"],
    );
    assert!(stdout.contains("in-process loop"), "{stdout}");
    // The daemon's last line never acts on the bundled flight, the park included (an
    // operator's park blends out of the moving cue: 8 ticks braked at the 0.6 g leg limit
    // when it started from a frozen pose).
    assert!(
        stdout.contains("the command limiter shaped 0 of"),
        "{stdout}"
    );
    // 100 rows/s over ≥ 86 s of simulated time (settle, engage, flight, park, settle).
    let rec = std::fs::read_to_string(out.join("recording.csv")).unwrap();
    assert!(rec.lines().count() > 8_500, "{} rows", rec.lines().count());
    let plots = tmp_dir("plot-inproc");
    let p = run_with_timeout(
        Command::new(BIN)
            .args(["plot", "--input"])
            .arg(out.join("recording.csv"))
            .arg("--out")
            .arg(&plots),
        Duration::from_secs(60),
    );
    assert!(p.status.success(), "{}", String::from_utf8_lossy(&p.stderr));
    assert!(
        std::fs::metadata(plots.join("fig5_cues.png"))
            .unwrap()
            .len()
            > 20_000
    );
    let _ = std::fs::remove_dir_all(&out);
    let _ = std::fs::remove_dir_all(&plots);
}

/// The in-process demo of `flight` (a path under `data/`) at 50× ends with the command
/// limiter at 0: its parks included.
fn demo_in_process_without_the_limiter(name: &str, flight: &str) {
    let flight = format!("{}/../../data/{flight}", env!("CARGO_MANIFEST_DIR"));
    let (out, stdout) = demo(
        name,
        &[
            "--speed",
            "50",
            "--quiet",
            "--mode",
            "in-process",
            "--input",
            &flight,
        ],
    );
    assert!(
        stdout.contains("the command limiter shaped 0 of"),
        "{stdout}"
    );
    let _ = std::fs::remove_dir_all(&out);
}

/// A park while a leg rides its stroke end: at the end of the 737 turns in turbulence (a
/// hold-out flight) leg 2 is at 4.1302 m, still moving out at 0.03 m/s, when the demo parks.
/// The park's coast carried it on past the stroke and the limiter shaped 145 ticks; through
/// the engine's park stage, none.
#[test]
fn demo_in_process_parks_a_leg_off_its_stroke_end_without_the_limiter() {
    demo_in_process_without_the_limiter(
        "inproc-turns",
        "validation/jsbsim-737-turns-turbulence.csv",
    );
}

/// A park from a cab held off neutral: at the end of the 747 turns (a hold-out flight) y is
/// at its braking limit, and a straight line in pose space into the park pose, where every
/// leg is at its lowest command, took a leg below it: the limiter shaped 670 ticks of that
/// park. The engine blends a move's legs between its two ends instead: none.
#[test]
fn demo_in_process_parks_from_off_neutral_without_the_limiter() {
    demo_in_process_without_the_limiter("inproc-747", "validation/jsbsim-747-turns.csv");
}

#[test]
fn sim_base_starts_parked_and_follows_commands() {
    let (_child, fb, listen) = sim_base(&[]);
    let p = driver::decode_feedback(&first(&fb)).unwrap();
    // At the daemon's park length (l_min + the 10 mm margin): its first command is no step.
    for l in p.lengths_m {
        assert!((l - PARK).abs() < 1e-6, "{l}");
    }
    assert_ne!(p.status & driver::status::AT_PARK, 0);
    assert_ne!(p.status & driver::status::SIMULATED, 0);
    let target = L_MIN + 0.05;
    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    let end = Instant::now() + Duration::from_millis(1500);
    let mut seq = 0;
    while Instant::now() < end {
        let c = CommandPacket {
            sequence: seq,
            timestamp_us: 0,
            state: motiond_protocol::MotionState::Engaged.code(),
            lengths_m: [target; 6],
            velocities_mps: [0.0; 6],
        };
        tx.send_to(&driver::encode_command(&c), listen).unwrap();
        seq += 1;
        std::thread::sleep(Duration::from_millis(10));
    }
    // 5 cm at 5 Hz: settled well within 1.5 s.
    let last = collect(&fb, Duration::from_millis(100));
    let p = driver::decode_feedback(last.last().unwrap()).unwrap();
    for l in p.lengths_m {
        assert!((l - target).abs() < 1e-3, "{l} vs {target}");
    }
    assert!(
        p.sequence_echo + 5 >= seq - 1,
        "echo {} of {seq}",
        p.sequence_echo
    );
    // Garbage is not a command.
    tx.send_to(b"not a packet", listen).unwrap();
    let p = driver::decode_feedback(&first(&fb)).unwrap();
    assert!((p.lengths_m[0] - target).abs() < 1e-3);
}

#[test]
fn sim_base_nan_fault_is_visible_in_the_feedback() {
    let (_child, fb, _) = sim_base(&["--fault", "nan=3"]);
    let bytes = first(&fb);
    assert_eq!(bytes.len(), driver::FEEDBACK_SIZE);
    assert!(raw_length(&bytes, 2).is_nan());
    assert!((raw_length(&bytes, 1) - PARK).abs() < 1e-6);
    // The decoder refuses it: the daemon can never take a NaN for a length.
    assert!(driver::decode_feedback(&bytes).is_err());
}

#[test]
fn sim_base_drop_after_stops_feedback_and_offset_moves_one_leg() {
    // Drop from 0.6 s to 1.6 s after start.
    let (_child, fb, _) = sim_base(&[
        "--fault",
        "drop",
        "--fault-after",
        "0.6",
        "--fault-for",
        "1.0",
    ]);
    first(&fb);
    let t0 = Instant::now();
    // Sent before the fault begins …
    let before = collect(&fb, Duration::from_millis(200));
    assert!(
        before.len() > 20,
        "{} packets before the fault",
        before.len()
    );
    std::thread::sleep(Duration::from_millis(900).saturating_sub(t0.elapsed()));
    // … nothing while it lasts (allow packets already queued in the socket) …
    let _ = collect(&fb, Duration::from_millis(50));
    let during = collect(&fb, Duration::from_millis(400));
    assert!(during.is_empty(), "{} packets during drop", during.len());
    // … and again once it is over.
    std::thread::sleep(Duration::from_millis(1900).saturating_sub(t0.elapsed()));
    let after = collect(&fb, Duration::from_millis(200));
    assert!(after.len() > 20, "{} packets after the fault", after.len());

    let (_child, fb, _) = sim_base(&["--fault", "offset=2:0.05", "--fault", "noise=0"]);
    let p = driver::decode_feedback(&first(&fb)).unwrap();
    assert!((p.lengths_m[1] - (PARK + 0.05)).abs() < 1e-9);
    assert!((p.lengths_m[0] - PARK).abs() < 1e-9);
}

#[test]
fn sim_base_faults_switch_at_run_time_over_the_control_socket() {
    let control = free_port();
    let (_child, fb, _) = sim_base(&["--control", &control.to_string()]);
    first(&fb);
    let ctl = UdpSocket::bind("127.0.0.1:0").unwrap();
    ctl.set_read_timeout(Some(Duration::from_secs(2))).unwrap();
    let ask = |line: &str| -> String {
        ctl.send_to(line.as_bytes(), control).unwrap();
        let mut buf = [0u8; 512];
        let n = ctl.recv(&mut buf).unwrap();
        String::from_utf8_lossy(&buf[..n]).into_owned()
    };
    assert!(ask("fault freeze").starts_with("ok"));
    assert!(ask("fault status=0x4").starts_with("ok"));
    let p =
        driver::decode_feedback(&collect(&fb, Duration::from_millis(100)).pop().unwrap()).unwrap();
    assert_eq!(p.faults, driver::faults::AMPLIFIER);
    assert!(ask("fault melt").starts_with("error"));
    assert!(ask("clear").starts_with("ok"));
    let _ = collect(&fb, Duration::from_millis(50));
    let p = driver::decode_feedback(&first(&fb)).unwrap();
    assert_eq!(p.faults, 0);
}

/// Run `motiond send` with `args` and collect what arrives.
fn send(format: &str, extra: &[&str]) -> Vec<Vec<u8>> {
    let (rx, addr) = receiver();
    let child = Command::new(BIN)
        .args([
            "send",
            "--to",
            &addr.to_string(),
            "--format",
            format,
            "--quiet",
        ])
        .args(extra)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let guard = Guard(child);
    let mut got = Vec::new();
    let mut buf = [0u8; 2048];
    let end = Instant::now() + Duration::from_secs(20);
    let mut idle = 0;
    while Instant::now() < end && idle < 5 {
        match rx.recv(&mut buf) {
            Ok(n) => {
                got.push(buf[..n].to_vec());
                idle = 0;
            }
            Err(_) => idle += 1,
        }
    }
    drop(guard);
    got
}

#[test]
fn send_native_streams_the_flight_values_in_order() {
    let got = send("native", &["--speed", "100"]);
    // 4501 samples; loopback UDP may drop a few under load, not many.
    assert!(got.len() > 4_000, "{} packets", got.len());
    let first = native::decode(&got[0]).unwrap();
    assert_eq!(first.sequence, 0);
    // Row 1 of data/jsbsim-737-doublets.csv.
    assert!((first.host_time_s - 0.0083).abs() < 1e-12);
    assert!((first.specific_force_mps2[2] + 9.788368).abs() < 1e-12);
    assert!((first.specific_force_mps2[0] - 0.3888132).abs() < 1e-12);
    assert_eq!(
        first.force_reference,
        motiond_core::ForceReference::PilotStation
    );
    let att = first.attitude_rad.unwrap();
    assert!((att[1] - 0.03971).abs() < 1e-12);
    let seqs: Vec<u32> = got
        .iter()
        .map(|b| native::decode(b).unwrap().sequence)
        .collect();
    assert!(seqs.windows(2).all(|w| w[1] > w[0]));
    let last = native::decode(got.last().unwrap()).unwrap();
    assert!(
        last.host_time_s > 74.0,
        "last sample at {} s",
        last.host_time_s
    );
}

#[test]
fn send_loop_keeps_sequence_and_host_time_rising_across_laps() {
    let got = send("native", &["--speed", "300", "--loop", "--duration", "0.8"]);
    let packets: Vec<_> = got.iter().map(|b| native::decode(b).unwrap()).collect();
    let last = packets.last().unwrap();
    // ≈ 3 laps of the 75 s flight in 0.8 s at 300×.
    assert!(
        last.host_time_s > 150.0,
        "last host time {} s",
        last.host_time_s
    );
    assert!(packets
        .windows(2)
        .all(|w| w[1].sequence > w[0].sequence && w[1].host_time_s > w[0].host_time_s));
}

#[test]
fn send_fgfs_and_xplane_encode_as_those_simulators_would() {
    let got = send("fgfs", &["--speed", "50", "--duration", "0.5"]);
    assert!(got.len() > 20, "{} fgfs packets", got.len());
    assert_eq!(got[0].len(), fgfs::SIZE_V24);
    let f = fgfs::decode_frame(&got[0]).unwrap();
    // −9.788368 m/s² at the pilot = −32.114 ft/s² (f32 on the wire).
    assert!((f.a_pilot_ftps2[2] + 9.788368 / 0.3048).abs() < 1e-4);
    assert!((f.attitude_rad[1] - 0.03971).abs() < 1e-6);
    assert!((f.attitude_rad[2] - 3.926991).abs() < 1e-5);

    let got = send(
        "xplane",
        &[
            "--rate",
            "100",
            "--duration",
            "0.5",
            "--xplane-version",
            "11",
        ],
    );
    assert!(
        (30..=60).contains(&got.len()),
        "{} xplane packets at 100 Hz for 0.5 s",
        got.len()
    );
    let x = xplane::decode_frame(&got[0]).unwrap();
    // G_normal = −f_z / g.
    assert!((x.g_loads[0] - 9.788368 / 9.80665).abs() < 1e-6);
    let att = x.attitude_deg.unwrap();
    assert!((att[0] - 0.03971f64.to_degrees()).abs() < 1e-4);
}

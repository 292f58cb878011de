//! Issue 14 (an adversarial trial of the release build): every defect fixed gets an
//! end-to-end test here, against the real `motiond run` with the real `motiond sim-base`
//! as its driver (harness in `tests/common/`). Each test names its item of the issue.

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::TcpStream;
use std::path::{Path, PathBuf};
use std::process::Command;
use std::time::{Duration, Instant};

use common::{closed_within, flight, fly, reply, temp_dir, Daemon, Settings, BIN};
use serde_json::Value;

fn u(v: &Value) -> u64 {
    v.as_u64().unwrap_or(0)
}

/// `motiond ctl ACTION --json` over the daemon's administrative Unix socket: exit code,
/// stdout, how long it took.
fn ctl_unix(d: &Daemon, action: &str) -> (i32, String, Duration) {
    let t0 = Instant::now();
    let out = Command::new(BIN)
        .args(["ctl", action, "--json", "--timeout", "5", "--socket"])
        .arg(d.ports.socket_path())
        .output()
        .expect("run motiond ctl");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        t0.elapsed(),
    )
}

fn tcp(d: &Daemon) -> TcpStream {
    let s = TcpStream::connect(("127.0.0.1", d.ports.control)).expect("connect");
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    s.set_write_timeout(Some(Duration::from_secs(5))).unwrap();
    s
}

/// One request line on `s`; the reply.
fn request(s: &mut TcpStream, line: &str) -> Result<Value, Value> {
    s.write_all(format!("{line}\n").as_bytes())
        .map_err(|e| Value::from(e.to_string()))?;
    let mut r = BufReader::new(s.try_clone().unwrap());
    let mut buf = Vec::new();
    r.read_until(b'\n', &mut buf)
        .map_err(|e| Value::from(e.to_string()))?;
    reply(&buf)
}

// ---------------------------------------------------------------------------------------
// Item 8: a restart never overwrites the recording; old recordings are pruned
// ---------------------------------------------------------------------------------------

/// The recordings in `dir`, by name.
fn csv_files(dir: &Path) -> Vec<PathBuf> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .map(|r| r.flatten().map(|e| e.path()).collect())
        .unwrap_or_default();
    v.retain(|p| p.extension().is_some_and(|e| e == "csv"));
    v.sort();
    v
}

#[test]
fn item8_a_restart_never_overwrites_the_recording_and_old_ones_are_pruned() {
    let rec_dir = temp_dir("record-rotation");
    let base = rec_dir.join("flight.csv");
    let settings = Settings {
        extra: format!(
            "[record]\npath = {:?}\nkeep = 2\n",
            base.display().to_string()
        ),
        ..Settings::default()
    };
    let states = flight();
    let mut seen: Vec<(PathBuf, String)> = Vec::new();
    for run in 0..3 {
        let mut d = Daemon::start(&format!("record-run{run}"), &settings);
        fly(d.ports.host, &states[..60], 120.0, 1);
        std::thread::sleep(Duration::from_millis(200));
        assert_eq!(d.terminate(), 0, "exit status\n{}", d.log());
        let log = d.log();
        let files = csv_files(&rec_dir);
        let new: Vec<&PathBuf> = files
            .iter()
            .filter(|f| !seen.iter().any(|(p, _)| p == *f))
            .collect();
        assert_eq!(new.len(), 1, "run {run}: one new recording, got {files:?}");
        let name = new[0].file_name().unwrap().to_string_lossy().into_owned();
        assert!(
            name.starts_with("flight-") && name.ends_with(".csv"),
            "{name}"
        );
        assert!(
            log.contains("recording to a new file") && log.contains(&name),
            "the log names the new recording {name}:\n{log}"
        );
        let text = std::fs::read_to_string(new[0]).unwrap();
        assert!(
            text.lines().count() > 10,
            "run {run}: {} lines",
            text.lines().count()
        );
        seen.push((new[0].clone(), text));
        // Earlier recordings within the retention are untouched, byte for byte.
        let kept = if run < 2 { 0 } else { 1 };
        for (p, t) in &seen[kept..] {
            assert_eq!(&std::fs::read_to_string(p).unwrap(), t, "{p:?} changed");
        }
        assert_eq!(files.len(), (run + 1).min(2), "record.keep = 2: {files:?}");
    }
    assert!(!seen[0].0.exists(), "the oldest recording is pruned");
    let _ = std::fs::remove_dir_all(&rec_dir);
}

// ---------------------------------------------------------------------------------------
// Item 5: no one can lock the control socket
// ---------------------------------------------------------------------------------------

#[test]
fn item5_unauthenticated_connections_are_closed_at_the_deadline_blank_lines_do_not_extend_it() {
    let d = Daemon::start(
        "auth-deadline",
        &Settings {
            control_extra: "auth_timeout_s = 2\n".into(),
            token: "s3cret".into(),
            ..Settings::default()
        },
    );
    let t0 = Instant::now();
    let mut silent = tcp(&d);
    let mut blank = tcp(&d);
    let mut authed = tcp(&d);
    let ok = request(
        &mut authed,
        r#"{"v":1,"id":1,"cmd":"status","token":"s3cret"}"#,
    );
    assert!(ok.is_ok(), "{ok:?}");
    // Blank lines every 200 ms for 6 s: the deadline (2 s) still closes it.
    let keep_alive = std::thread::spawn(move || {
        let t = Instant::now();
        while t.elapsed() < Duration::from_secs(6) {
            if blank.write_all(b"\n").is_err() {
                return Some(t.elapsed());
            }
            std::thread::sleep(Duration::from_millis(200));
            let mut b = [0u8; 64];
            blank.set_nonblocking(true).unwrap();
            let r = blank.read(&mut b);
            blank.set_nonblocking(false).unwrap();
            if matches!(r, Ok(0)) {
                return Some(t.elapsed());
            }
        }
        None
    });
    assert!(
        closed_within(&mut silent, Duration::from_secs(5)),
        "a silent connection still open {:?} after connecting (control.auth_timeout_s = 2)",
        t0.elapsed()
    );
    let silent_closed = t0.elapsed();
    let blank_closed = keep_alive.join().unwrap();
    assert!(
        blank_closed.is_some(),
        "a client sending only blank lines kept its slot for 6 s"
    );
    // The authenticated one is still served (idle_timeout_s = 600 s).
    let again = request(&mut authed, r#"{"v":1,"id":2,"cmd":"status"}"#);
    assert!(again.is_ok(), "authenticated connection: {again:?}");
    assert!(
        silent_closed >= Duration::from_millis(1900),
        "{silent_closed:?}"
    );
    eprintln!(
        "silent connection closed after {silent_closed:?}, blank-line one after {blank_closed:?}"
    );
    assert!(d
        .log()
        .contains("no valid request within control.auth_timeout_s"));
    d.finish();
}

#[test]
fn item5_ctl_park_is_answered_over_the_unix_socket_while_the_tcp_cap_is_held() {
    let d = Daemon::start("tcp-cap", &Settings::default());
    let (code, out, _) = ctl_unix(&d, "engage");
    assert_eq!(code, 0, "ctl engage over the Unix socket: {out}");
    // Wait over the Unix socket: a TCP status call's connection could still hold a slot
    // (the server not yet past its EOF) when the cap is filled, and one client too many
    // would then be refused in place of the 17th.
    let t0 = Instant::now();
    loop {
        let (_, out, _) = ctl_unix(&d, "status");
        let engaged =
            serde_json::from_str::<Value>(out.trim()).is_ok_and(|s| s["state"] == "engaged");
        if engaged {
            break;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(15),
            "not engaged after 15 s: {out}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    // Hold the whole TCP cap (16): 8 silent clients and 8 that send a valid request every
    // 500 ms (those keep their slots: the Unix socket is the path they cannot take).
    let mut silent: Vec<TcpStream> = (0..8).map(|_| tcp(&d)).collect();
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let mut keepers = Vec::new();
    for k in 0..8 {
        let mut s = tcp(&d);
        let stop = std::sync::Arc::clone(&stop);
        keepers.push(std::thread::spawn(move || {
            let mut answered = 0u32;
            while !stop.load(std::sync::atomic::Ordering::Relaxed) {
                let line = format!(r#"{{"v":1,"id":{k},"cmd":"status"}}"#);
                if request(&mut s, &line).is_ok() {
                    answered += 1;
                }
                std::thread::sleep(Duration::from_millis(500));
            }
            answered
        }));
    }
    std::thread::sleep(Duration::from_millis(300));
    // The 17th TCP client is turned away.
    let mut extra = tcp(&d);
    let mut line = Vec::new();
    BufReader::new(&mut extra)
        .read_until(b'\n', &mut line)
        .unwrap();
    let refused = reply(&line);
    assert!(
        refused
            .as_ref()
            .is_err_and(|e| e["code"] == "too_many_connections"),
        "{refused:?}"
    );
    // ctl park over the Unix socket is answered at once.
    let (code, out, took) = ctl_unix(&d, "park");
    assert_eq!(
        code,
        0,
        "ctl park while the TCP cap is held: {out}\n{}",
        d.log()
    );
    let v: Value = serde_json::from_str(out.trim()).expect("ctl --json output");
    assert_eq!(v["from"], "engaged", "{v}");
    eprintln!("ctl park answered in {took:?} (process start included) with the TCP cap held");
    let (code, out, _) = ctl_unix(&d, "status");
    assert_eq!(code, 0);
    let st: Value = serde_json::from_str(out.trim()).unwrap();
    assert!(
        matches!(st["state"].as_str(), Some("parking" | "parked")),
        "{st}"
    );
    // The silent ones were closed at the deadline (5 s default); the keepers stay served.
    for s in &mut silent {
        assert!(
            closed_within(s, Duration::from_secs(8)),
            "silent TCP client kept its slot"
        );
    }
    stop.store(true, std::sync::atomic::Ordering::Relaxed);
    for k in keepers {
        assert!(k.join().unwrap() >= 5, "a keep-alive client was not served");
    }
    // The audit trail names the client of every state change.
    let log = d.log();
    let audit: Vec<&str> = log
        .lines()
        .filter(|l| l.contains("control command accepted"))
        .collect();
    assert!(
        audit
            .iter()
            .any(|l| l.contains("engage") && l.contains("unix:uid="))
            && audit
                .iter()
                .any(|l| l.contains("park") && l.contains("unix:uid=")),
        "audit lines: {audit:#?}"
    );
    d.wait_parked_commands(Duration::from_secs(15));
    d.finish();
}

// ---------------------------------------------------------------------------------------
// Items 10 and 11: subscribed connections read requests whole; absurd rates are refused
// ---------------------------------------------------------------------------------------

/// Read lines from `r` until the response with `id`; the events skipped on the way.
fn response_for(r: &mut BufReader<TcpStream>, id: u64) -> (Result<Value, Value>, u32) {
    let mut events = 0;
    loop {
        let mut line = Vec::new();
        let n = r.read_until(b'\n', &mut line).unwrap_or(0);
        if n == 0 {
            return (Err(Value::from("connection closed")), events);
        }
        let v: Value = serde_json::from_slice(&line).unwrap_or(Value::Null);
        if v.get("event").is_some() {
            events += 1;
            continue;
        }
        if v["id"] == id || v["id"].is_null() {
            return (reply(&line), events);
        }
    }
}

#[test]
fn item10_a_request_split_by_telemetry_events_is_read_whole() {
    let d = Daemon::start("split-request", &Settings::default());
    let mut s = tcp(&d);
    let mut r = BufReader::new(s.try_clone().unwrap());
    s.write_all(b"{\"v\":1,\"id\":1,\"cmd\":\"subscribe\",\"rate_hz\":100}\n")
        .unwrap();
    let (sub, _) = response_for(&mut r, 1);
    assert!(sub.is_ok(), "{sub:?}");
    let mut answered = 0;
    for id in 2..7u64 {
        let req = format!("{{\"v\":1,\"id\":{id},\"cmd\":\"status\"}}\n");
        let (a, b) = req.as_bytes().split_at(req.len() / 2);
        s.write_all(a).unwrap();
        // 100 ms: ten telemetry events go out between the halves.
        std::thread::sleep(Duration::from_millis(100));
        s.write_all(b).unwrap();
        let (resp, events) = response_for(&mut r, id);
        assert!(events >= 1, "no telemetry event between the halves");
        match resp {
            Ok(v) if v["state"] == "parked" => answered += 1,
            other => panic!("split request {id}: {other:?}"),
        }
    }
    assert_eq!(answered, 5);
    d.finish();
}

#[test]
fn item11_subscribe_at_an_absurd_rate_is_refused_and_the_connection_lives() {
    let d = Daemon::start("subscribe-rate", &Settings::default());
    let mut s = tcp(&d);
    let mut r = BufReader::new(s.try_clone().unwrap());
    for (id, rate) in [(1u64, "1e-300"), (2, "0.0001"), (3, "1e300"), (4, "-5")] {
        let line = format!("{{\"v\":1,\"id\":{id},\"cmd\":\"subscribe\",\"rate_hz\":{rate}}}\n");
        s.write_all(line.as_bytes()).unwrap();
        let (resp, _) = response_for(&mut r, id);
        let e = resp.expect_err("an absurd rate is refused");
        assert_eq!(e["code"], "invalid_params", "rate {rate}: {e}");
    }
    s.write_all(b"{\"v\":1,\"id\":9,\"cmd\":\"status\"}\n")
        .unwrap();
    let (st, _) = response_for(&mut r, 9);
    assert!(
        st.is_ok_and(|v| v["state"] == "parked"),
        "the connection still answers"
    );
    assert!(!d.log().contains("panicked"), "{}", d.log());
    d.finish();
}

// ---------------------------------------------------------------------------------------
// Item 4: driver feedback only from the driver
// ---------------------------------------------------------------------------------------

#[test]
fn item4_feedback_from_another_address_is_refused_counted_and_logged() {
    use motiond_protocol::driver::{encode_feedback, faults, FeedbackPacket};
    let d = Daemon::start("spoofed-feedback", &Settings::default());
    d.engage();
    let before = d.status().unwrap();
    // A local process on another port: fault-bit bursts and lengths far from the commands
    // (a following-error fault if accepted), echoing the newest commanded sequence.
    let spoofer = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    let mut sent = 0u64;
    for k in 0..400u32 {
        let last = d.tap.last().expect("commands");
        let fb = FeedbackPacket {
            sequence_echo: last.sequence,
            lengths_m: last.lengths_m.map(|l| l + 0.2 * f64::from(k % 2)),
            status: 0,
            faults: if k < 40 { faults::ESTOP } else { 0 },
        };
        if spoofer
            .send_to(&encode_feedback(&fb), ("127.0.0.1", d.ports.feedback))
            .is_ok()
        {
            sent += 1;
        }
        std::thread::sleep(Duration::from_millis(2));
    }
    std::thread::sleep(Duration::from_millis(300));
    let s = d.status().unwrap();
    assert_eq!(
        s["state"], "engaged",
        "spoofed feedback changed the state: {s:#}"
    );
    assert!(s["fault"].is_null(), "{}", s["fault"]);
    let refused = u(&s["driver_refused"]["source"]);
    assert_eq!(
        refused, sent,
        "every spoofed datagram refused and counted: {s:#}"
    );
    assert_eq!(u(&s["driver"]["fault_bits"]), 0);
    // The driver's own feedback goes on being accepted.
    assert!(
        s["driver"]["feedback_age_ms"]
            .as_f64()
            .is_some_and(|a| a < 100.0),
        "{}",
        s["driver"]
    );
    assert_eq!(u(&before["driver_refused"]["source"]), 0);
    // Logged, rate-limited: ≈ 1 line a second for 1 s of spoofing, not 400.
    let log = d.log();
    let lines = log
        .lines()
        .filter(|l| l.contains("driver feedback from an unexpected address refused"))
        .count();
    assert!((1..=5).contains(&lines), "{lines} log lines\n{log}");
    d.call("park").unwrap();
    d.wait_parked_commands(Duration::from_secs(15));
    d.finish();
}

#[test]
fn item4_a_stale_sequence_echo_is_refused() {
    let d = Daemon::start("stale-echo", &Settings::default());
    // The proxy now answers with the echo of a sequence sent long ago.
    d.tap.rewrite_echo(Some(0x8000_0000));
    std::thread::sleep(Duration::from_millis(300));
    let s = d.status().unwrap();
    assert!(
        u(&s["driver_refused"]["sequence"]) > 50,
        "stale echoes refused: {}",
        s["driver_refused"]
    );
    let log = d.log();
    assert!(
        log.contains("sequence echo that was not recently sent"),
        "{log}"
    );
    // Engage is refused: no valid feedback (the daemon does not fly without its driver).
    std::thread::sleep(Duration::from_millis(1700));
    let e = d.call("engage");
    assert!(e.is_err(), "engage without valid feedback: {e:?}");
    d.tap.rewrite_echo(None);
    d.wait_for(Duration::from_secs(5), "fresh feedback", |s| {
        s["driver"]["feedback_age_ms"]
            .as_f64()
            .is_some_and(|a| a < 100.0)
    });
    d.finish();
}

// ---------------------------------------------------------------------------------------
// Item 12: "parked" is measured, not assumed from the commands
// ---------------------------------------------------------------------------------------

#[test]
fn item12_sigterm_with_a_silent_driver_exits_non_zero() {
    let mut d = Daemon::start("sigterm-frozen-driver", &Settings::default());
    d.engage();
    // The driver stops answering; the daemon is told to stop at once.
    d.sim.fault("drop");
    let t0 = Instant::now();
    let code = d.terminate();
    let log = d.log();
    assert_eq!(code, 1, "exit status with the park unmeasured\n{log}");
    assert!(log.contains("park not measured"), "{log}");
    assert!(!log.contains("base parked (measured)"), "{log}");
    eprintln!("exit 1 after {:?}", t0.elapsed());
    // The commands still went to park within the limits.
    common::check_commands(&d.tap.commands(), &d.limits);
    assert!(d.tap.at_park(&d.limits), "{:?}", d.tap.last());
}

#[test]
fn item12_sigterm_with_a_live_driver_exits_zero_after_a_measured_park() {
    let mut d = Daemon::start("sigterm-live-driver", &Settings::default());
    d.engage();
    let code = d.terminate();
    let log = d.log();
    assert_eq!(code, 0, "{log}");
    assert!(log.contains("base parked (measured)"), "{log}");
}

// ---------------------------------------------------------------------------------------
// Item 13: a fault bit in one feedback packet is never missed
// ---------------------------------------------------------------------------------------

#[test]
fn item13_a_fault_bit_in_a_single_feedback_packet_faults_every_time() {
    use motiond_protocol::driver::faults;
    // The daemon ticks at 100 Hz, the driver answers at 500 Hz: five packets per tick, so a
    // bit in one of them is overwritten before it is read four times in five unless latched.
    let d = Daemon::start(
        "fault-bit-once",
        &Settings {
            rate_hz: 100,
            // The default preset's pitch tilt loop needs ≥ 110 Hz (its validation refuses
            // 100 Hz, naming `shaping_pitch`); motiond-1 runs from 30 Hz.
            extra: "[washout]\npreset = \"motiond-1\"\n".into(),
            ..Settings::default()
        },
    );
    let rounds = 4;
    for round in 0..rounds {
        d.tap.fault_bits_once(faults::ESTOP);
        let t0 = Instant::now();
        while !d.tap.fault_bits_sent() {
            assert!(
                t0.elapsed() < Duration::from_secs(2),
                "the proxy sent no feedback"
            );
            std::thread::sleep(Duration::from_millis(1));
        }
        let s = d.wait_for(Duration::from_secs(3), "the driver fault", |s| {
            s["state"] == "fault"
        });
        assert_eq!(s["fault"]["kind"], "driver_fault", "round {round}: {s:#}");
        std::thread::sleep(Duration::from_millis(200));
        d.call("reset-fault").expect("reset-fault refused");
        d.wait_for(Duration::from_secs(5), "parked after reset", |s| {
            s["state"] == "parked" && s["fault"].is_null()
        });
    }
    d.finish();
}

// ---------------------------------------------------------------------------------------
// Items 6 and 7: open listeners warned; one host source at a time; the gravity check on
// the stream
// ---------------------------------------------------------------------------------------

#[test]
fn item6_open_listeners_are_warned_by_check_config_and_in_the_log() {
    let dir = temp_dir("open-listeners");
    let path = dir.join("open.toml");
    let (host, fb, ctl) = (common::free_udp(), common::free_udp(), common::free_tcp());
    std::fs::write(
        &path,
        format!(
            "[[host]]\nbind = \"0.0.0.0:{host}\"\nallow = []\n\n[driver]\ncommand_to = \
             \"127.0.0.1:{}\"\nfeedback_bind = \"0.0.0.0:{fb}\"\n\n[control]\nbind = \
             \"127.0.0.1:{ctl}\"\nsocket = \"\"\n",
            common::free_udp()
        ),
    )
    .unwrap();
    let out = Command::new(BIN)
        .args(["check-config"])
        .arg(&path)
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "valid, only warned: {err}");
    assert!(
        err.contains("warning: host[0].allow") && err.contains("0.0.0.0"),
        "{err}"
    );
    assert!(err.contains("warning: driver.feedback_bind"), "{err}");
    // The same warnings in the daemon's log at start.
    let log = dir.join("run.log");
    let mut child = Command::new(BIN)
        .args(["run", "--config"])
        .arg(&path)
        .stdin(std::process::Stdio::null())
        .stdout(std::process::Stdio::null())
        .stderr(std::fs::File::create(&log).unwrap())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let mut text = String::new();
    while t0.elapsed() < Duration::from_secs(10) && !text.contains("motiond running") {
        std::thread::sleep(Duration::from_millis(50));
        text = std::fs::read_to_string(&log).unwrap_or_default();
    }
    // SAFETY: a signal to our own child, by its pid.
    unsafe { libc::kill(child.id() as i32, libc::SIGTERM) };
    let _ = child.wait();
    assert!(
        text.contains("configuration:") && text.contains("host[0].allow"),
        "{text}"
    );
    assert!(text.contains("driver.feedback_bind"), "{text}");
    // The defaults are not warned about.
    let out = Command::new(BIN).args(["check-config"]).output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("warning"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn item6_a_second_sender_on_the_port_is_refused_until_the_first_goes_silent() {
    let d = Daemon::start("two-senders", &Settings::default());
    let first = common::HostSender::start(d.ports.host, 120.0, 1, 0);
    std::thread::sleep(Duration::from_millis(300));
    // A second stream with its own sequence numbers, from another socket.
    let second = common::HostSender::start(d.ports.host, 120.0, 5_000_000, 500);
    std::thread::sleep(Duration::from_millis(1500));
    let s = d.status().unwrap();
    let refused = u(&s["host"]["rejected_by_kind"]["other_source"]);
    assert!(refused > 120, "the second sender refused: {}", s["host"]);
    assert!(
        u(&s["host"]["skipped"]) < 10,
        "no interleaving (gaps): {}",
        s["host"]
    );
    assert!(d.log().contains("another source than the one followed"));
    // The first one stops: after the watchdog timeout the second takes over.
    let sent_first = first.stop();
    std::thread::sleep(Duration::from_millis(800));
    let s2 = d.status().unwrap();
    assert!(
        u(&s2["host"]["accepted"]) > sent_first + 30,
        "the second source followed after the first went silent: {} (first sent {sent_first})",
        s2["host"]
    );
    assert!(
        !s2["host"]["lost"].as_bool().unwrap_or(true),
        "{}",
        s2["host"]
    );
    assert!(d.log().contains("host stream: following this source"));
    second.stop();
    d.finish();
}

/// FGNetFDM packets of `state` at `hz` for `secs`, from `sock` to `port`.
fn fly_fgfs(
    sock: &std::net::UdpSocket,
    port: u16,
    state: &motiond_core::AircraftState,
    hz: f64,
    secs: f64,
) {
    use motiond_protocol::fgfs::{encode, FgfsFrame, FgfsVersion};
    let frame = FgfsFrame::from_state(state, FgfsVersion::default());
    let bytes = encode(&frame);
    let t0 = Instant::now();
    let mut k = 0u32;
    while t0.elapsed().as_secs_f64() < secs {
        let due = t0 + Duration::from_secs_f64(f64::from(k) / hz);
        if let Some(w) = due.checked_duration_since(Instant::now()) {
            std::thread::sleep(w);
        }
        sock.send_to(&bytes, ("127.0.0.1", port)).unwrap();
        k += 1;
    }
}

#[test]
fn item7_an_inverted_fgfs_stream_in_a_bank_is_refused_on_the_stream_and_logged() {
    use motiond_core::{AircraftState, G};
    use nalgebra::Vector3;
    let fgfs_port = common::free_udp();
    let d = Daemon::start(
        "gravity-stream",
        &Settings {
            extra: format!("[[host]]\nbind = \"127.0.0.1:{fgfs_port}\"\nformat = \"fgfs\"\n"),
            ..Settings::default()
        },
    );
    let bank = 35f64.to_radians();
    let mut inverted = AircraftState::level();
    inverted.attitude_rad = Some(Vector3::new(bank, 0.0, 0.0));
    // The inverted sign convention: +g/cos φ where level flight reads −g/cos φ.
    inverted.specific_force_mps2 = Vector3::new(0.0, 0.0, G / bank.cos());
    let sock = std::net::UdpSocket::bind("127.0.0.1:0").unwrap();
    fly_fgfs(&sock, fgfs_port, &inverted, 60.0, 2.0);
    let s = d.status().unwrap();
    let by_kind = &s["host"]["rejected_by_kind"];
    assert_eq!(
        u(&s["host"]["accepted"]),
        0,
        "no sample of the inverted stream: {}",
        s["host"]
    );
    assert!(u(&by_kind["gravity_sign"]) > 30, "{by_kind}");
    let log = d.log();
    assert!(
        log.contains("kind=\"gravity_sign\"") || log.contains("kind=gravity_sign"),
        "the refusal is logged with its reason:\n{log}"
    );
    assert!(log.contains("sign convention is inverted"), "{log}");
    let lines = log
        .lines()
        .filter(|l| l.contains("host datagrams refused"))
        .count();
    assert!(lines <= 4, "rate-limited: {lines} lines in 2 s");
    // After the watchdog timeout a correct stream (same bank) is judged anew and accepted,
    // including a −1 g push-over sample the per-packet check used to refuse.
    std::thread::sleep(Duration::from_millis(400));
    let mut upright = inverted;
    upright.specific_force_mps2 = Vector3::new(0.0, 0.0, -G / bank.cos());
    fly_fgfs(&sock, fgfs_port, &upright, 60.0, 1.5);
    let mut pushover = AircraftState::level();
    pushover.specific_force_mps2 = Vector3::new(0.0, 0.0, G);
    let before = u(&d.status().unwrap()["host"]["accepted"]);
    fly_fgfs(&sock, fgfs_port, &pushover, 60.0, 0.1);
    let s = d.status().unwrap();
    assert!(
        before > 20,
        "the upright stream accepted after its first second: {}",
        s["host"]
    );
    assert!(
        u(&s["host"]["accepted"]) > before,
        "a −1 g push-over in an upright stream is accepted: {}",
        s["host"]
    );
    d.finish();
}

// ---------------------------------------------------------------------------------------
// Item 15: limits beyond the base's warned, fractional integers refused, the ctl token
// kept off the command line
// ---------------------------------------------------------------------------------------

/// `motiond check-config FILE` with `text`, and extra environment: (exit code, stderr).
fn check_config(name: &str, text: &str, env: &[(&str, &str)]) -> (i32, String) {
    let dir = temp_dir(name);
    let path = dir.join("c.toml");
    std::fs::write(&path, text).unwrap();
    let out = Command::new(BIN)
        .arg("check-config")
        .arg(&path)
        .envs(env.iter().copied())
        .output()
        .unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn item15_limits_beyond_the_base_are_warned_and_fractional_integers_refused() {
    let (code, err) = check_config(
        "limits-beyond",
        "[safety]\nvelocity_limit_mps = 100.0\naccel_limit_mps2 = 1e6\nfollowing_error_m = 10.0\n",
        &[],
    );
    assert_eq!(code, 0, "valid, only warned: {err}");
    for key in [
        "safety.velocity_limit_mps",
        "safety.accel_limit_mps2",
        "safety.following_error_m",
    ] {
        assert!(err.contains(&format!("warning: {key}")), "{key}: {err}");
    }
    // 29.6 Hz is refused (not rounded to 30), in the file and in the environment.
    let (code, err) = check_config("rate-frac", "[pipeline]\nrate_hz = 29.6\n", &[]);
    assert_eq!(code, 1, "{err}");
    assert!(
        err.contains("pipeline.rate_hz") && err.contains("29.6 is not an integer"),
        "{err}"
    );
    let (code, err) = check_config(
        "rate-frac-env",
        "",
        &[("MOTIOND_PIPELINE__RATE_HZ", "29.6")],
    );
    assert_eq!(code, 1, "{err}");
    assert!(err.contains("pipeline.rate_hz"), "{err}");
    let (code, err) = check_config("rate-int", "[pipeline]\nrate_hz = 250\n", &[]);
    assert_eq!(code, 0, "{err}");
}

#[test]
fn item15_ctl_reads_the_token_from_the_environment_or_a_file() {
    let d = Daemon::start(
        "ctl-token",
        &Settings {
            token: "s3cret".into(),
            ..Settings::default()
        },
    );
    let addr = format!("127.0.0.1:{}", d.ports.control);
    let ctl = |extra: &[&str], env: Option<&str>| {
        let mut c = Command::new(BIN);
        c.args(["ctl", "status", "--json", "--addr", &addr])
            .args(extra);
        c.env_remove("MOTIOND_CONTROL__TOKEN");
        if let Some(t) = env {
            c.env("MOTIOND_CONTROL__TOKEN", t);
        }
        c.output().unwrap().status.code().unwrap_or(-1)
    };
    assert_eq!(ctl(&[], None), 1, "no token: refused");
    assert_eq!(ctl(&[], Some("s3cret")), 0, "MOTIOND_CONTROL__TOKEN");
    assert_eq!(ctl(&[], Some("wrong")), 1);
    let file = std::env::temp_dir().join(format!("motiond-token-{}", std::process::id()));
    std::fs::write(&file, "s3cret\n").unwrap();
    let f = file.display().to_string();
    assert_eq!(ctl(&["--token-file", &f], None), 0, "--token-file");
    let _ = std::fs::remove_file(&file);
    d.finish();
}

// ---------------------------------------------------------------------------------------
// Items 2 and 3: stalls
// ---------------------------------------------------------------------------------------

/// The command stream differenced on the time axis the commands carry (sequence × tick),
/// across every gap: velocity `Δl / (k·dt)` of each pair k ticks apart, acceleration
/// `Δv / (k₂·dt)` of each triple. Panics at the first violation; the largest gap, velocity and
/// acceleration.
fn check_time_axis(cmds: &[common::Recorded], lim: &common::Limits) -> (u32, f64, f64) {
    let dt = 1.0 / lim.rate_hz;
    let (mut max_gap, mut max_v, mut max_a) = (0u32, 0.0f64, 0.0f64);
    let vel = |a: &common::Recorded, b: &common::Recorded, i: usize| {
        let k = b.sequence.wrapping_sub(a.sequence);
        (k, (b.lengths_m[i] - a.lengths_m[i]) / (f64::from(k) * dt))
    };
    for w in cmds.windows(3) {
        for i in 0..6 {
            let (k1, v1) = vel(&w[0], &w[1], i);
            let (k2, v2) = vel(&w[1], &w[2], i);
            if k1 == 0 || k2 == 0 || k1 > 1 << 20 || k2 > 1 << 20 {
                continue;
            }
            max_gap = max_gap.max(k1).max(k2);
            let a = (v2 - v1) / (f64::from(k2) * dt);
            max_v = max_v.max(v2.abs());
            max_a = max_a.max(a.abs());
            assert!(
                v2.abs() <= lim.v_max * (1.0 + common::V_TOL_REL),
                "velocity {v2} m/s leg {i} at seq {} (gap {k2})",
                w[2].sequence
            );
            assert!(
                a.abs() <= lim.a_max * (1.0 + common::A_TOL_REL) + common::A_TOL_ABS,
                "acceleration {a} m/s² leg {i} at seq {} (gaps {k1}, {k2})",
                w[2].sequence
            );
        }
    }
    (max_gap, max_v, max_a)
}

#[test]
fn item2_a_stall_during_the_engage_ramp_makes_no_velocity_step_on_the_commands_time_axis() {
    let d = Daemon::start("stall-ramp", &Settings::default());
    d.call("engage").expect("engage refused");
    // Mid-ramp (3 s, peak ≈ 0.38 m/s at 1.5 s): the daemon stops for 0.3 s.
    std::thread::sleep(Duration::from_millis(1400));
    d.stall(Duration::from_millis(300));
    d.wait_for(Duration::from_secs(15), "engaged", |s| {
        s["state"] == "engaged"
    });
    let s = d.status().unwrap();
    assert!(
        s["fault"].is_null(),
        "a 0.3 s stall under a 2 s bound: {}",
        s["fault"]
    );
    assert!(u(&s["loop"]["skipped_ticks"]) >= 100, "{}", s["loop"]);
    let (gap, v, a) = check_time_axis(&d.tap.commands(), &d.limits);
    eprintln!("largest gap {gap} ticks; max velocity {v:.4} m/s, acceleration {a:.3} m/s²");
    assert!(gap >= 100, "the stall shows as a gap of {gap} ticks");
    // The limiter's counts (issue 12 item 1): whatever it did after the stall is counted
    // apart; in ordinary running it never acted; the two add up to `limited_ticks`.
    let s = d.status().unwrap();
    assert_eq!(u(&s["limiter_acted_ticks"]), 0, "{s:#}");
    assert_eq!(
        u(&s["limiter_acted_ticks"]) + u(&s["limiter_acted_after_stall_or_start_ticks"]),
        u(&s["limited_ticks"])
    );
    d.call("park").unwrap();
    d.wait_parked_commands(Duration::from_secs(15));
    d.finish();
}

#[test]
fn item3_a_stall_longer_than_the_bound_is_a_fault_with_a_controlled_park() {
    let d = Daemon::start(
        "stall-fault",
        &Settings {
            stall_fault_ms: 100,
            ..Settings::default()
        },
    );
    let host = common::HostSender::start(d.ports.host, 120.0, 1, 300);
    d.engage();
    std::thread::sleep(Duration::from_millis(500));
    d.stall(Duration::from_millis(400));
    let s = d.wait_for(Duration::from_secs(5), "the stall fault", |s| {
        s["state"] == "fault"
    });
    assert_eq!(s["fault"]["kind"], "stall", "{s:#}");
    d.wait_parked_commands(Duration::from_secs(15));
    host.stop();
    let (gap, _, _) = check_time_axis(&d.tap.commands(), &d.limits);
    assert!(gap >= 150, "{gap}");
    assert!(d.log().contains("stall"), "{}", d.log());
    // The reset needs every check to pass at that tick (an overrun on a busy machine is
    // "the cause still present"): retry for a while.
    let t0 = Instant::now();
    while let Err(e) = d.call("reset-fault") {
        assert!(
            t0.elapsed() < Duration::from_secs(5),
            "reset-fault refused: {e}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    d.wait_for(Duration::from_secs(5), "parked after reset", |s| {
        s["state"] == "parked" && s["fault"].is_null()
    });
    d.finish();
}

// ---------------------------------------------------------------------------------------
// Item 1 (part): the simulated base rests where the daemon parks
// ---------------------------------------------------------------------------------------

#[test]
fn item1_the_daemons_first_commands_are_where_the_simulated_base_rests() {
    let d = Daemon::start("rest-is-park", &Settings::default());
    let s = d.status().unwrap();
    let cmd: Vec<f64> = serde_json::from_value(s["lengths_cmd"].clone()).unwrap();
    let meas: Vec<f64> = serde_json::from_value(s["lengths_meas"].clone()).unwrap();
    for (c, m) in cmd.iter().zip(&meas) {
        assert!(
            (c - m).abs() < 1e-4,
            "parked command {c} m vs the base at rest {m} m: a step at every start"
        );
    }
    assert!(d.tap.at_park(&d.limits));
    // Enough commands for `finish` to check them as a stream (it wants more than half of
    // them consecutive): stopped after 4, on a busy machine 2 were.
    let t0 = Instant::now();
    while d.tap.commands().len() < 200 && t0.elapsed() < Duration::from_secs(10) {
        std::thread::sleep(Duration::from_millis(20));
    }
    d.finish();
}

// ---------------------------------------------------------------------------------------
// Item 1: a restart starts from where the base is, not from park
// ---------------------------------------------------------------------------------------

/// The largest |a − b| over the six legs.
fn worst(a: &[f64; 6], b: &[f64; 6]) -> f64 {
    (0..6).map(|i| (a[i] - b[i]).abs()).fold(0.0, f64::max)
}

#[test]
fn item1_a_daemon_restarted_mid_flight_starts_where_the_base_is_and_parks_only_on_park() {
    let mut d = Daemon::start("restart", &Settings::default());
    let host = common::HostSender::start(d.ports.host, 120.0, 1, 300);
    d.call("engage").expect("engage refused");
    // Half-way up the 3 s engage ramp (legs ≈ 0.3 m above park, ≈ 0.37 m/s): a crash.
    std::thread::sleep(Duration::from_millis(1500));
    d.kill();
    let before = d.tap.count();
    let last_old = d.tap.last().expect("commands before the crash");
    assert!(
        last_old.lengths_m.iter().all(|l| *l > d.limits.lo_m + 0.1),
        "the crash must leave the base away from park: {:?}",
        last_old.lengths_m
    );
    // systemd starts a new daemon; let it run for a second where the base stands.
    d.respawn();
    let t0 = Instant::now();
    while d.tap.count() < before + 500 {
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "{} commands after the restart\n{}",
            d.tap.count() - before,
            d.log()
        );
        std::thread::sleep(Duration::from_millis(10));
    }
    let cmds = d.tap.commands();
    let new = &cmds[before..];
    let first = new[0];
    let measured = first.measured_m.expect("feedback before the first command");
    let step = worst(&first.lengths_m, &measured);
    eprintln!(
        "first command after the restart {:.4?} m, measured {:.4?} m: {:.2} mm apart; \
         the crashed daemon's last {:.4?} m",
        first.lengths_m,
        measured,
        step * 1e3,
        last_old.lengths_m
    );
    assert!(
        step < 3e-3,
        "the first command after the restart is {:.1} mm from the measured lengths",
        step * 1e3
    );
    // No command of the new daemon moved the base towards park: it stands where it was
    // found (at most the stopping distance of a leg at full speed, v²/2a ≈ 32 mm).
    for c in new {
        assert!(
            worst(&c.lengths_m, &first.lengths_m) < 0.035,
            "seq {}: {:?} moved away from where the base was found {:?}",
            c.sequence,
            c.lengths_m,
            first.lengths_m
        );
    }
    let (gap, v, a) = check_time_axis(new, &d.limits);
    eprintln!("after the restart: largest gap {gap} ticks, |v| ≤ {v:.4} m/s, |a| ≤ {a:.3} m/s²");
    let s = d.wait_for(Duration::from_secs(5), "status", |s| {
        s["lengths_meas"].is_array()
    });
    assert_eq!(
        s["state"], "unparked",
        "away from park is not parked: {s:#}"
    );
    assert!(d.log().contains("found"), "{}", d.log());
    // The operator parks it (motiond ctl over the administrative socket).
    let (code, out, _) = ctl_unix(&d, "park");
    assert_eq!(code, 0, "ctl park: {out}");
    d.wait_for(Duration::from_secs(20), "parked", |s| {
        s["state"] == "parked"
    });
    host.stop();
    let cmds = d.tap.commands();
    let (_, v, a) = check_time_axis(&cmds[before..], &d.limits);
    eprintln!("down to park: |v| ≤ {v:.4} m/s, |a| ≤ {a:.3} m/s²");
    assert!(d.tap.at_park(&d.limits));
    d.finish();
}

// ---------------------------------------------------------------------------------------
// Item 14: the following-error threshold allows the servo's lag at the velocity limit
// ---------------------------------------------------------------------------------------

/// Engage and park in 1 s each (minimum-jerk peak 1.1 m/s for the ≈ 0.6 m rise: the limiter
/// holds the legs at 0.61 m/s for most of it, where the simulated servo lags ≈ 53 mm) with
/// the fixed part `error_m` of the threshold (default 50 mm), 250 ms, and `following_lag_s`
/// as given; the fault, if any, and the largest commanded speed.
fn saturated_engage_and_park(name: &str, error_m: f64, lag_s: f64) -> (Value, f64) {
    let d = Daemon::start(
        name,
        &Settings {
            engage_s: 1.0,
            park_s: 1.0,
            following_error_ms: 250,
            extra: String::new(),
            ..Settings::default()
        }
        .with_safety(&format!(
            "following_lag_s = {lag_s:?}\nfollowing_error_m = {error_m:?}"
        )),
    );
    d.call("engage").expect("engage refused");
    let s = d.wait_for(Duration::from_secs(15), "engaged or a fault", |s| {
        s["state"] == "engaged" || s["state"] == "fault"
    });
    if s["state"] == "engaged" {
        d.call("park").expect("park refused");
    }
    let s = d.wait_for(Duration::from_secs(15), "parked or a fault", |s| {
        s["state"] == "parked" || s["state"] == "fault"
    });
    let (_, v, _) = check_time_axis(&d.tap.commands(), &d.limits);
    let fault = s["fault"].clone();
    if fault.is_null() {
        d.finish();
    }
    (fault, v)
}

#[test]
fn item14_a_stream_at_the_velocity_limit_is_no_following_error_and_a_frozen_base_still_is() {
    // The default (velocity-aware, 0.1 s): no fault, though the legs ran at the limit.
    let (fault, v) = saturated_engage_and_park("lag-aware", 0.05, 0.1);
    assert!(v >= 0.6, "the limiter was not saturated: {v} m/s");
    assert!(
        fault.is_null(),
        "a healthy servo lagging at 0.61 m/s faulted: {fault}"
    );
    // A fixed threshold below the servo's lag at the limit (following_lag_s = 0) trips on the
    // same stream. 40 mm, not the old 50 mm: the lag is ≈ 53 mm, too close to 50 mm for a
    // test that must fail on a loaded machine as surely as on an idle one.
    let (fault, _) = saturated_engage_and_park("lag-fixed", 0.04, 0.0);
    assert_eq!(fault["kind"], "following_error", "{fault}");

    // A frozen base still faults: frozen at park, engaged. The threshold at 0.61 m/s is
    // 50 mm + 0.1 s × 0.61 m/s = 111 mm, which the command passes ≈ 0.35 s into the 1 s
    // ramp; 250 ms later the fault: within 0.75 s of the engage, on the daemon's clock.
    let d = Daemon::start(
        "lag-frozen",
        &Settings {
            engage_s: 1.0,
            park_s: 1.0,
            following_error_ms: 250,
            ..Settings::default()
        },
    );
    d.sim.fault("freeze");
    std::thread::sleep(Duration::from_millis(50));
    d.call("engage").expect("engage refused");
    let s = d.wait_for(Duration::from_secs(10), "the fault", |s| {
        s["state"] == "fault"
    });
    assert_eq!(s["fault"]["kind"], "following_error", "{s:#}");
    let at = |to: &str| {
        s["transitions"]
            .as_array()
            .and_then(|t| t.iter().rev().find(|t| t["to"] == to))
            .map(|t| t["at_s"].as_f64().unwrap_or(f64::NAN))
            .unwrap_or(f64::NAN)
    };
    let after = at("fault") - at("engaging");
    eprintln!("frozen base: following-error fault {after:.3} s after the engage");
    assert!(after > 0.25 && after <= 0.75, "{after} s: {s:#}");
    d.wait_parked_commands(Duration::from_secs(10));
    d.sim.clear();
    let t0 = Instant::now();
    while let Err(e) = d.call("reset-fault") {
        assert!(
            t0.elapsed() < Duration::from_secs(10),
            "reset-fault refused: {e}"
        );
        std::thread::sleep(Duration::from_millis(100));
    }
    d.wait_for(Duration::from_secs(10), "parked after reset", |s| {
        s["state"] == "parked"
    });
    d.finish();
}

#[test]
fn item1_a_stall_while_parked_loses_nothing_and_a_shutdown_right_after_it_exits_zero() {
    // The daemon stopped for 2 s (longer than the 1.5 s feedback timeout): its feedback looks
    // stale, the engine stops commanding and waits for the driver, is seeded again at park
    // and is parked; a SIGTERM at once after the stall still finds the park measured.
    let mut d = Daemon::start("stall-parked", &Settings::default());
    let before = d.tap.count();
    d.stall(Duration::from_millis(2000));
    let code = d.terminate();
    assert_eq!(
        code,
        0,
        "exit status after a stall while parked\n{}",
        d.log()
    );
    let cmds = d.tap.commands();
    // Nothing moved: every command at park.
    for c in &cmds[before..] {
        assert!(
            c.lengths_m.iter().all(|l| (l - d.limits.lo_m).abs() < 1e-4),
            "seq {}: {:?}",
            c.sequence,
            c.lengths_m
        );
    }
    common::check_commands(&cmds, &d.limits);
}

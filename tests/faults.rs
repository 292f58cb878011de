//! Fault-injection tests (issue 7, items 1 and 2): the real `motiond run` on loopback with
//! the real `motiond sim-base` as its driver (harness in `tests/common/`).
//!
//! Every test that moves the base ends with [`Daemon::finish`]: SIGTERM → exit 0, and every
//! actuator command recorded during the test finite, inside the limiter's length range, with
//! its differenced velocity and acceleration inside the limits (tolerances in
//! `common::V_TOL_REL`, `A_TOL_REL`, `A_TOL_ABS`).
//!
//! The malformed flood lasts `FLOOD_SECONDS` seconds (default 2 for CI; the full
//! version is `FLOOD_SECONDS=10`, which also asserts the ≥ 100 k packets/s send rate). A plain
//! variable: the configuration refuses every unknown `MOTIOND_*` variable.
//!
//! The flood and the connection storm load the 2-core machine: they take the write side of
//! [`HEAVY`], every other test its read side, so they never overlap with a timing-sensitive
//! test.

mod common;

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpStream, UdpSocket};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, RwLock};
use std::time::{Duration, Instant};

use common::{
    closed_within, config_text, flight, fly, packet, reply, udp_drops, Daemon, DriverTap,
    HostSender, Ports, Settings, BIN,
};
use serde_json::Value;

static HEAVY: RwLock<()> = RwLock::new(());

fn light() -> std::sync::RwLockReadGuard<'static, ()> {
    HEAVY.read().unwrap_or_else(|e| e.into_inner())
}

fn heavy() -> std::sync::RwLockWriteGuard<'static, ()> {
    HEAVY.write().unwrap_or_else(|e| e.into_inner())
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn u(v: &Value) -> u64 {
    v.as_u64().unwrap_or(0)
}

// ---------------------------------------------------------------------------------------
// Host input faults
// ---------------------------------------------------------------------------------------

#[test]
fn host_stops_mid_flight_fades_to_neutral_and_resumes() {
    let _g = light();
    let d = Daemon::start(
        "hoststop",
        &Settings {
            fade_s: 1.5,
            ..Settings::default()
        },
    );
    d.engage();
    // Fly the elevator doublet region, then stop sending mid-flight.
    let host = HostSender::start(d.ports.host, 120.0, 1, 280);
    d.wait_for(Duration::from_secs(20), "flying", |s| {
        u(&s["host"]["accepted"]) >= 150 && f(&s["cue_gain"]) == 1.0
    });
    let next = host.next_seq();
    let sent = host.stop();
    let stopped = Instant::now();
    // The watchdog notices after its timeout (250 ms); how soon after is the machine's
    // speed, not the daemon's behaviour: the bound is generous.
    let s = d.wait_for(Duration::from_secs(15), "host lost", |s| {
        s["host"]["lost"] == true
    });
    assert!(
        stopped.elapsed() >= Duration::from_millis(200),
        "lost after only {:?}",
        stopped.elapsed()
    );
    assert!(f(&s["host"]["last_age_ms"]) >= 240.0, "{s:#}");
    assert_eq!(s["state"], "engaged", "host loss is not a fault");
    // The fade is gradual: an intermediate gain is seen on the way to 0.
    let mut intermediate = false;
    let t0 = Instant::now();
    let s = loop {
        let s = d.status_retry();
        let g = f(&s["cue_gain"]);
        if g > 0.0 && g < 1.0 {
            intermediate = true;
        }
        if g == 0.0 {
            break s;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(20),
            "no fade to 0: {s:#}"
        );
        std::thread::sleep(Duration::from_millis(10));
    };
    assert!(intermediate, "the cue gain jumped from 1 to 0");
    for k in ["x", "y", "z", "psi", "theta", "phi"] {
        assert!(f(&s["pose_cmd"][k]).abs() < 1e-9, "{k} not neutral: {s:#}");
    }
    assert_eq!(
        u(&s["host"]["accepted"]),
        sent,
        "every sent packet accepted"
    );
    // Resume: the sender comes back with newer sequence numbers.
    let host = HostSender::start(d.ports.host, 120.0, next + 100, 400);
    d.wait_for(Duration::from_secs(15), "resumed", |s| {
        s["host"]["lost"] == false && f(&s["cue_gain"]) > 0.0
    });
    d.wait_for(Duration::from_secs(15), "full cue again", |s| {
        f(&s["cue_gain"]) == 1.0
    });
    host.stop();
    let s = d.status_retry();
    assert_eq!(s["fault"], Value::Null);
    assert_eq!(u(&s["host"]["rejected"]), 0);
    d.finish();
}

#[test]
fn host_bursts_duplicates_and_reordering_are_counted_exactly() {
    let _g = light();
    let d = Daemon::start("sequence", &Settings::default());
    d.engage();
    let states = flight();
    let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
    let to = ("127.0.0.1", d.ports.host);
    let drops0 = udp_drops(d.ports.host).unwrap_or(0);
    // Bursts: 200 packets in bursts of 20 back to back (a host that catches up).
    for b in 0..10u32 {
        for k in 1..=20u32 {
            let seq = b * 20 + k;
            sock.send_to(&packet(seq, &states[300 + seq as usize]), to)
                .unwrap();
        }
        std::thread::sleep(Duration::from_millis(15));
    }
    // Duplicates: 190..=199 again (inside the 64-packet window).
    for seq in 190..=199u32 {
        sock.send_to(&packet(seq, &states[300]), to).unwrap();
    }
    std::thread::sleep(Duration::from_millis(10));
    // Reordering: 205 first (a gap of 4), then 203, 204, 201, 202 (late), then 206.
    for seq in [205u32, 203, 204, 201, 202, 206] {
        sock.send_to(&packet(seq, &states[500]), to).unwrap();
        std::thread::sleep(Duration::from_millis(2));
    }
    let s = d.wait_for(Duration::from_secs(5), "all counted", |s| {
        u(&s["host"]["accepted"]) + u(&s["host"]["rejected"]) >= 216
    });
    let drops = udp_drops(d.ports.host).unwrap_or(0) - drops0;
    assert_eq!(
        drops, 0,
        "kernel dropped host packets; the counts below would be off"
    );
    let h = &s["host"];
    assert_eq!(u(&h["accepted"]), 202, "{h:#}");
    assert_eq!(u(&h["rejected"]), 14, "{h:#}");
    assert_eq!(u(&h["rejected_by_kind"]["duplicate"]), 10, "{h:#}");
    assert_eq!(u(&h["rejected_by_kind"]["late"]), 4, "{h:#}");
    assert_eq!(u(&h["skipped"]), 4, "{h:#}");
    assert_eq!(s["state"], "engaged");
    d.finish();
}

/// One malformed datagram of kind `k` (cycling through several ways to be wrong).
fn malformed(k: u64, valid: &[u8]) -> Vec<u8> {
    match k % 6 {
        // Too short.
        0 => vec![0xA5; 7],
        // Right size, wrong magic.
        1 => {
            let mut p = valid.to_vec();
            p[..4].copy_from_slice(b"NOPE");
            p
        }
        // Right framing, NaN specific force.
        2 => {
            let mut p = valid.to_vec();
            p[24..32].copy_from_slice(&f64::NAN.to_le_bytes());
            p
        }
        // Wrong version.
        3 => {
            let mut p = valid.to_vec();
            p[4..6].copy_from_slice(&99u16.to_le_bytes());
            p
        }
        // Too long.
        4 => {
            let mut p = valid.to_vec();
            p.extend_from_slice(&[0u8; 300]);
            p
        }
        // Undefined flag bits, infinite rate.
        _ => {
            let mut p = valid.to_vec();
            p[6..8].copy_from_slice(&0xFFFFu16.to_le_bytes());
            p[48..56].copy_from_slice(&f64::INFINITY.to_le_bytes());
            p
        }
    }
}

#[test]
fn malformed_flood_is_counted_and_the_loop_keeps_its_rate() {
    let _g = heavy();
    let explicit = std::env::var("FLOOD_SECONDS").ok();
    let seconds: f64 = explicit
        .as_deref()
        .and_then(|s| s.parse().ok())
        .filter(|s: &f64| s.is_finite() && *s > 0.0 && *s <= 600.0)
        .unwrap_or(2.0);
    const TARGET_PPS: f64 = 100_000.0;
    let d = Daemon::start("flood", &Settings::default());
    let rate = d.limits.rate_hz;
    d.engage();
    let host = HostSender::start(d.ports.host, 120.0, 1, 300);
    d.wait_for(Duration::from_secs(20), "flying", |s| {
        u(&s["host"]["accepted"]) >= 60
    });
    // Let the 10 Hz status summary refresh, then take the "before" figures.
    std::thread::sleep(Duration::from_millis(250));
    let s0 = d.status_retry();
    let s0_read = Instant::now();
    let legit0 = host_sent(&host);
    let drops0 = udp_drops(d.ports.host).unwrap_or(0);
    let t_start = Instant::now();

    let stop = Arc::new(AtomicBool::new(false));
    let flood_sent = Arc::new(AtomicU64::new(0));
    let flooder = {
        let (stop, sent) = (Arc::clone(&stop), Arc::clone(&flood_sent));
        let port = d.ports.host;
        let valid = packet(1, &flight()[0]).to_vec();
        std::thread::spawn(move || {
            let sock = UdpSocket::bind("127.0.0.1:0").unwrap();
            sock.connect(("127.0.0.1", port)).unwrap();
            let kinds: Vec<Vec<u8>> = (0..6).map(|k| malformed(k, &valid)).collect();
            let t0 = Instant::now();
            let mut n = 0u64;
            // Paced in 1 ms batches at the target rate (faster never: the figure is a rate).
            while !stop.load(Ordering::Relaxed) && t0.elapsed().as_secs_f64() < seconds {
                let due = (t0.elapsed().as_secs_f64() * TARGET_PPS) as u64;
                while n < due {
                    if sock.send(&kinds[(n % 6) as usize]).is_ok() {
                        sent.fetch_add(1, Ordering::Relaxed);
                    }
                    n += 1;
                }
                std::thread::yield_now();
            }
            t0.elapsed()
        })
    };
    // Status answers throughout the flood.
    let mut slowest = Duration::ZERO;
    let mut answers = 0;
    while !flooder.is_finished() {
        let t = Instant::now();
        // Answered (retried: one call may time out on a loaded machine; the flood must
        // not starve the control socket, which `status_retry`'s 20 s bound checks).
        let s = d.status_retry();
        slowest = slowest.max(t.elapsed());
        answers += 1;
        assert_eq!(s["state"], "engaged", "{s:#}");
        std::thread::sleep(Duration::from_millis(100));
    }
    let flood_elapsed = flooder.join().unwrap();
    let flood = flood_sent.load(Ordering::Relaxed);
    let pps = flood as f64 / flood_elapsed.as_secs_f64();
    std::thread::sleep(Duration::from_millis(100));
    let legit = host_sent(&host) - legit0;
    host.stop();
    // Let the listener drain its socket and the loop summary refresh: on a loaded machine
    // the listener may still be reading, so wait (up to 10 s) until every datagram is
    // accounted for, then take the figures.
    std::thread::sleep(Duration::from_millis(400));
    let t_drain = Instant::now();
    let (s1, s1_asked, drops, accepted, rejected) = loop {
        let asked = Instant::now();
        let s1 = d.status_retry();
        let drops = udp_drops(d.ports.host).unwrap_or(0) - drops0;
        let accepted = u(&s1["host"]["accepted"]) - u(&s0["host"]["accepted"]);
        let rejected = u(&s1["host"]["rejected"]) - u(&s0["host"]["rejected"]);
        if accepted + rejected + drops + 2 >= flood + legit
            || t_drain.elapsed() > Duration::from_secs(10)
        {
            break (s1, asked, drops, accepted, rejected);
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let elapsed = t_start.elapsed().as_secs_f64();
    let ticks = u(&s1["loop"]["ticks"]) - u(&s0["loop"]["ticks"]);
    let skipped = u(&s1["loop"]["skipped_ticks"]) - u(&s0["loop"]["skipped_ticks"]);
    // The grid tick of the last computed tick (published every wake-up, not at 10 Hz).
    let grid = u(&s1["tick"]) - u(&s0["tick"]);
    eprintln!(
        "flood: {flood} malformed in {:.2} s = {pps:.0}/s; legit {legit}; daemon: accepted \
         {accepted}, rejected {rejected}, kernel drops {drops}; by kind {}; loop: {ticks} \
         ticks, {skipped} skipped in {elapsed:.2} s; lateness p99 {} → {} µs; {answers} \
         status answers, slowest {slowest:?}",
        flood_elapsed.as_secs_f64(),
        s1["host"]["rejected_by_kind"],
        s0["loop"]["lateness_us"]["p99"],
        s1["loop"]["lateness_us"]["p99"],
    );
    // Every datagram is accounted for: accepted, refused (by the daemon) or dropped (by the
    // kernel, receive buffer full). A legit packet may be dropped too, hence the sum; the
    // legit count is read just after s0, so allow one packet of slack on each side.
    let accounted = accepted + rejected + drops;
    assert!(
        accounted.abs_diff(flood + legit) <= 2,
        "accounted {accounted} != sent {}",
        flood + legit
    );
    assert!(
        rejected >= flood.saturating_sub(drops),
        "{rejected} rejected"
    );
    assert!(
        accepted <= legit + 2,
        "{accepted} accepted of {legit} legit"
    );
    assert!(answers >= 1);
    // The loop kept its grid: the last computed tick is where the wall clock says (every
    // grid tick is computed or counted as skipped; a few ticks of slack for the wake-up in
    // progress; the span counts from the end of the first status read to the start of the
    // last, so that slow answers only shorten it). Engaged, no fault,
    // and (in `finish`) every command inside the limits. How many ticks a loaded machine
    // made it skip, and how fast status answered, are its speed: reported, and bounded
    // only in the full (FLOOD_SECONDS) run.
    let between = s1_asked.duration_since(s0_read).as_secs_f64();
    assert!(
        grid as f64 >= rate * between - 5.0,
        "grid tick advanced {grid} in at least {between:.2} s at {rate} Hz ({ticks} \
         computed, {skipped} skipped)"
    );
    assert_eq!(s1["state"], "engaged", "{s1:#}");
    assert_eq!(s1["fault"], Value::Null);
    if explicit.is_some() {
        assert!(slowest < Duration::from_secs(2), "status took {slowest:?}");
        assert!(
            skipped as f64 <= 0.02 * (ticks + skipped) as f64,
            "{skipped} skipped of {ticks}"
        );
        assert!(
            pps >= TARGET_PPS * 0.98,
            "flood rate {pps:.0}/s below 100 k/s"
        );
    }
    d.finish();
}

fn host_sent(h: &HostSender) -> u64 {
    // The sender counts what it sent; read it through the next sequence number.
    u64::from(h.next_seq()) - 1
}

// ---------------------------------------------------------------------------------------
// Driver feedback faults (sim-base fault injection)
// ---------------------------------------------------------------------------------------

/// Inject `spec` in sim-base (while flying, or before engaging); expect fault `kind`, a
/// controlled park, a latch; clear, reset, parked again.
fn driver_fault(name: &str, spec: &str, before_engage: bool, kind: &str) {
    let _g = light();
    let d = Daemon::start(name, &Settings::default());
    let host = HostSender::start(d.ports.host, 120.0, 1, 300);
    if before_engage {
        d.sim.fault(spec);
        std::thread::sleep(Duration::from_millis(50));
        d.call("engage").expect("engage refused");
    } else {
        d.engage();
        std::thread::sleep(Duration::from_millis(500));
        d.sim.fault(spec);
    }
    let s = d.wait_for(Duration::from_secs(20), "the fault", |s| {
        s["state"] == "fault"
    });
    assert_eq!(s["fault"]["kind"], kind, "{s:#}");
    // The fault parks the base under control and stays latched.
    d.wait_parked_commands(Duration::from_secs(20));
    let s = d.status_retry();
    assert_eq!(s["state"], "fault", "{s:#}");
    assert_eq!(s["fault"]["kind"], kind);
    let e = d
        .call("engage")
        .expect_err("engage accepted while in fault");
    assert!(e["code"].is_string(), "{e}");
    host.stop();
    d.sim.clear();
    d.reset_fault(Duration::from_secs(15));
    d.wait_for(Duration::from_secs(15), "parked after reset", |s| {
        s["state"] == "parked" && s["fault"].is_null()
    });
    d.finish();
}

#[test]
fn driver_feedback_lost_faults_and_parks() {
    driver_fault("fb-drop", "drop", false, "feedback_timeout");
}

#[test]
fn frozen_feedback_faults_with_following_error() {
    // Frozen at park while the engage ramp rises ≈ 0.3 m: the base does not follow.
    driver_fault("fb-freeze", "freeze", true, "following_error");
}

#[test]
fn one_leg_offset_faults_with_following_error() {
    driver_fault("fb-offset", "offset=3:0.08", false, "following_error");
}

#[test]
fn nan_in_feedback_faults_and_parks() {
    driver_fault("fb-nan", "nan=5", false, "non_finite");
}

// ---------------------------------------------------------------------------------------
// Control-socket abuse
// ---------------------------------------------------------------------------------------

fn connect(d: &Daemon) -> TcpStream {
    let s = TcpStream::connect(("127.0.0.1", d.ports.control)).unwrap();
    s.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
    s.set_write_timeout(Some(Duration::from_secs(5))).unwrap();
    s
}

fn read_reply(r: &mut BufReader<TcpStream>) -> Result<Value, Value> {
    let mut line = Vec::new();
    r.read_until(b'\n', &mut line)
        .map_err(|e| Value::from(e.to_string()))?;
    reply(&line)
}

#[test]
fn control_socket_garbage_lines_get_errors_and_the_connection_survives() {
    let _g = light();
    let d = Daemon::start("ctl-garbage", &Settings::default());
    let s = connect(&d);
    let mut w = s.try_clone().unwrap();
    let mut r = BufReader::new(s);
    let garbage: [&[u8]; 8] = [
        b"hello",
        b"{",
        b"{\"v\":1}",
        b"{\"v\":99,\"cmd\":\"status\"}",
        b"{\"v\":1,\"cmd\":\"fly-to-the-moon\"}",
        b"{\"v\":1,\"cmd\":\"subscribe\",\"rate_hz\":1e9}",
        b"\xff\xfe\x00\x01binary",
        b"[1,2,3]",
    ];
    for g in garbage {
        w.write_all(g).unwrap();
        w.write_all(b"\n").unwrap();
        let e = read_reply(&mut r).expect_err("garbage accepted");
        assert!(
            e["code"].is_string(),
            "{e} for {:?}",
            String::from_utf8_lossy(g)
        );
    }
    // The same connection still works.
    w.write_all(b"{\"v\":1,\"id\":3,\"cmd\":\"status\"}\n")
        .unwrap();
    let st = read_reply(&mut r).expect("status after garbage");
    assert_eq!(st["state"], "parked");
    d.finish_without_motion();
}

#[test]
fn control_socket_line_over_the_limit_is_refused_without_buffering() {
    let _g = light();
    let d = Daemon::start("ctl-long", &Settings::default());
    let rss0 = d.rss_kb();
    // Just over the limit, then a newline: answered line_too_long (or reset), then closed.
    let mut s = connect(&d);
    let mut line = vec![b'x'; 65536 + 100];
    line.push(b'\n');
    let _ = s.write_all(&line);
    let mut r = BufReader::new(s.try_clone().unwrap());
    if let Err(e) = read_reply(&mut r) {
        if e["code"].is_string() {
            assert_eq!(e["code"], "line_too_long", "{e}");
        }
    }
    assert!(closed_within(&mut s, Duration::from_secs(5)), "not closed");
    // 16 MiB without any newline: the daemon must not buffer it.
    let mut s = connect(&d);
    let chunk = vec![b'{'; 1 << 16];
    let t0 = Instant::now();
    let mut written = 0usize;
    while written < 16 << 20 && t0.elapsed() < Duration::from_secs(10) {
        match s.write(&chunk) {
            Ok(n) => written += n,
            Err(_) => break,
        }
    }
    assert!(closed_within(&mut s, Duration::from_secs(5)), "not closed");
    let rss1 = d.rss_kb();
    eprintln!("over-long lines: wrote {written} bytes; RSS {rss0} → {rss1} kB");
    assert!(rss1 < rss0 + 8 * 1024, "RSS grew {rss0} → {rss1} kB");
    assert_eq!(d.status().expect("status")["state"], "parked");
    d.finish_without_motion();
}

#[test]
fn control_socket_many_connections_at_once() {
    let _g = heavy();
    let d = Daemon::start(
        "ctl-many",
        &Settings {
            max_connections: 8,
            ..Settings::default()
        },
    );
    d.engage();
    let host = HostSender::start(d.ports.host, 120.0, 1, 300);
    let tick0 = u(&d.status_retry()["tick"]);
    // 64 connections at once, each asking for the status.
    let mut conns: Vec<TcpStream> = (0..64)
        .filter_map(|_| TcpStream::connect(("127.0.0.1", d.ports.control)).ok())
        .collect();
    assert!(conns.len() >= 60, "only {} connections", conns.len());
    let (mut served, mut refused) = (0, 0);
    for c in &mut conns {
        c.set_read_timeout(Some(Duration::from_secs(5))).unwrap();
        let _ = c.write_all(b"{\"v\":1,\"cmd\":\"status\"}\n");
    }
    for c in &conns {
        let mut line = Vec::new();
        let _ = BufReader::new(c).read_until(b'\n', &mut line);
        match reply(&line) {
            Ok(st) => {
                assert!(st["state"].is_string());
                served += 1;
            }
            Err(e) => {
                assert!(e["code"].is_string(), "{e}");
                refused += 1;
            }
        }
    }
    eprintln!("64 connections: {served} served, {refused} refused");
    // At most the cap is served (fewer when the server has not yet seen the close of the
    // status call before, which still holds its slot on a loaded machine); every other
    // connection is refused with an error code.
    assert!(
        (1..=8).contains(&served),
        "max_connections = 8: {served} served"
    );
    assert_eq!(served + refused, conns.len());
    drop(conns);
    // Slots are given back: the daemon answers again, and the loop never stopped.
    // (How fast is the machine's speed: reported, not bounded.)
    let t = Instant::now();
    let s = d.wait_for(Duration::from_secs(20), "answers again", |_| true);
    eprintln!("answered again after {:?}", t.elapsed());
    assert!(u(&s["tick"]) > tick0);
    assert_eq!(s["state"], "engaged");
    host.stop();
    d.finish();
}

#[test]
fn control_socket_client_that_never_reads_is_dropped_and_memory_stays_bounded() {
    let _g = light();
    let d = Daemon::start("ctl-noread", &Settings::default());
    let rss0 = d.rss_kb();
    let s = connect(&d);
    let mut w = s.try_clone().unwrap();
    w.set_write_timeout(Some(Duration::from_millis(500)))
        .unwrap();
    // Telemetry at the highest rate plus 20 000 status requests (≈ 40 MB of replies),
    // none of it ever read.
    let _ = w.write_all(b"{\"v\":1,\"cmd\":\"subscribe\",\"rate_hz\":100}\n");
    let req = b"{\"v\":1,\"cmd\":\"status\"}\n".repeat(1000);
    let writer = std::thread::spawn(move || {
        let t0 = Instant::now();
        for _ in 0..20 {
            if w.write_all(&req).is_err() || t0.elapsed() > Duration::from_secs(10) {
                break;
            }
        }
    });
    // Meanwhile, others are answered promptly.
    let mut slowest = Duration::ZERO;
    let mut max_rss = rss0;
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(4) {
        let t = Instant::now();
        d.status().expect("status while a client does not read");
        slowest = slowest.max(t.elapsed());
        max_rss = max_rss.max(d.rss_kb());
        std::thread::sleep(Duration::from_millis(100));
    }
    let _ = writer.join();
    // The server gave up on the client (write timeout): draining the socket reaches EOF.
    let mut s = s;
    assert!(
        closed_within(&mut s, Duration::from_secs(20)),
        "the daemon kept a client that never reads"
    );
    eprintln!("non-reading client: RSS {rss0} → max {max_rss} kB; slowest status {slowest:?}");
    assert!(slowest < Duration::from_secs(1), "status took {slowest:?}");
    assert!(max_rss < rss0 + 16 * 1024, "RSS grew {rss0} → {max_rss} kB");
    d.finish_without_motion();
}

// ---------------------------------------------------------------------------------------
// Bad configurations
// ---------------------------------------------------------------------------------------

/// Run `motiond run` with a bad configuration: it must exit non-zero within 10 s, name
/// `key` on stderr, and send nothing to the driver.
fn bad_config(name: &str, edit: impl Fn(String) -> String, env: &[(&str, &str)], key: &str) {
    let ports = Ports::fresh();
    let tap = DriverTap::start(ports.command, None);
    let dir = common::temp_dir(name);
    let path = dir.join("motiond.toml");
    std::fs::write(&path, edit(config_text(&Settings::default(), &ports))).unwrap();
    let mut cmd = Command::new(BIN);
    cmd.args(["run", "--config"])
        .arg(&path)
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    for (k, v) in env {
        cmd.env(k, v);
    }
    let mut child = cmd.spawn().unwrap();
    let t0 = Instant::now();
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if t0.elapsed() > Duration::from_secs(10) {
            let _ = child.kill();
            let _ = child.wait();
            panic!("{name}: the daemon started with a bad configuration");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut stderr = String::new();
    child
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut stderr)
        .unwrap();
    std::thread::sleep(Duration::from_millis(100));
    assert!(!status.success(), "{name}: exit status {status}");
    assert!(
        stderr.contains(key),
        "{name}: the message does not name `{key}`:\n{stderr}"
    );
    assert_eq!(tap.count(), 0, "{name}: a driver packet was sent");
    assert_eq!(tap.undecodable(), 0, "{name}: a driver datagram was sent");
    let _ = std::fs::remove_dir_all(&dir);
}

fn replace(from: &'static str, to: &'static str) -> impl Fn(String) -> String {
    move |t: String| {
        assert!(t.contains(from), "template lacks {from}");
        t.replace(from, to)
    }
}

#[test]
fn bad_configurations_name_the_key_exit_non_zero_and_move_nothing() {
    let _g = light();
    let same = |t: String| t;
    bad_config(
        "rate",
        replace("rate_hz = 500", "rate_hz = 5000"),
        &[],
        "pipeline.rate_hz",
    );
    bad_config(
        "velocity",
        replace(
            "engage_s = 3.0",
            "engage_s = 3.0\nvelocity_limit_mps = -0.5",
        ),
        &[],
        "safety.velocity_limit_mps",
    );
    bad_config(
        "accel-nan",
        replace("engage_s = 3.0", "engage_s = 3.0\naccel_limit_mps2 = nan"),
        &[],
        "safety.accel_limit_mps2",
    );
    bad_config(
        "fb-timeout",
        replace("feedback_timeout_ms = 1500", "feedback_timeout_ms = 5"),
        &[],
        "driver.feedback_timeout_ms",
    );
    bad_config(
        "timing",
        replace("timing = \"sleep\"", "timing = \"warp\""),
        &[],
        "timing",
    );
    bad_config(
        "unknown-key",
        replace("rate_hz = 500", "rate_hz = 500\nrate_hx = 1"),
        &[],
        "rate_hx",
    );
    bad_config(
        "token",
        |t: String| {
            let i = t.find("[control]\nbind = \"127.0.0.1:").unwrap();
            let mut t = t;
            t.replace_range(
                i..i + "[control]\nbind = \"127.0.0.1".len(),
                "[control]\nbind = \"0.0.0.0",
            );
            t
        },
        &[],
        "control.token",
    );
    bad_config(
        "line-bytes",
        replace("max_line_bytes = 65536", "max_line_bytes = 10"),
        &[],
        "control.max_line_bytes",
    );
    bad_config(
        "env-rate",
        same,
        &[("MOTIOND_PIPELINE__RATE_HZ", "10")],
        "pipeline.rate_hz",
    );
    bad_config(
        "env-unknown",
        same,
        &[("MOTIOND_BOGUS", "1")],
        "MOTIOND_BOGUS",
    );
    bad_config(
        "syntax",
        replace("[safety]", "[safety"),
        &[],
        "motiond.toml",
    );
    // An address in use: the host listener's port is taken.
    let taken = UdpSocket::bind("127.0.0.1:0").unwrap();
    let port = taken.local_addr().unwrap().port();
    let ports_line = format!("bind = \"127.0.0.1:{port}\"\nformat = \"native\"");
    bad_config(
        "host-in-use",
        move |t: String| {
            let i = t.find("[[host]]\n").unwrap() + "[[host]]\n".len();
            let j = t[i..].find("format = \"native\"").unwrap() + i + "format = \"native\"".len();
            let mut t = t;
            t.replace_range(i..j, &ports_line);
            t
        },
        &[],
        "host[0].bind",
    );
}

/// A quiet end for tests that never engage: SIGTERM → 0, and whatever was sent in limits.
trait FinishQuiet {
    fn finish_without_motion(self);
}

impl FinishQuiet for Daemon {
    fn finish_without_motion(mut self) {
        let code = self.terminate();
        assert_eq!(code, 0, "exit status after SIGTERM\n{}", self.log());
        common::check_commands(&self.tap.commands(), &self.limits);
    }
}

#[test]
fn a_long_flight_with_the_simulated_base_stays_in_limits() {
    let _g = light();
    let d = Daemon::start("flight", &Settings::default());
    d.engage();
    let states = flight();
    // 6 s of the doublets at 120 Hz (the sample flight is recorded at 60 Hz: 2× speed).
    fly(d.ports.host, &states[200..920], 120.0, 1);
    let s = d.status().unwrap();
    assert_eq!(s["state"], "engaged", "{s:#}");
    assert_eq!(s["fault"], Value::Null);
    assert!(s["pose_meas"].is_object());
    d.call("park").expect("park");
    d.wait_for(Duration::from_secs(10), "parked", |s| {
        s["state"] == "parked"
    });
    let c = d.finish();
    eprintln!("flight: {c:?}");
    assert!(c.commands > 3000, "{c:?}");
    assert!(c.max_velocity_mps > 0.01, "the base hardly moved: {c:?}");
}

#[test]
fn reset_stats_forgets_the_loop_statistics_and_keeps_the_packet_counters() {
    let _g = light();
    let d = Daemon::start("reset-stats", &Settings::default());
    d.engage();
    let states = flight();
    fly(d.ports.host, &states[200..320], 120.0, 1);
    // The summary in the status is refreshed at 10 Hz.
    std::thread::sleep(Duration::from_millis(150));
    let before = d.status().unwrap();
    let ticks = u(&before["loop"]["ticks"]);
    let accepted = u(&before["host"]["accepted"]);
    assert!(ticks > 1000 && accepted >= 120, "{before:#}");
    let r = d.call("reset-stats").expect("reset-stats");
    let ticks_before = u(&r["ticks_before"]);
    assert!(ticks_before >= ticks, "{r} vs {ticks}");
    let after = d.status().unwrap();
    let l = &after["loop"];
    // The reset publishes an empty summary at once; the next refreshes (10 Hz) count from
    // zero, so a status read soon after shows far fewer ticks than before (< 0.5 s of them).
    assert!(u(&l["ticks"]) < 250, "{after:#}");
    assert_eq!(u(&l["overruns"]), 0, "{after:#}");
    assert_eq!(
        u(&after["host"]["accepted"]),
        accepted,
        "packet counters are kept"
    );
    // It keeps counting from zero: 0.5 s more at 500 Hz is 250 ticks.
    std::thread::sleep(Duration::from_millis(600));
    let later = d.status().unwrap();
    let n = u(&later["loop"]["ticks"]);
    assert!(
        (150..=400).contains(&n),
        "{n} ticks in ~0.5 s after the reset"
    );
    assert!(f(&later["loop"]["lateness_us"]["p99"]) >= 0.0);
    d.call("park").expect("park");
    d.wait_parked_commands(Duration::from_secs(10));
    d.finish();
}

// ---------------------------------------------------------------------------------------
// pipeline.cpu reserves the CPU
// ---------------------------------------------------------------------------------------

/// `Cpus_allowed_list` of a /proc `status` file, e.g. `0-1`; empty if unreadable.
fn cpus_allowed(status: &std::path::Path) -> String {
    std::fs::read_to_string(status)
        .unwrap_or_default()
        .lines()
        .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
        .unwrap_or("")
        .trim()
        .to_owned()
}

/// (thread name, `Cpus_allowed_list`) of every thread of `pid`.
fn thread_cpus(pid: u32) -> Vec<(String, String)> {
    let mut out = Vec::new();
    for task in std::fs::read_dir(format!("/proc/{pid}/task")).unwrap() {
        let dir = task.unwrap().path();
        let comm = std::fs::read_to_string(dir.join("comm")).unwrap_or_default();
        out.push((comm.trim().to_owned(), cpus_allowed(&dir.join("status"))));
    }
    out
}

#[test]
fn pipeline_cpu_pins_the_pipeline_and_keeps_every_other_thread_off_it() {
    let _g = light();
    let allowed = parse_cpu_list(&cpus_allowed("/proc/self/status".as_ref()));
    if !(allowed.contains(&0) && allowed.contains(&1)) {
        eprintln!("skipped: needs CPUs 0 and 1 (allowed: {allowed:?})");
        return;
    }
    let d = Daemon::start(
        "cpu",
        &Settings {
            cpu: 1,
            ..Settings::default()
        },
    );
    d.engage();
    let threads = thread_cpus(d.pid());
    let pipeline: Vec<_> = threads
        .iter()
        // /proc's comm is cut to 15 bytes: "motiond-pipelin".
        .filter(|(n, _)| n.starts_with("motiond-pipelin"))
        .collect();
    assert_eq!(pipeline.len(), 1, "{threads:?}");
    assert_eq!(pipeline[0].1, "1", "{threads:?}");
    // The main thread and the tokio workers (at least two), on every CPU but 1.
    let others: Vec<_> = threads
        .iter()
        .filter(|(n, _)| !n.starts_with("motiond-pipelin"))
        .collect();
    assert!(others.len() >= 3, "{threads:?}");
    for (name, cpus) in &others {
        let list = parse_cpu_list(cpus);
        assert!(
            !list.is_empty() && !list.contains(&1),
            "{name} on {cpus}: {threads:?}"
        );
        assert!(list.contains(&0), "{name} on {cpus}");
    }
    assert!(
        d.log().contains("CPU reserved for the pipeline thread"),
        "{}",
        d.log()
    );
    d.call("park").expect("park");
    d.wait_parked_commands(Duration::from_secs(10));
    d.finish();
}

/// `0-3,5` → [0, 1, 2, 3, 5].
fn parse_cpu_list(s: &str) -> Vec<usize> {
    s.split(',')
        .filter(|p| !p.is_empty())
        .flat_map(|p| match p.split_once('-') {
            Some((a, b)) => (a.parse().unwrap()..=b.parse().unwrap()).collect::<Vec<usize>>(),
            None => vec![p.parse().unwrap()],
        })
        .collect()
}

// ---------------------------------------------------------------------------------------
// The benchmark command itself (smoke test: one short case, JSON)
// ---------------------------------------------------------------------------------------

#[test]
fn bench_reports_every_figure_as_json() {
    // The case includes a flood window: it loads the machine.
    let _g = heavy();
    let out = Command::new(BIN)
        .args([
            "bench",
            "--seconds",
            "1",
            "--windows",
            "1",
            // Pinning: the pipeline thread on CPU 0, the bench's senders off it.
            "--cpu",
            "0",
            "--rates",
            "500",
            "--modes",
            "sleep",
            "--priorities",
            "normal",
            "--no-cyclictest",
            "--json",
        ])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}\n{stdout}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Value = serde_json::from_str(&stdout).expect("bench --json is JSON");
    // One daemon run: the quiet case and the flood case, from interleaved windows.
    let cases = r["cases"].as_array().unwrap();
    assert_eq!(cases.len(), 2, "{r:#}");
    for (c, flood) in cases.iter().zip([false, true]) {
        assert_eq!(c["spec"]["rate_hz"], 500);
        assert_eq!(c["spec"]["flood"], flood, "{c:#}");
        assert_eq!(c["spec"]["cpu"], 0, "{c:#}");
        assert_eq!(c["pinned"], true, "{c:#}");
        for k in ["p50", "p99", "max"] {
            assert!(c["lateness_us"][k].as_f64().unwrap() >= 0.0, "{c:#}");
            assert!(c["compute_us"][k].as_f64().unwrap() > 0.0, "{c:#}");
            assert!(c["latency_us"][k].as_f64().unwrap() > 0.0, "{c:#}");
        }
        // One 1 s window at 500 Hz, counted from the reset (the engage ramp is not in it).
        // A busy machine stretches the window (the bench process is scheduled late: 777 ticks
        // with none caught up were seen) and catches ticks up: bound the grid ticks, not the
        // machine's speed. The upper bound still excludes the 5 s engage ramp (2500 ticks).
        // Under load the daemon may also skip ticks (42 computed, the rest skipped, was
        // seen): the grid ticks (computed + skipped) cover the window, at least half of it
        // (the loop summary the figures come from is refreshed at 10 Hz of wake-ups).
        let ticks = u(&c["ticks"]);
        let caught_up = c["caught_up_ticks"].as_u64().unwrap_or(0);
        let skipped = c["skipped_ticks"].as_u64().unwrap_or(0);
        assert!(
            ticks + skipped >= 250 && ticks <= 2000 + caught_up,
            "{ticks} ({caught_up} caught up, {skipped} skipped): {c:#}"
        );
        assert_eq!(c["window_lateness_p99_us"].as_array().unwrap().len(), 1);
        let steal = f(&c["steal_pct"]);
        assert!((0.0..=100.0).contains(&steal), "steal {steal}: {c:#}");
        assert_eq!(c["state"], "engaged", "{c:#}");
        assert!(u(&c["host_accepted"]) >= 100, "{c:#}");
    }
    assert!(u(&cases[1]["flood_sent"]) > 10_000, "{:#}", cases[1]);
    // Every malformed datagram sent is rejected by the daemon or dropped by the kernel
    // (machine-wide receive-buffer drops), and none rejected is unaccounted for.
    let (sent, rejected) = (u(&cases[1]["flood_sent"]), u(&cases[1]["host_rejected"]));
    let drops = u(&cases[1]["udp_rcvbuf_drops"]);
    assert!(
        rejected <= sent && rejected + drops >= sent,
        "{:#}",
        cases[1]
    );
    assert_eq!(u(&cases[0]["host_rejected"]), 0, "{:#}", cases[0]);
    assert_eq!(cases[1]["window_steal_pct"].as_array().unwrap().len(), 1);
    assert_eq!(u(&cases[0]["flood_sent"]), 0);
    assert_eq!(r["flood_effect"].as_array().unwrap().len(), 1, "{r:#}");
    let t = &r["latency_target"].as_array().unwrap()[0];
    assert_eq!(f(&t["target_us"]), 2100.0, "{t}");
}

//! X-Plane `RREF` input end to end, on loopback, against the real binaries: `motiond run` with
//! a `format = "xplane-rref"` listener subscribes at `xplane_address`, and
//!
//! - `motiond send --format xplane-rref` (the fake X-Plane) answers it: the daemon receives,
//!   engages and flies the sample flight with `motiond sim-base` as the base, parks, and
//!   cancels its subscription when it stops;
//! - a fake X-Plane in this test, which can fall silent and forget its subscriptions (an
//!   X-Plane restart), shows that the daemon renews the subscription after a silence of more
//!   than 1 s (`xplane_rref::subscription_due`), and only then does the stream resume.
//!
//! Every bound is on counts, with timeouts generous for a loaded 2-core machine; the one lower
//! bound on time (no renewal within 0.9 s of the silence) can only be met later under load.

mod common;

use std::io::{BufRead, BufReader};
use std::net::UdpSocket;
use std::process::{Child, Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use common::{free_udp, Daemon, Settings, BIN};
use motiond_protocol::xplane_rref::{decode_request, RrefFrame, Subscriptions, ANSWER_LEN, COUNT};
use motiond_protocol::MotionState;
use serde_json::Value;

/// The TOML of an extra `[[host]]` listener subscribing at `xplane`.
fn rref_host(xplane: u16) -> String {
    format!(
        "\n[[host]]\nbind = \"127.0.0.1:{}\"\nformat = \"xplane-rref\"\n\
         xplane_address = \"127.0.0.1:{xplane}\"\n",
        free_udp()
    )
}

fn accepted(s: &Value) -> u64 {
    s["host"]["accepted"].as_u64().unwrap_or(0)
}

/// `motiond send --format xplane-rref` as a child, its stderr lines collected.
struct FakeXplaneProcess {
    child: Child,
    lines: Arc<Mutex<Vec<String>>>,
    reader: Option<JoinHandle<()>>,
}

impl FakeXplaneProcess {
    fn start(port: u16) -> FakeXplaneProcess {
        let mut child = Command::new(BIN)
            .args(["send", "--format", "xplane-rref", "--listen"])
            .arg(format!("127.0.0.1:{port}"))
            .args(["--loop", "--speed", "2", "--duration", "300"])
            .stdin(Stdio::null())
            .stdout(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .expect("spawn motiond send");
        let lines = Arc::new(Mutex::new(Vec::new()));
        let stderr = child.stderr.take().expect("stderr piped");
        let l = Arc::clone(&lines);
        let reader = std::thread::spawn(move || {
            for line in BufReader::new(stderr).lines().map_while(Result::ok) {
                l.lock().unwrap().push(line);
            }
        });
        let p = FakeXplaneProcess {
            child,
            lines,
            reader: Some(reader),
        };
        p.wait_line(Duration::from_secs(10), "waiting for RREF subscriptions");
        p
    }

    fn count(&self, what: &str) -> usize {
        self.lines
            .lock()
            .unwrap()
            .iter()
            .filter(|l| l.contains(what))
            .count()
    }

    fn wait_line(&self, timeout: Duration, what: &str) {
        let t0 = Instant::now();
        while self.count(what) == 0 {
            assert!(
                t0.elapsed() < timeout,
                "send never printed {what:?}: {:?}",
                self.lines.lock().unwrap()
            );
            std::thread::sleep(Duration::from_millis(10));
        }
    }
}

impl Drop for FakeXplaneProcess {
    fn drop(&mut self) {
        let _ = self.child.kill();
        let _ = self.child.wait();
        if let Some(r) = self.reader.take() {
            let _ = r.join();
        }
    }
}

#[test]
fn the_daemon_subscribes_to_motiond_send_engages_and_flies() {
    let xplane = free_udp();
    let fake = FakeXplaneProcess::start(xplane);
    let settings = Settings {
        extra: rref_host(xplane),
        ..Settings::default()
    };
    let d = Daemon::start("rref-fly", &settings);
    fake.wait_line(Duration::from_secs(10), "subscribed");
    let s = d.wait_for(Duration::from_secs(20), "RREF samples", |s| {
        accepted(s) > 100 && s["host"]["format"] == "xplane-rref"
    });
    assert_eq!(s["state"], "parked");
    d.engage();
    let at_engage = accepted(&d.status().unwrap());
    // ≥ 4 s of answers at the requested 100 Hz while engaged.
    let s = d.wait_for(Duration::from_secs(60), "400 samples engaged", |s| {
        accepted(s) >= at_engage + 400
    });
    assert_eq!(s["state"], "engaged", "{s:#}");
    assert_eq!(s["fault"], Value::Null, "{s:#}");
    let kinds = s["host"]["rejected_by_kind"].as_object().unwrap();
    // Nothing refused but the first second's gravity judgement and the answers before the
    // whole subscription had been answered (the fake answers after the first request).
    for (kind, n) in kinds {
        assert!(
            kind == "gravity_pending" || (kind == "missing_record" && n.as_u64() < Some(9)),
            "refused {n} as {kind}: {s:#}"
        );
    }
    // The flight moved the base: the engaged commands of leg 0 span more than 5 mm.
    let engaged = MotionState::Engaged.code();
    let leg0: Vec<f64> = d
        .tap
        .commands()
        .iter()
        .filter(|c| c.state == engaged)
        .map(|c| c.lengths_m[0])
        .collect();
    assert!(leg0.len() > 1000, "{} engaged commands", leg0.len());
    let span = leg0.iter().cloned().fold(f64::MIN, f64::max)
        - leg0.iter().cloned().fold(f64::MAX, f64::min);
    assert!(span > 0.005, "leg 0 moved {span} m while engaged");
    d.call("park").expect("park refused");
    d.wait_for(Duration::from_secs(15), "parked", |s| {
        s["state"] == "parked"
    });
    let check = d.finish();
    assert!(check.commands > 2500, "{check:?}");
    // The daemon cancelled its subscription on the way out.
    fake.wait_line(Duration::from_secs(5), "unsubscribed");
}

/// A fake X-Plane in the test: logs every request, answers a level frame at the requested
/// rate, and can fall silent or forget every subscription (a restart).
struct FakeXplane {
    stop: Arc<AtomicBool>,
    silent: Arc<AtomicBool>,
    forget: Arc<AtomicBool>,
    /// Every request: when, and whether it stopped a subscription (frequency 0).
    requests: Arc<Mutex<Vec<(Instant, bool)>>>,
    /// When the newest answer went out.
    last_answer: Arc<Mutex<Option<Instant>>>,
    join: Option<JoinHandle<()>>,
}

impl FakeXplane {
    fn start(port: u16) -> FakeXplane {
        let sock = UdpSocket::bind(("127.0.0.1", port)).expect("fake X-Plane bind");
        sock.set_read_timeout(Some(Duration::from_millis(2)))
            .expect("timeout");
        let (stop, silent, forget) = (Arc::default(), Arc::default(), Arc::default());
        let (requests, last_answer) = (Arc::default(), Arc::default());
        let (st, si, fo) = (Arc::clone(&stop), Arc::clone(&silent), Arc::clone(&forget));
        let (rq, la) = (Arc::clone(&requests), Arc::clone(&last_answer));
        let join = std::thread::spawn(move || serve_fake(sock, st, si, fo, rq, la));
        FakeXplane {
            stop,
            silent,
            forget,
            requests,
            last_answer,
            join: Some(join),
        }
    }

    /// Requests with a frequency (subscribe) or without (stop).
    fn count(&self, stop: bool) -> u64 {
        self.requests
            .lock()
            .unwrap()
            .iter()
            .filter(|(_, s)| *s == stop)
            .count() as u64
    }

    fn subscribed(&self) -> u64 {
        self.count(false)
    }

    /// When the `k`-th subscribe request (0-based) arrived.
    fn subscribe_time(&self, k: u64) -> Instant {
        self.requests
            .lock()
            .unwrap()
            .iter()
            .filter(|(_, s)| !*s)
            .nth(k as usize)
            .map(|(t, _)| *t)
            .expect("request logged")
    }

    /// Wait until `f` holds; panics after `timeout`.
    fn wait(&self, timeout: Duration, what: &str, f: impl Fn(&FakeXplane) -> bool) {
        let t0 = Instant::now();
        while !f(self) {
            assert!(
                t0.elapsed() < timeout,
                "timed out waiting for {what}: {} subscribe, {} stop requests",
                self.count(false),
                self.count(true)
            );
            std::thread::sleep(Duration::from_millis(5));
        }
    }

    /// Silence, from the newest answer to the `k`-th subscribe request.
    fn silence_before(&self, k: u64, last_answer: Instant) -> Duration {
        self.subscribe_time(k).duration_since(last_answer)
    }
}

fn serve_fake(
    sock: UdpSocket,
    stop: Arc<AtomicBool>,
    silent: Arc<AtomicBool>,
    forget: Arc<AtomicBool>,
    requests: Arc<Mutex<Vec<(Instant, bool)>>>,
    last_answer: Arc<Mutex<Option<Instant>>>,
) {
    let mut subs = Subscriptions::default();
    let mut client = None;
    let mut next = Instant::now();
    let mut buf = [0u8; 2048];
    let mut out = [0u8; ANSWER_LEN];
    while !stop.load(Ordering::Relaxed) {
        if forget.swap(false, Ordering::Relaxed) {
            subs = Subscriptions::default();
        }
        if let Ok((n, from)) = sock.recv_from(&mut buf) {
            if let Ok(req) = decode_request(&buf[..n]) {
                requests
                    .lock()
                    .unwrap()
                    .push((Instant::now(), req.is_stop()));
                subs.apply(&req);
                client = Some(from);
            }
        }
        let (Some(to), Some(hz)) = (client, subs.max_freq_hz()) else {
            continue;
        };
        if silent.load(Ordering::Relaxed) || Instant::now() < next {
            continue;
        }
        next = Instant::now() + Duration::from_secs_f64(1.0 / f64::from(hz.max(1)));
        if let Some(n) = subs.write_answer(&RrefFrame::LEVEL, &mut out) {
            if sock.send_to(&out[..n], to).is_ok() {
                *last_answer.lock().unwrap() = Some(Instant::now());
            }
        }
    }
}

impl Drop for FakeXplane {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

/// The renewal policy's bound: no renewal before 1 s of silence after the newest answer
/// (the daemon's clock starts when it decodes the answer, never before it was sent). 5 ms for
/// the two clocks' reading order.
const MIN_SILENCE: Duration = Duration::from_millis(995);

#[test]
fn the_subscription_is_renewed_when_the_stream_stops_and_restarts() {
    let xplane = free_udp();
    let fake = FakeXplane::start(xplane);
    let settings = Settings {
        extra: rref_host(xplane),
        ..Settings::default()
    };
    let d = Daemon::start("rref-renew", &settings);
    let n = COUNT as u64;
    d.wait_for(Duration::from_secs(20), "RREF samples", |s| {
        accepted(s) > 100
    });
    let first = fake.subscribed();
    assert!(first >= n && first % n == 0, "{first} subscribe requests");

    // 1. The stream stops (X-Plane paused its output): renewed after > 1 s of silence.
    fake.silent.store(true, Ordering::Relaxed);
    std::thread::sleep(Duration::from_millis(50));
    let last = fake.last_answer.lock().unwrap().expect("answers sent");
    fake.wait(Duration::from_secs(15), "a renewal", |f| {
        f.subscribed() >= first + n
    });
    let silence = fake.silence_before(first, last);
    assert!(
        silence >= MIN_SILENCE,
        "renewed after {silence:?} of silence"
    );
    let silent_accepted = accepted(&d.status().unwrap());
    fake.silent.store(false, Ordering::Relaxed);
    d.wait_for(Duration::from_secs(20), "the stream back", |s| {
        accepted(s) > silent_accepted + 100
    });

    // 2. X-Plane restarts (forgets every subscription): the renewal brings the stream back.
    fake.forget.store(true, Ordering::Relaxed);
    fake.wait(Duration::from_secs(5), "forgotten", |f| {
        !f.forget.load(Ordering::Relaxed)
    });
    std::thread::sleep(Duration::from_millis(50));
    let last = fake.last_answer.lock().unwrap().expect("answers sent");
    let before = fake.subscribed();
    let forgotten_accepted = accepted(&d.status().unwrap());
    fake.wait(
        Duration::from_secs(15),
        "a renewal after the restart",
        |f| f.subscribed() >= before + n,
    );
    let silence = fake.silence_before(before, last);
    assert!(
        silence >= MIN_SILENCE,
        "renewed after {silence:?} of silence"
    );
    let s = d.wait_for(
        Duration::from_secs(20),
        "the stream after the restart",
        |s| accepted(s) > forgotten_accepted + 100,
    );
    assert_eq!(s["host"]["format"], "xplane-rref");
    assert_eq!(s["state"], "parked", "{s:#}");
    assert_eq!(s["fault"], Value::Null, "{s:#}");
    // Renewals come in whole batches (one request per dataref).
    assert_eq!(fake.subscribed() % n, 0, "{} requests", fake.subscribed());
    assert_eq!(fake.count(true), 0, "stop requests while running");

    // 3. On exit the daemon cancels: one frequency-0 request per dataref, exactly.
    let check = d.finish();
    assert!(check.commands > 500, "{check:?}");
    assert!(
        check.max_velocity_mps < 1e-9,
        "moved while parked: {check:?}"
    );
    fake.wait(Duration::from_secs(5), "the cancellation", |f| {
        f.count(true) >= n
    });
    std::thread::sleep(Duration::from_millis(100));
    assert_eq!(fake.count(true), n);
}

#[test]
fn send_needs_to_except_as_the_fake_xplane() {
    let o = Command::new(BIN)
        .args(["send", "--format", "fgfs", "--quiet"])
        .output()
        .expect("run motiond send");
    assert_eq!(o.status.code(), Some(1));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("--to is required with --format fgfs"), "{err}");
    // As the fake X-Plane it listens instead, and ends at --duration with its counts.
    let o = Command::new(BIN)
        .args(["send", "--format", "xplane-rref", "--duration", "0.3"])
        .arg("--listen")
        .arg(format!("127.0.0.1:{}", free_udp()))
        .output()
        .expect("run motiond send");
    assert!(o.status.success());
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(
        err.contains("0 answers to 0 clients; requests: 0 subscribe, 0 unsubscribe"),
        "{err}"
    );
}

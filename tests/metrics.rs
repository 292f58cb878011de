//! The Prometheus endpoint end to end: the real `motiond run` with `[metrics]` on loopback,
//! scraped over plain HTTP/1.1 (harness in `tests/common/`).

mod common;

use std::collections::BTreeMap;
use std::io::{Read, Write};
use std::net::{TcpStream, UdpSocket};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use common::{config_text, free_tcp, temp_dir, Daemon, HostSender, Ports, Settings, BIN};

/// One HTTP answer: status code, headers (lower-case names), body.
struct Answer {
    status: u16,
    headers: BTreeMap<String, String>,
    body: String,
}

fn get(port: u16, path: &str, token: Option<&str>) -> std::io::Result<Answer> {
    let mut s = TcpStream::connect(("127.0.0.1", port))?;
    s.set_read_timeout(Some(Duration::from_secs(10)))?;
    let auth = token.map_or(String::new(), |t| format!("Authorization: Bearer {t}\r\n"));
    write!(
        s,
        "GET {path} HTTP/1.1\r\nHost: 127.0.0.1\r\n{auth}Connection: close\r\n\r\n"
    )?;
    let mut raw = String::new();
    s.read_to_string(&mut raw)?;
    let (head, body) = raw.split_once("\r\n\r\n").unwrap_or((&raw, ""));
    let mut lines = head.lines();
    let status = lines
        .next()
        .and_then(|l| l.split_whitespace().nth(1))
        .and_then(|c| c.parse().ok())
        .unwrap_or(0);
    let headers = lines
        .filter_map(|l| l.split_once(':'))
        .map(|(k, v)| (k.trim().to_ascii_lowercase(), v.trim().to_owned()))
        .collect();
    Ok(Answer {
        status,
        headers,
        body: body.to_owned(),
    })
}

/// The samples of an exposition: `name{labels}` → value.
fn samples(text: &str) -> BTreeMap<String, f64> {
    text.lines()
        .filter(|l| !l.starts_with('#') && !l.is_empty())
        .filter_map(|l| {
            let (k, v) = l.rsplit_once(' ')?;
            Some((k.to_owned(), v.parse().ok()?))
        })
        .collect()
}

fn sample(m: &BTreeMap<String, f64>, key: &str) -> f64 {
    *m.get(key).unwrap_or_else(|| panic!("no sample {key}"))
}

/// The cumulative bucket counts of histogram `name`, in the order of their bounds.
fn buckets(m: &BTreeMap<String, f64>, name: &str) -> Vec<(f64, f64)> {
    let prefix = format!("{name}_bucket{{le=\"");
    let mut b: Vec<(f64, f64)> = m
        .iter()
        .filter_map(|(k, v)| {
            let le = k.strip_prefix(&prefix)?.strip_suffix("\"}")?;
            let bound = if le == "+Inf" {
                f64::INFINITY
            } else {
                le.parse().ok()?
            };
            Some((bound, *v))
        })
        .collect();
    b.sort_by(|a, c| a.0.total_cmp(&c.0));
    b
}

fn assert_histogram(m: &BTreeMap<String, f64>, name: &str, min_count: f64) {
    let b = buckets(m, name);
    assert_eq!(b.len(), 17, "{name}: 16 bounds and +Inf: {b:?}");
    assert!(
        b.windows(2).all(|w| w[0].1 <= w[1].1),
        "{name} not cumulative: {b:?}"
    );
    let count = sample(m, &format!("{name}_count"));
    assert_eq!(
        b[16],
        (f64::INFINITY, count),
        "{name}: +Inf bucket is the count"
    );
    assert!(count >= min_count, "{name}: {count} samples");
    let sum = sample(m, &format!("{name}_sum"));
    // Every value lies in (0, 60 s]: the sum is positive and below count × 60 s.
    assert!(
        sum > 0.0 && sum <= 60.0 * count,
        "{name}: sum {sum} of {count}"
    );
}

fn metrics_section(port: u16) -> String {
    format!("\n[metrics]\nenabled = true\nbind = \"127.0.0.1:{port}\"\n")
}

#[test]
fn a_scrape_reports_state_counters_and_loop_histograms() {
    let port = free_tcp();
    let d = Daemon::start(
        "metrics",
        &Settings {
            extra: metrics_section(port),
            ..Settings::default()
        },
    );
    let parked = samples(&get(port, "/metrics", None).unwrap().body);
    assert_eq!(sample(&parked, "motiond_state{state=\"parked\"}"), 1.0);
    assert_eq!(sample(&parked, "motiond_state{state=\"engaged\"}"), 0.0);

    let host = HostSender::start(d.ports.host, 60.0, 1, 0);
    d.engage();
    // Garbage on the host port: refused and counted by kind.
    let junk = UdpSocket::bind("127.0.0.1:0").unwrap();
    for _ in 0..7 {
        junk.send_to(&[0u8; 13], ("127.0.0.1", d.ports.host))
            .unwrap();
    }
    std::thread::sleep(Duration::from_millis(1500));
    let a = get(port, "/metrics", None).unwrap();
    let status = d.status().unwrap();
    assert_eq!(a.status, 200, "{}", a.body);
    assert!(
        a.headers["content-type"].starts_with("application/openmetrics-text"),
        "{:?}",
        a.headers
    );
    assert_eq!(a.body.lines().last(), Some("# EOF"));
    let m = samples(&a.body);
    // Exactly one state is current: engaged.
    let states: Vec<_> = m
        .iter()
        .filter(|(k, _)| k.starts_with("motiond_state{"))
        .collect();
    assert_eq!(states.len(), 7, "{states:?}");
    assert_eq!(states.iter().map(|(_, v)| **v).sum::<f64>(), 1.0);
    assert_eq!(sample(&m, "motiond_state{state=\"engaged\"}"), 1.0);
    assert!(
        !m.keys().any(|k| k.starts_with("motiond_fault{")),
        "no fault latched"
    );
    assert_eq!(sample(&m, "motiond_host_live"), 1.0);
    // Counters: the scrape came before the status, so the status has at least as many.
    let accepted = sample(&m, "motiond_host_packets_accepted_total");
    assert!(
        accepted >= 60.0,
        "{accepted} host packets in ≥ 1.5 s at 60 Hz"
    );
    assert!(accepted <= status["host"]["accepted"].as_f64().unwrap());
    let rejected: f64 = m
        .iter()
        .filter(|(k, _)| k.starts_with("motiond_host_packets_rejected_total{kind="))
        .map(|(_, v)| v)
        .sum();
    assert_eq!(rejected, 7.0, "every junk datagram refused once");
    let ticks = sample(&m, "motiond_loop_ticks_total");
    assert!(ticks >= 500.0, "{ticks} ticks");
    assert!(ticks <= status["loop"]["ticks"].as_f64().unwrap());
    assert!(sample(&m, "motiond_driver_feedback_received_total") >= 500.0);
    assert_eq!(sample(&m, "motiond_driver_fault_bits"), 0.0);
    for name in [
        "motiond_limited_ticks_total",
        "motiond_limiter_acted_ticks_total",
        "motiond_limiter_acted_after_stall_or_start_ticks_total",
        "motiond_host_events_total{kind=\"pause\"}",
        "motiond_host_events_total{kind=\"jump\"}",
        "motiond_host_events_total{kind=\"restart\"}",
        "motiond_driver_send_failures_total",
        "motiond_loop_overruns_total",
        "motiond_loop_skipped_ticks_total",
        "motiond_record_dropped_total",
    ] {
        assert!(sample(&m, name) >= 0.0, "{name}");
    }
    assert!(sample(&m, "motiond_uptime_seconds") > 1.0);
    assert_eq!(sample(&m, "motiond_intensity"), 1.0);
    assert_eq!(sample(&m, "motiond_intensity_target"), 1.0);
    assert_eq!(sample(&m, "motiond_host_event_active"), 0.0);
    assert_eq!(
        sample(&m, "motiond_limiter_acted_ticks_total")
            + sample(&m, "motiond_limiter_acted_after_stall_or_start_ticks_total"),
        sample(&m, "motiond_limited_ticks_total"),
        "the split adds up (one scrape, one snapshot)"
    );
    assert_histogram(&m, "motiond_loop_lateness_seconds", 500.0);
    assert_histogram(&m, "motiond_loop_compute_seconds", 500.0);
    assert_histogram(&m, "motiond_host_to_command_latency_seconds", 30.0);
    // Other paths and methods are not served.
    assert_eq!(get(port, "/", None).unwrap().status, 404);
    host.stop();
    d.finish();
}

#[test]
fn with_a_token_every_scrape_must_carry_it() {
    let (port, ports) = (free_tcp(), Ports::fresh());
    let dir = temp_dir("metrics-token");
    let text = config_text(
        &Settings {
            extra: metrics_section(port),
            // (The harness template writes `control.token` from this.)
            token: "s3cret".into(),
            ..Settings::default()
        },
        &ports,
    );
    let path = dir.join("motiond.toml");
    std::fs::write(&path, text).unwrap();
    let mut child = Command::new(BIN)
        .args(["run", "--config"])
        .arg(&path)
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    let first = loop {
        match get(port, "/metrics", None) {
            Ok(a) => break a,
            Err(_) if t0.elapsed() < Duration::from_secs(20) => {
                std::thread::sleep(Duration::from_millis(50))
            }
            Err(e) => panic!("no metrics endpoint: {e}"),
        }
    };
    assert_eq!(first.status, 401, "{}", first.body);
    assert_eq!(get(port, "/metrics", Some("wrong")).unwrap().status, 401);
    let ok = get(port, "/metrics", Some("s3cret")).unwrap();
    assert_eq!(ok.status, 200);
    // No driver in this test: nothing is known of the base, so it is not "parked".
    assert_eq!(
        sample(&samples(&ok.body), "motiond_state{state=\"unparked\"}"),
        1.0
    );
    // SAFETY: a signal to our own child, by its pid.
    unsafe { libc::kill(child.id() as libc::pid_t, libc::SIGTERM) };
    let _ = child.wait();
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_non_loopback_endpoint_without_a_token_is_refused() {
    let dir = temp_dir("metrics-open");
    let path = dir.join("motiond.toml");
    std::fs::write(
        &path,
        "[metrics]\nenabled = true\nbind = \"0.0.0.0:47301\"\n",
    )
    .unwrap();
    let out = Command::new(BIN)
        .args(["check-config", "--config"])
        .arg(&path)
        .env_remove("RUST_LOG")
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(1));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("control.token") && err.contains("metrics.bind"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

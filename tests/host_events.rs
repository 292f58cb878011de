//! Issue 12 item 4 against the real binary on loopback: `ctl intensity` (status shows the
//! target and the current value, the felt cue scales, the command is in the audit trail),
//! and a teleport and a pause injected by `motiond send` (faded out and back in, never
//! cued). Per-tick numbers come from the daemon's own recording (`[record]`).

mod common;

use std::collections::HashMap;
use std::net::UdpSocket;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::Arc;
use std::time::{Duration, Instant};

use common::{packet, Daemon, Settings, BIN};
use motiond_core::{AircraftState, G};
use serde_json::Value;

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn u(v: &Value) -> u64 {
    v.as_u64().unwrap_or(u64::MAX)
}

/// A recording path of its own for this test.
fn record_path(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("motiond-e2e-{name}-{}.csv", std::process::id()))
}

/// The daemon with its recording and the default 2 s fade.
fn start(name: &str, record: &Path) -> Daemon {
    Daemon::start(
        name,
        &Settings {
            extra: format!("[record]\npath = {:?}\n", record.display().to_string()),
            fade_s: FADE_S,
            ..Settings::default()
        },
    )
}

/// `host_watchdog.fade_s` (the default).
const FADE_S: f64 = 2.0;

/// The daemon's newest recording: its columns by name.
struct Recording {
    cols: HashMap<String, usize>,
    rows: Vec<Vec<f64>>,
}

impl Recording {
    fn read(record: &Path) -> Recording {
        let newest = motiond_config::record_files::newest(record).expect("a recording");
        let text = std::fs::read_to_string(&newest).expect("read the recording");
        let mut lines = text.lines();
        let cols = lines
            .next()
            .expect("header")
            .split(',')
            .enumerate()
            .map(|(i, c)| (c.to_owned(), i))
            .collect();
        // Text columns (phase, state) read as NaN.
        let rows = lines
            .map(|l| {
                l.split(',')
                    .map(|v| v.parse().unwrap_or(f64::NAN))
                    .collect()
            })
            .collect();
        let _ = std::fs::remove_file(newest);
        Recording { cols, rows }
    }

    fn col(&self, name: &str) -> Vec<f64> {
        let i = self.cols[name];
        self.rows.iter().map(|r| r[i]).collect()
    }

    /// The cab's angular rates from the commanded attitude, per row (0 for the first).
    fn cab_rates(&self) -> Vec<[f64; 3]> {
        let t = self.col("t_s");
        let (phi, theta, psi) = (
            self.col("phi_rad_cmd"),
            self.col("theta_rad_cmd"),
            self.col("psi_rad_cmd"),
        );
        let a: Vec<[f64; 3]> = (0..t.len()).map(|k| [phi[k], theta[k], psi[k]]).collect();
        let mut out = vec![[0.0; 3]; t.len()];
        for k in 1..t.len() {
            let dt = t[k] - t[k - 1];
            if dt > 0.0 {
                out[k] = std::array::from_fn(|i| (a[k][i] - a[k - 1][i]) / dt);
            }
        }
        out
    }
}

/// A host streaming a roll-rate sinusoid (0.1 rad/s at 0.5 Hz) as native packets at 60 Hz.
struct Sine {
    stop: Arc<AtomicBool>,
    join: Option<std::thread::JoinHandle<()>>,
}

impl Sine {
    fn start(port: u16) -> Sine {
        let stop = Arc::new(AtomicBool::new(false));
        let s = Arc::clone(&stop);
        let join = std::thread::spawn(move || {
            let sock = UdpSocket::bind("127.0.0.1:0").expect("bind");
            let t0 = Instant::now();
            let mut k = 0u32;
            while !s.load(Ordering::Relaxed) {
                let t = f64::from(k) / 60.0;
                if let Some(w) =
                    (t0 + Duration::from_secs_f64(t)).checked_duration_since(Instant::now())
                {
                    std::thread::sleep(w);
                }
                let mut st = AircraftState::level();
                st.rates_radps.x = 0.1 * (std::f64::consts::TAU * 0.5 * t).sin();
                st.specific_force_mps2.z = -G + 1e-4 * (3.0 * t).sin();
                // `packet` stamps host time seq/120: a running clock.
                let _ = sock.send_to(&packet(k, &st), ("127.0.0.1", port));
                k += 1;
            }
        });
        Sine {
            stop,
            join: Some(join),
        }
    }
}

impl Drop for Sine {
    fn drop(&mut self) {
        self.stop.store(true, Ordering::Relaxed);
        if let Some(j) = self.join.take() {
            let _ = j.join();
        }
    }
}

/// `motiond ctl ARGS --addr …`: exit status and stdout.
fn ctl(d: &Daemon, args: &[&str]) -> (i32, String) {
    let out = Command::new(BIN)
        .arg("ctl")
        .args(args)
        .args(["--addr", &format!("127.0.0.1:{}", d.ports.control)])
        .output()
        .expect("run motiond ctl");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
    )
}

fn rms(rates: &[[f64; 3]], t: &[f64], from: f64, to: f64) -> f64 {
    let v: Vec<f64> = rates
        .iter()
        .zip(t)
        .filter(|(_, t)| **t >= from && **t < to)
        .map(|(r, _)| r[0] * r[0])
        .collect();
    assert!(v.len() > 1000, "{} rows in [{from}, {to})", v.len());
    (v.iter().sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn ctl_intensity_scales_the_felt_cue_blended_and_is_reported_and_audited() {
    let record = record_path("intensity");
    let d = start("intensity", &record);
    d.engage();
    let host = Sine::start(d.ports.host);
    // The cue faded in (1 s) and the washout settled on the sinusoid.
    d.wait_for(Duration::from_secs(10), "full cue", |s| {
        f(&s["cue_gain"]) == 1.0
    });
    std::thread::sleep(Duration::from_secs(5));
    let before = d.status().expect("status");
    assert_eq!(
        before["intensity"],
        serde_json::json!({"target": 1.0, "current": 1.0})
    );
    let (code, out) = ctl(&d, &["intensity", "0.6", "--json"]);
    assert_eq!(code, 0, "{out}");
    let r: Value = serde_json::from_str(&out).expect("json");
    assert_eq!(f(&r["target"]), 0.6, "{r}");
    assert!((0.6..=1.0).contains(&f(&r["current"])), "{r}");
    let s = d.status().expect("status");
    assert_eq!(f(&s["intensity"]["target"]), 0.6);
    assert!(
        (0.6..=1.0).contains(&f(&s["intensity"]["current"])),
        "{s:#}"
    );
    assert_eq!(s["state"], "engaged", "set while engaged");
    let after = d.wait_for(Duration::from_secs(5), "blended", |s| {
        f(&s["intensity"]["current"]) == 0.6
    });
    std::thread::sleep(Duration::from_secs(5));
    // Refused outside [0, 1]; `ctl intensity` alone prints both values.
    let (code, _) = ctl(&d, &["intensity", "1.5"]);
    assert_eq!(code, 1, "1.5 accepted");
    let (code, out) = ctl(&d, &["intensity"]);
    assert_eq!(code, 0);
    assert!(out.contains("target 0.6 current 0.6"), "{out}");
    drop(host);
    let log = d.log();
    assert!(
        log.lines().any(|l| l.contains("control command accepted")
            && l.contains("intensity")
            && l.contains("tcp:")),
        "the audit trail names the command and its client:\n{log}"
    );
    let rate = f(&before["loop"]["rate_hz"]);
    let (t_before, t_after) = (f(&before["tick"]) / rate, f(&after["tick"]) / rate);
    d.finish();
    // The felt roll rate over whole periods (2 s) before the command and after the blend.
    let rec = Recording::read(&record);
    let (t, rates) = (rec.col("t_s"), rec.cab_rates());
    let full = rms(&rates, &t, t_before - 4.0, t_before);
    let reduced = rms(&rates, &t, t_after + 0.5, t_after + 4.5);
    let ratio = reduced / full;
    println!("felt roll rate RMS {full:.4} → {reduced:.4} rad/s: {ratio:.3}");
    assert!(full > 0.02, "{full}");
    assert!((ratio - 0.6).abs() < 0.05, "{ratio}");
}

#[test]
fn a_teleport_and_a_pause_from_motiond_send_are_faded_out_and_back_in_never_cued() {
    let record = record_path("hostevents");
    let d = start("hostevents", &record);
    d.engage();
    let flight = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../data/jsbsim-737-doublets.csv");
    let mut send = Command::new(BIN)
        .args(["send", "--format", "native", "--quiet", "--input"])
        .arg(&flight)
        .args(["--to", &format!("127.0.0.1:{}", d.ports.host)])
        .args([
            "--teleport-at",
            "10",
            "--pause-at",
            "16",
            "--pause-for",
            "2.5",
        ])
        .args(["--duration", "24"])
        .stdout(Stdio::null())
        .spawn()
        .expect("motiond send");
    // During the pause the packets keep coming: the host is live, the cue faded out for it.
    let s = d.wait_for(Duration::from_secs(40), "the pause", |s| {
        s["host_events"]["active"] == "pause"
    });
    assert_eq!(s["host"]["lost"], false, "{s:#}");
    let status = send.wait().expect("send ends");
    assert!(status.success());
    let s = d.status().expect("status");
    let ev = &s["host_events"];
    assert_eq!(
        (u(&ev["jumps"]), u(&ev["pauses"]), u(&ev["restarts"])),
        (1, 1, 0),
        "{ev}"
    );
    assert_eq!(s["fault"], Value::Null);
    d.finish();

    let rec = Recording::read(&record);
    let (t, gain, fz) = (
        rec.col("t_s"),
        rec.col("cue_gain"),
        rec.col("fz_pilot_mps2"),
    );
    let rates = rec.cab_rates();
    let peak = |from: f64, to: f64| {
        rates
            .iter()
            .zip(&t)
            .filter(|(_, t)| **t >= from && **t < to)
            .map(|(r, _)| r.iter().fold(0.0f64, |a, v| a.max(v.abs())))
            .fold(0.0, f64::max)
    };
    // The teleport: the jolt's first row.
    let j = fz
        .iter()
        .position(|v| *v < -2.5 * G)
        .expect("the jolt was recorded");
    let tj = t[j];
    let flying = peak(tj - 4.0, tj);
    let after = peak(tj, tj + 1.0);
    // The fade's own rate: the min-jerk gain's peak slope (1.875 / fade_s) times the cab's
    // attitude when it starts.
    let tilt = ["phi_rad_cmd", "theta_rad_cmd", "psi_rad_cmd"]
        .map(|c| rec.col(c)[j].abs())
        .into_iter()
        .fold(0.0, f64::max);
    let fade_rate = 1.875 / FADE_S * tilt;
    println!(
        "teleport at {tj:.2} s: peak cab rate {:.2}°/s before, {:.2}°/s in the second after \
         (the fade of a {:.2}° attitude alone: {:.2}°/s)",
        flying.to_degrees(),
        after.to_degrees(),
        tilt.to_degrees(),
        fade_rate.to_degrees()
    );
    // Never cued: the second after it moves the cab no faster than the flight before did
    // plus the fade of where the cab was (the jolt undetected: 14°/s, engine test
    // `a_teleport_is_faded_out_and_back_in_never_cued`).
    assert!(
        after <= 1.1 * (flying + fade_rate) + 0.5f64.to_radians(),
        "{after} vs {flying} + {fade_rate}"
    );
    // Faded out (the 2 s fade) and back in.
    let gain_at = |time: f64| {
        t.iter()
            .position(|x| *x >= time)
            .map_or(f64::NAN, |k| gain[k])
    };
    assert_eq!(gain_at(tj - 0.01), 1.0);
    let fade_rows = (FADE_S * 500.0) as usize;
    assert!(gain[j..]
        .iter()
        .take(fade_rows - 10)
        .zip(gain[j + 1..].iter())
        .all(|(a, b)| b <= a));
    // At 0 (the washout reset) once the fade is through; back up from there at once, the
    // host having sent normal samples for more than resume_after_ms (1 s).
    let zero = t
        .iter()
        .zip(&gain)
        .position(|(x, g)| *x >= tj && *g == 0.0)
        .map(|k| t[k]);
    assert!(
        // (Later only by ticks a stalled machine skipped.)
        zero.is_some_and(|z| z <= tj + FADE_S + 0.5),
        "{zero:?} {tj}"
    );
    let back = t
        .iter()
        .zip(&gain)
        .find(|(x, g)| **x > tj + FADE_S && **g == 1.0);
    assert!(back.is_some(), "the cue came back after the teleport");
    // The pause: the rows whose input is the flight's sample at 16 s (the one the paused
    // host repeats); the gain reaches 0 within the 250 ms freeze, a frame, the fade (and
    // slack), and comes back after.
    let text = std::fs::read_to_string(&flight).expect("flight");
    let samples: Vec<Vec<f64>> = text
        .lines()
        .skip(1)
        .map(|l| {
            l.split(',')
                .map(|v| v.parse().unwrap_or(f64::NAN))
                .collect()
        })
        .collect();
    let t0 = samples[0][0];
    let frozen = samples
        .iter()
        .rev()
        .find(|r| r[0] <= t0 + 16.0)
        .expect("the sample at 16 s");
    let (fx, fzc, pc) = (
        rec.col("fx_pilot_mps2"),
        rec.col("fz_pilot_mps2"),
        rec.col("p_rad_s"),
    );
    let p = (0..t.len())
        .find(|&k| t[k] > tj && fx[k] == frozen[2] && fzc[k] == frozen[4] && pc[k] == frozen[5])
        .expect("the paused host's sample was recorded");
    let tp = t[p];
    assert!(tp > tj + 2.0, "{tp} {tj}");
    // Detected 250 ms after the freeze (at the next packet), faded over FADE_S; slack for
    // a busy machine (a late sender or catch-up ticks).
    let zero = t
        .iter()
        .zip(&gain)
        .find(|(x, g)| **x >= tp && **g == 0.0)
        .map(|(x, _)| *x)
        .expect("faded out for the pause");
    assert!(zero <= tp + 0.25 + FADE_S + 0.5, "{zero} {tp}");
    // At rest while paused, after the fade.
    assert!(peak(zero, tp + 2.45) < 1e-6, "{}", peak(zero, tp + 2.45));
    let back = t
        .iter()
        .zip(&gain)
        .find(|(x, g)| **x > tp + 2.5 && **g == 1.0);
    assert!(back.is_some(), "the cue came back after the pause");
}

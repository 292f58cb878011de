//! The demo through the real daemon: `motiond run`, `motiond sim-base` and `motiond send`
//! started as child processes of this binary on free loopback ports, driven through
//! `motiond ctl` (engage, status, park), then stopped (SIGTERM) and their recording read back.
//!
//! The daemon runs in real time: engage and park take `safety.engage_s` / `park_s` of wall
//! time whatever `--speed` is, and `--speed X` plays the flight X times faster into the
//! daemon (the washout then sees an X-times faster flight).

use std::net::{SocketAddr, TcpListener, UdpSocket};
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use motiond_config::{Config, HostSection};
use serde_json::Value;

/// How to run the daemon demo.
#[derive(Debug, Clone)]
pub struct DaemonOptions {
    /// This binary.
    pub exe: PathBuf,
    /// Where the config, logs and recording go.
    pub out: PathBuf,
    /// A flight CSV for `motiond send` (None: the bundled one).
    pub input: Option<PathBuf>,
    /// Host stream time scale.
    pub speed: f64,
    /// Progress on stderr.
    pub progress: bool,
}

/// What the daemon demo produced.
#[derive(Debug)]
pub struct DaemonRun {
    /// The daemon's recording file.
    pub record: PathBuf,
    /// The last status (JSON) before stopping.
    pub status: Value,
    /// Faults seen (state `fault` or a latched fault at any poll).
    pub faults: Vec<String>,
    /// Wall-clock duration, s.
    pub wall_s: f64,
}

/// Why the daemon demo could not run.
#[derive(Debug, thiserror::Error)]
pub enum DaemonRunError {
    #[error("{0}: {1}")]
    Io(String, std::io::Error),
    #[error("writing the demo configuration: {0}")]
    Config(String),
    #[error("{0}")]
    Timeout(String),
    #[error("`motiond {what}` exited early with {status} (see {log})")]
    ChildExited {
        what: &'static str,
        status: std::process::ExitStatus,
        log: String,
    },
}

/// A child that is stopped (SIGTERM, then SIGKILL) when dropped.
struct Managed {
    child: Child,
    what: &'static str,
    log: PathBuf,
}

impl Managed {
    fn spawn(
        exe: &Path,
        what: &'static str,
        args: &[String],
        log: PathBuf,
    ) -> Result<Managed, DaemonRunError> {
        let file = std::fs::File::create(&log)
            .map_err(|e| DaemonRunError::Io(log.display().to_string(), e))?;
        let err = file
            .try_clone()
            .map_err(|e| DaemonRunError::Io(log.display().to_string(), e))?;
        let child = Command::new(exe)
            .args(args)
            .stdin(Stdio::null())
            .stdout(file)
            .stderr(err)
            .spawn()
            .map_err(|e| DaemonRunError::Io(format!("starting motiond {what}"), e))?;
        Ok(Managed { child, what, log })
    }

    fn check_alive(&mut self) -> Result<(), DaemonRunError> {
        match self.child.try_wait() {
            Ok(Some(status)) => Err(DaemonRunError::ChildExited {
                what: self.what,
                status,
                log: self.log.display().to_string(),
            }),
            _ => Ok(()),
        }
    }

    fn finished(&mut self) -> bool {
        matches!(self.child.try_wait(), Ok(Some(_)))
    }

    /// SIGTERM, wait up to `grace`, then SIGKILL.
    fn stop(&mut self, grace: Duration) {
        if self.finished() {
            return;
        }
        if let Ok(pid) = libc::pid_t::try_from(self.child.id()) {
            // SAFETY: sending a signal to our own child process by its pid.
            unsafe {
                libc::kill(pid, libc::SIGTERM);
            }
        }
        let end = Instant::now() + grace;
        while Instant::now() < end {
            if self.finished() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl Drop for Managed {
    fn drop(&mut self) {
        self.stop(Duration::from_secs(2));
    }
}

fn free_udp() -> Result<SocketAddr, DaemonRunError> {
    UdpSocket::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .map_err(|e| DaemonRunError::Io("finding a free UDP port".into(), e))
}

fn free_tcp() -> Result<SocketAddr, DaemonRunError> {
    TcpListener::bind("127.0.0.1:0")
        .and_then(|s| s.local_addr())
        .map_err(|e| DaemonRunError::Io("finding a free TCP port".into(), e))
}

/// `motiond ctl ACTION --json --addr A`; the parsed JSON output, if any.
fn ctl(exe: &Path, action: &str, addr: SocketAddr) -> Option<Value> {
    let out = Command::new(exe)
        .args(["ctl", action, "--json", "--addr", &addr.to_string()])
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .output()
        .ok()?;
    serde_json::from_slice(&out.stdout).ok()
}

fn state_of(status: &Value) -> &str {
    status.get("state").and_then(Value::as_str).unwrap_or("?")
}

/// The loopback addresses of one demo.
struct Addrs {
    host: SocketAddr,
    control: SocketAddr,
}

/// The demo's configuration (free loopback ports, a recording), written to the output
/// directory; returns it, its path and the addresses.
fn write_config(
    base: &Config,
    opts: &DaemonOptions,
    record: &Path,
) -> Result<(Config, String, Addrs), DaemonRunError> {
    let host = free_udp()?;
    let command = free_udp()?;
    let feedback = free_udp()?;
    let control = free_tcp()?;
    let mut config = base.clone();
    config.host = vec![HostSection {
        bind: host,
        ..HostSection::default()
    }];
    config.driver.command_to = command;
    config.driver.feedback_bind = feedback;
    config.control.bind = control;
    // The file is read back by `motiond run --config`, which takes a relative path in it as
    // relative to the file's own directory (`opts.out`), not to this process's directory:
    // write the paths absolute (the default `--out motiond-demo` is relative).
    config.record.path = absolute(record)?;
    if !config.geometry.file.as_os_str().is_empty() {
        config.geometry.file = absolute(&config.geometry.file)?;
    }
    config.log.filter = "warn".into();
    let text = toml::to_string(&config).map_err(|e| DaemonRunError::Config(e.to_string()))?;
    let config_path = opts.out.join("demo-config.toml");
    std::fs::write(&config_path, text)
        .map_err(|e| DaemonRunError::Io(config_path.display().to_string(), e))?;
    let cfg = config_path.display().to_string();
    Ok((config, cfg, Addrs { host, control }))
}

/// `path` made absolute against the current directory (not resolved: it need not exist yet).
fn absolute(path: &Path) -> Result<PathBuf, DaemonRunError> {
    std::path::absolute(path).map_err(|e| DaemonRunError::Io(path.display().to_string(), e))
}

/// `motiond send` of the flight to `host`, led in while the base engages.
fn spawn_sender(
    opts: &DaemonOptions,
    host: SocketAddr,
    lead_in: f64,
) -> Result<Managed, DaemonRunError> {
    let mut send_args: Vec<String> = ["send", "--to", &host.to_string(), "--format", "native"]
        .map(String::from)
        .to_vec();
    send_args.extend(["--speed".into(), opts.speed.to_string()]);
    send_args.extend(["--lead-in".into(), lead_in.to_string(), "--quiet".into()]);
    if let Some(input) = &opts.input {
        send_args.extend(["--input".into(), input.display().to_string()]);
    }
    Managed::spawn(&opts.exe, "send", &send_args, opts.out.join("send.log"))
}

/// The three processes of the demo.
struct Procs {
    base: Managed,
    daemon: Managed,
    sender: Option<Managed>,
}

/// Fly: poll the status until the sender has played the whole flight.
fn fly_flight(
    opts: &DaemonOptions,
    control: SocketAddr,
    procs: &mut Procs,
    wall: Instant,
    status: &mut Value,
    faults: &mut Vec<String>,
) -> Result<(), DaemonRunError> {
    let mut last_progress = Instant::now() - Duration::from_secs(10);
    loop {
        if let Some(s) = ctl(&opts.exe, "status", control) {
            note_faults(&s, faults);
            if opts.progress && last_progress.elapsed() >= Duration::from_secs(1) {
                last_progress = Instant::now();
                eprintln!(
                    "demo [{:6.1} s wall] {}",
                    wall.elapsed().as_secs_f64(),
                    line(&s)
                );
            }
            *status = s;
        }
        procs.daemon.check_alive()?;
        procs.base.check_alive()?;
        if procs.sender.as_mut().is_none_or(Managed::finished) {
            return Ok(());
        }
        if wall.elapsed() > Duration::from_secs(3600) {
            return Err(DaemonRunError::Timeout(
                "the flight took over an hour".into(),
            ));
        }
        std::thread::sleep(Duration::from_millis(250));
    }
}

/// Park and wait for the base to be down.
fn park(
    opts: &DaemonOptions,
    control: SocketAddr,
    config: &Config,
    procs: &mut Procs,
    wall: Instant,
    status: &mut Value,
    faults: &mut Vec<String>,
) {
    let _ = ctl(&opts.exe, "park", control);
    let park_wait = Duration::from_secs_f64(config.safety.park_s + 10.0);
    let parked = wait_for(
        &opts.exe,
        control,
        park_wait,
        "the park",
        |s| matches!(state_of(s), "parked" | "fault"),
        &mut procs.daemon,
    );
    match parked {
        Ok(s) => {
            note_faults(&s, faults);
            *status = s;
        }
        Err(e) => faults.push(e.to_string()),
    }
    if opts.progress {
        eprintln!(
            "demo [{:6.1} s wall] {}",
            wall.elapsed().as_secs_f64(),
            line(status)
        );
    }
}

/// Fly the demo through the daemon.
pub fn fly(base: &Config, opts: &DaemonOptions) -> Result<DaemonRun, DaemonRunError> {
    let wall = Instant::now();
    let record = opts.out.join("daemon-record.csv");
    // The daemon writes a new `daemon-record-<UTC time>.csv` next to `record.path` at every
    // start (never overwriting one): clear the earlier demos' recordings.
    for (old, _) in motiond_config::record_files::recordings(&record).unwrap_or_default() {
        let _ = std::fs::remove_file(old);
    }
    let (config, cfg, addrs) = write_config(base, opts, &record)?;
    let control = addrs.control;
    let base_proc = Managed::spawn(
        &opts.exe,
        "sim-base",
        &["sim-base", "--config", &cfg, "--no-stdin", "--quiet"].map(String::from),
        opts.out.join("sim-base.log"),
    )?;
    let daemon = Managed::spawn(
        &opts.exe,
        "run",
        &["run", "--config", &cfg].map(String::from),
        opts.out.join("daemon.log"),
    )?;
    let mut procs = Procs {
        base: base_proc,
        daemon,
        sender: None,
    };
    let mut faults = Vec::new();
    let mut status = wait_for(
        &opts.exe,
        control,
        Duration::from_secs(15),
        "the daemon's control socket",
        |_| true,
        &mut procs.daemon,
    )?;
    procs.base.check_alive()?;
    procs.sender = Some(spawn_sender(
        opts,
        addrs.host,
        config.safety.engage_s + 1.0,
    )?);
    // Let the first host packets arrive, then engage.
    std::thread::sleep(Duration::from_millis(300));
    if let Some(reply) = ctl(&opts.exe, "engage", control) {
        if opts.progress {
            eprintln!("demo: engage → {}", reply);
        }
    }
    fly_flight(opts, control, &mut procs, wall, &mut status, &mut faults)?;
    park(
        opts,
        control,
        &config,
        &mut procs,
        wall,
        &mut status,
        &mut faults,
    );
    // Stop everything; the daemon flushes its recording on SIGTERM.
    drop(procs.sender.take());
    procs.daemon.stop(Duration::from_secs_f64(
        config.shutdown.park_timeout_s + 5.0,
    ));
    procs.base.stop(Duration::from_secs(2));
    Ok(DaemonRun {
        record: motiond_config::record_files::newest(&record).unwrap_or(record),
        status,
        faults,
        wall_s: wall.elapsed().as_secs_f64(),
    })
}

fn wait_for(
    exe: &Path,
    control: SocketAddr,
    timeout: Duration,
    what: &str,
    done: impl Fn(&Value) -> bool,
    daemon: &mut Managed,
) -> Result<Value, DaemonRunError> {
    let end = Instant::now() + timeout;
    while Instant::now() < end {
        daemon.check_alive()?;
        if let Some(s) = ctl(exe, "status", control) {
            if done(&s) {
                return Ok(s);
            }
        }
        std::thread::sleep(Duration::from_millis(200));
    }
    Err(DaemonRunError::Timeout(format!(
        "timed out after {:.0} s waiting for {what}",
        timeout.as_secs_f64()
    )))
}

fn note_faults(status: &Value, faults: &mut Vec<String>) {
    let fault = status.get("fault").filter(|f| !f.is_null());
    if let Some(f) = fault {
        let text = f.to_string();
        if !faults.contains(&text) {
            faults.push(text);
        }
    } else if state_of(status) == "fault" {
        let text = "state fault".to_string();
        if !faults.contains(&text) {
            faults.push(text);
        }
    }
}

fn line(s: &Value) -> String {
    let pose = |k: &str| {
        s.get("pose_cmd")
            .and_then(|p| p.get(k))
            .and_then(Value::as_f64)
            .unwrap_or(f64::NAN)
    };
    let accepted = s
        .pointer("/host/accepted")
        .and_then(Value::as_u64)
        .unwrap_or(0);
    format!(
        "{}: host packets {accepted}, x {:+.3} m, y {:+.3} m, z {:+.3} m, θ {:+.2}°, φ {:+.2}°",
        state_of(s),
        pose("x"),
        pose("y"),
        pose("z"),
        pose("theta").to_degrees(),
        pose("phi").to_degrees()
    )
}

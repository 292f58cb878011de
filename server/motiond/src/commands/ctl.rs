//! `motiond ctl status|engage|park|hold|resume|reset|params|watch|intensity [VALUE] [--json]
//! [--socket PATH |
//! --addr A [--token T | --token-file F]]`: talk to a running daemon over its control socket
//! (the token also from `MOTIOND_CONTROL__TOKEN`) — by default the
//! administrative Unix socket (`/run/motiond/control.sock`, root or the daemon's user; no
//! TCP client can exhaust it), with `--addr` (or without a socket file) the TCP one.
//!
//! `params` prints the washout parameters; `params --set KEY=VALUE…` (dotted keys, JSON
//! values, e.g. `low_pass_x.k1=0.5`) changes them (only while parked or in hold). `watch` is
//! a live view (one line per telemetry event, `--rate` Hz; `--json` prints the events).
//! `intensity 0.6` sets the master intensity (0–1, blended in over a second, allowed while
//! engaged); `intensity` alone prints the target and the current value.
//! Exit status: 0 on success, 1 when the daemon refused the request, 2 when it cannot be
//! reached.

use std::process::ExitCode;
use std::time::Duration;

use motiond_protocol::control::{Command, Response, Status};
use serde_json::{Map, Value};

use motiond_daemon::control::client::Client;

/// Arguments of `motiond ctl`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// What to do.
    #[arg(value_enum)]
    pub action: Action,
    /// With `intensity`: the new master intensity, 0..=1 (without it: print the intensity).
    #[arg(allow_negative_numbers = true)]
    pub value: Option<f64>,
    /// Print JSON.
    #[arg(long)]
    pub json: bool,
    /// The TCP control socket's address (host:port). Without it, the administrative Unix
    /// socket (`--socket`) is used; if that does not exist, the default TCP address.
    #[arg(long)]
    pub addr: Option<String>,
    /// The administrative Unix socket (`control.socket`; root or the daemon's user).
    #[arg(long, value_name = "PATH", default_value = motiond_config::DEFAULT_CONTROL_SOCKET)]
    pub socket: std::path::PathBuf,
    /// Token for the TCP socket (visible in `ps`: prefer `--token-file` or the
    /// `MOTIOND_CONTROL__TOKEN` environment variable, which are used without this flag).
    #[arg(long)]
    pub token: Option<String>,
    /// Read the token from this file (its first line; e.g. mode 0600).
    #[arg(long, value_name = "PATH", conflicts_with = "token")]
    pub token_file: Option<std::path::PathBuf>,
    /// With `params`: set `KEY=VALUE` (dotted key, JSON value); repeatable.
    #[arg(long = "set", value_name = "KEY=VALUE")]
    pub set: Vec<String>,
    /// With `watch`: events per second.
    #[arg(long, default_value_t = 5.0)]
    pub rate: f64,
    /// With `watch`: stop after this many events (0 = until interrupted).
    #[arg(long, default_value_t = 0)]
    pub count: u64,
    /// Seconds to wait for the daemon.
    #[arg(long, default_value_t = 5.0)]
    pub timeout: f64,
}

/// The `ctl` actions.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Action {
    Status,
    Engage,
    Park,
    Hold,
    Resume,
    Reset,
    /// Forget the loop statistics (lateness, compute, latency, overruns).
    ResetStats,
    Params,
    Watch,
    /// The master intensity (0–1): `intensity 0.6` sets it, `intensity` prints it.
    Intensity,
}

fn set_path(root: &mut Map<String, Value>, key: &str, value: Value) {
    let mut parts = key.split('.').peekable();
    let mut node = root;
    while let Some(part) = parts.next() {
        if parts.peek().is_none() {
            node.insert(part.to_owned(), value);
            return;
        }
        let entry = node
            .entry(part.to_owned())
            .or_insert_with(|| Value::Object(Map::new()));
        if !entry.is_object() {
            *entry = Value::Object(Map::new());
        }
        let Value::Object(next) = entry else { return };
        node = next;
    }
}

fn parse_sets(sets: &[String]) -> anyhow::Result<Map<String, Value>> {
    let mut map = Map::new();
    for s in sets {
        let (k, v) = s
            .split_once('=')
            .ok_or_else(|| anyhow::anyhow!("--set {s:?}: expected KEY=VALUE"))?;
        let value: Value = serde_json::from_str(v)
            .map_err(|e| anyhow::anyhow!("--set {k}: {v:?} is not a JSON value: {e}"))?;
        set_path(&mut map, k.trim(), value);
    }
    Ok(map)
}

fn fmt3(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.4}"))
        .collect::<Vec<_>>()
        .join(" ")
}

fn human_status(s: &Status) -> String {
    let mut out = String::new();
    let fault = s
        .fault
        .as_ref()
        .map_or("none".to_owned(), |f| format!("{} ({})", f.kind, f.message));
    out.push_str(&format!(
        "state      {}\nfault      {fault}\n",
        s.state.name()
    ));
    out.push_str(&format!(
        "host       accepted {} rejected {} last age {} lost {}\n",
        s.host.accepted,
        s.host.rejected,
        s.host
            .last_age_ms
            .map_or("-".to_owned(), |a| format!("{a:.1} ms")),
        s.host.lost
    ));
    let l = &s.loop_;
    out.push_str(&format!(
        "loop       {} Hz  lateness p50 {:.1} p99 {:.1} max {:.1} µs  overruns {}  skipped {}\n",
        l.rate_hz,
        l.lateness_us.p50,
        l.lateness_us.p99,
        l.lateness_us.max,
        l.overruns,
        l.skipped_ticks
    ));
    if let Some(lat) = &s.latency_us {
        out.push_str(&format!(
            "latency    host → command p50 {:.1} p99 {:.1} µs\n",
            lat.p50, lat.p99
        ));
    }
    if let Some(k) = s.extra.get("intensity") {
        out.push_str(&format!(
            "intensity  target {} current {:.3}\n",
            k.get("target").and_then(Value::as_f64).unwrap_or(f64::NAN),
            k.get("current").and_then(Value::as_f64).unwrap_or(f64::NAN)
        ));
    }
    if let Some(e) = s.extra.get("host_events") {
        out.push_str(&format!(
            "host events pauses {} jumps {} restarts {} active {}\n",
            e["pauses"],
            e["jumps"],
            e["restarts"],
            e.get("active").and_then(Value::as_str).unwrap_or("-")
        ));
    }
    out.push_str(&format!("pose cmd   {}\n", fmt3(&s.pose_cmd.to_array())));
    if let Some(p) = &s.pose_meas {
        out.push_str(&format!("pose meas  {}\n", fmt3(&p.to_array())));
    }
    out.push_str(&format!("lengths    {}\n", fmt3(&s.lengths_cmd)));
    if let Some(m) = &s.lengths_meas {
        out.push_str(&format!("measured   {}\n", fmt3(m)));
    }
    for t in s.transitions.iter().rev().take(5).rev() {
        out.push_str(&format!(
            "  {:9.3} s  {} → {}  ({})\n",
            t.at_s,
            t.from.name(),
            t.to.name(),
            t.reason
        ));
    }
    out
}

fn print_response(r: &Response, json: bool, human: impl Fn(&Value) -> String) -> ExitCode {
    if json {
        let v = if r.ok {
            r.result.clone().unwrap_or(Value::Null)
        } else {
            serde_json::to_value(&r.error).unwrap_or(Value::Null)
        };
        println!("{v}");
    } else if r.ok {
        print!("{}", human(r.result.as_ref().unwrap_or(&Value::Null)));
    } else if let Some(e) = &r.error {
        eprintln!("motiond ctl: refused ({:?}): {}", e.code, e.message);
    }
    if r.ok {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}

/// `ctl watch`: subscribe and print the telemetry events.
fn watch(client: &mut Client, args: &Args) -> anyhow::Result<ExitCode> {
    let r = client.call(Command::Subscribe { rate_hz: args.rate })?;
    if !r.ok {
        return Ok(print_response(&r, args.json, |_| String::new()));
    }
    client.set_timeout(Some(Duration::from_secs(10)))?;
    let mut n = 0u64;
    loop {
        let e = client.next_event()?;
        if args.json {
            println!("{}", serde_json::to_string(&e)?);
        } else {
            let s = &e.status;
            println!(
                "{:>8.2}s {:<8} fault={:<22} host={:<6} lat p99={:>7.1}µs z={:+.4} θ={:+.4} φ={:+.4}",
                s.uptime_s,
                s.state.name(),
                s.fault.as_ref().map_or("-", |f| f.kind.as_str()),
                if s.host.lost { "lost" } else { "live" },
                s.loop_.lateness_us.p99,
                s.pose_cmd.z,
                s.pose_cmd.theta,
                s.pose_cmd.phi
            );
        }
        n += 1;
        if args.count > 0 && n >= args.count {
            return Ok(ExitCode::SUCCESS);
        }
    }
}

/// The environment variable the daemon reads its token from, read by `ctl` too.
const TOKEN_ENV: &str = "MOTIOND_CONTROL__TOKEN";

/// The token: `--token`, else the first line of `--token-file`, else `MOTIOND_CONTROL__TOKEN`.
fn token(args: &Args) -> anyhow::Result<Option<String>> {
    if let Some(t) = &args.token {
        return Ok(Some(t.clone()));
    }
    if let Some(path) = &args.token_file {
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("--token-file {}: {e}", path.display()))?;
        let t = text.lines().next().unwrap_or_default().trim().to_owned();
        anyhow::ensure!(!t.is_empty(), "--token-file {}: empty", path.display());
        return Ok(Some(t));
    }
    Ok(std::env::var(TOKEN_ENV).ok().filter(|t| !t.is_empty()))
}

/// Run the subcommand.
pub fn run(mut args: Args) -> anyhow::Result<ExitCode> {
    let timeout = Duration::from_secs_f64(args.timeout.clamp(0.1, 600.0));
    args.token = token(&args)?;
    // The Unix socket by default (a path no TCP client can exhaust); TCP with --addr, or
    // when there is no socket file (a daemon without `control.socket`).
    let connected = match &args.addr {
        Some(addr) => Client::connect(addr, args.token.clone(), timeout),
        None if args.socket.exists() => Client::connect_unix(&args.socket, timeout),
        None => Client::connect(
            motiond_config::DEFAULT_CONTROL_BIND,
            args.token.clone(),
            timeout,
        ),
    };
    let mut client = match connected {
        Ok(c) => c,
        Err(e) => {
            eprintln!("motiond ctl: {e}");
            return Ok(ExitCode::from(2));
        }
    };
    let command = match args.action {
        Action::Status => Command::Status,
        Action::Engage => Command::Engage,
        Action::Park => Command::Park,
        Action::Hold => Command::Hold,
        Action::Resume => Command::Resume,
        Action::Reset => Command::ResetFault,
        Action::ResetStats => Command::ResetStats,
        Action::Params if args.set.is_empty() => Command::GetParams,
        Action::Params => Command::SetParams {
            params: parse_sets(&args.set)?,
        },
        Action::Watch => return watch(&mut client, &args),
        Action::Intensity => match args.value {
            Some(value) => Command::Intensity { value },
            None => Command::Status,
        },
    };
    let r = client.call(command)?;
    Ok(print_answer(&r, &args))
}

/// The answer `r` to `args`' action, printed as the user asked (JSON or human).
fn print_answer(r: &Response, args: &Args) -> ExitCode {
    let state_human = |v: &Value| {
        format!(
            "{} → {}\n",
            v.get("from").and_then(Value::as_str).unwrap_or("?"),
            v.get("state").and_then(Value::as_str).unwrap_or("?")
        )
    };
    match args.action {
        Action::Status => print_response(r, args.json, |v| {
            serde_json::from_value::<Status>(v.clone())
                .map(|s| human_status(&s))
                .unwrap_or_else(|_| format!("{v}\n"))
        }),
        Action::Params => print_response(r, args.json, |v| {
            format!(
                "{}\n",
                serde_json::to_string_pretty(v.get("params").unwrap_or(v)).unwrap_or_default()
            )
        }),
        Action::ResetStats => print_response(r, args.json, |v| {
            format!(
                "loop statistics reset (after {} ticks)\n",
                v.get("ticks_before").and_then(Value::as_u64).unwrap_or(0)
            )
        }),
        Action::Intensity if args.value.is_none() => print_response(r, args.json, |v| {
            let k = v.get("intensity").unwrap_or(&Value::Null);
            format!(
                "intensity  target {} current {}\n",
                k.get("target").and_then(Value::as_f64).unwrap_or(f64::NAN),
                k.get("current").and_then(Value::as_f64).unwrap_or(f64::NAN)
            )
        }),
        Action::Intensity => print_response(r, args.json, |v| {
            format!(
                "intensity  target {} (from {}, blended over 1 s)\n",
                v.get("target").and_then(Value::as_f64).unwrap_or(f64::NAN),
                v.get("current").and_then(Value::as_f64).unwrap_or(f64::NAN)
            )
        }),
        _ => print_response(r, args.json, state_human),
    }
}

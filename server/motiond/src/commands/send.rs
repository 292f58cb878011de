//! `motiond send --input FLIGHT.csv --to HOST:PORT --format native|fgfs|xplane` (or
//! `--format xplane-rref [--listen HOST:PORT]`): a host simulation stand-in that streams a
//! recorded flight as that simulation would.
//!
//! - `native`: motiond's host packet with sequence, host time, forces (at the pilot for the
//!   bundled flight), rates, rate derivatives and attitude.
//! - `fgfs`: FGNetFDM v24 as `fgfs --native-fdm` / JSBSim's FLIGHTGEAR output: attitude,
//!   Euler-angle rates (converted from the body rates with φ, θ), pilot accelerations in ft/s².
//! - `xplane`: X-Plane `DATA` rows 4 (g loads), 16 (angular velocities; `--xplane-version`
//!   11: Q, P, R rad/s, 12: P, Q, R deg/s) and 17 (attitude, deg). X-Plane reports forces at the
//!   c.g.; the recorded values are sent as they are.
//! - `xplane-rref`: a fake X-Plane ([`rref`]): it waits on `--listen` for `RREF` subscriptions
//!   (from `motiond run` with `format = "xplane-rref"`) and answers each subscriber at the
//!   rate it asked for; `--to` is not used.
//!
//! Without `--rate` every recorded sample is sent at its own time (divided by `--speed`); with
//! it, packets go out at that rate carrying the latest sample (sample and hold).
//!
//! What a host does that is not flight, to test the daemon's host-event detection (issue 12
//! item 4): `--pause-at S --pause-for D` pauses the host at flight time `S` for `D` wall
//! seconds (the sample at `S` again and again, its host time frozen; then the flight goes
//! on from `S`, so its last `D` seconds are not sent); `--teleport-at S` resets the aircraft
//! at `S`: its heading 90° further from then on, and a two-packet jolt of the gear onto the
//! runway (`f_z` −3 g, a 2 rad/s roll rate).

use std::net::{SocketAddr, UdpSocket};
use std::path::PathBuf;
use std::process::ExitCode;
use std::time::{Duration, Instant};

use anyhow::Context;
use motiond_core::AircraftState;
use motiond_protocol::fgfs::{self, FgfsFrame, FgfsVersion};
use motiond_protocol::native::{self, HostPacket};
use motiond_protocol::xplane::{self, XplaneFrame};
use motiond_protocol::{HostFormat, XplaneVersion};

use motiond_protocol::xplane_rref::{self, RrefFrame};
use motiond_tools::flight::Flight;

mod rref;

/// A wire format `motiond send` can produce: the protocol's [`HostFormat`] (the one
/// definition) minus `auto`, which is a listener setting, not a format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Format(pub HostFormat);

impl clap::ValueEnum for Format {
    fn value_variants<'a>() -> &'a [Format] {
        &[
            Format(HostFormat::Native),
            Format(HostFormat::Fgfs),
            Format(HostFormat::Xplane),
            Format(HostFormat::XplaneRref),
        ]
    }

    fn to_possible_value(&self) -> Option<clap::builder::PossibleValue> {
        let help = match self.0 {
            HostFormat::Native => "motiond's native host packet (120 bytes)",
            HostFormat::Fgfs => "FlightGear / JSBSim FGNetFDM v24 (408 bytes)",
            HostFormat::Xplane => "X-Plane UDP DATA rows 4, 16, 17",
            HostFormat::XplaneRref => {
                "a fake X-Plane: answers RREF subscriptions received on --listen"
            }
            HostFormat::Auto => return None,
        };
        Some(clap::builder::PossibleValue::new(self.0.name()).help(help))
    }
}

/// Arguments of `motiond send`.
#[derive(Debug, clap::Args)]
pub struct Args {
    /// Flight CSV (columns of data/jsbsim-737-doublets.csv) [default: the bundled sample flight].
    #[arg(long)]
    pub input: Option<PathBuf>,
    /// Destination, e.g. 127.0.0.1:47100 (native) or 127.0.0.1:47101 (fgfs); required except
    /// with --format xplane-rref.
    #[arg(long)]
    pub to: Option<SocketAddr>,
    /// With --format xplane-rref: where the fake X-Plane receives subscriptions (X-Plane's
    /// receive port; the daemon's host.xplane_address).
    #[arg(long, default_value = "127.0.0.1:49000")]
    pub listen: SocketAddr,
    /// Packet format.
    #[arg(long, value_enum, default_value_t = Format(HostFormat::Native))]
    pub format: Format,
    /// Packets per second (default: one per recorded sample, at its time).
    #[arg(long)]
    pub rate: Option<f64>,
    /// Time scale: 2 plays the flight twice as fast.
    #[arg(long, default_value_t = 1.0)]
    pub speed: f64,
    /// Start again at the end (until interrupted or --duration).
    #[arg(long = "loop")]
    pub repeat: bool,
    /// Stop after this many wall-clock seconds.
    #[arg(long, value_name = "S")]
    pub duration: Option<f64>,
    /// Before the flight, send its first sample for this many wall-clock seconds (at the
    /// flight's rate, or --rate), e.g. while the base engages.
    #[arg(long, value_name = "S", default_value_t = 0.0)]
    pub lead_in: f64,
    /// Pause the host at this flight time, s (with --pause-for).
    #[arg(long, value_name = "S", requires = "pause_for")]
    pub pause_at: Option<f64>,
    /// Length of the pause, wall-clock s.
    #[arg(long, value_name = "S", requires = "pause_at")]
    pub pause_for: Option<f64>,
    /// Teleport (reset) the aircraft at this flight time, s.
    #[arg(long, value_name = "S")]
    pub teleport_at: Option<f64>,
    /// Row-16 convention for --format xplane: 11 or 12.
    #[arg(long, default_value_t = 12)]
    pub xplane_version: u32,
    /// No progress on stderr.
    #[arg(long, short)]
    pub quiet: bool,
}

/// Encodes one sample in a host format.
#[derive(Debug, Clone, Copy)]
pub struct Encoder {
    format: Format,
    xplane: XplaneVersion,
}

impl Encoder {
    /// An encoder for `format` (X-Plane packets with `xplane` conventions).
    pub fn new(format: Format, xplane: XplaneVersion) -> Encoder {
        Encoder { format, xplane }
    }

    /// The datagram for `state` at host time `t` with `sequence` (native only), into `buf`;
    /// returns its length.
    pub fn encode(&self, sequence: u32, t: f64, state: &AircraftState, buf: &mut [u8]) -> usize {
        let bytes: &[u8] = match self.format.0 {
            HostFormat::Native => {
                &native::encode(&HostPacket::from_state(sequence, t, state, false))
            }
            HostFormat::Fgfs => &fgfs::encode_v24(&FgfsFrame::from_state(state, FgfsVersion::V24)),
            HostFormat::Xplane => &xplane::encode(&XplaneFrame::from_state(state, self.xplane)),
            // What X-Plane answers motiond's own subscription (the fake X-Plane answers with
            // each client's indices instead).
            HostFormat::XplaneRref => &xplane_rref::encode_answer(&RrefFrame::from_state(state)),
            HostFormat::Auto => &[],
        };
        let n = bytes.len().min(buf.len());
        buf[..n].copy_from_slice(&bytes[..n]);
        n
    }
}

/// Run the subcommand.
pub fn run(args: Args) -> anyhow::Result<ExitCode> {
    if !(args.speed.is_finite() && args.speed > 0.0) {
        anyhow::bail!("--speed must be positive, got {}", args.speed);
    }
    if let Some(rate) = args.rate {
        if !(rate.is_finite() && (0.1..=10_000.0).contains(&rate)) {
            anyhow::bail!("--rate must be within 0.1..=10000 Hz, got {rate}");
        }
    }
    if !(args.lead_in.is_finite() && (0.0..=3600.0).contains(&args.lead_in)) {
        anyhow::bail!("--lead-in must be within 0..=3600 s, got {}", args.lead_in);
    }
    for (name, v) in [
        ("--pause-at", args.pause_at),
        ("--pause-for", args.pause_for),
        ("--teleport-at", args.teleport_at),
    ] {
        if v.is_some_and(|v| !(v.is_finite() && (0.0..=86_400.0).contains(&v))) {
            anyhow::bail!("{name} must be within 0..=86400 s, got {v:?}");
        }
    }
    let xplane = XplaneVersion::from_number(args.xplane_version)
        .with_context(|| format!("--xplane-version {}: use 11 or 12", args.xplane_version))?;
    let flight = match &args.input {
        Some(path) => Flight::read(path)?,
        None => Flight::sample()?,
    };
    if flight.t.is_empty() || flight.states.len() != flight.t.len() {
        anyhow::bail!("the flight has no samples");
    }
    if args.format.0 == HostFormat::XplaneRref {
        rref::serve(&flight, &args)?;
        return Ok(ExitCode::SUCCESS);
    }
    let to = args
        .to
        .with_context(|| format!("--to is required with --format {}", args.format.0))?;
    let socket = UdpSocket::bind(if to.is_ipv4() { "0.0.0.0:0" } else { "[::]:0" })
        .context("binding the sending socket")?;
    let stats = stream(
        &flight,
        &socket,
        to,
        &args,
        Encoder::new(args.format, xplane),
    )?;
    if !args.quiet {
        eprintln!(
            "send: {} packets to {} ({:?}), {:.1} s of flight in {:.1} s",
            stats.packets, to, args.format.0, stats.flight_s, stats.wall_s
        );
    }
    Ok(ExitCode::SUCCESS)
}

struct StreamStats {
    packets: u64,
    flight_s: f64,
    wall_s: f64,
}

/// The lead-in: the first sample, host time counting up to the flight's first time; returns
/// the next sequence number.
fn lead_in(
    flight: &Flight,
    socket: &UdpSocket,
    to: SocketAddr,
    args: &Args,
    encoder: &Encoder,
    buf: &mut [u8],
) -> u32 {
    let mut sequence: u32 = 0;
    if args.lead_in > 0.0 {
        let period = 1.0 / args.rate.unwrap_or(flight.rate_hz().max(1.0));
        let lead_start = Instant::now();
        let mut k = 0u64;
        loop {
            let due = k as f64 * period;
            if due >= args.lead_in {
                break;
            }
            let now = lead_start.elapsed().as_secs_f64();
            if due > now {
                std::thread::sleep(Duration::from_secs_f64(due - now));
            }
            let t = flight.t[0] - (args.lead_in - due);
            let n = encoder.encode(sequence, t, &flight.states[0], buf);
            let _ = socket.send_to(&buf[..n], to);
            sequence = sequence.wrapping_add(1);
            k += 1;
        }
    }
    sequence
}

/// Where in the flight the next packet is, lap after lap.
struct Laps<'a> {
    flight: &'a Flight,
    args: &'a Args,
    duration: f64,
    /// One lap of --loop: the flight plus one mean sample period, so host time keeps rising.
    lap_s: f64,
    lap_start: Instant,
    laps: u64,
    period: Option<Duration>,
    /// The next sample (without --rate).
    k: usize,
    deadline: Instant,
}

impl<'a> Laps<'a> {
    fn new(flight: &'a Flight, args: &'a Args, start: Instant) -> Laps<'a> {
        let gap = if flight.rate_hz() > 0.0 {
            1.0 / flight.rate_hz()
        } else {
            0.0
        };
        Laps {
            flight,
            args,
            duration: flight.duration(),
            lap_s: flight.duration() + gap,
            lap_start: start,
            laps: 0,
            period: args.rate.map(|r| Duration::from_secs_f64(1.0 / r)),
            k: 0,
            deadline: start,
        }
    }

    /// The sample to send, when, and its flight time since the lap's first sample (the sample
    /// time without --rate; the send time with it, so repeated samples keep a rising host
    /// time); `None` at the end of the flight without --loop.
    fn next_packet(&mut self) -> Option<(usize, Instant, f64)> {
        let (flight, args) = (self.flight, self.args);
        loop {
            match self.period {
                Some(p) => {
                    let elapsed = (self.deadline - self.lap_start).as_secs_f64() * args.speed;
                    if elapsed > self.duration {
                        if !args.repeat {
                            return None;
                        }
                        self.laps += 1;
                        self.lap_start = self.deadline;
                        continue;
                    }
                    let due = self.deadline;
                    self.deadline += p;
                    return Some((flight.index_at(elapsed), due, elapsed));
                }
                None => {
                    if self.k >= flight.t.len() {
                        if !args.repeat {
                            return None;
                        }
                        self.laps += 1;
                        // The next lap starts one mean sample period after the last sample.
                        self.lap_start += Duration::from_secs_f64(self.lap_s / args.speed);
                        self.k = 0;
                    }
                    let offset = flight.t[self.k] - flight.t[0];
                    let due = self.lap_start + Duration::from_secs_f64(offset / args.speed);
                    self.k += 1;
                    return Some((self.k - 1, due, offset));
                }
            }
        }
    }
}

/// The pause and the teleport of `--pause-at`, `--pause-for`, `--teleport-at`.
struct Inject {
    pause: Option<(f64, f64)>,
    teleport_at: Option<f64>,
    /// Packets of the teleport's jolt sent so far.
    jolts: u32,
}

impl Inject {
    /// The flight time to send at `offset` when a pause is set (frozen during it, shifted
    /// after it).
    fn pause_offset(&self, offset: f64) -> Option<f64> {
        let (at, len) = self.pause?;
        Some(if offset < at {
            offset
        } else if offset < at + len {
            at
        } else {
            offset - len
        })
    }

    /// The state sent at flight time `offset`: after the teleport, 90° further in heading,
    /// with the jolt in its first two packets.
    fn state(&mut self, offset: f64, s: &AircraftState) -> AircraftState {
        let mut out = *s;
        if self.teleport_at.is_some_and(|t| offset >= t) {
            let mut att = out.attitude_rad.unwrap_or(out.rates_radps * 0.0);
            att.z += std::f64::consts::FRAC_PI_2;
            out.attitude_rad = Some(att);
            if self.jolts < 2 {
                self.jolts += 1;
                out.specific_force_mps2.z = -3.0 * motiond_core::G;
                out.rates_radps.x = 2.0;
            }
        }
        out
    }
}

fn stream(
    flight: &Flight,
    socket: &UdpSocket,
    to: SocketAddr,
    args: &Args,
    encoder: Encoder,
) -> anyhow::Result<StreamStats> {
    let mut buf = [0u8; 1024];
    let mut sequence = lead_in(flight, socket, to, args, &encoder, &mut buf);
    let start = Instant::now();
    let mut laps = Laps::new(flight, args, start);
    let mut inject = Inject {
        pause: args.pause_at.zip(args.pause_for),
        teleport_at: args.teleport_at,
        jolts: 0,
    };
    let mut next_progress = 5.0;
    let mut flight_s = 0.0;
    loop {
        let wall = start.elapsed().as_secs_f64();
        if args.duration.is_some_and(|d| wall >= d) {
            break;
        }
        let Some((index, due, offset)) = laps.next_packet() else {
            break;
        };
        let now = Instant::now();
        if due > now {
            std::thread::sleep(due - now);
        }
        let (offset, index) = match inject.pause_offset(offset) {
            Some(o) => (o, flight.index_at(o)),
            None => (offset, index),
        };
        let t_flight = flight.t[0] + offset + laps.laps as f64 * laps.lap_s;
        let state = inject.state(offset, &flight.states[index]);
        let n = encoder.encode(sequence, t_flight, &state, &mut buf);
        // A host simulation keeps sending when nobody listens; so does this.
        let _ = socket.send_to(&buf[..n], to);
        sequence = sequence.wrapping_add(1);
        flight_s = offset + laps.laps as f64 * laps.lap_s;
        if !args.quiet && wall >= next_progress {
            eprintln!("send: t = {flight_s:.1} s of flight, {sequence} packets");
            next_progress += 5.0;
        }
    }
    Ok(StreamStats {
        packets: u64::from(sequence),
        flight_s,
        wall_s: start.elapsed().as_secs_f64(),
    })
}

//! `motiond replay`: the daemon's engine run offline over a recorded flight.
//!
//! Reads a flight CSV ([`crate::flight::reader`]) and runs the daemon's [`Engine`] — the
//! washout (centroid transformation, the whole Figure 4 washout, braking with Appendix A's
//! predicted limits, lead, actuator lengths, felt cue), the supervisor and the limiter — in
//! simulated time against an ideal base ([`motiond_sim::Rig`] with [`IdealBase`]): engaged
//! before the first sample, at a fixed rate, the input held between samples. Each step
//! writes one row of the washout's output ([`crate::flight::writer`]: 35 columns, 52 with
//! `--diagnostics`), as the engine's probe sees it. Deterministic: identical bytes on every
//! run. `--summary` prints the fidelity table, `--summary --json` the same as JSON.
//! By default the seed's trim option runs first (the engine's hold mode on the first sample
//! until the error signals vanish, at most [`MAX_TRIM_S`]); `--no-trim` starts from neutral.
//! Should the engine leave the cue (a fault), the replay stops with an error.
//!
//! The engine runs on the calling thread; the rows go in batches of [`BATCH`] through a
//! bounded channel to a second thread that formats and writes them, in order. The two are
//! balanced by need: when the channel is full (the writer behind), the engine's thread
//! formats the batch itself and sends it as bytes. Formatting is a pure function of the row,
//! so the bytes are those of a single-threaded run whichever thread formats.
//!
//! `--params FILE`: a TOML file of `WashoutParams` fields (partial allowed; the rest come
//! from the preset the file names with `preset = "…"`, else the default preset), e.g.
//! `limit_factor = [2.0, 2.0, 3.0]` or `[low_pass_x] xi = 0.7`; an optional
//! `[centroid]` table sets `pilot_from_cg_m` and `centroid_from_pilot_m` (default zeros).

use std::fs::{File, OpenOptions};
use std::io::{Seek, Write};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::mpsc::{self, TrySendError};

use anyhow::Context;
use motiond_config::Config;
use motiond_core::centroid::CentroidOffsets;
use motiond_core::cueing::SelectedOutput;
use motiond_core::limits::StandardLimits;
use motiond_core::pipeline::PipelineOutput;
use motiond_core::washout::WashoutParams;
use motiond_core::{AircraftState, Geometry};
use motiond_engine::{Command, Engine, EngineError, EngineParams, State};
use motiond_sim::{IdealBase, Rig};

use crate::flight::fidelity::{self, FidelityRecorder, Summary};
use crate::flight::writer::{RecordRow, RowFormatter};
use crate::flight::{parse_flight, Columns, FlightError, FlightSample, RecordWriter};

/// What to replay.
#[derive(Debug, Clone)]
pub struct Options {
    /// Flight CSV (columns of data/jsbsim-737-doublets.csv).
    pub input: PathBuf,
    /// Output CSV, one row per step.
    pub output: PathBuf,
    /// Engine rate, Hz.
    pub rate_hz: f64,
    /// TOML file of washout parameters (partial; the rest from the preset it names, else the
    /// default preset).
    pub params: Option<PathBuf>,
    /// Print the fidelity summary.
    pub summary: bool,
    /// With `summary`: as JSON keyed by channel.
    pub json: bool,
    /// Also write the diagnostic columns.
    pub diagnostics: bool,
    /// Start from neutral instead of using the seed's trim option.
    pub no_trim: bool,
}

/// Longest hold-mode pre-roll of the trim option, s of pipeline time.
pub const MAX_TRIM_S: f64 = 120.0;

/// Rows per batch handed to the writer thread.
pub const BATCH: usize = 256;

/// Batches in flight between the pipeline and the writer thread (the channel's bound).
const IN_FLIGHT: usize = 4;

/// A batch for the writer thread: rows to format, or rows formatted already.
enum Batch {
    Rows(Vec<RecordRow>),
    Bytes(Box<RowFormatter>),
}

/// The engine against an ideal base, engaged, in simulated time: what the replay steps.
#[derive(Clone)]
pub struct Replayer {
    rig: Rig<IdealBase>,
}

/// Why the engine did not run the washout.
#[derive(Debug, thiserror::Error)]
pub enum ReplayError {
    #[error("{0}")]
    Engine(#[from] EngineError),
    #[error("the engine refused the washout parameters: {0}")]
    Params(String),
    #[error("the engine did not engage (state {0})")]
    NotEngaged(&'static str),
    #[error("the engine left the cue at step {step} (state {state}{fault})")]
    LeftCue {
        step: u64,
        state: &'static str,
        fault: String,
    },
}

impl Replayer {
    /// The engine of `params`, engaged at neutral with its washout at rest.
    pub fn new(params: EngineParams) -> Result<Replayer, ReplayError> {
        let mut replayer = Replayer::parked(params)?;
        replayer.engage()?;
        Ok(replayer)
    }

    /// The engine of `params`, seeded by the ideal base and parked (not engaged yet): a
    /// template to clone for many replays (`motiond tune`: new washout parameters with
    /// [`Replayer::set_washout`], then [`Replayer::engage`]).
    pub fn parked(params: EngineParams) -> Result<Replayer, ReplayError> {
        let mut rig = Rig::new(Engine::new(params)?, IdealBase);
        rig.tick(None);
        Ok(Replayer { rig })
    }

    /// New washout parameters through the engine's `set-params` path (parked or in hold).
    pub fn set_washout(&mut self, params: WashoutParams) -> Result<(), ReplayError> {
        self.rig
            .set_params(params.into())
            .map_err(|e| ReplayError::Params(e.to_string()))
    }

    /// Engage a parked engine and run until it is engaged at neutral, its washout at rest.
    pub fn engage(&mut self) -> Result<(), ReplayError> {
        let engage_ticks = {
            let p = self.rig.engine().params();
            p.ticks(p.safety.engage_s)
        };
        if self.rig.command(Command::Engage).is_err() {
            let state = self.rig.engine().supervisor().state();
            return Err(ReplayError::NotEngaged(state.name()));
        }
        // The engage ramp, then the limiter catching up; no host sample, so the washout is
        // reset on every tick and starts from rest.
        for _ in 0..engage_ticks.saturating_mul(4).max(1000) {
            if self.rig.engine().supervisor().state() == State::Engaged {
                return Ok(());
            }
            self.rig.tick(None);
        }
        Err(ReplayError::NotEngaged(
            self.rig.engine().supervisor().state().name(),
        ))
    }

    /// Engine ticks run so far (the engage, the trim and the flight's).
    pub fn ticks(&self) -> u64 {
        self.rig.tick_index()
    }

    /// The fixed step, s.
    pub fn step_s(&self) -> f64 {
        self.rig.engine().params().dt_s()
    }

    /// One engine tick on `state`; the washout's output of this tick.
    pub fn step(&mut self, state: &AircraftState) -> Result<PipelineOutput, ReplayError> {
        self.step_or_faded(state)?.ok_or_else(|| self.left_cue())
    }

    /// One engine tick on `state`: the washout's output, or `None` on a tick where the
    /// engine is still engaged but a host event (pause, reset, teleport, restart) has faded
    /// the cue out and the washout rests (as the daemon does; no row is written then).
    pub fn step_or_faded(
        &mut self,
        state: &AircraftState,
    ) -> Result<Option<PipelineOutput>, ReplayError> {
        self.step_commanded(state).map(|(o, _)| o)
    }

    /// [`Replayer::step_or_faded`], the washout's output shown to `probe` inside the tick
    /// instead of copied out of it (the tuner's loop: no copy of the output per step);
    /// whether the washout ran (the engine still engaged when it did not).
    pub fn step_into<P: FnMut(&PipelineOutput)>(
        &mut self,
        state: &AircraftState,
        probe: &mut P,
    ) -> Result<bool, ReplayError> {
        let mut ran = false;
        self.rig
            .tick_probed(Some(state), &mut |o: &SelectedOutput| {
                ran = true;
                o.with_record(&mut *probe);
            });
        if ran || self.rig.engine().supervisor().state() == State::Engaged {
            Ok(ran)
        } else {
            Err(self.left_cue())
        }
    }

    /// [`Replayer::step_or_faded`], with the lengths the engine commanded this tick (after
    /// the output limiter), m.
    pub fn step_commanded(
        &mut self,
        state: &AircraftState,
    ) -> Result<(Option<PipelineOutput>, [f64; 6]), ReplayError> {
        let mut washout = None;
        let tick = self
            .rig
            .tick_probed(Some(state), &mut |o: &SelectedOutput| {
                washout = Some(o.record())
            });
        let lengths = tick.command.lengths_m;
        match washout {
            Some(o) => Ok((Some(o), lengths)),
            None if self.rig.engine().supervisor().state() == State::Engaged => Ok((None, lengths)),
            None => Err(self.left_cue()),
        }
    }

    fn left_cue(&self) -> ReplayError {
        let sup = self.rig.engine().supervisor();
        ReplayError::LeftCue {
            step: self.rig.tick_index(),
            state: sup.state().name(),
            fault: sup.fault().map_or(String::new(), |f| format!(": {f}")),
        }
    }

    /// Ticks in which the limiter changed a leg.
    pub fn limited_ticks(&self) -> u64 {
        self.rig.engine().limited_ticks()
    }

    /// What the engine counted (the daemon's `ctl status` keys): the limiter's ticks,
    /// ordinary and after a start or a stall, and the host events.
    pub fn engine_counts(&self) -> serde_json::Value {
        let e = self.rig.engine();
        let (l, h) = (e.limiter_counts(), e.host_events().counts());
        serde_json::json!({
            "limiter_acted_ticks": l.acted_ticks,
            "limiter_acted_after_stall_or_start_ticks": l.acted_after_stall_or_start_ticks,
            "host_events": {"pauses": h.pauses, "jumps": h.jumps, "restarts": h.restarts},
        })
    }

    /// The seed's trim option: iterate θ, φ in the engine's hold mode on `state` until the
    /// error signals vanish (at most [`MAX_TRIM_S`] of engine time), then resume.
    pub fn trim(&mut self, state: &AircraftState) -> Result<(), ReplayError> {
        self.hold()?;
        self.trim_held(state)
    }

    /// Enter the engine's hold mode (engaged only): where the trim runs, and where new
    /// washout parameters may be set on an engaged engine ([`Replayer::set_washout`]).
    pub fn hold(&mut self) -> Result<(), ReplayError> {
        self.rig
            .command(Command::Hold)
            .map_err(|_| self.not_engaged())
    }

    /// One tick without a host sample (the washout rests).
    pub fn idle(&mut self) {
        self.rig.tick(None);
    }

    /// [`Replayer::trim`] on an engine already in hold.
    pub fn trim_held(&mut self, state: &AircraftState) -> Result<(), ReplayError> {
        let max_steps = (MAX_TRIM_S / self.step_s()).ceil() as u64;
        for _ in 0..max_steps {
            // The flag read inside the tick (no copy of the output per hold tick).
            let mut converged = false;
            if !self.step_into(state, &mut |o| converged = o.flags.trim_converged)? {
                return Err(self.left_cue());
            }
            if converged {
                break;
            }
        }
        self.rig
            .command(Command::Resume)
            .map_err(|_| self.not_engaged())
    }

    fn not_engaged(&self) -> ReplayError {
        ReplayError::NotEngaged(self.rig.engine().supervisor().state().name())
    }
}

/// The engine's settings for a replay: the defaults of every section, at `rate_hz`, with
/// the washout parameters and centroid offsets of `--params`.
pub fn engine_params(opts: &Options) -> anyhow::Result<EngineParams> {
    let (washout, offsets) = match &opts.params {
        Some(path) => load_params(path)?,
        // The daemon's default: the default preset.
        None => (WashoutParams::default(), CentroidOffsets::default()),
    };
    let defaults = EngineParams::from_config(&Config::default()).context("default settings")?;
    Ok(EngineParams {
        rate_hz: opts.rate_hz,
        geometry: Geometry::langley_default(),
        washout,
        offsets,
        ..defaults
    })
}

/// Run a replay.
pub fn run(opts: &Options) -> anyhow::Result<ExitCode> {
    let params = engine_params(opts)?;
    let (l_min, l_max) = (params.geometry.l_min(), params.geometry.l_max());
    let rate = params.rate_hz;
    let tilt_limit = params.washout.tilt_rate_limit_radps;
    let mut replayer = Replayer::new(params).context("invalid washout parameters")?;
    let flight = load_and_trim(&opts.input, &mut replayer, !opts.no_trim)
        .with_context(|| format!("cannot read flight {}", opts.input.display()))?;
    let mut recorder = opts.summary.then(|| {
        FidelityRecorder::new(rate, (l_min, l_max), StandardLimits::table_i())
            .with_tilt_rate_limit(tilt_limit)
            .without_limiter_replica()
    });
    let columns = if opts.diagnostics {
        Columns::Diagnostics
    } else {
        Columns::Standard
    };
    // Full batches go to the writer thread; emptied ones come back for reuse.
    let (full_tx, full_rx) = mpsc::sync_channel::<Batch>(IN_FLIGHT);
    let (empty_tx, empty_rx) = mpsc::channel::<Batch>();
    let (written, stepped) = std::thread::scope(|scope| {
        let output = opts.output.as_path();
        let write_thread = scope.spawn(move || -> anyhow::Result<()> {
            // Overwritten in place, not truncated first: see `write_batches`.
            let file = OpenOptions::new()
                .write(true)
                .create(true)
                .truncate(false)
                .open(output)
                .with_context(|| format!("cannot create {}", output.display()))?;
            write_batches(&file, columns, full_rx, empty_tx)
                .with_context(|| format!("cannot write {}", output.display()))
        });
        let mut batches = Batches {
            full: full_tx,
            empty: empty_rx,
            columns,
            spare_rows: Vec::new(),
            spare_bytes: Vec::new(),
        };
        let limited_before = replayer.limited_ticks();
        let stepped = step_flight(&mut replayer, &flight, recorder.as_mut(), &mut batches);
        if let Some(r) = recorder.as_mut() {
            r.set_output_limiter_ticks(replayer.limited_ticks() - limited_before);
        }
        drop(batches);
        (write_thread.join(), stepped)
    });
    match written {
        Ok(result) => result?,
        Err(_) => anyhow::bail!("the writer thread of {} panicked", opts.output.display()),
    }
    stepped?;
    if let Some(r) = recorder {
        print_fidelity(&r.summary(), &replayer.engine_counts(), opts.json)?;
    }
    Ok(ExitCode::SUCCESS)
}

/// The summary, with the engine's own counts under `engine` (JSON) or as a last line.
fn print_fidelity(summary: &Summary, engine: &serde_json::Value, json: bool) -> anyhow::Result<()> {
    let stdout = std::io::stdout();
    let mut out = stdout.lock();
    if json {
        let mut v = serde_json::to_value(summary)?;
        if let Some(m) = v.as_object_mut() {
            m.insert("engine".into(), engine.clone());
        }
        serde_json::to_writer_pretty(&mut out, &v)?;
        writeln!(out)?;
    } else {
        print_summary(&mut out, summary)?;
        let h = &engine["host_events"];
        writeln!(
            out,
            "engine: limiter acted {} ticks (after a stall or a start {}); host events: \
             pauses {}, jumps {}, restarts {}",
            engine["limiter_acted_ticks"],
            engine["limiter_acted_after_stall_or_start_ticks"],
            h["pauses"],
            h["jumps"],
            h["restarts"]
        )?;
    }
    Ok(())
}

/// The engine's side of the channel to the writer thread.
struct Batches {
    full: mpsc::SyncSender<Batch>,
    empty: mpsc::Receiver<Batch>,
    columns: Columns,
    spare_rows: Vec<Vec<RecordRow>>,
    // The boxes travel through the channel as `Batch::Bytes` and come back for reuse.
    #[allow(clippy::vec_box)]
    spare_bytes: Vec<Box<RowFormatter>>,
}

impl Batches {
    /// Hand a full batch to the writer (or format it here when the writer is behind);
    /// returns the empty vector for the next one, `Err` when the writer has stopped.
    fn send(&mut self, rows: Vec<RecordRow>) -> Result<Vec<RecordRow>, ()> {
        for b in self.empty.try_iter() {
            match b {
                Batch::Rows(v) => self.spare_rows.push(v),
                Batch::Bytes(f) => self.spare_bytes.push(f),
            }
        }
        let next = self
            .spare_rows
            .pop()
            .unwrap_or_else(|| Vec::with_capacity(BATCH));
        match self.full.try_send(Batch::Rows(rows)) {
            Ok(()) => {}
            // The writer is behind: format this batch here (a step costs about half the
            // formatting of its row, 350 ns against 650 ns), then wait for room.
            Err(TrySendError::Full(Batch::Rows(mut full))) => {
                let mut bytes = self
                    .spare_bytes
                    .pop()
                    .unwrap_or_else(|| Box::new(RowFormatter::new(0, self.columns)));
                for row in &full {
                    bytes.push(row);
                }
                full.clear();
                self.spare_rows.push(full);
                self.full.send(Batch::Bytes(bytes)).map_err(|_| ())?;
            }
            Err(TrySendError::Full(bytes)) => self.full.send(bytes).map_err(|_| ())?,
            Err(TrySendError::Disconnected(_)) => return Err(()),
        }
        Ok(next)
    }
}

/// Step the engine over the flight, input held between samples; the rows go to `batches`.
fn step_flight(
    replayer: &mut Replayer,
    flight: &[FlightSample],
    mut recorder: Option<&mut FidelityRecorder>,
    batches: &mut Batches,
) -> Result<(), ReplayError> {
    let h = replayer.step_s();
    let t0 = flight[0].t_s;
    let t_end = flight[flight.len() - 1].t_s;
    let mut rows = Vec::with_capacity(BATCH);
    let mut i = 0;
    let mut k: u64 = 0;
    loop {
        let t = t0 + k as f64 * h;
        if t > t_end + 1e-9 {
            break;
        }
        // Input held between samples: the latest sample at or before t.
        while i + 1 < flight.len() && flight[i + 1].t_s <= t + 1e-12 {
            i += 1;
        }
        k += 1;
        let Some(out) = replayer.step_or_faded(&flight[i].state)? else {
            // The washout rests (reset): the records start over from rest.
            if let Some(r) = recorder.as_deref_mut() {
                r.restart_motion();
            }
            continue;
        };
        rows.push(RecordRow::new(t, &out));
        if let Some(r) = recorder.as_deref_mut() {
            r.push(&out);
        }
        if rows.len() < BATCH {
            continue;
        }
        match batches.send(rows) {
            Ok(next) => rows = next,
            // The writer stopped on an error: it is reported by the join.
            Err(()) => return Ok(()),
        }
    }
    if !rows.is_empty() {
        // An error here is the writer's, reported by the join.
        let _ = batches.full.send(Batch::Rows(rows));
    }
    Ok(())
}

/// The writer thread: the header, then the batches in order, each emptied one sent back.
///
/// An existing output is overwritten in place and cut to the new length at the end, rather
/// than truncated first: truncating a large file that is still in the page cache costs
/// 1–18 ms here, as much as a third of the whole replay. On a write error the file is cut
/// after the bytes written, so no stale rows of an earlier output follow them.
fn write_batches(
    file: &File,
    columns: Columns,
    full: mpsc::Receiver<Batch>,
    empty: mpsc::Sender<Batch>,
) -> std::io::Result<()> {
    let result = write_all_batches(file, columns, full, empty);
    // Only a regular file has a length to cut (not /dev/null, a pipe or a terminal). Its
    // write position, from 0 (opened without truncation or append), is the bytes written.
    let mut position = file;
    let cut = match file.metadata().map(|m| m.file_type().is_file()) {
        Ok(true) => position.stream_position().and_then(|end| file.set_len(end)),
        Ok(false) => Ok(()),
        Err(e) => Err(e),
    };
    result.and(cut)
}

fn write_all_batches<W: Write>(
    out: W,
    columns: Columns,
    full: mpsc::Receiver<Batch>,
    empty: mpsc::Sender<Batch>,
) -> std::io::Result<()> {
    let mut writer = RecordWriter::new(out, columns)?;
    for batch in full {
        let emptied = match batch {
            Batch::Rows(mut rows) => {
                for row in &rows {
                    writer.write_record(row)?;
                }
                rows.clear();
                Batch::Rows(rows)
            }
            Batch::Bytes(mut bytes) => {
                writer.write_formatted(&bytes)?;
                bytes.clear();
                Batch::Bytes(bytes)
            }
        };
        // The pipeline may have finished already: nothing to reuse then.
        let _ = empty.send(emptied);
    }
    writer.finish()?;
    Ok(())
}

/// Read the flight and, unless `trim` is false, run the seed's trim option on its first
/// sample (the engine's hold mode until the error signals vanish, at most [`MAX_TRIM_S`];
/// not recorded).
///
/// The trim needs only the first sample, so it runs on the first data row while another
/// thread parses the whole file: the two take about the same time. Should the full parse give
/// another first sample (a quoted field spanning lines, say), the trim is run again from the
/// untrimmed engine, so the result never depends on the overlap.
fn load_and_trim(
    path: &Path,
    replayer: &mut Replayer,
    trim: bool,
) -> anyhow::Result<Vec<FlightSample>> {
    let text = std::fs::read(path).map_err(|source| FlightError::Io {
        path: path.to_path_buf(),
        source,
    })?;
    let untrimmed = replayer.clone();
    let (flight, early, trimmed) = std::thread::scope(|scope| {
        let parse = scope.spawn(|| parse_flight(&text[..]));
        let early = if trim {
            parse_flight(header_and_first_row(&text))
                .ok()
                .and_then(|f| f.into_iter().next())
        } else {
            None
        };
        let trimmed = early.as_ref().map(|first| replayer.trim(&first.state));
        // A panic in the parser is a bug; report it as an error rather than unwinding.
        let flight = parse.join().unwrap_or_else(|_| {
            Err(FlightError::Csv {
                line: 0,
                message: "internal error: the CSV parser panicked".to_string(),
            })
        });
        (flight, early, trimmed)
    });
    let flight = flight?;
    if trim && early.as_ref() != flight.first() {
        *replayer = untrimmed;
        replayer.trim(&flight[0].state)?;
    } else if let Some(t) = trimmed {
        t?;
    }
    Ok(flight)
}

/// The bytes of the header line and the first data line.
fn header_and_first_row(text: &[u8]) -> &[u8] {
    let mut newlines = text
        .iter()
        .enumerate()
        .filter(|&(_, &b)| b == b'\n')
        .map(|(i, _)| i);
    match newlines.nth(1) {
        Some(end) => &text[..=end],
        None => text,
    }
}

/// Parse a `--params` TOML: its preset (else the default) overlaid with the file's entries
/// (tables merge recursively); an optional `[centroid]` table gives the centroid offsets.
pub fn load_params(path: &Path) -> anyhow::Result<(WashoutParams, CentroidOffsets)> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    parse_params(&text).with_context(|| format!("invalid parameter file {}", path.display()))
}

/// See [`load_params`].
pub fn parse_params(text: &str) -> anyhow::Result<(WashoutParams, CentroidOffsets)> {
    // One reader for replay and tune (`crate::flight::params`): the keys at the top level or
    // under `[washout]`, over the preset the file names.
    Ok(crate::flight::params::parse_params(text)?)
}

fn print_summary(out: &mut impl Write, s: &Summary) -> std::io::Result<()> {
    writeln!(
        out,
        "replay: {} steps at {} Hz ({:.2} s)",
        s.steps, s.rate_hz, s.duration_s
    )?;
    fidelity::write_table(out, s)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn partial_params_overlay_their_preset() {
        let (p, o) = parse_params(
            "preset = \"table-v\"\nlimit_factor = [2.0, 2.0, 3.0]\n[low_pass_x]\nxi = 0.7\n[centroid]\ncentroid_from_pilot_m = [0.0, 0.0, 1.0]\n",
        )
        .unwrap();
        let mut want = WashoutParams::table_v();
        want.limit_factor = [2.0, 2.0, 3.0];
        want.low_pass_x.xi = 0.7;
        assert_eq!(p, want);
        assert_eq!(o.centroid_from_pilot_m, [0.0, 0.0, 1.0]);
        assert!(parse_params("no_such_field = 1").is_err());
        assert!(parse_params("[low_pass_x]\nxi = -1.0").is_err());
        assert_eq!(parse_params("").unwrap().0, WashoutParams::default());
        let (p, _) = parse_params("[low_pass_y]\nxi = 0.5\n").unwrap();
        let mut want = WashoutParams::motiond_default();
        want.low_pass_y.xi = 0.5;
        assert_eq!(p, want);
        assert!(parse_params("preset = \"no-such-preset\"").is_err());
    }

    fn pipeline() -> Replayer {
        let opts = Options {
            input: PathBuf::new(),
            output: PathBuf::new(),
            rate_hz: 500.0,
            params: None,
            summary: false,
            json: false,
            diagnostics: false,
            no_trim: false,
        };
        Replayer::new(engine_params(&opts).unwrap()).unwrap()
    }

    /// The next step's output after `load_and_trim` of `text`, and after the plain sequence
    /// (parse everything, then trim on the first sample).
    fn trimmed_both_ways(name: &str, text: &str) -> (PipelineOutput, PipelineOutput) {
        let path = std::env::temp_dir().join(format!("motiond-trim-{}-{name}", std::process::id()));
        std::fs::write(&path, text).unwrap();
        let mut overlapped = pipeline();
        let flight = load_and_trim(&path, &mut overlapped, true).unwrap();
        let _ = std::fs::remove_file(&path);
        let mut plain = pipeline();
        let reference = parse_flight(text.as_bytes()).unwrap();
        assert_eq!(flight, reference);
        plain.trim(&reference[0].state).unwrap();
        (
            overlapped.step(&flight[1].state).unwrap(),
            plain.step(&reference[1].state).unwrap(),
        )
    }

    const HEAD: &str =
        "t_s,phase,fx_pilot_mps2,fy_pilot_mps2,fz_pilot_mps2,p_rad_s,q_rad_s,r_rad_s\n";

    #[test]
    fn a_host_reset_in_the_flight_is_faded_out_and_back_in_not_an_error() {
        // A reset in the middle of a steady flight: one sample with a 12 g spike (past any
        // flight's forces). The engine fades the cue out and back in; replay goes on (writing
        // no rows while the washout rests: one tick here, at the reset, the 2 s fade-out
        // outlasting the 1 s of normal samples the cue waits for), and the cue is never the
        // spike.
        let mut r = pipeline();
        let level = AircraftState::level();
        let mut spike = level;
        spike.specific_force_mps2.x = 12.0 * motiond_core::G;
        let (mut faded, mut after, mut worst, mut rested) = (0, 0, 0.0f64, 0);
        for k in 0..(6.0 * 500.0) as usize {
            let s = if k == 500 { &spike } else { &level };
            let o = r.step_or_faded(s).unwrap();
            rested += usize::from(o.is_none());
            let gain = r
                .rig
                .engine()
                .snapshot(Default::default(), 0, 0, 0)
                .cue_gain;
            match o {
                Some(o) if gain > 0.0 => {
                    worst = worst.max(o.felt.specific_force_mps2[0].abs());
                    after += usize::from(k > 500);
                }
                _ => faded += 1,
            }
        }
        assert_eq!(r.engine_counts()["host_events"]["jumps"], 1);
        assert!(rested >= 1, "the washout never rested at its reset");
        assert!(faded > 0, "the reset was not faded out");
        assert!(
            after > faded,
            "the cue did not come back ({after} live, {faded} faded)"
        );
        assert!(worst < 1.0, "the spike reached the cue: {worst} m/s²");
    }

    #[test]
    fn the_overlapped_trim_equals_trimming_after_the_whole_parse() {
        let rows = "0.0,trim,1.2,-0.4,-9.7,0.01,0.02,0.0\n0.1,trim,1.2,-0.4,-9.7,0.01,0.02,0.0\n";
        let (a, b) = trimmed_both_ways("plain", &format!("{HEAD}{rows}"));
        assert_eq!(a, b);
        assert!(
            a.pose.theta > 0.05,
            "trimmed nose-up for fx = 1.2: {}",
            a.pose.theta
        );
        // A quoted field spanning lines: the early parse of the cut text fails, so the trim
        // runs after the full parse, on its first sample.
        let quoted =
            "0.0,\"tr\nim\",1.2,-0.4,-9.7,0.01,0.02,0.0\n0.1,trim,1.2,-0.4,-9.7,0.01,0.02,0.0\n";
        let (a, b) = trimmed_both_ways("quoted", &format!("{HEAD}{quoted}"));
        assert_eq!(a, b);
        assert!(a.pose.theta > 0.05);
        assert_eq!(header_and_first_row(b"a\nb\nc\n"), b"a\nb\n");
        assert_eq!(header_and_first_row(b"a\nb"), b"a\nb");
    }
}

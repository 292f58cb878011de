//! The whole hardware-free loop in one process, for `motiond demo --mode in-process`: the
//! recorded flight → the daemon's engine (washout, supervisor, command limiter; the same
//! [`Engine`] as `motiond run`) → the simulated base ([`ServoBase`], the servo model) →
//! measured lengths → the engine's Newton–Raphson inverse transformation → measured pose,
//! with park → engage → fly → park commanded as `motiond ctl` would, in simulated time
//! ([`motiond_sim::Rig`]).
//!
//! This is the stand-in for the daemon path (`motiond run` + `motiond sim-base` + `motiond
//! send` on loopback): it produces the same recording columns and the same [`Checks`], so the
//! demo's summary, plots and exit status do not depend on which path ran.

use std::time::{Duration, Instant};

use hdrhistogram::Histogram;
use motiond_core::cueing::SelectedOutput;
use motiond_core::pipeline::PipelineOutput;
use motiond_core::servo::ServoParams;
use motiond_core::AircraftState;
use motiond_engine::{Command, Engine, EngineError, EngineParams, State, TickOutput};
use motiond_sim::{Rig, ServoBase};

use super::summary::{Checks, Recorder};
use crate::flight::Flight;

/// How the in-process loop runs.
#[derive(Debug, Clone)]
pub struct InProcessOptions {
    /// Servo model ticks per engine tick (the driver runs faster than the engine).
    pub servo_substeps: usize,
    /// Servo model parameters.
    pub servo: ServoParams,
    /// Time scale: simulated seconds per wall-clock second.
    pub speed: f64,
    /// Time parked before engaging and after parking, s.
    pub settle_s: f64,
    /// Record one row every this many engine ticks.
    pub record_every: usize,
    /// Print progress on stderr.
    pub progress: bool,
}

/// Phase codes of the `phase` column of the recording: the motiond state codes
/// (`motiond_protocol::MotionState::code`), so daemon recordings use the same.
pub mod phase {
    /// Resting at the park pose.
    pub const PARKED: f64 = 0.0;
    /// Park → neutral.
    pub const ENGAGING: f64 = 1.0;
    /// The washout driving the base.
    pub const ENGAGED: f64 = 2.0;
    /// → park.
    pub const PARKING: f64 = 4.0;
}

/// What the in-process loop produced.
#[derive(Debug)]
pub struct InProcessRun {
    /// The recording (plot and summary input).
    pub recorder: Recorder,
    /// Tick-level checks.
    pub checks: Checks,
    /// Ticks in which the engine's limiter changed at least one leg.
    pub limited_ticks: u64,
    /// Faults the engine raised (`code: message`).
    pub faults: Vec<String>,
    /// Compute time of one loop tick (engine + servo), ns.
    pub tick_ns: Histogram<u64>,
    /// Wall-clock duration, s.
    pub wall_s: f64,
}

/// Why the loop could not run.
#[derive(Debug, thiserror::Error)]
pub enum InProcessError {
    #[error("engine: {0}")]
    Engine(#[from] EngineError),
    #[error("servo model: {0}")]
    Servo(#[from] motiond_core::servo::ServoError),
    #[error("bad options: {0}")]
    Options(&'static str),
    #[error("the engine did not {what} (state {state})")]
    Stuck {
        what: &'static str,
        state: &'static str,
    },
}

/// The loop's state between ticks.
struct Loop<'a> {
    rig: Rig<ServoBase>,
    opts: &'a InProcessOptions,
    flight: &'a Flight,
    checks: Checks,
    recorder: Recorder,
    tick_ns: Histogram<u64>,
    faults: Vec<String>,
    /// Recording time of tick 0, s (0 is the nominal first flight sample).
    t_start: f64,
    h: f64,
    wall_start: Instant,
    last_phase: f64,
    next_progress: f64,
}

/// Fly `flight` through the whole loop on an engine of `params`.
pub fn fly(
    params: EngineParams,
    checks: Checks,
    flight: &Flight,
    opts: &InProcessOptions,
) -> Result<InProcessRun, InProcessError> {
    check_options(flight, opts)?;
    let (engage_s, park_s) = (params.safety.engage_s, params.safety.park_s);
    let base = ServoBase::new(
        &params.geometry,
        &opts.servo,
        params.rate_hz,
        opts.servo_substeps,
        motiond_core::kinematics::lengths(&params.geometry, &params.park_pose()),
    )?;
    let h = params.dt_s();
    let mut l = Loop {
        rig: Rig::new(Engine::new(params)?, base),
        opts,
        flight,
        checks,
        recorder: Recorder::default(),
        tick_ns: Histogram::<u64>::new_with_bounds(1, 10_000_000_000, 3)
            .map_err(|_| InProcessError::Options("histogram bounds"))?,
        faults: Vec::new(),
        t_start: -(engage_s + opts.settle_s),
        h,
        wall_start: Instant::now(),
        last_phase: -1.0,
        next_progress: -(engage_s + opts.settle_s),
    };
    l.hold_for(opts.settle_s);
    l.command(Command::Engage, "engage")?;
    l.until(State::Engaged, engage_s, "engage")?;
    l.fly_flight();
    l.command(Command::Park, "park")?;
    l.until(State::Parked, park_s, "park")?;
    l.hold_for(opts.settle_s);
    Ok(InProcessRun {
        limited_ticks: l.rig.engine().limited_ticks(),
        faults: l.faults,
        recorder: l.recorder,
        checks: l.checks,
        tick_ns: l.tick_ns,
        wall_s: l.wall_start.elapsed().as_secs_f64(),
    })
}

fn check_options(flight: &Flight, opts: &InProcessOptions) -> Result<(), InProcessError> {
    if !(opts.speed.is_finite() && opts.speed > 0.0) {
        return Err(InProcessError::Options("speed must be positive"));
    }
    if flight.t.is_empty() || flight.states.len() != flight.t.len() {
        return Err(InProcessError::Options("the flight has no samples"));
    }
    if opts.servo_substeps == 0 || opts.record_every == 0 {
        return Err(InProcessError::Options(
            "substeps and record_every must be ≥ 1",
        ));
    }
    Ok(())
}

impl Loop<'_> {
    fn state(&self) -> State {
        self.rig.engine().supervisor().state()
    }

    fn command(&mut self, cmd: Command, what: &'static str) -> Result<(), InProcessError> {
        self.rig.command(cmd).map_err(|_| InProcessError::Stuck {
            what,
            state: self.state().name(),
        })
    }

    /// Tick without a host sample for `seconds`.
    fn hold_for(&mut self, seconds: f64) {
        for _ in 0..(seconds / self.h).round() as u64 {
            self.step(None);
        }
    }

    /// Tick without a host sample until the engine is in `state` (its ramp of `ramp_s`, then
    /// the limiter catching up; at most four ramps and 10 s).
    fn until(
        &mut self,
        state: State,
        ramp_s: f64,
        what: &'static str,
    ) -> Result<(), InProcessError> {
        let bound = ((4.0 * ramp_s + 10.0) / self.h).ceil() as u64;
        for _ in 0..bound {
            let settled = state != State::Parked || self.rig.engine().settled();
            if self.state() == state && settled {
                return Ok(());
            }
            if self.state() == State::Fault {
                break;
            }
            self.step(None);
        }
        Err(InProcessError::Stuck {
            what,
            state: self.state().name(),
        })
    }

    /// The flight, each sample held until the next, from the first engaged tick.
    fn fly_flight(&mut self) {
        let first = self.rig.tick_index();
        let duration = self.flight.duration();
        loop {
            let t = (self.rig.tick_index() - first) as f64 * self.h;
            if t > duration || self.state() == State::Fault {
                break;
            }
            let i = self.flight.index_at(t);
            let state = self.flight.states[i];
            self.step(Some((&state, i)));
        }
    }

    /// One engine tick (with the servo's answer), checked, recorded and paced.
    fn step(&mut self, host: Option<(&AircraftState, usize)>) {
        let started = Instant::now();
        let mut washout: Option<PipelineOutput> = None;
        let out = self
            .rig
            .tick_probed(host.map(|h| h.0), &mut |o: &SelectedOutput| {
                washout = Some(o.record())
            });
        let _ = self
            .tick_ns
            .record((started.elapsed().as_nanos() as u64).max(1));
        let k = out.command.tick;
        let t = self.t_start + k as f64 * self.h;
        let code = f64::from(out.row.state.code());
        let measured_pose = self.rig.engine().measured_pose();
        let measured = out.row.lengths_meas;
        self.checks.observe(
            t,
            code,
            &out.row.pose_cmd,
            &out.command.lengths_m,
            measured.as_ref(),
            measured_pose.is_some(),
        );
        if k % self.opts.record_every as u64 == 0 {
            self.recorder.push(
                t,
                code,
                washout.as_ref(),
                &out.row.pose_cmd,
                &out.command.lengths_m,
                measured_pose.as_ref(),
                measured.as_ref(),
            );
        }
        self.note_fault();
        if self.opts.progress && (code != self.last_phase || t >= self.next_progress) {
            self.progress(t, code, &out, host.map(|h| h.1));
        }
        self.pace(k);
    }

    fn note_fault(&mut self) {
        if let Some(f) = self.rig.engine().supervisor().fault() {
            let text = format!("{}: {f}", f.code());
            if !self.faults.contains(&text) {
                self.faults.push(text);
            }
        }
    }

    fn progress(&mut self, t: f64, code: f64, out: &TickOutput, sample: Option<usize>) {
        let name = match code {
            c if c == phase::ENGAGING => "engaging",
            c if c == phase::ENGAGED => "flying",
            c if c == phase::PARKING => "parking",
            _ => "parked",
        };
        let what = match sample.map(|i| self.flight.phases.get(i).map_or("", String::as_str)) {
            None => String::new(),
            Some("") => String::new(),
            Some("trim") => " (trimmed cruise)".to_string(),
            // The bundled flight's doublets are named by their control surface.
            Some(p @ ("elevator" | "aileron" | "rudder")) => format!(" ({p} doublet)"),
            // Any other flight's phases as it names them (`roll`, `rotate`, `flare`, …).
            Some(p) => format!(" ({p})"),
        };
        let pose = &out.row.pose_cmd;
        eprintln!(
            "demo [{t:7.1} s] {name}{what}: x {:+.3} m, y {:+.3} m, z {:+.3} m, θ {:+.2}°, φ {:+.2}°; following error {:.1} mm; limited ticks {}",
            pose.x,
            pose.y,
            pose.z,
            pose.theta.to_degrees(),
            pose.phi.to_degrees(),
            1e3 * self.checks.current_following_error_m(),
            self.rig.engine().limited_ticks(),
        );
        self.last_phase = code;
        self.next_progress = (t / 10.0).floor() * 10.0 + 10.0;
    }

    /// Pace the loop: simulated time runs `speed` times faster than the wall clock.
    fn pace(&self, k: u64) {
        let target = Duration::from_secs_f64(((k + 1) as f64 * self.h / self.opts.speed).max(0.0));
        let now = self.wall_start.elapsed();
        if target > now + Duration::from_millis(2) {
            std::thread::sleep(target - now);
        }
    }
}

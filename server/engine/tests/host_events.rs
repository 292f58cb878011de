//! Issue 12 item 4 through the whole engine (washout, fade, limiter, felt cue of the
//! commanded lengths): a teleport is faded out, never cued; the master intensity scales the
//! felt cue and its blend adds no spike; the host's frame rate leaves no staircase in the
//! felt rates; the limiter's counts after the start; the cue faded in and out of a
//! manoeuvre without the limiter (and, as a property test, a host lost at any time of any
//! manoeuvre).

use motiond_core::centroid::CentroidOffsets;
use motiond_core::pipeline::MotionPipeline;
use motiond_core::washout::WashoutParams;
use motiond_core::{AircraftState, Geometry, Pose, G};
use motiond_engine::{
    Command, ControlMsg, ControlRequest, Engine, EngineParams, FeedbackInput, HostInput, State,
    TickInput,
};

const RATE: f64 = 500.0;
const DT_NS: u64 = 2_000_000;

/// The engine with an ideal driver (feedback = the last command) and a native host at
/// `host_hz` whose samples come from a closure of the host's time.
struct Rig {
    engine: Engine,
    tick: u64,
    host_hz: f64,
    host_count: u64,
    host_arrival: u64,
    host_state: AircraftState,
    host_time: f64,
    last_cmd: [f64; 6],
    /// The host sends no frame from this time on, s.
    host_until: f64,
}

impl Rig {
    fn new(params: EngineParams, host_hz: f64) -> Rig {
        let engine = Engine::new(params).unwrap();
        let last_cmd = engine.limiter().positions();
        Rig {
            engine,
            tick: 0,
            host_hz,
            host_count: 0,
            host_arrival: 0,
            host_state: AircraftState::level(),
            host_time: 0.0,
            last_cmd,
            host_until: f64::INFINITY,
        }
    }

    fn t(&self) -> f64 {
        self.tick as f64 / RATE
    }

    /// One tick; a new host frame when one is due (`state(t)` then).
    fn step(&mut self, state: &mut impl FnMut(f64) -> (AircraftState, f64)) -> [f64; 3] {
        let now = 1_000_000_000 + self.tick * DT_NS;
        let frame = (self.t() * self.host_hz).floor() as u64;
        if frame + 1 != self.host_count && self.t() < self.host_until {
            self.host_count = frame + 1;
            self.host_arrival = now;
            (self.host_state, self.host_time) = state(frame as f64 / self.host_hz);
        }
        let out = self.engine.tick(&TickInput {
            tick: self.tick,
            now_ns: now,
            host: Some(HostInput {
                state: self.host_state,
                hold_request: false,
                arrival_ns: self.host_arrival,
                count: self.host_count,
                host_time_s: Some(self.host_time),
                sequence: Some(self.host_count as u32),
            }),
            feedback: Some(FeedbackInput {
                lengths_m: self.last_cmd,
                fault_bits: 0,
                arrival_ns: now,
                count: self.tick + 1,
            }),
            overrun_streak: 0,
        });
        self.last_cmd = out.command.lengths_m;
        self.tick += 1;
        self.engine
            .snapshot(Default::default(), 0, 0, now)
            .cab_rates_radps
    }

    fn request(&mut self, request: ControlRequest) {
        self.engine
            .handle(ControlMsg { id: 1, request })
            .result
            .unwrap();
    }

    fn engage(&mut self, state: &mut impl FnMut(f64) -> (AircraftState, f64)) {
        // The engine is seeded from feedback (3 packets over ≥ 6 ms) before it takes an
        // engage; 50 ticks are plenty at any rate used here.
        for _ in 0..50 {
            self.step(state);
        }
        self.request(ControlRequest::Command(Command::Engage));
        while self.engine.supervisor().state() != State::Engaged {
            self.step(state);
        }
    }
}

fn params() -> EngineParams {
    EngineParams::from_config(&motiond_config::Config::default()).unwrap()
}

/// A banked turn with light turbulence (never two equal samples).
fn turn(t: f64) -> AircraftState {
    let mut s = AircraftState::level();
    let gust = 0.3 * (2.1 * t).sin() + 0.2 * (5.3 * t).sin();
    s.specific_force_mps2.z = -1.1 * G + gust;
    s.specific_force_mps2.y = 0.2 * gust;
    s.rates_radps.x = 0.02 * (1.3 * t).sin();
    s.rates_radps.z = 0.05;
    let mut att = s.rates_radps;
    att.x = 25f64.to_radians();
    att.y = 0.03;
    att.z = 0.05 * t;
    s.attitude_rad = Some(att);
    s
}

/// A reset of the host at `t_jump`: on the runway, heading 90° further, a crash of the gear
/// onto it (+3 g, a 2 rad/s roll jolt for two frames), then at rest.
fn reset_at(t_jump: f64) -> impl FnMut(f64) -> (AircraftState, f64) {
    move |t| {
        if t < t_jump {
            return (turn(t), t);
        }
        let mut s = AircraftState::level();
        let frames = ((t - t_jump) * 60.0).round();
        if frames < 2.0 {
            s.specific_force_mps2.z = -3.0 * G;
            s.rates_radps.x = 2.0;
        }
        s.specific_force_mps2.x = 1e-4 * (3.0 * t).sin();
        let mut att = s.rates_radps;
        att.x = 0.0;
        att.y = 0.0;
        att.z = 0.05 * t_jump + std::f64::consts::FRAC_PI_2;
        s.attitude_rad = Some(att);
        (s, t)
    }
}

fn peak_rate(rates: &[[f64; 3]]) -> f64 {
    rates
        .iter()
        .map(|r| r.iter().fold(0.0f64, |a, v| a.max(v.abs())))
        .fold(0.0, f64::max)
}

#[test]
fn a_teleport_is_faded_out_and_back_in_never_cued() {
    let run = |detect: bool| {
        let mut p = params();
        if !detect {
            p.host_watchdog.attitude_jump_deg = 180.0;
            p.host_watchdog.force_spike_g = 30.0;
            p.host_watchdog.rate_spike_radps = 20.0;
        }
        let fade_s = p.host_watchdog.fade_s;
        let mut rig = Rig::new(p, 60.0);
        let t_jump = 20.0;
        let mut host = reset_at(t_jump);
        rig.engage(&mut host);
        let mut before = Vec::new();
        let mut after = Vec::new();
        let mut back = Vec::new();
        let mut gains = Vec::new();
        let mut at_jump = None;
        let mut off_neutral = 0.0f64;
        while rig.t() < t_jump + 8.0 {
            let r = rig.step(&mut host);
            let t = rig.t();
            let pose = rig.engine.snapshot(Default::default(), 0, 0, 0).pose_cmd;
            if t > t_jump - 4.0 && t < t_jump {
                before.push(r);
            } else if t >= t_jump && t < t_jump + 1.0 {
                at_jump.get_or_insert(pose);
                after.push(r);
            } else if t >= t_jump + 2.0 {
                // Faded in again on a host at rest on the runway.
                back.push(r);
                let a = [pose.psi, pose.theta, pose.phi];
                off_neutral = a.iter().fold(off_neutral, |m, v| m.max(v.abs()));
            }
            gains.push((t, rig.engine.snapshot(Default::default(), 0, 0, 0).cue_gain));
        }
        let events = rig.engine.host_events().counts();
        let tilt = at_jump.map_or(f64::NAN, |p| {
            p.psi.abs().max(p.theta.abs()).max(p.phi.abs())
        });
        let fade_rate = 1.875 / fade_s * tilt;
        let flight = (peak_rate(&before), peak_rate(&after), peak_rate(&back));
        (flight, fade_rate, off_neutral, gains, events)
    };
    let ((flying, faded, back), fade_rate, off_neutral, gains, events) = run(true);
    let ((_, cued, _), _, _, _, none) = run(false);
    println!(
        "peak felt rate: flying {:.2}°/s, the second after the teleport {:.2}°/s faded (the \
         fade of the attitude alone {:.2}°/s), {:.2}°/s undetected; faded back in \
         {:.3}°/s, {:.4}° from neutral",
        flying.to_degrees(),
        faded.to_degrees(),
        fade_rate.to_degrees(),
        cued.to_degrees(),
        back.to_degrees(),
        off_neutral.to_degrees()
    );
    assert_eq!(events.jumps, 1, "{events:?}");
    assert_eq!(none.total(), 0);
    // Undetected, the crash is cued; detected, the second after it moves the cab no faster
    // than the flight before it did plus the fade's own rate of where the cab was (the
    // min-jerk gain's peak slope 1.875 / fade_s times the attitude at the jump).
    assert!(cued > 3.0 * (flying + fade_rate), "{cued}");
    assert!(
        faded <= 1.2 * (flying.max(1f64.to_radians()) + fade_rate),
        "{faded} vs {flying} + {fade_rate}"
    );
    // Back in from a washout at rest: the host is at rest on the runway, so is the cab
    // (before the washout was reset on the fade-in it wound its old yaw and heave back in:
    // 4° and 3°/s of yaw with the host at rest).
    assert!(back < 0.05f64.to_radians(), "{}", back.to_degrees());
    assert!(
        off_neutral < 0.01f64.to_radians(),
        "{}",
        off_neutral.to_degrees()
    );
    // The gain: down to 0 over the 2 s fade (the washout reset there), back up once it is
    // at 0 and the host has sent 1 s of normal samples, over the 2 s fade.
    let at = |t: f64| {
        gains
            .iter()
            .find(|(s, _)| *s >= t)
            .map_or(f64::NAN, |g| g.1)
    };
    assert_eq!(at(19.99), 1.0);
    assert!((at(21.0) - 0.5).abs() < 0.01, "{}", at(21.0));
    // (at zero on the ramp's last tick, 2 s after its first: its target neutral exactly)
    assert!(at(22.0) < 1e-6, "{}", at(22.0));
    assert_eq!(at(22.002), 0.0);
    assert!(at(22.5) > 0.0 && at(22.5) < 0.2, "{}", at(22.5));
    assert_eq!(at(24.1), 1.0);
}

/// The felt roll rate of a roll-rate sinusoid, RMS over `[t0, t1)`.
fn rms(samples: &[(f64, f64)], t0: f64, t1: f64) -> f64 {
    let v: Vec<f64> = samples
        .iter()
        .filter(|(t, _)| *t >= t0 && *t < t1)
        .map(|s| s.1 * s.1)
        .collect();
    (v.iter().sum::<f64>() / v.len() as f64).sqrt()
}

#[test]
fn the_intensity_scales_the_felt_cue_and_its_blend_adds_no_spike() {
    let mut rig = Rig::new(params(), 60.0);
    let mut host = |t: f64| {
        let mut s = AircraftState::level();
        s.rates_radps.x = 0.1 * (std::f64::consts::TAU * 0.5 * t).sin();
        s.specific_force_mps2.z = -G + 0.5 * (std::f64::consts::TAU * 0.5 * t).cos();
        (s, t)
    };
    rig.engage(&mut host);
    let mut felt = Vec::new();
    let mut peak_step = 0.0f64;
    let mut prev: Option<[f64; 3]> = None;
    while rig.t() < 40.0 {
        if (rig.t() - 20.0).abs() < 1e-9 {
            rig.request(ControlRequest::SetIntensity(0.6));
        }
        let r = rig.step(&mut host);
        if let Some(p) = prev {
            if rig.t() > 10.0 {
                peak_step = peak_step.max((r[0] - p[0]).abs());
            }
        }
        prev = Some(r);
        felt.push((rig.t(), r[0]));
    }
    let k = rig.engine.intensity();
    assert_eq!((k.current(), k.target()), (0.6, 0.6));
    // Whole periods (2 s) well after the engage and after the blend.
    let full = rms(&felt, 12.0, 20.0);
    let reduced = rms(&felt, 32.0, 40.0);
    let ratio = reduced / full;
    println!("felt roll rate RMS {full:.5} → {reduced:.5} rad/s: ratio {ratio:.4}");
    assert!((ratio - 0.6).abs() < 0.02, "{ratio}");
    // The blend itself: the felt rate changes per tick no more than the cue itself does.
    let blend_step = felt
        .windows(2)
        .filter(|w| w[0].0 >= 20.0 && w[0].0 < 21.5)
        .map(|w| (w[1].1 - w[0].1).abs())
        .fold(0.0, f64::max);
    assert!(blend_step <= peak_step + 1e-12, "{blend_step} {peak_step}");
    let flying_step = felt
        .windows(2)
        .filter(|w| w[0].0 >= 12.0 && w[0].0 < 20.0)
        .map(|w| (w[1].1 - w[0].1).abs())
        .fold(0.0, f64::max);
    assert!(
        blend_step <= flying_step * 1.05,
        "{blend_step} vs {flying_step}"
    );
}

/// The amplitude of `x` (sampled at `RATE`) at `f_hz` (one DFT bin over whole periods).
fn amplitude_at(x: &[f64], f_hz: f64) -> f64 {
    let n = x.len() as f64;
    let (mut re, mut im) = (0.0, 0.0);
    for (k, v) in x.iter().enumerate() {
        let w = std::f64::consts::TAU * f_hz * k as f64 / RATE;
        re += v * w.cos();
        im += v * w.sin();
    }
    2.0 * (re * re + im * im).sqrt() / n
}

/// The felt pitch rate of a 0.4 Hz pitch-rate sinusoid sent at `host_hz`, through the
/// washout at 500 Hz with `params`: its amplitude at the signal, and the staircase's at the
/// host's rate (a held sinusoid's steps modulate the frame-rate sawtooth: its lines are at
/// `host_hz ± 0.4 Hz`).
fn staircase(params: WashoutParams, host_hz: f64) -> (f64, f64) {
    let mut p = MotionPipeline::new(
        Geometry::langley_default(),
        params,
        CentroidOffsets::default(),
        RATE,
    )
    .unwrap();
    let mut q = Vec::new();
    for k in 0..(30.0 * RATE) as u64 {
        let t = k as f64 / RATE;
        let held = (t * host_hz).floor() / host_hz;
        let mut s = AircraftState::level();
        s.rates_radps.y = 0.05 * (std::f64::consts::TAU * 0.4 * held).sin();
        let out = p.step(&s);
        if t >= 10.0 {
            q.push(out.felt.rates_radps[1]);
        }
    }
    let lower = amplitude_at(&q, host_hz - 0.4);
    let upper = amplitude_at(&q, host_hz + 0.4);
    (amplitude_at(&q, 0.4), lower.hypot(upper))
}

#[test]
fn a_host_at_30_to_120_hz_leaves_no_staircase_in_the_felt_rates() {
    // The filter's property, on motiond-1 (the same 20 ms filter as the default): the
    // default motiond-2's pitch cue at 0.4 Hz is a third of motiond-1's (its pitch notch,
    // README "The Objective Motion Cueing Test"), so its stair is 10 % of that signal.
    let filtered = WashoutParams::motiond_1();
    assert!(filtered.input_filter_tau_s > 0.0);
    assert_eq!(
        filtered.input_filter_tau_s,
        WashoutParams::default().input_filter_tau_s
    );
    let raw = WashoutParams {
        input_filter_tau_s: 0.0,
        ..filtered
    };
    for hz in [30.0, 60.0, 120.0] {
        let (signal, stair) = staircase(filtered, hz);
        let (raw_signal, raw_stair) = staircase(raw, hz);
        println!(
            "{hz} Hz host: felt q at 0.4 Hz {signal:.5} rad/s, at {hz} Hz {stair:.2e} with the \
             {} ms filter, {raw_stair:.2e} without ({:.1}%)",
            filtered.input_filter_tau_s * 1e3,
            100.0 * raw_stair / raw_signal
        );
        // The filter takes the host's frame rate out to below 1 % of the signal, at least
        // a third of the unfiltered line, and keeps the signal within 1 %.
        assert!(stair < 0.01 * signal, "{hz}: {stair} vs {signal}");
        assert!(stair < raw_stair / 3.0, "{hz}: {stair} vs {raw_stair}");
        assert!(
            (signal / raw_signal - 1.0).abs() < 0.01,
            "{signal} {raw_signal}"
        );
    }
}

#[test]
fn the_limiter_never_acts_on_a_flight_after_the_start() {
    let mut rig = Rig::new(params(), 60.0);
    let mut host = |t: f64| (turn(t), t);
    rig.engage(&mut host);
    while rig.t() < 30.0 {
        rig.step(&mut host);
    }
    let c = rig.engine.limiter_counts();
    assert_eq!(c.acted_ticks, 0, "{c:?}");
    assert_eq!(rig.engine.limited_ticks(), c.total());
}

/// A vigorous manoeuvre in turbulence, already under way when the host's first sample comes
/// (no trim): strong forces and rates at several frequencies.
fn manoeuvre(t: f64) -> AircraftState {
    let mut s = AircraftState::level();
    s.specific_force_mps2.x = 3.0 * (0.7 * t).sin() + 1.0 * (4.1 * t).sin();
    s.specific_force_mps2.y = 3.0 * (1.3 * t).sin() + 1.0 * (5.3 * t).cos();
    s.specific_force_mps2.z = -G + 4.0 * (3.0 * t).sin();
    s.rates_radps.x = 0.5 * (2.0 * t).cos();
    s.rates_radps.y = 0.3 * (1.7 * t).cos();
    s.rates_radps.z = 0.3 * (1.1 * t).cos();
    let mut att = s.rates_radps;
    att.x = 0.25 * (2.0 * t).sin();
    att.y = 0.3 / 1.7 * (1.7 * t).sin();
    att.z = 0.3 / 1.1 * (1.1 * t).sin();
    s.attitude_rad = Some(att);
    s
}

/// [`manoeuvre`] with its forces' variation and its rates scaled by `amp`.
fn manoeuvre_at(amp: f64) -> impl FnMut(f64) -> (AircraftState, f64) {
    move |t| {
        let mut s = manoeuvre(t);
        s.specific_force_mps2.x *= amp;
        s.specific_force_mps2.y *= amp;
        s.specific_force_mps2.z = -G + amp * (s.specific_force_mps2.z + G);
        s.rates_radps *= amp;
        (s, t)
    }
}

/// The largest change of the commanded pose in one tick: `[translation m, angle rad]`.
fn largest_pose_step(poses: &[Pose]) -> [f64; 2] {
    poses.windows(2).fold([0.0f64; 2], |m, w| {
        let (a, b) = (w[0].to_array(), w[1].to_array());
        let d: [f64; 6] = std::array::from_fn(|i| (b[i] - a[i]).abs());
        [
            m[0].max(d[0].max(d[1]).max(d[2])),
            m[1].max(d[3].max(d[4]).max(d[5])),
        ]
    })
}

#[test]
fn a_host_starting_in_a_manoeuvre_is_faded_in_without_the_limiter() {
    // The fade-in from a washout at rest scales the washout's input, not its pose: the pose
    // commanded is the washout's own, inside its feasibility stage. With the pose scaled
    // (before), the gain's slope times a pose moving fast from rest made the limiter act in
    // the fade-in: 241, 335, 425 ticks at amp 0.4, 1, 2.
    for amp in [0.4, 1.0, 2.0] {
        let mut rig = Rig::new(params(), 60.0);
        let mut host = manoeuvre_at(amp);
        rig.engage(&mut host);
        let t0 = rig.t();
        let mut felt_p = Vec::new();
        while rig.t() < t0 + 20.0 {
            let r = rig.step(&mut host);
            if rig.t() > t0 + 10.0 {
                felt_p.push(r[0]);
            }
        }
        let c = rig.engine.limiter_counts();
        let snap = rig.engine.snapshot(Default::default(), 0, 0, 0);
        let rms = (felt_p.iter().map(|v| v * v).sum::<f64>() / felt_p.len() as f64).sqrt();
        println!(
            "amp {amp}: limiter {c:?}, felt roll rate rms {:.2}°/s",
            rms.to_degrees()
        );
        assert_eq!(c.total(), 0, "amp {amp}: {c:?}");
        assert_eq!(snap.cue_gain, 1.0);
        // Faded in: the roll cue is there (the aircraft's roll rate is 0.35·amp rad/s rms).
        assert!(rms > 0.05 * amp, "amp {amp}: {rms}");
    }
}

#[test]
fn a_host_lost_in_its_fade_in_fades_out_from_the_washouts_pose_without_a_step() {
    // The host goes silent 0.8 s into the fade-in (on the input, gain ≈ 0.3): the fade-out
    // coasts on from the pose commanded, the washout's own, without a step, and the gain
    // falls from where it was.
    let p = params();
    let timeout_s = p.host_timeout_s();
    let fade_s = p.host_watchdog.fade_s;
    let mut rig = Rig::new(p, 60.0);
    let mut host = manoeuvre_at(1.0);
    rig.engage(&mut host);
    let t0 = rig.t();
    rig.host_until = t0 + 0.8;
    let mut poses = Vec::new();
    let mut gains = Vec::new();
    while rig.t() < t0 + 0.8 + timeout_s + fade_s + 1.0 {
        rig.step(&mut host);
        let snap = rig.engine.snapshot(Default::default(), 0, 0, 0);
        poses.push(snap.pose_cmd);
        gains.push(snap.cue_gain);
    }
    let c = rig.engine.limiter_counts();
    let [dx, da] = largest_pose_step(&poses);
    let last = poses.last().copied().unwrap_or(Pose::NEUTRAL).to_array();
    println!(
        "limiter {c:?}; largest step {:.2} mm, {:.4}°; end {last:?}",
        dx * 1e3,
        da.to_degrees()
    );
    // It was fading in, then out: up to its peak, down from there, to 0.
    let peak = gains.iter().copied().fold(0.0f64, f64::max);
    let at_peak = gains.iter().position(|&g| g == peak).unwrap_or(0);
    // 0.8 s and the 250 ms timeout into the 2 s fade-in: min_jerk(0.525) = 0.53.
    assert!(peak > 0.3 && peak < 0.7, "{peak}");
    assert!(
        gains[at_peak..].windows(2).all(|w| w[1] <= w[0]),
        "{gains:?}"
    );
    assert_eq!(gains.last().copied(), Some(0.0));
    assert_eq!(c.total(), 0, "{c:?}");
    // No step (the limiter would have taken it): the translation within the legs' speed
    // limit, 0.61 m/s, per tick; the rotation within 0.5 rad/s (the cue's own, not a step).
    assert!(dx <= 0.61 * 0.002 * (1.0 + 1e-6), "{dx}");
    assert!(da < 0.5 * 0.002, "{da}");
    // At neutral once faded out.
    assert!(last.iter().all(|v| v.abs() < 1e-12), "{last:?}");
}

#[test]
fn a_host_lost_in_a_manoeuvre_is_faded_to_neutral_without_the_limiter() {
    // The fade-out coasts the last targets into a ramp to neutral whose length the legs'
    // limits set. Scaling the washout's pose instead made the limiter act on 45, 281 ticks
    // (amp 0.4, lost at 3, 5 s), 60, 557, 713 (amp 1) and 439, 632, 716 (amp 2).
    let p = params();
    let dt = p.dt_s();
    for amp in [0.4, 1.0, 2.0] {
        for lost_s in [3.0, 5.0, 7.3] {
            let mut rig = Rig::new(p.clone(), 60.0);
            let mut host = manoeuvre_at(amp);
            rig.engage(&mut host);
            let t0 = rig.t();
            rig.host_until = t0 + lost_s;
            let mut poses = Vec::new();
            let mut neutral_at = None;
            while rig.t() < t0 + lost_s + 8.0 {
                rig.step(&mut host);
                let pose = rig.engine.snapshot(Default::default(), 0, 0, 0).pose_cmd;
                if neutral_at.is_none() && pose == Pose::NEUTRAL && rig.t() > t0 + lost_s {
                    neutral_at = Some(rig.t() - t0 - lost_s);
                }
                poses.push(pose);
            }
            let c = rig.engine.limiter_counts();
            let [dx, _] = largest_pose_step(&poses);
            println!("amp {amp}, lost at {lost_s} s: {c:?}, at neutral after {neutral_at:?} s");
            assert_eq!(c.total(), 0, "amp {amp}, lost at {lost_s} s: {c:?}");
            assert!(dx <= 0.61 * dt * (1.0 + 1e-6), "{dx}");
            // At neutral after the host timeout and the ramp (2 s, longer from far out).
            assert!(neutral_at.is_some_and(|t| t < 6.0), "{neutral_at:?}");
        }
    }
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig {
        cases: 12,
        failure_persistence: None,
        ..proptest::prelude::ProptestConfig::default()
    })]

    /// Any manoeuvre (amp 0.2–2.5 of [`manoeuvre`]), any host rate, the host lost at any time
    /// of it (in its fade-in too): the limiter never acts, the cue gain only falls once the
    /// watchdog has noticed, until it is zero, and from the
    /// first tick at zero the command is neutral exactly (the status contract of
    /// `tests/faults.rs`, which once caught the gain a tick ahead of the pose).
    #[test]
    fn any_host_loss_fades_to_exactly_neutral_without_the_limiter(
        amp in 0.2f64..2.5,
        lost_s in 0.3f64..8.0,
        host_hz in proptest::sample::select(vec![30.0, 60.0, 120.0]),
    ) {
        let mut rig = Rig::new(params(), host_hz);
        let mut host = manoeuvre_at(amp);
        rig.engage(&mut host);
        let t0 = rig.t();
        rig.host_until = t0 + lost_s;
        let (mut prev, mut zero_ticks) = (f64::INFINITY, 0u32);
        while rig.t() < t0 + lost_s + 8.0 {
            rig.step(&mut host);
            let s = rig.engine.snapshot(Default::default(), 0, 0, 0);
            // Rising still (a fade-in under way) until the watchdog's timeout after the last
            // frame: 250 ms.
            if rig.t() <= t0 + lost_s + 0.25 + 0.004 {
                continue;
            }
            proptest::prop_assert!(s.cue_gain <= prev, "the gain rose: {prev} → {}", s.cue_gain);
            prev = s.cue_gain;
            if s.cue_gain == 0.0 {
                zero_ticks += 1;
                proptest::prop_assert_eq!(s.pose_cmd, Pose::NEUTRAL);
            }
        }
        let c = rig.engine.limiter_counts();
        proptest::prop_assert_eq!(c.total(), 0, "{:?}", c);
        // Faded out within the timeout and the longest ramp: 0.25 + 5.8 s (the stroke's 1.5 m
        // at 80 % of 0.61 m/s, 1.875 d/T), so at zero for 1.9 s at least.
        proptest::prop_assert!(zero_ticks > 900, "{} ticks at zero gain", zero_ticks);
    }
}

use super::*;
use motiond_core::G;

/// A host at `hz` sending `state_at(t)`: its samples as the engine receives them.
struct Host {
    hz: f64,
    k: u64,
    native: bool,
}

impl Host {
    fn new(hz: f64) -> Host {
        Host {
            hz,
            k: 0,
            native: true,
        }
    }

    fn t(&self) -> f64 {
        self.k as f64 / self.hz
    }

    fn sample(&mut self, state: AircraftState, host_time_s: f64) -> HostInput {
        let arrival_ns = 1_000_000_000 + (self.t() * 1e9) as u64;
        self.k += 1;
        HostInput {
            state,
            hold_request: false,
            arrival_ns,
            count: self.k,
            host_time_s: self.native.then_some(host_time_s),
            sequence: self.native.then_some(self.k as u32),
        }
    }
}

/// A banked turn with a slow yaw rate and a little noise: never two equal samples.
fn turn(t: f64) -> AircraftState {
    let mut s = AircraftState::level();
    let wobble = 0.01 * (7.0 * t).sin();
    s.specific_force_mps2.z = -1.1 * G + wobble;
    s.specific_force_mps2.x = 0.2 + wobble;
    s.rates_radps.z = 0.05;
    s.rates_radps.y = 0.01 + 0.1 * wobble;
    let mut att = s.rates_radps;
    att.x = 25f64.to_radians();
    att.y = 0.02;
    att.z = 0.05 * t;
    s.attitude_rad = Some(att);
    s
}

fn events() -> HostEvents {
    HostEvents::new(HostEventParams::default())
}

#[test]
fn default_thresholds_are_the_documented_ones() {
    let p = HostEventParams::default();
    assert_eq!(p.freeze_ns, 250_000_000);
    assert!((p.attitude_jump_rad - 20f64.to_radians()).abs() < 1e-12);
    assert!((p.force_spike_mps2 - 10.0 * G).abs() < 1e-9);
    assert_eq!((p.rate_spike_radps, p.time_jump_s), (8.0, 1.0));
    assert_eq!(p.resume_after_ns, 1_000_000_000);
    assert_eq!(p.new_stream_after_ns, 250_000_000);
}

#[test]
fn a_host_starting_again_after_a_silence_is_a_new_stream_not_a_restart() {
    let mut ev = events();
    let mut host = Host::new(120.0);
    for _ in 0..120 {
        let t = host.t();
        ev.observe(&host.sample(turn(t), t), false);
    }
    // 300 ms of silence (the watchdog's 250 ms timeout), then its clock from 0 again.
    host.k += 36;
    let mut again = host.sample(turn(0.0), 0.0);
    again.sequence = Some(1000);
    assert_eq!(ev.observe(&again, false), None);
    assert_eq!(ev.gate(true), Gate::Open);
    // Within the timeout the same is a restart.
    let mut ev = events();
    let mut host = Host::new(120.0);
    for _ in 0..120 {
        let t = host.t();
        ev.observe(&host.sample(turn(t), t), false);
    }
    host.k += 20;
    assert_eq!(
        ev.observe(&host.sample(turn(0.0), 0.0), false),
        Some(HostEvent::Restart)
    );
}

#[test]
fn a_two_second_pause_is_detected_within_a_frame_of_freeze_ms_and_resumes() {
    for (hz, native) in [(60.0, true), (30.0, false), (120.0, true)] {
        let mut host = Host::new(hz);
        host.native = native;
        let mut ev = events();
        for _ in 0..(3.0 * hz) as u64 {
            let t = host.t();
            assert_eq!(ev.observe(&host.sample(turn(t), t), false), None);
            assert_eq!(ev.gate(false), Gate::Open);
        }
        // Paused: the same sample again and again (the host clock stops too).
        let (t_pause, frozen) = (host.t(), turn(host.t()));
        let mut detected_after_s = None;
        while host.t() < t_pause + 2.0 {
            let dt = host.t() - t_pause;
            if let Some(e) = ev.observe(&host.sample(frozen, t_pause), false) {
                assert_eq!(e, HostEvent::Pause);
                assert!(detected_after_s.is_none(), "one detection per pause");
                detected_after_s = Some(dt);
            }
        }
        let after = detected_after_s.expect("pause detected");
        // 250 ms after the last change, at the next sample.
        assert!(
            after >= 0.25 && after <= 0.25 + 1.0 / hz + 1e-9,
            "{hz} Hz: {after}"
        );
        assert_eq!(ev.gate(false), Gate::Closed(frozen));
        assert_eq!(ev.active(), Some(HostEvent::Pause));
        // Resumed: the gate stays closed for resume_after (1 s) of normal samples, and
        // until the fade is at zero.
        // The host's clock continues from where it stopped.
        let t_resume = host.t();
        let clock = |t: f64| t_pause + 1.0 / hz + (t - t_resume);
        while host.t() < t_resume + 0.99 {
            let t = host.t();
            assert_eq!(ev.observe(&host.sample(turn(t), clock(t)), false), None);
            assert_eq!(ev.gate(true), Gate::Closed(frozen), "{hz} Hz");
        }
        for _ in 0..3 {
            let t = host.t();
            ev.observe(&host.sample(turn(t), clock(t)), false);
        }
        assert_eq!(ev.gate(false), Gate::Closed(frozen), "not faded out yet");
        assert_eq!(ev.gate(true), Gate::Open);
        assert_eq!(ev.active(), None);
        assert_eq!(ev.counts().pauses, 1);
        assert_eq!(ev.counts().total(), 1);
    }
}

#[test]
fn with_a_running_clock_a_steady_input_is_flight_and_a_stopped_clock_a_pause() {
    let mut host = Host::new(60.0);
    let mut ev = events();
    let s = turn(0.0);
    for _ in 0..600 {
        let t = host.t();
        assert_eq!(ev.observe(&host.sample(s, t), false), None);
    }
    // The clock stops, the motion goes on.
    let t_stop = host.t();
    let mut detected = None;
    for k in 0..60 {
        let mut moving = s;
        moving.specific_force_mps2.x += 0.001 * f64::from(k + 1);
        if ev.observe(&host.sample(moving, t_stop), false).is_some() {
            detected = Some(k);
            break;
        }
    }
    assert_eq!(detected, Some(15), "250 ms at 60 Hz");
    // A native sender that leaves its clock at 0: the motion decides.
    let mut ev = events();
    let mut host = Host::new(60.0);
    let mut first = None;
    for k in 0..60 {
        if ev.observe(&host.sample(s, 0.0), false).is_some() {
            first = Some(k);
            break;
        }
    }
    assert_eq!(first, Some(15));
}

#[test]
fn a_frozen_host_in_hold_is_no_pause() {
    let mut host = Host::new(60.0);
    let mut ev = events();
    let s = turn(0.0);
    for _ in 0..600 {
        assert_eq!(ev.observe(&host.sample(s, 0.0), true), None);
    }
    // Released from hold on the same sample: the freeze timer starts at the release.
    for k in 0..14 {
        assert_eq!(ev.observe(&host.sample(s, 0.0), false), None, "{k}");
    }
    assert_eq!(
        ev.observe(&host.sample(s, 0.0), false),
        Some(HostEvent::Pause)
    );
}

#[test]
fn a_ninety_degree_heading_jump_is_a_jump_and_the_pre_jump_sample_is_held() {
    let mut host = Host::new(60.0);
    let mut ev = events();
    let mut last = turn(0.0);
    for _ in 0..120 {
        let t = host.t();
        last = turn(t);
        assert_eq!(ev.observe(&host.sample(last, t), false), None);
    }
    let t = host.t();
    let mut jumped = turn(t);
    if let Some(a) = jumped.attitude_rad.as_mut() {
        a.z += std::f64::consts::FRAC_PI_2;
    }
    assert_eq!(
        ev.observe(&host.sample(jumped, t), false),
        Some(HostEvent::Jump(JumpKind::Attitude))
    );
    assert_eq!(ev.gate(false), Gate::Closed(last));
    // A 15° jump (below the 20° threshold plus what the rates explain) is none.
    let mut ev = events();
    let mut host = Host::new(60.0);
    for _ in 0..10 {
        let t = host.t();
        ev.observe(&host.sample(turn(t), t), false);
    }
    let t = host.t();
    let mut small = turn(t);
    if let Some(a) = small.attitude_rad.as_mut() {
        a.x += 15f64.to_radians();
    }
    assert_eq!(ev.observe(&host.sample(small, t), false), None);
}

#[test]
fn force_and_rate_spikes_are_jumps() {
    let mut ev = events();
    let mut host = Host::new(60.0);
    for _ in 0..10 {
        let t = host.t();
        ev.observe(&host.sample(turn(t), t), false);
    }
    let t = host.t();
    let mut spike = turn(t);
    spike.specific_force_mps2.z = -10.5 * G;
    assert_eq!(
        ev.observe(&host.sample(spike, t), false),
        Some(HostEvent::Jump(JumpKind::Force))
    );
    let t = host.t();
    let mut spin = turn(t);
    spin.rates_radps.x = 8.5;
    assert_eq!(
        ev.observe(&host.sample(spin, t), false),
        Some(HostEvent::Jump(JumpKind::Rate))
    );
    assert_eq!(ev.counts().jumps, 2);
    // 9.5 g and 7.5 rad/s are flight.
    let mut ev = events();
    let mut s = turn(0.0);
    s.specific_force_mps2.z = -9.5 * G;
    s.rates_radps.x = 7.5;
    s.attitude_rad = None;
    assert_eq!(ev.observe(&host.sample(s, 0.0), false), None);
}

#[test]
fn a_replay_restart_is_a_restart() {
    // The host clock going back.
    let mut ev = events();
    let mut host = Host::new(60.0);
    for _ in 0..600 {
        let t = host.t();
        ev.observe(&host.sample(turn(t), t), false);
    }
    let s = turn(0.0);
    let mut restarted = host.sample(s, 0.0);
    restarted.sequence = Some(601);
    assert_eq!(ev.observe(&restarted, false), Some(HostEvent::Restart));
    // Forward by 5 s at once (a seek).
    let mut ev = events();
    let mut host = Host::new(60.0);
    for _ in 0..60 {
        let t = host.t();
        ev.observe(&host.sample(turn(t), t), false);
    }
    let t = host.t();
    assert_eq!(
        ev.observe(&host.sample(turn(t), t + 5.0), false),
        Some(HostEvent::Restart)
    );
    // The sequence starting again (clock continuous).
    let mut ev = events();
    let mut host = Host::new(60.0);
    for _ in 0..600 {
        let t = host.t();
        ev.observe(&host.sample(turn(t), t), false);
    }
    let t = host.t();
    let mut s = host.sample(turn(t), t);
    s.sequence = Some(0);
    assert_eq!(ev.observe(&s, false), Some(HostEvent::Restart));
    // Wrapping of the counter is none.
    let mut ev = events();
    let mut host = Host::new(60.0);
    for k in 0..4u32 {
        let t = host.t();
        let mut s = host.sample(turn(t), t);
        s.sequence = Some((u32::MAX - 1).wrapping_add(k));
        assert_eq!(ev.observe(&s, false), None);
    }
}

#[test]
fn a_full_roll_and_a_loop_through_the_vertical_are_flight() {
    // A 360° roll at 4 rad/s (φ wraps through ±π) and a loop at 1 rad/s (θ through ±90°,
    // where φ and ψ flip by π), sent at 30 Hz without a host clock.
    let mut ev = events();
    let mut host = Host::new(30.0);
    host.native = false;
    for k in 0..300u32 {
        let t = f64::from(k) / 30.0;
        let mut s = AircraftState::level();
        let t_roll = std::f64::consts::FRAC_PI_2; // one full turn at 4 rad/s
        let roll = t < t_roll;
        let (phi, theta, psi);
        if roll {
            s.rates_radps.x = 4.0;
            let a = (4.0 * t + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU);
            phi = a - std::f64::consts::PI;
            theta = 0.0;
            psi = 0.0;
        } else {
            s.rates_radps.y = 1.0;
            s.specific_force_mps2.z = -3.0 * G;
            // Pitch angle γ = t − t_roll around the loop, as Euler angles.
            let g = (t - t_roll).rem_euclid(std::f64::consts::TAU);
            let (sg, cg) = g.sin_cos();
            theta = sg.atan2(cg.abs());
            let over = cg < 0.0;
            phi = if over { std::f64::consts::PI } else { 0.0 };
            psi = if over { std::f64::consts::PI } else { 0.0 };
        }
        s.specific_force_mps2.x = 0.001 * f64::from(k % 7);
        let mut att = s.rates_radps;
        att.x = phi;
        att.y = theta;
        att.z = psi;
        s.attitude_rad = Some(att);
        assert_eq!(ev.observe(&host.sample(s, t), false), None, "t = {t}");
    }
}

/// The columns of a bundled flight CSV (`data/jsbsim-737-doublets.csv`).
fn read_flight(path: &std::path::Path) -> Option<Vec<(f64, AircraftState)>> {
    let text = std::fs::read_to_string(path).ok()?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next()?.split(',').collect();
    let col = |name: &str| header.iter().position(|h| *h == name);
    let names = [
        "t_s",
        "fx_pilot_mps2",
        "fy_pilot_mps2",
        "fz_pilot_mps2",
        "p_rad_s",
        "q_rad_s",
        "r_rad_s",
        "phi_rad",
        "theta_rad",
        "psi_rad",
    ];
    let idx: Vec<usize> = names.iter().map(|n| col(n)).collect::<Option<_>>()?;
    let mut out = Vec::new();
    for line in lines.filter(|l| !l.trim().is_empty()) {
        let f: Vec<&str> = line.split(',').collect();
        let v: Vec<f64> = idx.iter().map(|&i| f[i].trim().parse().unwrap()).collect();
        let mut s = AircraftState::level();
        s.specific_force_mps2.x = v[1];
        s.specific_force_mps2.y = v[2];
        s.specific_force_mps2.z = v[3];
        s.rates_radps.x = v[4];
        s.rates_radps.y = v[5];
        s.rates_radps.z = v[6];
        let mut att = s.rates_radps;
        att.x = v[7];
        att.y = v[8];
        att.z = v[9];
        s.attitude_rad = Some(att);
        out.push((v[0], s));
    }
    Some(out)
}

#[test]
fn no_detection_on_any_bundled_flight() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../..");
    let mut flights = 0;
    for dir in [root.join("data"), root.join("../shared/data")] {
        let Ok(entries) = std::fs::read_dir(&dir) else {
            continue;
        };
        for e in entries.flatten() {
            let path = e.path();
            if path.extension().is_none_or(|x| x != "csv") {
                continue;
            }
            let Some(flight) = read_flight(&path) else {
                continue; // not a flight (the position-limit table)
            };
            flights += 1;
            // As the daemon gets it (native, one sample per frame), and as a replay holds
            // it (every 2 ms tick a new count, no host clock).
            let mut live = events();
            let mut held = events();
            let t0 = flight[0].0;
            let mut i = 0;
            for (k, (t, s)) in flight.iter().enumerate() {
                let h = HostInput {
                    state: *s,
                    hold_request: false,
                    arrival_ns: 1_000_000_000 + ((t - t0) * 1e9) as u64,
                    count: k as u64 + 1,
                    host_time_s: Some(*t),
                    sequence: Some(k as u32),
                };
                assert_eq!(live.observe(&h, false), None, "{} at {t} s", path.display());
            }
            let end = flight[flight.len() - 1].0;
            let mut tick = 0u64;
            loop {
                let t = t0 + tick as f64 * 0.002;
                if t > end {
                    break;
                }
                while i + 1 < flight.len() && flight[i + 1].0 <= t + 1e-12 {
                    i += 1;
                }
                let h = HostInput {
                    state: flight[i].1,
                    hold_request: false,
                    arrival_ns: 1_000_000_000 + tick * 2_000_000,
                    count: tick + 1,
                    host_time_s: None,
                    sequence: None,
                };
                assert_eq!(held.observe(&h, false), None, "{} at {t} s", path.display());
                tick += 1;
            }
            assert_eq!(live.counts().total() + held.counts().total(), 0);
        }
    }
    // The six flights of data/ (the shared copy of the doublets, when present, once more).
    assert!(flights >= 6, "{flights} flights found");
}

proptest::proptest! {
    #![proptest_config(proptest::prelude::ProptestConfig::with_cases(256))]
    /// The spike detectors' squared thresholds decide as the norms did, bit for bit: at the
    /// threshold's own neighbours (a few units in the last place either side of `limit²`)
    /// and anywhere around it.
    #[test]
    fn the_squared_spike_threshold_decides_as_the_norm(
        limit in 1e-3f64..1e3,
        scale in 0.5f64..2.0,
        v in proptest::array::uniform3(-1.0f64..1.0),
    ) {
        let t = sqrt_threshold(limit);
        let (below, above) = (f64::from_bits(t.to_bits() - 1), f64::from_bits(t.to_bits() + 1));
        proptest::prop_assert!(t.sqrt() <= limit && below.sqrt() <= limit);
        proptest::prop_assert!(above.sqrt() > limit);
        let sq = limit * limit;
        for k in -4i64..=4 {
            let q = f64::from_bits((sq.to_bits() as i64 + k) as u64);
            proptest::prop_assert_eq!(q.sqrt() > limit, q > t, "q {}", q);
        }
        let mut w = AircraftState::level().specific_force_mps2;
        for k in 0..3 {
            w[k] = v[k] * limit * scale;
        }
        proptest::prop_assert_eq!(w.norm() > limit, w.norm_squared() > t);
    }
}

#[test]
fn the_squared_spike_thresholds_of_odd_limits() {
    assert!(sqrt_threshold(f64::NAN).is_nan());
    assert_eq!(sqrt_threshold(f64::INFINITY), f64::INFINITY);
    assert!(sqrt_threshold(-1.0) < 0.0);
    assert_eq!(sqrt_threshold(0.0), 0.0);
    // The defaults (10 g, 10 rad/s): within an ulp or two of the square.
    for limit in [HostEventParams::default().force_spike_mps2, 10.0] {
        let t = sqrt_threshold(limit);
        assert!((t - limit * limit).abs() <= 4.0 * f64::EPSILON * limit * limit);
    }
}

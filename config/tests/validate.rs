//! Validation: ranges, thresholds, cross-checks, geometry files; every message names its key.

use std::collections::HashMap;
use std::path::Path;

use motiond_config::{load_from_str, BaseKind, Config, ConfigError, Problem};

fn problems(c: &Config) -> Vec<Problem> {
    match c.validate() {
        Err(ConfigError::Invalid { problems }) => problems,
        other => panic!("expected validation problems, got {other:?}"),
    }
}

fn keys(c: &Config) -> Vec<String> {
    problems(c).into_iter().map(|p| p.key).collect()
}

fn from(text: &str) -> Config {
    load_from_str(text, "test.toml", &HashMap::new()).unwrap()
}

#[test]
fn rate_outside_the_range_is_named_with_its_value() {
    let p = problems(&from("[pipeline]\nrate_hz = 5000\n"));
    assert_eq!(p.len(), 1, "{p:?}");
    assert_eq!(
        p[0].to_string(),
        "pipeline.rate_hz: 5000 is outside 30..=2000"
    );
    assert_eq!(
        keys(&from("[pipeline]\nrate_hz = 29\n")),
        ["pipeline.rate_hz"]
    );
    // The whole range with motiond-1; the default (motiond-2) from 110 Hz: its pitch tilt
    // loop is too fast for a longer step, and the validation says which block.
    for ok in [30, 2000] {
        from(&format!(
            "[pipeline]\nrate_hz = {ok}\n[washout]\npreset = \"motiond-1\"\n"
        ))
        .validate()
        .unwrap();
    }
    for ok in [110, 2000] {
        from(&format!("[pipeline]\nrate_hz = {ok}\n"))
            .validate()
            .unwrap();
    }
    let p = problems(&from("[pipeline]\nrate_hz = 100\n"));
    assert_eq!(p.len(), 1, "{p:?}");
    assert_eq!(p[0].key, "washout");
    assert!(p[0].message.contains("shaping_pitch"), "{}", p[0]);
}

#[test]
fn every_problem_is_reported_not_just_the_first() {
    let c = from(
        "[pipeline]\nrealtime_priority = 120\ncpu = -2\n\
         [host_watchdog]\ntimeout_ms = 5\nfade_s = -1.0\n\
         [driver]\nfeedback_timeout_ms = 19\n\
         [safety]\nvelocity_limit_mps = 0.0\nfollowing_error_ms = 10\n",
    );
    let k = keys(&c);
    assert_eq!(
        k,
        [
            "pipeline.realtime_priority",
            "pipeline.cpu",
            "host_watchdog.timeout_ms",
            "host_watchdog.fade_s",
            "driver.feedback_timeout_ms",
            "safety.velocity_limit_mps",
            "safety.following_error_ms",
        ]
    );
    let text = c.validate().unwrap_err().to_string();
    assert!(
        text.starts_with("invalid configuration (7 problems):"),
        "{text}"
    );
    assert!(
        text.contains("host_watchdog.timeout_ms: 5 ms is below the 20 ms minimum"),
        "{text}"
    );
}

#[test]
fn no_fault_threshold_below_20_ms() {
    for t in [20, 21, 1000] {
        from(&format!("[driver]\nfeedback_timeout_ms = {t}\n"))
            .validate()
            .unwrap();
    }
    // 10 ticks at 500 Hz = 20 ms passes, 9 = 18 ms fails; at 2 kHz 39 = 19.5 ms fails.
    from("[pipeline]\noverrun_fault_streak = 10\n")
        .validate()
        .unwrap();
    assert_eq!(
        keys(&from("[pipeline]\noverrun_fault_streak = 9\n")),
        ["pipeline.overrun_fault_streak"]
    );
    assert_eq!(
        keys(&from(
            "[pipeline]\nrate_hz = 2000\noverrun_fault_streak = 39\n"
        )),
        ["pipeline.overrun_fault_streak"]
    );
    from("[pipeline]\nrate_hz = 2000\noverrun_fault_streak = 40\n")
        .validate()
        .unwrap();
}

#[test]
fn a_non_loopback_control_bind_needs_a_token() {
    let p = problems(&from("[control]\nbind = \"0.0.0.0:47300\"\n"));
    assert_eq!(p.len(), 1);
    assert_eq!(p[0].key, "control.token");
    assert!(p[0].message.contains("0.0.0.0:47300"), "{}", p[0]);
    from("[control]\nbind = \"0.0.0.0:47300\"\ntoken = \"abc\"\n")
        .validate()
        .unwrap();
    from("[control]\nbind = \"[::1]:47300\"\n")
        .validate()
        .unwrap();
    assert_eq!(
        keys(&from("[control]\ntoken = \"a b\"\n")),
        ["control.token"],
        "whitespace in a token"
    );
}

#[test]
fn non_finite_and_negative_values_are_rejected() {
    let c = from(
        "[washout]\nbrake_velocity_limit_mps = nan\nlimit_factor = [2.5, -1.0, 3.0]\n\
         rotation_decoupling_s = -1.0\n\
         [washout.vertical_high_pass]\nomega_n_z1_radps = inf\n\
         [centroid]\npilot_from_cg_m = [0.0, nan, 0.0]\n\
         [shutdown]\npark_timeout_s = -inf\n",
    );
    assert_eq!(
        keys(&c),
        [
            "washout.vertical_high_pass.omega_n_z1_radps",
            "washout.limit_factor[1]",
            "washout.brake_velocity_limit_mps",
            "washout.rotation_decoupling_s",
            "centroid.pilot_from_cg_m[1]",
            "shutdown.park_timeout_s",
        ]
    );
}

#[test]
fn neutral_point_must_lie_inside_the_usable_stroke() {
    let p = problems(&from("[geometry]\nz_neut_m = 1.6\n"));
    assert_eq!(p[0].key, "geometry.z_neut_m", "{p:?}");
    assert!(p[0].message.contains("1.6"), "{}", p[0]);
    // Inside the stroke but inside the margin: 0.005 m < 0.01 m margin.
    assert_eq!(
        keys(&from("[geometry]\nz_neut_m = 0.005\n")),
        ["geometry.z_neut_m"]
    );
    assert_eq!(
        keys(&from("[safety]\nlength_margin_m = 0.8\n")),
        ["safety.length_margin_m"],
        "two 0.8 m margins exceed the 1.524 m stroke"
    );
    assert_eq!(
        keys(&from("[geometry]\nz_neut_m = nan\n")),
        ["geometry.z_neut_m"]
    );
}

#[test]
fn shutdown_must_leave_time_to_park() {
    let p = problems(&from("[shutdown]\npark_timeout_s = 4.0\n"));
    assert_eq!(p.len(), 1);
    assert_eq!(p[0].key, "shutdown.park_timeout_s");
    assert!(p[0].message.contains("safety.park_s = 5"), "{}", p[0]);
}

#[test]
fn duplicate_udp_ports_and_bad_host_settings() {
    let c = from(
        "[[host]]\nbind = \"127.0.0.1:47100\"\n[[host]]\nbind = \"127.0.0.1:47100\"\n\
         format = \"xplane\"\nxplane_version = 10\n[[host]]\nbind = \"127.0.0.1:47201\"\n",
    );
    let p = problems(&c);
    let k: Vec<&str> = p.iter().map(|p| p.key.as_str()).collect();
    assert_eq!(
        k,
        [
            "host[1].xplane_version",
            "host[1].bind",
            "driver.feedback_bind"
        ]
    );
    assert!(p[1].message.contains("host[0].bind"), "{}", p[1]);
    // Port 0 (ephemeral, as tests use) never clashes.
    from("[[host]]\nbind = \"127.0.0.1:0\"\n[[host]]\nbind = \"127.0.0.1:0\"\n[driver]\nfeedback_bind = \"127.0.0.1:0\"\n")
        .validate()
        .unwrap();
    let mut none = Config::default();
    none.host.clear();
    assert_eq!(keys(&none), ["host"]);
}

#[test]
fn xplane_rref_address_is_checked_naming_the_key() {
    let rref = |bind: &str, to: &str| {
        from(&format!(
            "[[host]]\nbind = \"{bind}\"\nformat = \"xplane-rref\"\nxplane_address = \"{to}\"\n"
        ))
    };
    rref("127.0.0.1:47103", "127.0.0.1:49000")
        .validate()
        .unwrap();
    rref("0.0.0.0:47103", "192.168.1.21:49000")
        .validate()
        .unwrap();
    assert_eq!(
        keys(&rref("127.0.0.1:47103", "127.0.0.1:0")),
        ["host[0].xplane_address"]
    );
    assert_eq!(
        keys(&rref("0.0.0.0:47103", "0.0.0.0:49000")),
        ["host[0].xplane_address"]
    );
    let p = problems(&rref("127.0.0.1:47103", "192.168.1.21:49000"));
    assert_eq!(p.len(), 1);
    assert_eq!(p[0].key, "host[0].xplane_address");
    assert!(p[0].message.contains("loopback bind"), "{}", p[0]);
    assert_eq!(
        keys(&rref("[::1]:47103", "127.0.0.1:49000")),
        ["host[0].xplane_address"]
    );
    // Another format ignores a remote address (the key is unused there).
    from("[[host]]\nxplane_address = \"192.168.1.21:49000\"\n")
        .validate()
        .unwrap();
}

#[test]
fn driver_destination_and_control_limits() {
    assert_eq!(
        keys(&from("[driver]\ncommand_to = \"0.0.0.0:47200\"\n")),
        ["driver.command_to"]
    );
    assert_eq!(
        keys(&from("[driver]\ncommand_to = \"127.0.0.1:0\"\n")),
        ["driver.command_to"]
    );
    assert_eq!(
        keys(&from(
            "[control]\nmax_connections = 0\nmax_line_bytes = 10\nidle_timeout_s = 0\n"
        )),
        [
            "control.max_connections",
            "control.max_line_bytes",
            "control.idle_timeout_s"
        ]
    );
    assert_eq!(
        keys(&from("[pipeline]\nspin_us = 2000\n")),
        ["pipeline.spin_us"],
        "spin as long as the 2 ms period"
    );
}

#[test]
fn log_filter_and_record_path_are_checked() {
    assert_eq!(keys(&from("[log]\nfilter = \"info,[=\"\n")), ["log.filter"]);
    from("[log]\nfilter = \"warn,motiond=debug\"\n")
        .validate()
        .unwrap();
    assert_eq!(
        keys(&from("[record]\npath = \"/nonexistent-dir/rec.csv\"\n")),
        ["record.path"]
    );
    assert_eq!(keys(&from("[record]\npath = \"/tmp\"\n")), ["record.path"]);
}

#[test]
fn geometry_files_are_read_and_checked() {
    let dir = std::env::temp_dir().join(format!("motiond-config-geom-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let shared = Path::new(env!("CARGO_MANIFEST_DIR")).join("../data/langley-geometry.toml");
    let text = std::fs::read_to_string(&shared).unwrap();

    let mut c = Config::default();
    c.geometry.base = BaseKind::File;
    c.geometry.file = shared.clone();
    c.validate().unwrap();
    let g = c.geometry().unwrap();
    assert!((g.l_min() - 2.6162).abs() < 1e-12 && (g.l_max() - 4.1402).abs() < 1e-12);

    // Only five joints.
    let cut = text.rfind("[[joints]]").unwrap();
    let five = dir.join("five.toml");
    std::fs::write(&five, &text[..cut]).unwrap();
    c.geometry.file = five;
    let p = problems(&c);
    assert_eq!(p[0].key, "geometry.file");
    assert!(
        p[0].message
            .contains("expected 6 [[joints]] tables, found 5"),
        "{}",
        p[0]
    );

    // A stroke that leaves no room for the neutral point.
    let short = dir.join("short.toml");
    std::fs::write(&short, text.replace("l_max = 4.1402", "l_max = 3.0")).unwrap();
    c.geometry.file = short;
    assert_eq!(keys(&c)[0], "geometry.z_neut_m");

    // Missing key, unreadable file, no file.
    let bad = dir.join("bad.toml");
    std::fs::write(&bad, text.replace("l_min = 2.6162", "")).unwrap();
    c.geometry.file = bad;
    let p = problems(&c);
    assert!(
        p[0].key == "geometry.file" && p[0].message.contains("l_min"),
        "{}",
        p[0]
    );
    c.geometry.file = dir.join("missing.toml");
    let p = problems(&c);
    assert!(
        p[0].key == "geometry.file" && p[0].message.contains("cannot read"),
        "{}",
        p[0]
    );
    c.geometry.file = "".into();
    assert_eq!(keys(&c), ["geometry.file"]);

    // A file given with the built-in base is flagged rather than silently ignored.
    let mut l = Config::default();
    l.geometry.file = shared;
    assert_eq!(keys(&l), ["geometry.file"]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn washout_stability_is_checked_by_the_core_at_the_configured_rate() {
    // k1·g·k2 = 0.105·9.81·3.8 ≈ 3.9 < k3 = 5: the pitch tilt loop is unstable.
    let m1 = "[washout]\npreset = \"motiond-1\"\n";
    let p = problems(&from(&format!(
        "{m1}[washout.shaping_pitch]\nk3_per_s = 5.0\n"
    )));
    assert_eq!(p.len(), 1, "{p:?}");
    assert_eq!(p[0].key, "washout");
    assert!(p[0].message.contains("shaping_pitch"), "{}", p[0]);
    // ω_n = 20 rad/s: ω·h = 0.67 > 0.5 at 30 Hz, 0.04 at 500 Hz.
    let fast = &format!("{m1}[washout.low_pass_x]\nomega_n_radps = 20.0\n");
    from(fast).validate().unwrap();
    assert_eq!(
        keys(&from(&format!("{fast}[pipeline]\nrate_hz = 30\n"))),
        ["washout"]
    );
}

#[test]
fn a_non_loopback_metrics_bind_needs_a_token_and_its_own_port() {
    // Off, any bind is accepted; on, a non-loopback one needs control.token.
    from("[metrics]\nbind = \"0.0.0.0:47301\"\n")
        .validate()
        .unwrap();
    let open = from("[metrics]\nenabled = true\nbind = \"0.0.0.0:47301\"\n");
    let p = problems(&open);
    assert_eq!(p.len(), 1, "{p:?}");
    assert_eq!(p[0].key, "control.token");
    assert!(
        p[0].message.contains("metrics.bind = 0.0.0.0:47301"),
        "{}",
        p[0].message
    );
    let tokened =
        from("[metrics]\nenabled = true\nbind = \"0.0.0.0:47301\"\n[control]\ntoken = \"t\"\n");
    tokened.validate().unwrap();
    let clash = from("[metrics]\nenabled = true\nbind = \"127.0.0.1:47300\"\n");
    assert_eq!(keys(&clash), ["metrics.bind"]);
    assert!(!Config::default().metrics.enabled, "off by default");
}

#[test]
fn host_event_thresholds_are_checked_naming_their_keys() {
    let c = from(
        "[host_watchdog]\nfreeze_ms = 40\nattitude_jump_deg = 0.0\nforce_spike_g = 1.5\n\
         rate_spike_radps = 25.0\ntime_jump_s = -1.0\n",
    );
    assert_eq!(
        keys(&c),
        [
            "host_watchdog.freeze_ms",
            "host_watchdog.attitude_jump_deg",
            "host_watchdog.force_spike_g",
            "host_watchdog.rate_spike_radps",
            "host_watchdog.time_jump_s",
        ]
    );
    let text = c.validate().unwrap_err().to_string();
    assert!(
        text.contains("host_watchdog.force_spike_g: 1.5 is outside [2, 30]"),
        "{text}"
    );
    assert!(
        text.contains("host_watchdog.attitude_jump_deg: 0 is outside (0, 180]"),
        "{text}"
    );
    from(
        "[host_watchdog]\nfreeze_ms = 50\nattitude_jump_deg = 180.0\nforce_spike_g = 2.0\n\
         rate_spike_radps = 20.0\ntime_jump_s = 0.1\nresume_after_ms = 0\n",
    )
    .validate()
    .unwrap();
    // The defaults are the documented ones.
    let w = Config::default().host_watchdog;
    assert_eq!((w.freeze_ms, w.resume_after_ms), (250, 1000));
    assert_eq!(
        (
            w.attitude_jump_deg,
            w.force_spike_g,
            w.rate_spike_radps,
            w.time_jump_s
        ),
        (20.0, 10.0, 8.0, 1.0)
    );
}

//! End-to-end tests of `motiond replay`: the real binary on the bundled flight and on broken
//! files (issue 3, item 7).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

const BIN: &str = env!("CARGO_BIN_EXE_motiond");
const FLIGHT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/jsbsim-737-doublets.csv"
);

/// A fresh scratch directory for one test.
fn scratch(name: &str) -> PathBuf {
    let dir =
        std::env::temp_dir().join(format!("motiond-cli-replay-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    dir
}

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run motiond")
}

fn replay(input: &Path, output: &Path, extra: &[&str]) -> Output {
    let mut args = vec![
        "replay",
        "--input",
        input.to_str().unwrap(),
        "--output",
        output.to_str().unwrap(),
    ];
    args.extend_from_slice(extra);
    run(&args)
}

/// The first `lines` lines (header included) of the bundled flight.
fn short_flight(dir: &Path, lines: usize) -> PathBuf {
    let text = std::fs::read_to_string(FLIGHT).unwrap();
    let head: Vec<&str> = text.lines().take(lines).collect();
    let path = dir.join("short.csv");
    std::fs::write(&path, head.join("\n") + "\n").unwrap();
    path
}

fn ok(out: &Output) {
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
}

#[test]
fn writes_the_documented_columns_one_row_per_step_and_identical_bytes_twice() {
    let dir = scratch("bytes");
    // 600 samples at 60 Hz: t = 0.0083 … 9.9917 s (the elevator doublet starts at 5 s).
    let input = short_flight(&dir, 601);
    let (a, b) = (dir.join("a.csv"), dir.join("b.csv"));
    ok(&replay(&input, &a, &[]));
    ok(&replay(&input, &b, &[]));
    let (ta, tb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_eq!(ta, tb, "two runs differ");
    let text = String::from_utf8(ta).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let want = [
        "t", "fxc", "fyc", "fzc", "p", "q", "r", "x", "y", "z", "psi", "theta", "phi", "l1", "l2",
        "l3", "l4", "l5", "l6", "fx_felt", "fy_felt", "fz_felt", "p_felt", "q_felt", "r_felt",
    ];
    assert_eq!(&header[..want.len()], &want);
    for col in [
        "xl_neg", "xl_pos", "zl_neg", "zl_pos", "brake_x", "brake_y", "brake_z", "limited",
    ] {
        assert!(header.contains(&col), "missing {col}");
    }
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    // 500 Hz over 9.9834 s: 4992 steps + the first.
    assert_eq!(rows.len(), 4992, "rows");
    assert!(rows
        .iter()
        .all(|r| r.len() == header.len() && r.iter().all(|v| v.is_finite())));
    assert!((rows[1][0] - rows[0][0] - 0.002).abs() < 1e-9);
    // The input at the centroid is the file's (offsets default to zero) and the trim option
    // starts the cab tilted so the felt fx matches the sustained 0.389 m/s² through the
    // tilt low-pass's steady-state gain k1 (0.58 in the default preset).
    assert!((rows[0][1] - 0.3888132).abs() < 1e-9);
    let fx_felt = header.iter().position(|h| *h == "fx_felt").unwrap();
    let k1 = motiond_core::washout::WashoutParams::default()
        .low_pass_x
        .k1;
    assert!(
        (rows[0][fx_felt] - k1 * 0.3888).abs() < 0.01,
        "{} against {}",
        rows[0][fx_felt],
        k1 * 0.3888
    );
    // Lengths in range.
    for r in &rows {
        for l in &r[13..19] {
            assert!((2.6162..=4.1402).contains(l), "{l}");
        }
    }
    assert_eq!(header.len(), 35, "{header:?}");
    // --diagnostics adds the braking limits and the commanded rates and accelerations; the
    // 35 standard columns are the same bytes.
    let d = dir.join("d.csv");
    ok(&replay(&input, &d, &["--diagnostics"]));
    let diag = std::fs::read_to_string(&d).unwrap();
    let dh: Vec<&str> = diag.lines().next().unwrap().split(',').collect();
    assert_eq!(dh.len(), 52);
    for col in ["xb_neg", "zb_pos", "xdot", "phidot", "xddot", "zddot"] {
        assert!(dh.contains(&col), "missing {col}");
    }
    // The feasibility stage's flags close the row: 0/1, and no fallback on this flight.
    assert_eq!(&dh[50..], &["scaled", "fallback"]);
    for line in diag.lines().skip(1) {
        let f: Vec<&str> = line.split(',').collect();
        assert!(matches!(f[50], "0" | "1"), "{line}");
        assert_eq!(f[51], "0", "{line}");
    }
    let standard_of = |line: &str| -> Vec<String> {
        let f: Vec<&str> = line.split(',').collect();
        let keep = |name: &str| header.contains(&name);
        dh.iter()
            .zip(f)
            .filter(|(n, _)| keep(n))
            .map(|(_, v)| v.to_string())
            .collect()
    };
    for (a, b) in text.lines().skip(1).zip(diag.lines().skip(1)).step_by(97) {
        let a: Vec<String> = a.split(',').map(String::from).collect();
        assert_eq!(a, standard_of(b));
    }
    // --rate changes the step count; 30 Hz is accepted with a preset whose filters are
    // stable there (motiond-1); the default's pitch tilt loop needs ≥ 110 Hz, and replay
    // refuses it at 30 Hz naming the block.
    let c = dir.join("c.csv");
    let low = replay(&input, &c, &["--rate", "30"]);
    assert!(!low.status.success());
    assert!(
        String::from_utf8_lossy(&low.stderr).contains("shaping_pitch"),
        "{}",
        String::from_utf8_lossy(&low.stderr)
    );
    let m1 = dir.join("m1.toml");
    std::fs::write(&m1, "[washout]\npreset = \"motiond-1\"\n").unwrap();
    ok(&replay(
        &input,
        &c,
        &["--rate", "30", "--params", m1.to_str().unwrap()],
    ));
    let n = std::fs::read_to_string(&c).unwrap().lines().count() - 1;
    assert_eq!(n, 300);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn the_bundled_flight_with_table_v_violates_no_limit() {
    let dir = scratch("full");
    let out = replay(
        Path::new(FLIGHT),
        &dir.join("out.csv"),
        &["--summary", "--json"],
    );
    ok(&out);
    let v: Value = serde_json::from_slice(&out.stdout).unwrap();
    for ch in ["fx", "fy", "fz", "p", "q", "r"] {
        let c = &v["channels"][ch];
        for key in [
            "content",
            "correlation",
            "gain",
            "rms_error",
            "nrms_error",
            "delay_s",
            "false_cue",
            "wrong_sign_fraction",
            "max_error",
            "max_error_t_s",
            "sustained_error",
            "sustained_error_t_s",
            "range_excess",
            "input_std",
            "felt_std",
            "input_min",
            "input_max",
            "felt_min",
            "felt_max",
        ] {
            assert!(c.get(key).is_some(), "{ch}.{key}");
        }
        assert!(c["rms_error"].as_f64().unwrap() >= 0.0);
        let wrong = c["wrong_sign_fraction"].as_f64().unwrap();
        assert!((0.0..=1.0).contains(&wrong), "{ch}: {wrong}");
        // Correlation, gain and delay where the aircraft moves; the false cue where it does not.
        let content = c["content"].as_bool().unwrap();
        let std = c["input_std"].as_f64().unwrap();
        let threshold = if ch.starts_with('f') {
            0.1
        } else {
            0.5f64.to_radians()
        };
        assert_eq!(content, std > threshold, "{ch}: std {std}");
        assert_eq!(c["gain"].is_number(), content, "{ch}");
        assert_eq!(c["false_cue"].is_object(), !content, "{ch}");
        if !content {
            assert!(c["correlation"].is_null() && c["delay_s"].is_null(), "{ch}");
            assert!(c["false_cue"]["felt_std"].as_f64().unwrap() >= 0.0);
        }
    }
    // The bundled cruise: f_x has no content (std < 0.1 m/s²), the lateral doublet gives f_y,
    // p and r content.
    assert_eq!(v["channels"]["fx"]["content"].as_bool(), Some(false));
    for ch in ["fy", "p", "r"] {
        assert_eq!(v["channels"][ch]["content"].as_bool(), Some(true), "{ch}");
    }
    let tilt = &v["tilt_rate"];
    assert!(tilt["p99_radps"].as_f64().unwrap() <= tilt["max_radps"].as_f64().unwrap());
    assert!(tilt["max_radps"].as_f64().unwrap() > 0.0);
    assert!(v["feasibility_steps"].as_u64().is_some());
    for dof in ["x", "y", "z", "psi", "theta", "phi"] {
        assert!(
            v["excursions"][dof]["min_margin"].as_f64().unwrap() > 0.0,
            "{dof}"
        );
    }
    for key in [
        "predicted_limits",
        "length_range",
        "acceleration",
        "velocity",
        "angle_range",
        "output_limiter",
        "feasibility_fallback",
        "tilt_rate",
    ] {
        assert_eq!(v["violations"][key].as_u64(), Some(0), "violations.{key}");
    }
    assert_eq!(v["steps"].as_u64(), Some(37501));
    // The engine's own counts (the daemon's status keys): the limiter never acted on the
    // flight, no host event.
    assert_eq!(v["engine"]["limiter_acted_ticks"].as_u64(), Some(0));
    assert!(v["engine"]["limiter_acted_after_stall_or_start_ticks"]
        .as_u64()
        .is_some());
    for k in ["pauses", "jumps", "restarts"] {
        assert_eq!(v["engine"]["host_events"][k].as_u64(), Some(0), "{k}");
    }
    // Yaw is the one channel the tilt coordination leaves alone: well correlated.
    assert!(v["channels"]["r"]["correlation"].as_f64().unwrap() > 0.7);
    // The text table carries the same rows.
    let out = replay(Path::new(FLIGHT), &dir.join("out2.csv"), &["--summary"]);
    ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    for needle in [
        "channel",
        "fx ",
        "r ",
        "excursions",
        "violations: predicted limits 0, length range 0, acceleration 0, velocity 0, \
         angle range 0, output limiter 0, feasibility fallback 0, tilt rate 0",
        "tilt rate p99",
        "engine: limiter acted 0 ticks",
        "host events: pauses 0, jumps 0, restarts 0",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn params_file_overlays_table_v() {
    let dir = scratch("params");
    let input = short_flight(&dir, 121);
    let params = dir.join("p.toml");
    std::fs::write(
        &params,
        "[low_pass_x]\nxi = 0.7\n[centroid]\ncentroid_from_pilot_m = [0.0, 0.0, 1.0]\n",
    )
    .unwrap();
    ok(&replay(
        &input,
        &dir.join("o.csv"),
        &["--params", params.to_str().unwrap()],
    ));
    std::fs::write(&params, "[low_pass_x]\nxi = -0.7\n").unwrap();
    let out = replay(
        &input,
        &dir.join("o.csv"),
        &["--params", params.to_str().unwrap()],
    );
    assert!(!out.status.success());
    assert!(
        String::from_utf8_lossy(&out.stderr).contains("xi"),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    std::fs::write(&params, "no_such_parameter = 1\n").unwrap();
    let out = replay(
        &input,
        &dir.join("o.csv"),
        &["--params", params.to_str().unwrap()],
    );
    assert!(!out.status.success());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn bad_files_fail_with_the_line_number() {
    let dir = scratch("bad");
    let text = std::fs::read_to_string(FLIGHT).unwrap();
    let lines: Vec<String> = text.lines().take(20).map(String::from).collect();
    let write = |name: &str, content: &str| {
        let p = dir.join(name);
        std::fs::write(&p, content).unwrap();
        p
    };
    let mut non_numeric = lines.clone();
    non_numeric[7] = non_numeric[7].replacen("trim,", "trim,abc", 1);
    // The fx field of line 6 becomes `inf`.
    let mut non_finite = lines.clone();
    let mut fields: Vec<&str> = lines[5].split(',').collect();
    fields[2] = "inf";
    non_finite[5] = fields.join(",");
    let mut backwards = lines.clone();
    backwards.swap(10, 11);
    let missing: Vec<String> = lines
        .iter()
        .map(|l| l.split(',').take(7).collect::<Vec<_>>().join(","))
        .collect();
    let cases = [
        ("non_numeric.csv", non_numeric.join("\n"), "line 8"),
        ("non_finite.csv", non_finite.join("\n"), "line 6"),
        ("backwards.csv", backwards.join("\n"), "line 12"),
        ("missing.csv", missing.join("\n"), "r_rad_s"),
        ("empty.csv", lines[0].clone(), "no data"),
    ];
    for (name, content, needle) in cases {
        let p = write(name, &content);
        let out = replay(&p, &dir.join("o.csv"), &[]);
        assert!(!out.status.success(), "{name} should fail");
        assert!(
            !dir.join("o.csv").exists(),
            "{name}: a bad input created the output"
        );
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(needle), "{name}: {needle:?} not in {err}");
    }
    let out = replay(&dir.join("does-not-exist.csv"), &dir.join("o.csv"), &[]);
    assert!(!out.status.success());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_existing_output_is_replaced_exactly_and_kept_on_bad_input() {
    let dir = scratch("overwrite");
    let input = short_flight(&dir, 121);
    let fresh = dir.join("fresh.csv");
    ok(&replay(&input, &fresh, &[]));
    let want = std::fs::read(&fresh).unwrap();
    // A longer earlier output (written in place and cut to length, not truncated first).
    let old = dir.join("old.csv");
    std::fs::write(&old, vec![b'x'; 3 * want.len() + 12_345]).unwrap();
    ok(&replay(&input, &old, &[]));
    assert_eq!(
        std::fs::read(&old).unwrap(),
        want,
        "overwritten output differs"
    );
    // A shorter one.
    std::fs::write(&old, b"t\n").unwrap();
    ok(&replay(&input, &old, &[]));
    assert_eq!(std::fs::read(&old).unwrap(), want);
    // A bad input (line 9 not a number) leaves the output as it was.
    let text = std::fs::read_to_string(&input).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[8] = lines[8].replacen("trim,", "trim,abc", 1);
    let bad = dir.join("bad.csv");
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let out = replay(&bad, &old, &[]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 9"));
    assert_eq!(
        std::fs::read(&old).unwrap(),
        want,
        "a bad input touched the output"
    );
    // A long input is parsed while the trim runs: a bad row late in it (line 4001 of 4502),
    // or time going back in the middle, still fails with its line number and leaves the
    // output untouched.
    let full = std::fs::read_to_string(FLIGHT).unwrap();
    let mut lines: Vec<String> = full.lines().map(String::from).collect();
    lines[4000] = lines[4000].replacen(',', ",x", 2);
    let bad = dir.join("bad-late.csv");
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let out = replay(&bad, &old, &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("line 4001"), "{err}");
    assert_eq!(
        std::fs::read(&old).unwrap(),
        want,
        "a bad input touched the output"
    );
    let mut lines: Vec<String> = full.lines().map(String::from).collect();
    for l in &mut lines[2200..2400] {
        let (_, rest) = l.split_once(',').unwrap();
        *l = format!("1.0,{rest}");
    }
    std::fs::write(&bad, lines.join("\n")).unwrap();
    let out = replay(&bad, &old, &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("does not increase"), "{err}");
    assert_eq!(std::fs::read(&old).unwrap(), want);
    // Not a regular file: nothing to cut.
    ok(&replay(&input, Path::new("/dev/null"), &[]));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_output_that_cannot_be_created_fails_with_its_name() {
    let dir = scratch("no-output");
    let input = short_flight(&dir, 121);
    let output = dir.join("missing-dir").join("o.csv");
    let out = replay(&input, &output, &[]);
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("cannot create") && err.contains("missing-dir"),
        "{err}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// The two aggressive F-16 flights (training and hold-out) ride the legs' bounds for seconds
/// on end: no step past any limit and no step from the legs-braked-one-by-one fallback, on
/// the default preset and on table-v. Before the coasting-factor search also tried each
/// sample projected onto the legs' windows, a leg riding its bound (velocity ±1e-9 m/s) left
/// every reference off its window by the curvature of eq. (A1): 11 fallback steps on the
/// split-S at the default, 414 (and 49 past the acceleration limit) with a tuned set, 484 on
/// the training F-16 with table-v.
#[test]
fn the_aggressive_flights_stay_inside_every_limit_without_the_fallback() {
    let dir = scratch("aggressive");
    let table_v = dir.join("table-v.toml");
    std::fs::write(&table_v, "[washout]\npreset = \"table-v\"\n").unwrap();
    let root = concat!(env!("CARGO_MANIFEST_DIR"), "/../../data");
    for flight in ["jsbsim-f16-aggressive.csv", "jsbsim-f16-split-s.csv"] {
        for params in [None, Some(table_v.to_str().unwrap())] {
            let mut extra = vec!["--summary", "--json"];
            if let Some(p) = params {
                extra.extend_from_slice(&["--params", p]);
            }
            let out = replay(&Path::new(root).join(flight), &dir.join("out.csv"), &extra);
            ok(&out);
            let v: Value = serde_json::from_slice(&out.stdout).unwrap();
            let violations = v["violations"].as_object().unwrap();
            assert!(!violations.is_empty());
            for (name, count) in violations {
                assert_eq!(count.as_u64(), Some(0), "{flight} {params:?}: {name}");
            }
            assert!(v["feasibility_steps"].as_u64().unwrap() > 1000, "{flight}");
        }
    }
}

/// Flights past the ones we have (`scripts/stress-flights.py`): the stressed variants on
/// which the engine's cue fades made the output limiter act, before the fade-in scaled the
/// washout's input and the fade-out became a coast (README "How the cue fades, without the
/// limiter"). 10 runs, each with and without trim; on that build 8 of them had the limiter
/// acting, 43 to 1622 ticks (the F-16 at 2× its amplitude 289 untrimmed, at 1.5× with noise
/// 512, the split-S 1157–1622, the 737 turns at 2× 43 untrimmed). The script exits 1 if
/// the limiter acts on any run.
#[test]
fn the_stressed_flights_never_need_the_output_limiter() {
    let script = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../scripts/stress-flights.py"
    );
    let mut cmd = Command::new("python3");
    cmd.args([script, "--motiond", BIN, "--jobs", "2"]);
    for v in [
        "737-turns-turbulence-x2",
        "f16-aggressive-x2",
        "f16-aggressive-x1.5n",
        "f16-split-s-x2",
        "f16-split-s-x1.5n",
    ] {
        cmd.args(["--only", v]);
    }
    let out = cmd.output().expect("run python3 scripts/stress-flights.py");
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("10 runs, 0 with the output limiter acting"),
        "{text}"
    );
}

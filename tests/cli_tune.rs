//! End-to-end tests of `motiond tune` and `motiond omct` (issue 13): the real binary on short
//! slices of the bundled flight. `--list` prints the search space; bad input exits 1 naming
//! the problem and writes nothing; a short run writes a TOML that `replay --params` accepts,
//! commented with the objective and the preset it started from, byte-identical when run
//! twice with the same seed and job count; SIGINT writes the best so far and exits 130;
//! `omct --json` gives 120 finite points (in a debug build too: `motiond omct`'s arguments
//! once tripped clap's debug assertions).
//!
//! Every run is a few evaluations on a few seconds of flight; nothing asserts a duration
//! (a loaded 2-core machine only makes them slower).

mod common;

use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

use common::{flight_slice as slice, temp_dir, BIN};
use serde_json::Value;

fn run(args: &[&str]) -> Output {
    Command::new(BIN).args(args).output().expect("run motiond")
}

fn stderr(out: &Output) -> String {
    String::from_utf8_lossy(&out.stderr).into_owned()
}

fn ok(out: &Output) {
    assert!(out.status.success(), "failed: {}", stderr(out));
}

/// An edit of one CSV row (index, cells); `false` drops the row.
type RowEdit = dyn Fn(usize, &mut Vec<String>) -> bool;

fn s(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A short search: two groups of the space, population 4, 8 evaluations, one job.
fn short_tune(flight: &Path, out: &Path, seed: &str) -> Output {
    run(&[
        "tune",
        "--flight",
        s(flight),
        "--from",
        "table-v",
        "--param",
        "rate_scale,low_pass_y",
        "--population",
        "4",
        "--evaluations",
        "8",
        "--jobs",
        "1",
        "--seed",
        seed,
        "--quiet",
        "--out",
        s(out),
    ])
}

#[test]
fn list_prints_every_parameter_of_the_space_with_bounds() {
    let out = run(&["tune", "--list"]);
    ok(&out);
    let text = String::from_utf8_lossy(&out.stdout);
    let mut lines = text.lines();
    let first = lines.next().unwrap();
    let n: usize = first
        .strip_prefix("search space (")
        .and_then(|r| r.split_whitespace().next())
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no parameter count in {first:?}"));
    assert!(n >= 20, "{n} parameters");
    assert!(lines.next().unwrap().starts_with("name"));
    let mut rows: Vec<&str> = lines.collect();
    // The last line names the opt-in parameters, outside the default space.
    let opt_in = rows.pop().unwrap_or_default();
    assert!(
        opt_in.starts_with("opt-in") && opt_in.contains("brake_band_mps"),
        "{opt_in}"
    );
    assert_eq!(rows.len(), n, "{text}");
    for row in &rows {
        let f: Vec<&str> = row.split_whitespace().collect();
        let (lo, hi, start): (f64, f64, f64) = (
            f[1].parse().unwrap(),
            f[2].parse().unwrap(),
            f[4].parse().unwrap(),
        );
        assert!(lo.is_finite() && hi.is_finite() && lo < hi, "{row}");
        assert!(["lin", "log"].contains(&f[3]), "{row}");
        assert!(start.is_finite(), "{row}");
    }
    for name in [
        "rate_scale",
        "low_pass_x",
        "vertical_high_pass",
        "limit_factor",
    ] {
        assert!(
            rows.iter().any(|r| r.starts_with(name)),
            "{name} not listed"
        );
    }
}

#[test]
fn bad_input_exits_1_naming_the_problem_and_writes_nothing() {
    let dir = temp_dir("tune-bad");
    let out = dir.join("tuned.toml");
    let good = slice(&dir, "good.csv", 1440, 120);
    // The broken flights are the good one edited: a column dropped, one value made
    // non-finite, every row removed.
    let text = std::fs::read_to_string(&good).unwrap();
    let column =
        |row: &str, name: &str| -> usize { row.split(',').position(|c| c == name).unwrap() };
    let header = text.lines().next().unwrap();
    // `edit(row, cells)` changes a row in place; `false` drops it.
    let edited = |name: &str, edit: &RowEdit| {
        let mut out = String::new();
        for (i, line) in text.lines().enumerate() {
            let mut cells: Vec<String> = line.split(',').map(str::to_owned).collect();
            if edit(i, &mut cells) {
                out.push_str(&(cells.join(",") + "\n"));
            }
        }
        let path = dir.join(name);
        std::fs::write(&path, out).unwrap();
        path
    };
    let r = column(header, "r_rad_s");
    let missing = edited("missing.csv", &move |_, c| {
        c.remove(r);
        true
    });
    let set = |col: usize, row: usize, value: &'static str| {
        move |i: usize, c: &mut Vec<String>| {
            if i == row {
                c[col] = value.to_owned();
            }
            true
        }
    };
    let nan = edited("nan.csv", &set(column(header, "q_rad_s"), 40, "NaN"));
    let inf = edited("inf.csv", &set(column(header, "fx_pilot_mps2"), 3, "inf"));
    let empty = edited("empty.csv", &|i, _| i == 0);
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let unknown = write("unknown.toml", "preset = \"table-v\"\nno_such_key = 1\n");
    let cases: [(Vec<&str>, &[&str]); 5] = [
        (vec!["--flight", s(&missing)], &["missing.csv", "r_rad_s"]),
        (
            vec!["--flight", s(&good), "--flight", s(&nan)],
            &["nan.csv", "not finite"],
        ),
        (vec!["--flight", s(&inf)], &["inf.csv", "not finite"]),
        (vec!["--flight", s(&empty)], &["empty.csv", "no data rows"]),
        (
            vec!["--flight", s(&good), "--from", s(&unknown)],
            &["--from", "no_such_key"],
        ),
    ];
    for (args, needles) in cases {
        let mut a = vec!["tune", "--evaluations", "4", "--jobs", "1", "--quiet"];
        a.extend(args.iter().copied());
        a.extend(["--out", s(&out)]);
        let o = run(&a);
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(1), "{args:?}: {err}");
        for n in needles {
            assert!(err.contains(n), "{args:?}: `{n}` not in {err:?}");
        }
        assert!(!out.exists(), "{args:?} wrote {}", out.display());
        let leftovers = std::fs::read_dir(&dir)
            .unwrap()
            .filter(|e| {
                let name = e.as_ref().unwrap().file_name();
                name.to_string_lossy().contains("tuned")
            })
            .count();
        assert_eq!(leftovers, 0, "{args:?} left a partial file");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_short_run_writes_a_replayable_commented_toml_identical_for_the_same_seed() {
    let dir = temp_dir("tune-run");
    // 6 s around the aileron doublet (fy, p, r have content).
    let flight = slice(&dir, "aileron.csv", 1440, 360);
    let (a, c) = (dir.join("a.toml"), dir.join("c.toml"));
    // The same command twice (the file names its command line, --out included).
    ok(&short_tune(&flight, &a, "3"));
    let ta = std::fs::read(&a).unwrap();
    std::fs::remove_file(&a).unwrap();
    ok(&short_tune(&flight, &a, "3"));
    let tb = std::fs::read(&a).unwrap();
    assert!(ta == tb, "same seed and jobs, different files");

    let text = String::from_utf8(ta).unwrap();
    for needle in [
        "# objective: J = ",
        "# started from: preset table-v",
        "# training flights: ",
        "aileron.csv",
        "[washout]\npreset = \"table-v\"\n",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    let evals: usize = text
        .lines()
        .find(|l| l.starts_with("# J: "))
        .and_then(|l| {
            l.split(" evaluations (")
                .next()?
                .rsplit(' ')
                .next()?
                .parse()
                .ok()
        })
        .unwrap_or_else(|| panic!("no evaluation count in\n{text}"));
    assert!((4..=12).contains(&evals), "{evals} evaluations");

    // `replay --params` takes the file as it is.
    let csv = dir.join("replayed.csv");
    let o = run(&[
        "replay",
        "--input",
        s(&flight),
        "--output",
        s(&csv),
        "--params",
        s(&a),
        "--summary",
        "--json",
    ]);
    ok(&o);
    let summary: Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(summary.is_object(), "{summary}");
    // 6 s at 500 Hz, one header line.
    let rows = std::fs::read_to_string(&csv).unwrap().lines().count() - 1;
    assert!((2900..=3100).contains(&rows), "{rows} rows");

    // Another seed searches elsewhere (the determinism above is not a constant output).
    ok(&short_tune(&flight, &c, "4"));
    let body = |p: &Path| -> String {
        std::fs::read_to_string(p)
            .unwrap()
            .lines()
            .filter(|l| !l.starts_with('#'))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_ne!(body(&a), body(&c), "seeds 3 and 4 gave the same parameters");
    let _ = std::fs::remove_dir_all(&dir);
}

/// Whether `pid` has a handler installed for SIGINT (Linux: `SigCgt` of /proc/PID/status).
fn catches_sigint(pid: u32) -> bool {
    let Ok(status) = std::fs::read_to_string(format!("/proc/{pid}/status")) else {
        return false;
    };
    status
        .lines()
        .find_map(|l| l.strip_prefix("SigCgt:"))
        .and_then(|m| u64::from_str_radix(m.trim(), 16).ok())
        .is_some_and(|mask| mask & (1 << (2 - 1)) != 0)
}

#[test]
fn sigint_writes_the_best_so_far_and_exits_130() {
    let dir = temp_dir("tune-sigint");
    let flight = slice(&dir, "aileron.csv", 1440, 600);
    let out = dir.join("tuned.toml");
    let mut child = Command::new(BIN)
        .args([
            "tune",
            "--flight",
            s(&flight),
            "--from",
            "table-v",
            "--evaluations",
            "1000000",
            "--jobs",
            "1",
            "--quiet",
            "--out",
            s(&out),
        ])
        .stdout(Stdio::null())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // SIGINT only once the handler is in place (before it, SIGINT would just kill it).
    let deadline = Instant::now() + Duration::from_secs(120);
    while !catches_sigint(child.id()) {
        assert!(child.try_wait().unwrap().is_none(), "tune ended early");
        assert!(Instant::now() < deadline, "no SIGINT handler after 120 s");
        std::thread::sleep(Duration::from_millis(20));
    }
    // Let it search a little (not needed for the result: the start is the best so far).
    std::thread::sleep(Duration::from_millis(300));
    let kill = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(kill.success());
    let status = loop {
        if let Some(st) = child.try_wait().unwrap() {
            break st;
        }
        if Instant::now() > deadline + Duration::from_secs(60) {
            let _ = child.kill();
            panic!("tune did not stop after SIGINT");
        }
        std::thread::sleep(Duration::from_millis(20));
    };
    let mut err = String::new();
    if let Some(mut e) = child.stderr.take() {
        let _ = std::io::Read::read_to_string(&mut e, &mut err);
    }
    assert_eq!(status.code(), Some(130), "{err}");
    let text = std::fs::read_to_string(&out).expect("the best so far was written");
    assert!(text.contains("(interrupted: the best so far)"), "{text}");
    assert!(text.contains("[washout]\npreset = \"table-v\"\n"), "{text}");
    let o = run(&[
        "replay",
        "--input",
        s(&flight),
        "--output",
        s(&dir.join("replayed.csv")),
        "--params",
        s(&out),
    ]);
    ok(&o);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `motiond omct --json` on a configuration at 30 Hz (the lowest rate a configuration
/// allows, still 6× the highest OMCT frequency, 2.52 Hz): the same 120 points through the
/// same CLI path in a debug build in seconds instead of minutes; the library's own tests run
/// the 500 Hz system.
#[test]
fn omct_json_gives_120_finite_points() {
    let dir = temp_dir("omct-json");
    let config = dir.join("motiond.toml");
    // 30 Hz keeps the debug build fast; the default preset needs ≥ 110 Hz, motiond-1 not.
    std::fs::write(
        &config,
        "[pipeline]\nrate_hz = 30\n[washout]\npreset = \"motiond-1\"\n",
    )
    .unwrap();
    let o = run(&["omct", "--json", "--config", s(&config)]);
    ok(&o);
    let report: Value = serde_json::from_slice(&o.stdout).unwrap();
    let points = report["points"].as_array().expect("points");
    assert_eq!(points.len(), 120);
    let mut tests = std::collections::BTreeSet::new();
    for p in points {
        tests.insert(p["test"].to_string());
        for key in ["frequency_radps", "gain", "phase_deg"] {
            let v = p[key]
                .as_f64()
                .unwrap_or_else(|| panic!("{key} not a number in {p}"));
            assert!(v.is_finite(), "{key} = {v} in {p}");
        }
        let phase = p["phase_deg"].as_f64().unwrap();
        assert!(phase > -180.0 && phase <= 180.0, "{p}");
        assert!(p["gain"].as_f64().unwrap() >= 0.0, "{p}");
    }
    assert_eq!(tests.len(), 10, "{tests:?}");
    // The 12 frequencies 10^(0.2 k), k = −5 … 6.
    let mut w: Vec<f64> = points
        .iter()
        .map(|p| p["frequency_radps"].as_f64().unwrap())
        .collect();
    w.sort_by(f64::total_cmp);
    w.dedup_by(|a, b| (*a / *b - 1.0).abs() < 1e-9);
    assert_eq!(w.len(), 12, "{w:?}");
    for (k, w) in (-5..=6).zip(&w) {
        let want = 10f64.powf(0.2 * f64::from(k));
        assert!((w / want - 1.0).abs() < 1e-6, "{w} vs {want}");
    }
    assert_eq!(report["rate_hz"].as_f64(), Some(30.0));
    let _ = std::fs::remove_dir_all(&dir);
}

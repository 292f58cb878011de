//! `motiond tune` as a library: bad input stops before any work and writes nothing; a run is
//! deterministic for a seed (and identical across job counts); its TOML loads back as the
//! same parameters through the replay's parameter reader.

use std::path::{Path, PathBuf};

use motiond_tools::flight::params::load_params;
use motiond_tune::{Args, Outcome, TuneError};

const FLIGHT: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/../../data/jsbsim-737-doublets.csv"
);

fn scratch(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("motiond-tune-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The first `rows` samples of the bundled flight (the aileron doublet starts at 25 s).
fn short_flight(dir: &Path, name: &str, first_row: usize, rows: usize) -> PathBuf {
    let text = std::fs::read_to_string(FLIGHT).unwrap();
    let mut lines = text.lines();
    let mut out = format!("{}\n", lines.next().unwrap());
    for l in lines.skip(first_row).take(rows) {
        out.push_str(l);
        out.push('\n');
    }
    let p = dir.join(name);
    std::fs::write(&p, out).unwrap();
    p
}

fn args(flights: Vec<PathBuf>, out: &Path) -> Args {
    Args {
        flights,
        holdouts: Vec::new(),
        from: Some("default".into()),
        evaluations: 16,
        seed: 7,
        jobs: Some(1),
        config: None,
        out: Some(out.to_path_buf()),
        json: false,
        list: false,
        weights: Vec::new(),
        params: vec!["rate_scale".into(), "low_pass_y".into()],
        sigma: 0.15,
        population: Some(8),
        quiet: true,
    }
}

#[test]
fn bad_input_is_an_error_and_writes_nothing() {
    let dir = scratch("bad");
    let out = dir.join("tuned.toml");
    let good = short_flight(&dir, "good.csv", 1400, 300);
    let head = "t_s,fx_pilot_mps2,fy_pilot_mps2,fz_pilot_mps2,p_rad_s,q_rad_s,r_rad_s\n";
    let write = |name: &str, text: &str| {
        let p = dir.join(name);
        std::fs::write(&p, text).unwrap();
        p
    };
    let missing = write(
        "missing.csv",
        "t_s,fx_pilot_mps2,fy_pilot_mps2,fz_pilot_mps2,p_rad_s,q_rad_s\n0,0,0,-9.8,0,0\n",
    );
    let nan = write(
        "nan.csv",
        &format!("{head}0,0,0,-9.8,0,0,0\n0.1,0,0,-9.8,0,NaN,0\n"),
    );
    let empty = write("empty.csv", head);
    for (flights, what) in [
        (vec![missing], "r_rad_s"),
        (vec![good.clone(), nan], "not finite"),
        (vec![empty], "no data rows"),
        (vec![dir.join("no-such.csv")], "no-such.csv"),
    ] {
        let e = motiond_tune::run(args(flights, &out)).unwrap_err();
        assert!(matches!(e, TuneError::Flight { .. }), "{e}");
        assert!(e.to_string().contains(what), "{e}");
        assert!(!out.exists());
    }
    let mut a = args(vec![good.clone()], &out);
    a.params = vec!["low_pass_q.xi".into()];
    let e = motiond_tune::run(a).unwrap_err();
    assert!(
        matches!(e, TuneError::UnknownParam(ref n) if n == "low_pass_q.xi"),
        "{e}"
    );
    let mut a = args(vec![good.clone()], &out);
    a.weights = vec!["fw=2".into()];
    assert!(matches!(motiond_tune::run(a), Err(TuneError::Weight(_))));
    let mut a = args(vec![good.clone()], &out);
    a.from = Some(dir.join("nope.toml").display().to_string());
    assert!(matches!(motiond_tune::run(a), Err(TuneError::From { .. })));
    let bad_params = write("bad.toml", "preset = \"table-v\"\nno_such_key = 1\n");
    let mut a = args(vec![good.clone()], &out);
    a.from = Some(bad_params.display().to_string());
    let e = motiond_tune::run(a).unwrap_err();
    assert!(e.to_string().contains("no_such_key"), "{e}");
    assert!(matches!(
        motiond_tune::run(args(Vec::new(), &out)),
        Err(TuneError::NoFlights)
    ));
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_run_is_deterministic_across_job_counts_and_its_toml_loads_back() {
    let dir = scratch("det");
    // 6 s around the aileron doublet (fy, p, r have content).
    let flight = short_flight(&dir, "aileron.csv", 1440, 360);
    let holdout = short_flight(&dir, "rudder.csv", 2640, 300);
    let runs: Vec<String> = [(1, "a.toml"), (2, "b.toml"), (1, "c.toml")]
        .iter()
        .map(|&(jobs, name)| {
            let out = dir.join(name);
            let mut a = args(vec![flight.clone()], &out);
            a.holdouts = vec![holdout.clone()];
            a.jobs = Some(jobs);
            assert_eq!(motiond_tune::run(a).unwrap(), Outcome::Done);
            std::fs::read_to_string(&out).unwrap()
        })
        .collect();
    // Everything but the comment lines (wall time, job count) is identical.
    let body = |t: &str| -> String {
        t.lines()
            .filter(|l| !l.starts_with('#'))
            .collect::<Vec<_>>()
            .join("\n")
    };
    assert_eq!(body(&runs[0]), body(&runs[1]), "jobs 1 vs 2");
    assert_eq!(body(&runs[0]), body(&runs[2]), "same seed twice");
    let text = &runs[0];
    for needle in [
        "# objective: J = ",
        "# training flights: ",
        "# hold-out flights: ",
        "aileron.csv",
        "rudder.csv",
        "[washout]\npreset = \"motiond-2\"\n",
        "before",
        "after",
    ] {
        assert!(text.contains(needle), "missing {needle:?} in\n{text}");
    }
    // The whole parameter set, loadable by replay's reader; the tuned values differ from
    // the start on the tuned keys only.
    let (params, _) = load_params(&dir.join("a.toml")).unwrap();
    let start = motiond_core::washout::WashoutParams::motiond_default();
    assert_eq!(params.preset, start.preset);
    assert_eq!(params.shaping_pitch, start.shaping_pitch);
    assert_eq!(params.low_pass_x, start.low_pass_x);
    let table: toml::Table = toml::from_str(text).unwrap();
    let washout = table["washout"].as_table().unwrap();
    for key in [
        "vertical_high_pass",
        "low_pass_x",
        "rate_scale",
        "limit_factor",
        "high_pass_y",
    ] {
        assert!(washout.contains_key(key), "{key}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_omct_weight_of_zero_leaves_the_search_bit_for_bit_unchanged() {
    let dir = scratch("omct0");
    let flight = short_flight(&dir, "aileron.csv", 1440, 360);
    let runs: Vec<String> = [(Vec::new(), "a.toml"), (vec!["omct=0".into()], "b.toml")]
        .into_iter()
        .map(|(weights, name)| {
            let out = dir.join(name);
            let mut a = args(vec![flight.clone()], &out);
            a.weights = weights;
            assert_eq!(motiond_tune::run(a).unwrap(), Outcome::Done);
            std::fs::read_to_string(&out).unwrap()
        })
        .collect();
    // The parameters, J before and after, the counts and the fidelity table: every line
    // but the command's (which names the weight).
    let body = |t: &str| -> Vec<String> {
        t.lines()
            .filter(|l| !l.starts_with("# command:"))
            .map(str::to_owned)
            .collect()
    };
    assert_eq!(body(&runs[0]), body(&runs[1]));
    assert!(!runs[1].contains("OMCT term"), "{}", runs[1]);
    assert!(runs[1].contains("# J: "), "{}", runs[1]);
    let _ = std::fs::remove_dir_all(&dir);
}

//! Loading: defaults ← file ← environment, unknown keys, types, examples.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use motiond_config::{
    load_from_str, load_with_env, BaseKind, Config, ConfigError, HostFormat, LogFormat, Timing,
};

fn no_env() -> HashMap<String, String> {
    HashMap::new()
}

fn env(pairs: &[(&str, &str)]) -> HashMap<String, String> {
    pairs
        .iter()
        .map(|(k, v)| (k.to_string(), v.to_string()))
        .collect()
}

fn load_err(text: &str, env: &HashMap<String, String>) -> String {
    match load_from_str(text, "test.toml", env) {
        Err(ConfigError::Load { message }) => message,
        other => panic!("expected a load error, got {other:?}"),
    }
}

fn repo_file(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").join(rel)
}

#[test]
fn no_file_and_no_env_gives_the_defaults_which_validate() {
    let c = load_with_env(None, &no_env()).unwrap();
    assert_eq!(c, Config::default());
    c.validate().unwrap();
    assert_eq!(c.pipeline.rate_hz, 500);
    assert_eq!(c.host.len(), 2);
    assert_eq!(c.control.bind.to_string(), "127.0.0.1:47300");
    let g = c.geometry().unwrap();
    assert!((g.z_neut() - 0.6487).abs() < 1e-9, "z_neut {}", g.z_neut());
}

#[test]
fn a_partial_file_changes_only_its_keys() {
    let c = load_from_str(
        "[pipeline]\nrate_hz = 1000\n[washout.low_pass_x]\nk1 = 0.5\n",
        "test.toml",
        &no_env(),
    )
    .unwrap();
    let d = Config::default();
    assert_eq!(c.pipeline.rate_hz, 1000);
    assert_eq!(c.pipeline.spin_us, d.pipeline.spin_us);
    assert_eq!(c.washout.low_pass_x.k1, 0.5);
    assert_eq!(c.washout.low_pass_x.xi, d.washout.low_pass_x.xi);
    assert_eq!(c.washout.low_pass_y, d.washout.low_pass_y);
    assert_eq!(c.host, d.host);
}

#[test]
fn host_tables_in_the_file_replace_the_default_listeners() {
    let c = load_from_str(
        "[[host]]\nbind = \"127.0.0.1:47102\"\nformat = \"xplane\"\nxplane_version = 11\n",
        "test.toml",
        &no_env(),
    )
    .unwrap();
    assert_eq!(c.host.len(), 1);
    assert_eq!(c.host[0].bind.port(), 47102);
    assert_eq!(c.host[0].format, HostFormat::Xplane);
    assert_eq!(c.host[0].xplane_version, 11);
    assert!(c.host[0].gravity_check, "per-table default kept");
    assert!(c.host[0].allow.is_empty());
}

#[test]
fn environment_strings_parse_as_numbers_and_booleans_and_override_the_file() {
    let e = env(&[
        ("MOTIOND_PIPELINE__RATE_HZ", "1000"),
        ("MOTIOND_PIPELINE__CPU_DMA_LATENCY", "true"),
        ("MOTIOND_PIPELINE__CPU", "-1"),
        ("MOTIOND_PIPELINE__TIMING", "spin"),
        ("MOTIOND_SAFETY__PARK_S", "6.5"),
        ("MOTIOND_SAFETY__ENGAGE_S", "7"),
        ("MOTIOND_WASHOUT__LOW_PASS_Y__XI", "0.5"),
        ("MOTIOND_LOG__FORMAT", "json"),
        ("motiond_host_watchdog__timeout_ms", "300"),
        ("UNRELATED", "x"),
    ]);
    let c = load_from_str("[pipeline]\nrate_hz = 250\n", "test.toml", &e).unwrap();
    assert_eq!(c.pipeline.rate_hz, 1000, "environment beats the file");
    assert!(c.pipeline.cpu_dma_latency);
    assert_eq!(c.pipeline.cpu, -1);
    assert_eq!(c.pipeline.timing, Timing::Spin);
    assert_eq!(c.safety.park_s, 6.5);
    assert_eq!(c.safety.engage_s, 7.0, "an integer string into a float key");
    assert_eq!(c.washout.low_pass_y.xi, 0.5);
    assert_eq!(c.log.format, LogFormat::Json);
    assert_eq!(c.host_watchdog.timeout_ms, 300);
    c.validate().unwrap();
}

#[test]
fn the_tilt_rate_limit_is_switched_off_by_none_in_the_file_or_the_environment() {
    let default = load_from_str("", "test.toml", &no_env()).unwrap();
    assert!(
        default.washout.tilt_rate_limit_radps.is_some(),
        "the default preset limits the tilt rate"
    );
    let c = load_from_str(
        "[washout]\ntilt_rate_limit_radps = \"none\"\n",
        "test.toml",
        &no_env(),
    )
    .unwrap();
    assert_eq!(c.washout.tilt_rate_limit_radps, None);
    c.validate().unwrap();
    let e = env(&[("MOTIOND_WASHOUT__TILT_RATE_LIMIT_RADPS", "none")]);
    assert_eq!(
        load_from_str("", "t.toml", &e)
            .unwrap()
            .washout
            .tilt_rate_limit_radps,
        None
    );
    let e = env(&[("MOTIOND_WASHOUT__TILT_RATE_LIMIT_RADPS", "0.1")]);
    assert_eq!(
        load_from_str("", "t.toml", &e)
            .unwrap()
            .washout
            .tilt_rate_limit_radps,
        Some(0.1)
    );
    // table-v has none; a number in the file sets one on top of it.
    let c = load_from_str(
        "[washout]\npreset = \"table-v\"\ntilt_rate_limit_radps = 0.07\n",
        "test.toml",
        &no_env(),
    )
    .unwrap();
    assert_eq!(c.washout.tilt_rate_limit_radps, Some(0.07));
    let err = load_err("[washout]\ntilt_rate_limit_radps = \"off\"\n", &no_env());
    assert!(
        err.contains("tilt_rate_limit_radps") || err.contains("none"),
        "{err}"
    );
}

#[test]
fn free_text_keys_from_the_environment_are_taken_verbatim() {
    let e = env(&[
        ("MOTIOND_CONTROL__TOKEN", "007"),
        ("MOTIOND_LOG__FILTER", "true"),
    ]);
    let c = load_with_env(None, &e).unwrap();
    assert_eq!(c.control.token, "007", "not parsed as the integer 7");
    assert_eq!(c.log.filter, "true");
}

#[test]
fn a_misspelt_environment_variable_is_an_error_naming_it() {
    let m = match load_with_env(None, &env(&[("MOTIOND_PIPELNE__RATE_HZ", "100")])) {
        Err(ConfigError::Load { message }) => message,
        other => panic!("{other:?}"),
    };
    assert!(m.contains("MOTIOND_PIPELNE__RATE_HZ"), "{m}");
    let m = match load_with_env(None, &env(&[("MOTIOND_PIPELINE__RATEHZ", "100")])) {
        Err(ConfigError::Load { message }) => message,
        other => panic!("{other:?}"),
    };
    assert!(m.contains("ratehz") && m.contains("pipeline"), "{m}");
    let m = match load_with_env(None, &env(&[("MOTIOND_PIPELINE__RATE_HZ", "fast")])) {
        Err(ConfigError::Load { message }) => message,
        other => panic!("{other:?}"),
    };
    assert!(m.contains("pipeline.rate_hz"), "{m}");
}

#[test]
fn unknown_keys_in_the_file_are_errors_naming_the_key_and_section() {
    let m = load_err("[pipeline]\nrate_hzz = 3\n", &no_env());
    assert!(m.contains("rate_hzz") && m.contains("`pipeline`"), "{m}");
    assert!(m.starts_with("test.toml"), "{m}");
    let m = load_err("[washout.low_pass_x]\nkk = 1\n", &no_env());
    assert!(m.contains("kk") && m.contains("washout.low_pass_x"), "{m}");
    let m = load_err("[pipelines]\nrate_hz = 3\n", &no_env());
    assert!(m.contains("pipelines"), "{m}");
    let m = load_err(
        "[[host]]\nbind = \"127.0.0.1:1\"\n[[host]]\nfmt = \"x\"\n",
        &no_env(),
    );
    assert!(m.contains("fmt") && m.contains("host[1]"), "{m}");
}

#[test]
fn wrong_types_and_values_name_the_key() {
    let m = load_err("[pipeline]\nrate_hz = \"fast\"\n", &no_env());
    assert!(m.contains("pipeline.rate_hz"), "{m}");
    let m = load_err("[pipeline]\ntiming = \"busy\"\n", &no_env());
    assert!(m.contains("pipeline.timing") && m.contains("busy"), "{m}");
    let m = load_err("[control]\nbind = \"localhost\"\n", &no_env());
    assert!(m.contains("control.bind"), "{m}");
    let m = load_err("[[host]]\nformat = \"msfs\"\n", &no_env());
    assert!(m.contains("host[0]") && m.contains("msfs"), "{m}");
    let m = load_err("[[host]]\nallow = [\"not-an-ip\"]\n", &no_env());
    assert!(m.contains("allow"), "{m}");
    let m = load_err("[pipeline\nrate_hz = 1\n", &no_env());
    assert!(m.contains("line 1"), "syntax errors carry the line: {m}");
}

#[test]
fn an_unreadable_file_is_a_read_error_naming_the_path() {
    let p = Path::new("/nonexistent/motiond.toml");
    match load_with_env(Some(p), &no_env()) {
        Err(e @ ConfigError::Read { .. }) => {
            assert!(e.to_string().contains("/nonexistent/motiond.toml"), "{e}")
        }
        other => panic!("{other:?}"),
    }
}

#[test]
fn the_printed_toml_loads_back_to_the_same_configuration() {
    let c = load_with_env(Some(&repo_file("config/motiond.full.toml")), &no_env()).unwrap();
    let text = c.to_toml().unwrap();
    let back = load_from_str(&text, "printed", &no_env()).unwrap();
    assert_eq!(back, c);
    let d = Config::default().to_toml().unwrap();
    assert_eq!(
        load_from_str(&d, "printed", &no_env()).unwrap(),
        Config::default()
    );
}

#[test]
fn the_commented_example_is_exactly_the_defaults() {
    let c = load_with_env(Some(&repo_file("config/motiond.example.toml")), &no_env()).unwrap();
    assert_eq!(c, Config::default());
}

#[test]
fn every_shipped_example_loads_and_validates() {
    let mut seen = 0;
    for rel in [
        "config/motiond.example.toml",
        "config/motiond.full.toml",
        "deploy/motiond.toml",
    ] {
        let path = repo_file(rel);
        let c = load_with_env(Some(&path), &no_env()).unwrap_or_else(|e| panic!("{rel}: {e}"));
        c.validate().unwrap_or_else(|e| panic!("{rel}: {e}"));
        c.geometry().unwrap_or_else(|e| panic!("{rel}: {e}"));
        seen += 1;
    }
    assert_eq!(seen, 3);
    // Any further *.toml beside them is an example too.
    for dir in ["config", "deploy"] {
        for entry in std::fs::read_dir(repo_file(dir)).unwrap() {
            let path = entry.unwrap().path();
            let name = path.file_name().unwrap().to_string_lossy().into_owned();
            if name.starts_with("motiond") && name.ends_with(".toml") {
                let c = load_with_env(Some(&path), &no_env())
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
                c.validate()
                    .unwrap_or_else(|e| panic!("{}: {e}", path.display()));
            }
        }
    }
}

#[test]
fn the_full_example_reads_its_geometry_relative_to_itself() {
    let c = load_with_env(Some(&repo_file("config/motiond.full.toml")), &no_env()).unwrap();
    assert_eq!(c.geometry.base, BaseKind::File);
    assert!(c.geometry.file.exists(), "{}", c.geometry.file.display());
    assert_eq!(c.host.len(), 4);
    assert_eq!(c.host[2].allow.len(), 2);
    assert_eq!(c.host[3].format, HostFormat::XplaneRref);
    assert_eq!(c.host[3].xplane_address.port(), 49000);
    let g = c.geometry().unwrap();
    let builtin = motiond_core::Geometry::langley(0.6487).unwrap();
    for i in 0..6 {
        // The data file prints joints to 1 µm.
        assert!(
            (g.upper()[i] - builtin.upper()[i]).norm() < 2e-6,
            "upper {i}"
        );
        assert!(
            (g.lower()[i] - builtin.lower()[i]).norm() < 2e-6,
            "lower {i}"
        );
    }
    assert!((g.z_neut() - 0.6487).abs() < 1e-9);
}

#[test]
fn redaction_hides_the_token_only() {
    let mut c = Config::default();
    c.control.token = "s3cret".into();
    let r = c.redacted();
    assert_eq!(r.control.token, motiond_config::REDACTED);
    assert!(!r.to_toml().unwrap().contains("s3cret"));
    assert_eq!(Config::default().redacted(), Config::default());
}

/// The default preset is what `motiond tune` wrote (README.md gives the command): the
/// committed output, read as a configuration file, has every washout key and equals
/// `motiond-2` value for value (the file names `motiond-1`, the preset the search started
/// from).
#[test]
fn the_default_preset_is_the_committed_tune_output_value_for_value() {
    use motiond_core::washout::{Preset, WashoutParams};
    let path = repo_file("config/presets/motiond-2.toml");
    let text = std::fs::read_to_string(&path).unwrap();
    assert!(
        text.contains("# command: motiond tune "),
        "{}",
        path.display()
    );
    let c = load_from_str(&text, "motiond-2.toml", &no_env()).unwrap();
    assert_eq!(
        c.washout.preset,
        Preset::Motiond1,
        "the start of the search"
    );
    let mut tuned = c.washout;
    tuned.preset = Preset::Motiond2;
    assert_eq!(tuned, WashoutParams::motiond_2());
    assert_eq!(Preset::default(), Preset::Motiond2);
    assert_eq!(WashoutParams::default(), WashoutParams::motiond_2());
    assert_eq!(Preset::from_name("default"), Some(Preset::Motiond2));
    // motiond-1 is kept as it was: a configuration naming it keeps its motion.
    let m1 = load_from_str("[washout]\npreset = \"motiond-1\"\n", "m1.toml", &no_env()).unwrap();
    assert_eq!(m1.washout, WashoutParams::motiond_1());
    assert_eq!(m1.washout.rate_scale, [0.816, 0.736, 0.806]);
}

#[test]
fn the_cueing_algorithm_is_chosen_by_name_and_a_wrong_name_names_the_key() {
    use motiond_core::cueing::Algorithm;
    assert_eq!(Config::default().cueing.algorithm, Algorithm::Langley);
    let c = load_from_str(
        "[cueing]\nalgorithm = \"langley\"\n",
        "test.toml",
        &no_env(),
    )
    .unwrap();
    assert_eq!(c.cueing.algorithm, Algorithm::Langley);
    let c = load_from_str(
        "",
        "test.toml",
        &env(&[("MOTIOND_CUEING__ALGORITHM", "langley")]),
    )
    .unwrap();
    assert_eq!(c.cueing.algorithm, Algorithm::Langley);

    let e = load_err("[cueing]\nalgorithm = \"optimal\"\n", &no_env());
    for needle in [
        "cueing.algorithm",
        "(file)",
        "`optimal`",
        "expected one of langley",
    ] {
        assert!(e.contains(needle), "{needle:?} not in {e:?}");
    }
    let e = load_err("", &env(&[("MOTIOND_CUEING__ALGORITHM", "mpc")]));
    for needle in ["cueing.algorithm", "MOTIOND_CUEING__ALGORITHM", "`mpc`"] {
        assert!(e.contains(needle), "{needle:?} not in {e:?}");
    }
    // A misspelt key of the section is an error too.
    let e = load_err("[cueing]\nalgorythm = \"langley\"\n", &no_env());
    assert!(e.contains("algorythm"), "{e}");
    // The printed configuration carries the choice and loads back.
    let printed = Config::default().to_toml().unwrap();
    assert!(
        printed.contains("[cueing]\nalgorithm = \"langley\"\n"),
        "{printed}"
    );
}

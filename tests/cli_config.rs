//! `motiond check-config` end to end: the real binary, defaults + file + environment.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn repo(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(rel)
}

/// `motiond check-config ARGS` with a clean environment (no MOTIOND_*, no RUST_LOG)
/// plus `env`.
fn check_config(args: &[&str], env: &[(&str, &str)]) -> Output {
    let mut cmd = Command::new(env!("CARGO_BIN_EXE_motiond"));
    cmd.arg("check-config").args(args);
    for (k, _) in std::env::vars() {
        if k.to_uppercase().starts_with("MOTIOND_") || k == "RUST_LOG" {
            cmd.env_remove(k);
        }
    }
    cmd.envs(env.iter().copied());
    cmd.output().expect("run motiond")
}

fn stdout(o: &Output) -> String {
    String::from_utf8(o.stdout.clone()).unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8(o.stderr.clone()).unwrap()
}

fn temp_file(name: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("motiond-cli-config-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn defaults_print_as_toml_with_the_agreed_ports() {
    let o = check_config(&[], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.starts_with("# motiond effective configuration"),
        "{text}"
    );
    let v: toml::Table = text.parse().unwrap();
    assert_eq!(v["pipeline"]["rate_hz"].as_integer(), Some(500));
    let hosts = v["host"].as_array().unwrap();
    let binds: Vec<&str> = hosts.iter().map(|h| h["bind"].as_str().unwrap()).collect();
    assert_eq!(binds, ["127.0.0.1:47100", "127.0.0.1:47101"]);
    assert_eq!(v["driver"]["command_to"].as_str(), Some("127.0.0.1:47200"));
    assert_eq!(
        v["driver"]["feedback_bind"].as_str(),
        Some("127.0.0.1:47201")
    );
    assert_eq!(v["control"]["bind"].as_str(), Some("127.0.0.1:47300"));
    // The default washout is the tuned preset, named in the output.
    assert_eq!(v["washout"]["preset"].as_str(), Some("motiond-2"));
    assert!(
        text.contains("# washout preset: motiond-2 (version "),
        "{text}"
    );
}

#[test]
fn the_table_v_preset_gives_the_seeds_values_and_file_keys_override_it() {
    let f = temp_file(
        "preset.toml",
        "[washout]\npreset = \"table-v\"\n[washout.low_pass_y]\nxi = 0.5\n",
    );
    let o = check_config(&[f.to_str().unwrap()], &[]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(
        text.contains("# washout preset: table-v (version 1)"),
        "{text}"
    );
    let v: toml::Table = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .collect::<Vec<_>>()
        .join("\n")
        .parse()
        .unwrap();
    let w = &v["washout"];
    assert_eq!(w["preset"].as_str(), Some("table-v"));
    assert_eq!(w["low_pass_x"]["xi"].as_float(), Some(0.028));
    assert_eq!(w["low_pass_y"]["xi"].as_float(), Some(0.5));
    assert_eq!(
        w["tilt_rate_limit_radps"].as_str(),
        Some("none"),
        "table-v has no tilt-rate limit, written so that it reads back as none"
    );
    assert_eq!(w["high_pass_x"]["gain"].as_float(), Some(0.0));
    // The environment chooses the preset over the file; an unknown one is refused by name.
    let o = check_config(
        &[f.to_str().unwrap()],
        &[("MOTIOND_WASHOUT__PRESET", "motiond-1")],
    );
    assert!(
        stdout(&o).contains("# washout preset: motiond-1"),
        "{}",
        stdout(&o)
    );
    let o = check_config(&[], &[("MOTIOND_WASHOUT__PRESET", "no-such")]);
    assert!(!o.status.success());
    assert!(stderr(&o).contains("washout.preset"), "{}", stderr(&o));
}

#[test]
fn json_shows_file_and_environment_applied_and_hides_the_token() {
    let f = temp_file(
        "env.toml",
        "[pipeline]\nrate_hz = 250\ntiming = \"spin\"\n[control]\nbind = \"0.0.0.0:47300\"\n",
    );
    let o = check_config(
        &[f.to_str().unwrap(), "--json"],
        &[
            ("MOTIOND_PIPELINE__RATE_HZ", "1000"),
            ("MOTIOND_PIPELINE__CPU_DMA_LATENCY", "true"),
            ("MOTIOND_CONTROL__TOKEN", "007-secret"),
        ],
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["pipeline"]["rate_hz"], 1000, "environment beats the file");
    assert_eq!(v["pipeline"]["timing"], "spin", "file beats the defaults");
    assert_eq!(v["pipeline"]["cpu_dma_latency"], true);
    assert_eq!(v["pipeline"]["spin_us"], 200, "defaults fill the rest");
    assert_eq!(v["control"]["token"], "<redacted>");
    assert!(!stdout(&o).contains("007-secret"));
}

#[test]
fn invalid_configuration_lists_every_problem_and_fails() {
    let f = temp_file(
        "bad.toml",
        "[pipeline]\nrate_hz = 5000\n[host_watchdog]\ntimeout_ms = 5\n[control]\nbind = \"0.0.0.0:47300\"\n",
    );
    let o = check_config(&[f.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        o.stdout.is_empty(),
        "nothing printed as effective: {}",
        stdout(&o)
    );
    let e = stderr(&o);
    assert!(
        e.contains("pipeline.rate_hz: 5000 is outside 30..=2000"),
        "{e}"
    );
    assert!(e.contains("host_watchdog.timeout_ms: 5 ms"), "{e}");
    assert!(e.contains("control.token: must be set"), "{e}");

    let o = check_config(&["--json", "--config", f.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(1));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["valid"], false);
    let keys: Vec<&str> = v["problems"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p["key"].as_str().unwrap())
        .collect();
    assert_eq!(
        keys,
        [
            "pipeline.rate_hz",
            "host_watchdog.timeout_ms",
            "control.token"
        ]
    );
}

#[test]
fn unknown_keys_missing_files_bad_env_and_bad_rust_log_fail_with_a_message() {
    let f = temp_file("typo.toml", "[safety]\nvelocity_limt_mps = 0.5\n");
    let o = check_config(&[f.to_str().unwrap()], &[]);
    assert_eq!(o.status.code(), Some(1));
    let e = stderr(&o);
    assert!(
        e.contains("velocity_limt_mps") && e.contains("safety"),
        "{e}"
    );

    let o = check_config(&["/nonexistent/motiond.toml"], &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        stderr(&o).contains("/nonexistent/motiond.toml"),
        "{}",
        stderr(&o)
    );

    let o = check_config(&[], &[("MOTIOND_PIPELINE__RATE_HZ", "fast")]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("pipeline.rate_hz"), "{}", stderr(&o));

    let o = check_config(&[], &[("RUST_LOG", "info,[=")]);
    assert_eq!(o.status.code(), Some(1));
    assert!(stderr(&o).contains("RUST_LOG"), "{}", stderr(&o));
}

#[test]
fn printed_configuration_checks_again_to_the_same_output() {
    let first = check_config(&[repo("config/motiond.full.toml").to_str().unwrap()], &[]);
    assert!(first.status.success(), "{}", stderr(&first));
    // The full example has a token: redacted, and "<redacted>" is a valid token, so the
    // printed file still validates; the paths were made absolute.
    let printed = temp_file("printed.toml", &stdout(&first));
    let second = check_config(&[printed.to_str().unwrap()], &[]);
    assert!(second.status.success(), "{}", stderr(&second));
    let body = |o: &Output| stdout(o).lines().skip(1).collect::<Vec<_>>().join("\n");
    assert_eq!(body(&first), body(&second));
}

#[test]
fn shipped_examples_pass() {
    for rel in [
        "config/motiond.example.toml",
        "config/motiond.full.toml",
        "deploy/motiond.toml",
    ] {
        let o = check_config(&[repo(rel).to_str().unwrap()], &[]);
        assert!(o.status.success(), "{rel}: {}", stderr(&o));
    }
}

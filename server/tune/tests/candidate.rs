//! The candidate set without the lean (`config/candidates/motiond-2-sustained.toml`, README
//! "Candidate without the lean"): a tune output that loads, differs from the default, and on
//! the C172 in turbulence leans the cab no more than 0.6 m/s² over any 5 s where the default
//! leans it past 1.5, with no step past a limit.

use std::path::{Path, PathBuf};

use motiond_core::washout::WashoutParams;
use motiond_tools::flight::params::load_params;
use motiond_tune::evaluate::{Base, Evaluator, Flight};

fn repo(path: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../..")
        .join(path)
}

#[test]
fn the_candidate_removes_the_default_lean_in_turbulence_inside_every_limit() {
    let file = repo("config/candidates/motiond-2-sustained.toml");
    let text = std::fs::read_to_string(&file).unwrap();
    assert!(text.contains("# command: motiond tune "), "a tune output");
    assert!(text.contains("sustained=1"), "made with the sustained term");
    let (candidate, _) = load_params(&file).unwrap();
    assert_ne!(candidate, WashoutParams::default());

    let flight = Flight::read(&repo("data/jsbsim-c172-turbulence.csv")).unwrap();
    let base = Base::default_at(500.0).unwrap();
    let mut e = Evaluator::new(&base, flight.steps(500.0)).unwrap();
    let lean = |e: &mut Evaluator, p: &WashoutParams| {
        let s = e.run(p, &flight, false).unwrap();
        assert_eq!(s.violations.hard(), 0, "{:?}", s.violations);
        s.channels["fy"].sustained_error
    };
    let default = lean(&mut e, &WashoutParams::default());
    let tuned = lean(&mut e, &candidate);
    // Measured: −1.88 and −0.44 m/s².
    assert!(default.abs() > 1.5, "default {default}");
    assert!(tuned.abs() < 0.6, "candidate {tuned}");
}

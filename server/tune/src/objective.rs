//! The objective `motiond tune` minimises, from the replay's fidelity statistics.
//!
//! Over the training flights `f` and the six channels `c` (f_x, f_y, f_z, p, q, r), with `C`
//! the pairs whose aircraft signal has content and `N` the others:
//!
//! ```text
//! J = Σ_{(f,c)∈C} w_c·[ (1 − ρ_fc) + a·nrms_fc + b·max(0, g₀ − G_fc)
//!                        + h·max(0, ρ*_c − ρ_fc) ] / Σ_{(f,c)∈C} w_c
//!   + d · Σ_{(f,c)∈N} w_c·(σ_felt,fc / σ_ref,c)² / Σ_{(f,c)∈N} w_c
//! ```
//!
//! - `ρ`: correlation of felt on aircraft; `nrms`: RMS(felt − aircraft) / σ(aircraft);
//! - `G`: least-squares gain of felt on aircraft, `cov/var`: below `g₀` the cue is smaller
//!   than the aircraft's, so shrinking the motion cannot win (correlation ignores scale);
//! - `ρ*_c`: the per-flight correlation goals of issue 12 (f_x 0.75, f_y 0.5, f_z 0.3, p, q, r
//!   0.75): the shortfall term keeps the search from giving up one channel of one flight for
//!   a small gain everywhere else (the mean alone does that);
//! - the false cue: σ of the felt cue where the aircraft has no content, against
//!   `σ_ref` = 0.3 m/s² and 1°/s (issue 12's bound);
//! - the range excess (off by default, `e = 0`): `+ e · Σ_{f,c} max(0, x_fc − x*_c)/x*_c / n`,
//!   over every flight and channel (`n` pairs), `x_fc` how far the felt cue leaves the
//!   aircraft's range on that axis (`range_excess` of the fidelity summary: a one-step spike
//!   of the feasibility stage counts), `x*_c` the allowance of issue 12 (1 m/s², 3°/s);
//! - the sustained term (off by default, `e_s = 0`): `+ e_s · Σ_{f, c∈{f_x, f_y}} max(0,
//!   |S_fc| − S*)/S* / n_s`, over every flight and the two horizontal specific forces (`n_s`
//!   pairs), `S_fc` the sustained error of the fidelity summary (the largest 5 s mean of
//!   felt − aircraft: a cab left tilted is felt as a steady lean or push, which correlation
//!   and the false cue's standard deviation do not see), `S*` = [`SUSTAINED_ALLOWANCE`]
//!   (0.5 m/s², the side force of a 3° lean);
//! - the OMCT term (off by default, `e_o = 0`): `+ e_o · P`, `P` the mean shortfall of a short
//!   Objective Motion Cueing Test of the candidate ([`crate::omct`]): the direct pitch-rate
//!   and roll-rate tests at 1.585, 2.512, 3.981, 6.310 and 10 rad/s, each point counting
//!   `max(0, G₀ − G)/G₀ + max(0, |φ| − φ₀)/(180° − φ₀)` with `G₀ = 0.4`, `φ₀ = 60°` (1 for a
//!   missing cue, 2 for no cue or one in anti-phase). Time-domain fidelity on the flights
//!   never sees a notch in the rotational response there; this term does. Added by
//!   [`with_omct`], only to an accepted candidate;
//! - defaults `w_c = 1`, `a = 0.5`, `b = 2`, `g₀ = 0.5`, `h = 2`, `d = 1`, `e = 0`,
//!   `e_s = 0`, `e_o = 0`.
//!
//! A candidate is **rejected** (a hard constraint, not a penalty) when any replay has a step
//! past a limit: stroke, Table I velocity, acceleration and angles, the daemon's output
//! limiter acting, the feasibility stage's fallback, the tilt rate past its limit
//! ([`motiond_tools::flight::fidelity::Violations::hard`]); or when its parameters fail
//! validation. A rejected candidate gets `REJECTED + ln(1 + steps past a limit)` so the
//! search is steered back, and it can never be the best.

use motiond_tools::flight::fidelity::{Summary, CHANNELS};

/// The value of a rejected candidate (plus `ln(1 + steps past a limit)`); every accepted one
/// is far below.
pub const REJECTED: f64 = 1000.0;
/// The value of a candidate whose parameters fail validation.
pub const INVALID: f64 = 2000.0;
/// The false-cue reference `σ_ref` per channel (m/s², rad/s).
pub const FALSE_CUE_REF: [f64; 6] = [
    0.3,
    0.3,
    0.3,
    std::f64::consts::PI / 180.0,
    std::f64::consts::PI / 180.0,
    std::f64::consts::PI / 180.0,
];

/// The range-excess allowance `x*_c` per channel (issue 12: 1 m/s², 3°/s).
pub const RANGE_ALLOWANCE: [f64; 6] = [
    1.0,
    1.0,
    1.0,
    3.0 * std::f64::consts::PI / 180.0,
    3.0 * std::f64::consts::PI / 180.0,
    3.0 * std::f64::consts::PI / 180.0,
];

/// The sustained-error allowance `S*` of the sustained term, m/s² (the side force of a 3°
/// lean, g·sin 3° ≈ 0.51).
pub const SUSTAINED_ALLOWANCE: f64 = 0.5;

/// Per-flight correlation goals `ρ*_c` (issue 12), [`CHANNELS`] order.
pub const CORRELATION_GOALS: [f64; 6] = [0.75, 0.5, 0.3, 0.75, 0.75, 0.75];

/// The formula, for `--help`, the output's comments and the README.
pub const FORMULA: &str =
    "J = Σ_C w_c·[(1 − ρ) + a·nrms + b·max(0, g₀ − G) + h·max(0, ρ* − ρ)] / Σ_C w_c \
+ d·Σ_N w_c·(σ_felt/σ_ref)² / Σ_N w_c, over the training flights × channels with content (C) \
and without (N); ρ correlation, nrms = RMS(felt − aircraft)/σ(aircraft), G least-squares gain \
of felt on aircraft, ρ* the correlation goal (fx 0.75, fy 0.5, fz 0.3, p q r 0.75), σ_ref \
0.3 m/s² and 1°/s; with `--weight range=e` also + e·mean over flights × channels of \
max(0, x − x*)/x*, x how far the felt cue leaves the aircraft's range, x* 1 m/s² and 3°/s; \
with `--weight sustained=e_s` also + e_s·mean over flights × (fx, fy) of max(0, |S| − S*)/S*, \
S the largest 5 s mean of felt − aircraft, S* 0.5 m/s²; with `--weight omct=e_o` also + e_o·P, P the mean over a short OMCT's direct pitch-rate and \
roll-rate tests at 1.585, 2.512, 3.981, 6.310, 10 rad/s of max(0, G₀ − G)/G₀ + \
max(0, |φ| − φ₀)/(180° − φ₀), G₀ 0.4, φ₀ 60°; a candidate past any limit on any flight is \
rejected";

/// The weights of the objective.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Weights {
    /// `w_c` in [`CHANNELS`] order.
    pub channel: [f64; 6],
    /// `a`.
    pub nrms: f64,
    /// `b`.
    pub gain: f64,
    /// `g₀`.
    pub gain_target: f64,
    /// `h`.
    pub goal: f64,
    /// `d`.
    pub false_cue: f64,
    /// `e` (0: off).
    pub range: f64,
    /// `e_s`, the sustained term's weight (0: off).
    pub sustained: f64,
    /// `e_o`, the OMCT term's weight (0: off, and no OMCT is run).
    pub omct: f64,
}

impl Default for Weights {
    fn default() -> Weights {
        Weights {
            channel: [1.0; 6],
            nrms: 0.5,
            gain: 2.0,
            gain_target: 0.5,
            goal: 2.0,
            false_cue: 1.0,
            range: 0.0,
            sustained: 0.0,
            omct: 0.0,
        }
    }
}

impl Weights {
    /// Apply `NAME=VALUE` settings: a channel name (`fx … r`) sets `w_c`; `nrms`, `gain`,
    /// `gain_target`, `goal`, `false_cue`, `range`, `sustained`, `omct` set `a`, `b`, `g₀`,
    /// `h`, `d`, `e`, `e_s`, `e_o`. An error names the bad setting.
    pub fn apply(&mut self, settings: &[String]) -> Result<(), String> {
        for s in settings.iter().flat_map(|s| s.split(',')) {
            let s = s.trim();
            if s.is_empty() {
                continue;
            }
            let (name, value) = s
                .split_once('=')
                .ok_or_else(|| format!("`{s}`: expected NAME=VALUE"))?;
            let value: f64 = value
                .trim()
                .parse()
                .ok()
                .filter(|v: &f64| v.is_finite() && *v >= 0.0)
                .ok_or_else(|| format!("`{s}`: the weight must be a finite number ≥ 0"))?;
            let name = name.trim();
            match name {
                "nrms" => self.nrms = value,
                "gain" => self.gain = value,
                "gain_target" => self.gain_target = value,
                "goal" => self.goal = value,
                "false_cue" => self.false_cue = value,
                "range" => self.range = value,
                "sustained" => self.sustained = value,
                "omct" => self.omct = value,
                _ => match CHANNELS.iter().position(|c| *c == name) {
                    Some(k) => self.channel[k] = value,
                    None => {
                        return Err(format!(
                            "`{name}`: unknown weight (channels {}; nrms, gain, gain_target, \
                             goal, false_cue, range, sustained, omct)",
                            CHANNELS.join(", ")
                        ))
                    }
                },
            }
        }
        Ok(())
    }
}

/// Steps past a limit over the replays (0: the candidate is accepted).
pub fn hard_violations(summaries: &[Summary]) -> usize {
    summaries.iter().map(|s| s.violations.hard()).sum()
}

/// The objective of accepted replays (see the module documentation); [`REJECTED`] + … for a
/// rejected set.
pub fn objective(summaries: &[Summary], w: &Weights) -> f64 {
    let hard = hard_violations(summaries);
    if hard > 0 {
        return REJECTED + (1.0 + hard as f64).ln();
    }
    let (mut content, mut content_w, mut none, mut none_w) = (0.0, 0.0, 0.0, 0.0);
    let (mut excess, mut pairs) = (0.0, 0usize);
    let (mut sustained, mut sustained_pairs) = (0.0, 0usize);
    for s in summaries {
        for (k, name) in CHANNELS.iter().enumerate() {
            let Some(c) = s.channels.get(name) else {
                continue;
            };
            excess += (c.range_excess - RANGE_ALLOWANCE[k]).max(0.0) / RANGE_ALLOWANCE[k];
            pairs += 1;
            if matches!(*name, "fx" | "fy") {
                sustained +=
                    (c.sustained_error.abs() - SUSTAINED_ALLOWANCE).max(0.0) / SUSTAINED_ALLOWANCE;
                sustained_pairs += 1;
            }
            let wc = w.channel[k];
            if c.content {
                let rho = c.correlation.unwrap_or(0.0);
                let nrms = c.nrms_error.unwrap_or(1.0);
                let gain = c.gain.unwrap_or(0.0);
                content += wc
                    * ((1.0 - rho)
                        + w.nrms * nrms
                        + w.gain * (w.gain_target - gain).max(0.0)
                        + w.goal * (CORRELATION_GOALS[k] - rho).max(0.0));
                content_w += wc;
            } else {
                let std = c.false_cue.map_or(c.felt_std, |f| f.felt_std);
                let r = std / FALSE_CUE_REF[k];
                none += wc * r * r;
                none_w += wc;
            }
        }
    }
    let j = if content_w > 0.0 {
        content / content_w
    } else {
        0.0
    } + if none_w > 0.0 {
        w.false_cue * none / none_w
    } else {
        0.0
    };
    // Added only when weighted, so that `e = 0` leaves the objective bit for bit as before.
    let j = if w.range > 0.0 && pairs > 0 {
        j + w.range * excess / pairs as f64
    } else {
        j
    };
    // Likewise `e_s = 0`.
    let j = if w.sustained > 0.0 && sustained_pairs > 0 {
        j + w.sustained * sustained / sustained_pairs as f64
    } else {
        j
    };
    if j.is_finite() {
        j
    } else {
        REJECTED
    }
}

/// `j` with the OMCT term `e_o · penalty` added: only when the term is weighted and `j` is
/// an accepted candidate's (so `e_o = 0` returns `j` bit for bit, and a rejected
/// candidate's value is kept). A non-finite sum is [`REJECTED`].
pub fn with_omct(j: f64, penalty: f64, w: &Weights) -> f64 {
    if !(w.omct > 0.0 && j < REJECTED) {
        return j;
    }
    let j = j + w.omct * penalty;
    if j.is_finite() {
        j
    } else {
        REJECTED
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::{Base, Evaluator, Flight};
    use motiond_core::washout::WashoutParams;
    use motiond_tools::flight::fidelity::ChannelStats;

    fn bundled_summary() -> Summary {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../data/jsbsim-737-doublets.csv");
        let flight = Flight::read(&path).unwrap();
        let base = Base::default_at(500.0).unwrap();
        let mut e = Evaluator::new(&base, flight.steps(500.0)).unwrap();
        e.run(&WashoutParams::table_v(), &flight, false).unwrap()
    }

    /// The bundled flight's summary with `clear` applied to every channel, and its objective
    /// with the default weights (an accepted candidate's).
    fn cleared(clear: impl Fn(&mut ChannelStats)) -> (Summary, f64) {
        let mut s = bundled_summary();
        s.channels.values_mut().for_each(clear);
        let j0 = j(&s, &Weights::default());
        assert!(j0 < REJECTED, "{j0}");
        (s, j0)
    }

    fn j(s: &Summary, w: &Weights) -> f64 {
        objective(std::slice::from_ref(s), w)
    }

    #[test]
    fn the_range_term_adds_its_mean_excess_past_the_allowance_and_is_off_at_zero() {
        let (mut s, j0) = cleared(|c| c.range_excess = 0.0);
        let (off, on) = (
            Weights::default(),
            Weights {
                range: 2.0,
                ..Weights::default()
            },
        );
        assert_eq!(j(&s, &on), j0, "no excess, no term");
        // f_y 3 m/s² past the range (2 past the allowance), r 6°/s (3°/s past it): the mean
        // over the 6 channels of (2/1 + 3/3) = 0.5, times e = 2.
        s.channels.get_mut("fy").unwrap().range_excess = 3.0;
        s.channels.get_mut("r").unwrap().range_excess = 6.0f64.to_radians();
        let j1 = j(&s, &on);
        assert!((j1 - j0 - 2.0 * 0.5).abs() < 1e-12, "{j1} vs {j0}");
        assert_eq!(j(&s, &off), j0, "e = 0 ignores it");
        // An excess inside the allowance costs nothing.
        s.channels.get_mut("fy").unwrap().range_excess = 0.9;
        s.channels.get_mut("r").unwrap().range_excess = 2.0f64.to_radians();
        assert_eq!(j(&s, &on), j0);
    }

    #[test]
    fn the_sustained_term_adds_the_horizontal_leans_past_the_allowance_and_is_off_at_zero() {
        let (mut s, j0) = cleared(|c| c.sustained_error = 0.0);
        let (off, on) = (
            Weights::default(),
            Weights {
                sustained: 3.0,
                ..Weights::default()
            },
        );
        assert_eq!(j(&s, &on), j0, "no lean, no term");
        // f_y −1.5 m/s² held for 5 s (1 past the allowance: 2 allowances), f_x 0.4 (inside):
        // the mean over the two channels is 1, times e_s = 3. f_z and the rates never count.
        s.channels.get_mut("fy").unwrap().sustained_error = -1.5;
        s.channels.get_mut("fx").unwrap().sustained_error = 0.4;
        s.channels.get_mut("fz").unwrap().sustained_error = 30.0;
        s.channels.get_mut("p").unwrap().sustained_error = 1.0;
        let j1 = j(&s, &on);
        assert!((j1 - j0 - 3.0).abs() < 1e-12, "{j1} vs {j0}");
        assert_eq!(j(&s, &off).to_bits(), j0.to_bits());
    }

    #[test]
    fn the_omct_term_adds_its_weighted_penalty_to_accepted_candidates_only() {
        let s = bundled_summary();
        let off = Weights::default();
        let on = Weights {
            omct: 3.0,
            ..Weights::default()
        };
        let j0 = objective(std::slice::from_ref(&s), &off);
        assert!(j0 < REJECTED, "{j0}");
        // e_o = 0: the objective bit for bit, whatever the penalty.
        for p in [0.0, 0.37, 2.0, f64::NAN, f64::INFINITY] {
            assert_eq!(with_omct(j0, p, &off).to_bits(), j0.to_bits(), "P {p}");
        }
        // The term does not touch the flights' part: the objective is the same with e_o set.
        assert_eq!(
            objective(std::slice::from_ref(&s), &on).to_bits(),
            j0.to_bits()
        );
        assert!((with_omct(j0, 0.25, &on) - (j0 + 0.75)).abs() < 1e-12);
        assert_eq!(with_omct(j0, 0.0, &on), j0);
        // A rejected or invalid candidate keeps its value; a non-finite sum is rejected.
        assert_eq!(with_omct(REJECTED + 1.5, 0.25, &on), REJECTED + 1.5);
        assert_eq!(with_omct(INVALID, 0.25, &on), INVALID);
        assert_eq!(with_omct(j0, f64::NAN, &on), REJECTED);
    }

    #[test]
    fn weights_parse_and_reject_unknown_names() {
        let mut w = Weights::default();
        w.apply(&["fy=2".into(), "q=0.5,gain=3".into()]).unwrap();
        assert_eq!(w.channel, [1.0, 2.0, 1.0, 1.0, 0.5, 1.0]);
        assert_eq!(w.gain, 3.0);
        assert!(w.apply(&["fw=1".into()]).unwrap_err().contains("fw"));
        assert!(w.apply(&["fx=-1".into()]).is_err());
        assert!(w.apply(&["fx".into()]).is_err());
        assert!(w.apply(&["fx=nan".into()]).is_err());
        w.apply(&["range=2".into()]).unwrap();
        assert_eq!(w.range, 2.0);
        assert_eq!(Weights::default().omct, 0.0, "off by default");
        w.apply(&["omct=1.5".into()]).unwrap();
        assert_eq!(w.omct, 1.5);
        assert!(w.apply(&["omct=-1".into()]).is_err());
    }
}

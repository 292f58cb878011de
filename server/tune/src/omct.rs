//! The OMCT term of the objective (`--weight omct=e`, off by default): a short Objective
//! Motion Cueing Test of each candidate, on the points that matter most to a pilot.
//!
//! The time-domain fidelity of the flights never sees a notch in the rotational response (a
//! strong tilt-error derivative fighting the rate cue, say): the flights have little content
//! there. This term measures the candidate's direct **pitch-rate** and **roll-rate** tests
//! (felt `q`/aircraft `q`, felt `p`/aircraft `p`, the OMCT's definitions) at the five OMCT
//! frequencies 1.585, 2.512, 3.981, 6.310 and 10.00 rad/s ([`POINTS`]), with the same engine
//! and the analysis crate's own OMCT code ([`motiond_analysis::measure::measure`]: the
//! engine on the base the flights use, the felt cue rebuilt from the commanded lengths, the
//! least-squares fit of the fundamental) at the OMCT's own input amplitudes, only on a
//! shorter, fixed schedule ([`settings`]).
//!
//! ```text
//! P = (1/n) Σ_i [ max(0, G₀ − G_i)/G₀ + max(0, |φ_i| − φ₀)/(180° − φ₀) ]
//! J ← J + e·P        (only for e > 0 and an accepted candidate)
//! ```
//!
//! over the `n` = 10 points, `G_i` and `φ_i` the gain and phase of point `i`. A point
//! counts at most 2 (no cue at all, or a cue in anti-phase), 1 for a missing cue; `P` is a
//! mean, so on the scale of the range term. The floors, `G₀` = 0.4 ([`GAIN_FLOOR`]) and
//! `φ₀` = 60° ([`PHASE_LIMIT_DEG`]), are motiond's: the criterion's published fidelity
//! boundaries (ICAO 9625 Attachment F; Hosman & Advani 2016) were not found in any text
//! this project could reach (`cueing-notes.md`); a pilot notices a rate cue at less than
//! about half the aircraft's, or one lagging more than about a sixth of a period.
//!
//! Cost: 2 inputs × 5 frequencies, each ramped in over [`RAMP_PERIODS`] periods, settled
//! over [`SETTLE_PERIODS`] and fitted over [`FIT_PERIODS`]: 58 s of simulated time per
//! input, 58 000 engine steps with the felt chain at 500 Hz for both: 67 ms of CPU against
//! 521 ms for the seven training flights of the default preset's command, +13 % per
//! candidate (`cargo run --release -p motiond-tune --example omct_cpu`).
//!
//! The short schedule against the full OMCT (`motiond omct`, which runs every point until
//! its gain settles to 1e-3; the ignored test `schedule_against_the_full_omct` prints
//! both): `motiond-2` the same to 1e-4 on every point (P 0.3955 both); `motiond-1` within
//! 0.04 in gain at 3.981 rad/s pitch, 1e-4 elsewhere (P 0.111 against 0.123); Table V,
//! whose x/y low-pass rings at 1 rad/s with ξ = 0.028, within 0.01 in gain and 7° in phase
//! at 1.585 rad/s (P 0.214 against 0.203). Each job owns one [`Probe`]; the
//! engine is built per candidate (its washout parameters are the candidate's), the felt
//! chain and the limit monitor once; a step allocates nothing.

use motiond_analysis::felt::FeltChain;
use motiond_analysis::limits::LimitUse;
use motiond_analysis::measure::{measure, Settings};
use motiond_analysis::omct::{frequencies, Amplitudes, Input, Test};
use motiond_analysis::{EngineSystem, OmctError};
use motiond_core::washout::WashoutParams;
use motiond_engine::EngineParams;

/// The gain floor `G₀`.
pub const GAIN_FLOOR: f64 = 0.4;
/// The phase limit `φ₀`, degrees.
pub const PHASE_LIMIT_DEG: f64 = 60.0;
/// Ramp length, periods of the input.
pub const RAMP_PERIODS: f64 = 2.0;
/// Settling after the ramp, periods.
pub const SETTLE_PERIODS: f64 = 2.0;
/// The fit window, periods.
pub const FIT_PERIODS: f64 = 2.0;

/// The points: (test, index into [`frequencies`]): pitch and roll at 1.585 … 10 rad/s.
pub const POINTS: [(Test, usize); 10] = [
    (Test::Pitch, 6),
    (Test::Pitch, 7),
    (Test::Pitch, 8),
    (Test::Pitch, 9),
    (Test::Pitch, 10),
    (Test::Roll, 6),
    (Test::Roll, 7),
    (Test::Roll, 8),
    (Test::Roll, 9),
    (Test::Roll, 10),
];

/// The measurement schedule of the term: a fixed ramp, settle and fit window in periods of
/// the input, one block (no convergence test: `max_time_s` ends the run after the first).
pub fn settings() -> Settings {
    Settings {
        ramp_periods: RAMP_PERIODS,
        min_ramp_s: 0.0,
        settle_periods: SETTLE_PERIODS,
        min_settle_s: 0.0,
        // A block is `ceil(min_block_s / T)` periods: FIT_PERIODS whole periods at every ω.
        min_block_s: 0.0,
        tolerance: 1e-3,
        // Shorter than any first block: the run stops after it.
        max_time_s: 1e-3,
        servo: None,
    }
}

/// One point's result.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct PointResult {
    pub test: Test,
    pub frequency_radps: f64,
    pub gain: f64,
    pub phase_deg: f64,
    /// The point's share of `P` before the mean (0 … 2).
    pub penalty: f64,
}

/// The points of one candidate and their penalty `P`.
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct Score {
    pub points: Vec<PointResult>,
    /// `P`, the mean of the points' penalties.
    pub penalty: f64,
}

/// One point's penalty: gain short of `G₀` relative to it, phase past `φ₀` relative to the
/// rest of the half turn. A non-finite gain or phase counts the most, 2.
pub fn point_penalty(gain: f64, phase_deg: f64) -> f64 {
    // `f64::max` ignores a NaN: check first.
    if !(gain.is_finite() && phase_deg.is_finite()) {
        return 2.0;
    }
    (GAIN_FLOOR - gain).max(0.0) / GAIN_FLOOR
        + (phase_deg.abs() - PHASE_LIMIT_DEG).max(0.0) / (180.0 - PHASE_LIMIT_DEG)
}

/// One job's OMCT rig: the engine settings of the base, a felt chain and a limit monitor.
pub struct Probe {
    engine: EngineParams,
    chain: FeltChain,
    limits: LimitUse,
    amplitudes: Amplitudes,
    settings: Settings,
}

impl Probe {
    /// A probe on the engine settings `engine` (their washout is replaced by each
    /// candidate's).
    pub fn new(engine: &EngineParams) -> Result<Probe, OmctError> {
        let rate = engine.rate_hz;
        Ok(Probe {
            chain: FeltChain::new(&engine.geometry, rate, None)?,
            limits: LimitUse::new(&engine.geometry, 1.0 / rate),
            engine: engine.clone(),
            amplitudes: Amplitudes::motiond(),
            settings: settings(),
        })
    }

    /// The points of `params` and their penalty.
    pub fn score(&mut self, params: &WashoutParams) -> Result<Score, OmctError> {
        let mut system = EngineSystem::new(EngineParams {
            washout: *params,
            ..self.engine.clone()
        })?;
        let omegas = frequencies();
        let mut points = Vec::with_capacity(POINTS.len());
        for (test, k) in POINTS {
            let input: Input = test.input();
            let m = measure(
                &mut system,
                &mut self.chain,
                &mut self.limits,
                input,
                omegas[k],
                self.amplitudes.of(input)[k],
                &self.settings,
            )?;
            let g = m.gain(test);
            let (gain, phase_deg) = (g.norm(), g.arg().to_degrees());
            points.push(PointResult {
                test,
                frequency_radps: omegas[k],
                gain,
                phase_deg,
                penalty: point_penalty(gain, phase_deg),
            });
        }
        let penalty = points.iter().map(|p| p.penalty).sum::<f64>() / points.len() as f64;
        Ok(Score { points, penalty })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluate::Base;
    use motiond_core::washout::Preset;

    /// The term's schedule against the full OMCT's (`Settings::default()`, what `motiond
    /// omct` runs), and the time of one score: `cargo test --release -p motiond-tune --
    /// --ignored --nocapture schedule`.
    #[test]
    #[ignore = "a measurement, run by hand in release"]
    fn schedule_against_the_full_omct() {
        let base = Base::default_at(500.0).unwrap();
        for preset in Preset::ALL {
            let params = preset.params();
            let mut probe = Probe::new(&base.engine).unwrap();
            let t0 = std::time::Instant::now();
            let fast = probe.score(&params).unwrap();
            let dt = t0.elapsed();
            probe.settings = Settings::default();
            let full = probe.score(&params).unwrap();
            println!(
                "{}: P {:.4} (full {:.4}), {:.1} ms",
                preset.name(),
                fast.penalty,
                full.penalty,
                dt.as_secs_f64() * 1e3
            );
            for (a, b) in fast.points.iter().zip(&full.points) {
                println!(
                    "  {:<6}{:>7.3}  {:.4}/{:+7.2}  full {:.4}/{:+7.2}",
                    a.test.name(),
                    a.frequency_radps,
                    a.gain,
                    a.phase_deg,
                    b.gain,
                    b.phase_deg
                );
            }
        }
    }

    /// On the points of the term, `motiond omct` (the full schedule) gives `motiond-2` a
    /// pitch notch near 6 rad/s (0.08 / −163° at 6.31 rad/s, 0.09 at 10 rad/s) that `motiond-1`
    /// has not: the term is finite, ≥ 0, and larger for `motiond-2`; the short schedule
    /// finds the notch within 0.02 in gain and 5° in phase.
    #[test]
    fn the_term_sees_the_pitch_notch_of_motiond_2() {
        let base = Base::default_at(500.0).unwrap();
        let mut probe = Probe::new(&base.engine).unwrap();
        let m2 = probe.score(&Preset::Motiond2.params()).unwrap();
        let m1 = probe.score(&Preset::Motiond1.params()).unwrap();
        for s in [&m1, &m2] {
            assert!(s.penalty.is_finite() && s.penalty >= 0.0, "{}", s.penalty);
            assert_eq!(s.points.len(), 10);
        }
        assert!(
            m2.penalty > m1.penalty + 0.1,
            "motiond-2 {} vs motiond-1 {}",
            m2.penalty,
            m1.penalty
        );
        let notch = m2.points[3];
        assert_eq!(notch.test, Test::Pitch);
        assert!((notch.frequency_radps - 6.310).abs() < 1e-3);
        assert!((notch.gain - 0.08).abs() < 0.02, "{notch:?}");
        assert!((notch.phase_deg + 163.0).abs() < 5.0, "{notch:?}");
        // The same candidate twice on one probe: the same bits (no state carried).
        assert_eq!(probe.score(&Preset::Motiond2.params()).unwrap(), m2);
    }

    #[test]
    fn a_point_counts_its_gain_shortfall_and_its_phase_excess() {
        assert_eq!(point_penalty(0.5, 10.0), 0.0);
        assert_eq!(point_penalty(0.4, -60.0), 0.0);
        assert!((point_penalty(0.2, 0.0) - 0.5).abs() < 1e-12);
        assert!((point_penalty(0.0, 0.0) - 1.0).abs() < 1e-12);
        assert!((point_penalty(1.0, -120.0) - 0.5).abs() < 1e-12);
        assert!((point_penalty(0.0, 180.0) - 2.0).abs() < 1e-12);
        assert_eq!(point_penalty(f64::NAN, 0.0), 2.0);
        assert_eq!(point_penalty(0.5, f64::NAN), 2.0);
        assert_eq!(point_penalty(f64::INFINITY, 0.0), 2.0);
    }
}

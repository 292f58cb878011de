//! Fidelity statistics of a replay (`motiond replay --summary`, the demo summary, `motiond
//! tune`): for each of f_x, f_y, f_z, p, q, r, the input at the centroid ("aircraft") against
//! the felt cue; the excursion of each degree of freedom against its limits; the tilt rate;
//! the limits the pipeline's feasibility stage and the daemon's output limiter enforced;
//! limit violations (which must be zero).
//!
//! # Per channel
//! A channel has *content* when the aircraft signal's standard deviation is above
//! [`Thresholds::content_std`] (default [`CONTENT_STD_FORCE_MPS2`] = 0.1 m/s² for f,
//! [`CONTENT_STD_RATE_DEG_S`] = 0.5°/s for the rates). Correlation and delay of a signal that
//! does not move are noise, so they are reported only there:
//!
//! - with content: Pearson `correlation`, the least-squares `gain` of felt on aircraft
//!   (`cov(a, f) / var(a)`, the slope of the regression line: 1 = the cue's size kept, 0.2 =
//!   a cab that barely moves, whatever the correlation), `nrms_error` (RMS error / aircraft
//!   standard deviation) and `delay_s` (cross-correlation lag);
//! - without content: the `false_cue` instead, the felt standard deviation and its peak
//!   `max |felt − mean(aircraft)|` (what the pilot feels where the aircraft does nothing).
//!
//! On every channel: `rms_error` (RMS of felt − aircraft), `max_error` (the felt − aircraft
//! error of largest magnitude, signed, and when), `range_excess` (how far the felt cue leaves
//! the aircraft's range on that axis), `sustained_error` (the mean of felt − aircraft over
//! the [`SUSTAINED_WINDOW_S`] = 5 s window where its magnitude is largest, signed, and when
//! that window ends: a cab left tilted, felt as a steady lean or push that correlation,
//! which removes the means, and the false cue's standard deviation do not see), and
//! `wrong_sign_fraction`: the fraction of steps at
//! which the felt cue is beyond the perception threshold *opposite* to the aircraft's,
//! `(f − ref)·sign(a − ref) < −threshold` with `ref` = −g for f_z (the variation about 1 g)
//! and 0 otherwise. Perception thresholds ([`PERCEPTION_THRESHOLDS`], cueing-notes.md):
//! linear acceleration, 3 s pulse, x 0.063, y 0.057, z 0.154 m/s² (Benson et al., 1986);
//! rotation, 3.3 s pulse, roll 2.04, pitch 2.07, yaw 1.5°/s (Benson et al., 1989).
//!
//! # Limits
//! `violations` counts steps past a limit the base must never pass (all must be zero): the
//! actuator stroke, Table I's translational velocity and acceleration of the *commanded pose*
//! (differenced, as the base gets it), Table I's angle ranges, steps where the daemon's
//! output limiter (same envelope as `motiond run`: stroke less 0.01 m, 0.61 m/s, 0.6 g,
//! braking-aware) would have changed a command, the feasibility stage's fallback, the tilt
//! rate past its configured limit, and (kept for comparison with older runs) steps outside
//! Appendix A's predicted limits, which are a means to the limits, not one of them.
//! `feasibility_steps` counts the steps the pipeline's feasibility stage scaled: a limit
//! acting by construction, not a violation.
//!
//! # Jolts
//! `jolts` counts, per axis x, y, z, the steps at which the felt specific force changes by
//! more than [`JOLT_MPS2`] (0.5 m/s²) from the step before, and gives the largest such
//! change. No aircraft signal does that at this rate: a 30–120 Hz host through the 20 ms
//! input filter changes by a tenth of a frame's step per 2 ms step. What does is the
//! pipeline cutting an acceleration at once (the seed's braking at a soft limit, the
//! feasibility stage scaling a step): a felt bump the pilot did not fly.

use std::collections::BTreeMap;

use motiond_core::limits::envelope::DEFAULT_LENGTH_MARGIN_M;
use motiond_core::limits::StandardLimits;
use motiond_core::pipeline::PipelineOutput;
use motiond_core::G;
use motiond_engine::limiter::LimiterReport;
use motiond_engine::{Limiter, LimiterParams};
use serde::Serialize;

/// Channel names, in the order of the centroid signals and the felt cue.
pub const CHANNELS: [&str; 6] = ["fx", "fy", "fz", "p", "q", "r"];
/// Degree-of-freedom names, in pose order.
pub const DOFS: [&str; 6] = ["x", "y", "z", "psi", "theta", "phi"];
/// The cross-correlation delay is searched over ±this, s.
pub const MAX_DELAY_S: f64 = 2.0;
/// ... on the signals decimated to about this rate, Hz (the delay's resolution).
pub const DELAY_RATE_HZ: f64 = 100.0;
/// Default content threshold of the specific-force channels (aircraft standard deviation),
/// m/s².
pub const CONTENT_STD_FORCE_MPS2: f64 = 0.1;
/// Default content threshold of the rate channels (aircraft standard deviation), °/s.
pub const CONTENT_STD_RATE_DEG_S: f64 = 0.5;
/// Perception thresholds `[x, y, z]` m/s² (Benson et al., 1986, 3 s pulse) and
/// `[roll, pitch, yaw]` °/s (Benson et al., 1989, 3.3 s pulse), from cueing-notes.md; in the
/// channel order of [`CHANNELS`] (rates in °/s here, rad/s in [`Thresholds`]).
pub const PERCEPTION_THRESHOLDS: [f64; 6] = [0.063, 0.057, 0.154, 2.04, 2.07, 1.5];
/// Daemon output limiter defaults (`[safety]` of the configuration): leg velocity, m/s.
pub const LIMITER_VELOCITY_MPS: f64 = 0.61;
/// ... and leg acceleration, m/s² (0.6 g).
pub const LIMITER_ACCEL_MPS2: f64 = 0.6 * G;
/// A one-step change of the felt specific force above this is a jolt, m/s².
pub const JOLT_MPS2: f64 = 0.5;
/// The window of the sustained error, s: longer than the 3 s pulses of the perception
/// thresholds, so what it finds is felt as a lean or a push, not a transient.
pub const SUSTAINED_WINDOW_S: f64 = 5.0;
/// Relative slack on the Table I velocity and acceleration checks (rounding of the
/// differenced pose; the feasibility stage holds them to 1e-9 relative).
const LIMIT_SLACK: f64 = 1e-6;

/// The thresholds of the per-channel statistics, SI (m/s², rad/s), in [`CHANNELS`] order.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Thresholds {
    /// A channel has content when the aircraft's standard deviation exceeds this.
    pub content_std: [f64; 6],
    /// Perception thresholds for the wrong-sign fraction.
    pub perception: [f64; 6],
}

impl Default for Thresholds {
    fn default() -> Thresholds {
        let r = CONTENT_STD_RATE_DEG_S.to_radians();
        let p = PERCEPTION_THRESHOLDS;
        Thresholds {
            content_std: [
                CONTENT_STD_FORCE_MPS2,
                CONTENT_STD_FORCE_MPS2,
                CONTENT_STD_FORCE_MPS2,
                r,
                r,
                r,
            ],
            perception: [
                p[0],
                p[1],
                p[2],
                p[3].to_radians(),
                p[4].to_radians(),
                p[5].to_radians(),
            ],
        }
    }
}

/// The false cue of a channel without content.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct FalseCue {
    /// Standard deviation of the felt cue.
    pub felt_std: f64,
    /// `max |felt − mean(aircraft)|`.
    pub felt_peak: f64,
}

/// One cue channel (SI units: m/s², rad/s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct ChannelStats {
    /// Whether the aircraft signal has content (standard deviation above the threshold).
    pub content: bool,
    /// Pearson correlation of felt vs aircraft (`null` without content or if felt is
    /// constant).
    pub correlation: Option<f64>,
    /// Least-squares gain of felt on aircraft, `cov(a, f)/var(a)` (`null` without content).
    pub gain: Option<f64>,
    /// RMS of felt − aircraft.
    pub rms_error: f64,
    /// RMS error over the aircraft's standard deviation (`null` without content).
    pub nrms_error: Option<f64>,
    /// Lag of the felt cue behind the aircraft maximising their cross-correlation, s
    /// (positive: the cue lags; `null` without content, if felt is constant, or not computed).
    pub delay_s: Option<f64>,
    /// Without content: the felt standard deviation and peak (`null` with content).
    pub false_cue: Option<FalseCue>,
    /// Fraction of steps with the felt cue beyond the perception threshold opposite to the
    /// aircraft.
    pub wrong_sign_fraction: f64,
    /// The felt − aircraft error of largest magnitude (signed).
    pub max_error: f64,
    /// When it happened, s from the first step.
    pub max_error_t_s: f64,
    /// The mean of felt − aircraft over the [`SUSTAINED_WINDOW_S`] window where its magnitude
    /// is largest (signed; over the whole run if shorter).
    pub sustained_error: f64,
    /// When that window ends, s from the first step.
    pub sustained_error_t_s: f64,
    /// How far the felt cue leaves the aircraft's range `[input_min, input_max]` (≥ 0).
    pub range_excess: f64,
    pub input_std: f64,
    pub felt_std: f64,
    pub input_min: f64,
    pub input_max: f64,
    pub felt_min: f64,
    pub felt_max: f64,
}

/// One degree of freedom.
#[derive(Debug, Clone, Serialize)]
pub struct Excursion {
    pub min: f64,
    pub max: f64,
    /// Tightest limits met during the run (translations: Appendix A's prediction; angles:
    /// Table I).
    pub limit_neg: f64,
    pub limit_pos: f64,
    /// Smallest distance to the limit in force at each step (negative = past it).
    pub min_margin: f64,
}

/// Counts of steps past a limit (all must be zero, see the module documentation).
#[derive(Debug, Clone, Default, Serialize)]
pub struct Violations {
    /// Steps with x, y or z outside Appendix A's predicted limits (a means, not a limit).
    pub predicted_limits: usize,
    /// Steps with an actuator length outside `[l_min, l_max]`.
    pub length_range: usize,
    /// Steps with a translational acceleration of the commanded pose beyond Table I.
    pub acceleration: usize,
    /// Steps with a translational velocity of the commanded pose beyond Table I.
    pub velocity: usize,
    /// Steps with an angle outside Table I's range.
    pub angle_range: usize,
    /// Steps at which the daemon's output limiter would have changed a command.
    pub output_limiter: usize,
    /// Steps of the feasibility stage's fallback (legs set one by one).
    pub feasibility_fallback: usize,
    /// Steps with the tilt rate past the configured limit (0 when none is configured).
    pub tilt_rate: usize,
}

impl Violations {
    /// Steps past a limit of the base: everything but the predicted limits.
    pub fn hard(&self) -> usize {
        self.length_range
            + self.acceleration
            + self.velocity
            + self.angle_range
            + self.output_limiter
            + self.feasibility_fallback
            + self.tilt_rate
    }
}

/// Tilt-coordination rate `max(|φ̇_T|, |θ̇_T|)` over the run, rad/s.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct TiltRate {
    pub p99_radps: f64,
    pub max_radps: f64,
    /// The configured limit, when one is.
    pub limit_radps: Option<f64>,
}

/// One-step changes of the felt specific force above [`JOLT_MPS2`] (module docs, "Jolts").
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct Jolts {
    /// The threshold, m/s².
    pub threshold_mps2: f64,
    /// Steps past it, `[x, y, z]`.
    pub count: [usize; 3],
    /// The largest one-step change, `[x, y, z]`, m/s².
    pub max_mps2: [f64; 3],
}

impl Jolts {
    /// The jolts of the felt specific force `felt[axis][step]`.
    pub fn of(felt: [&[f64]; 3]) -> Jolts {
        let mut j = Jolts {
            threshold_mps2: JOLT_MPS2,
            ..Jolts::default()
        };
        for (k, f) in felt.iter().enumerate() {
            for w in f.windows(2) {
                let d = (w[1] - w[0]).abs();
                j.count[k] += usize::from(d > JOLT_MPS2);
                j.max_mps2[k] = j.max_mps2[k].max(d);
            }
        }
        j
    }
}

impl std::fmt::Display for Jolts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "jolts (felt specific force changing > {} m/s² in one step) x/y/z: {}/{}/{}, \
             largest {:.2}/{:.2}/{:.2} m/s²",
            self.threshold_mps2,
            self.count[0],
            self.count[1],
            self.count[2],
            self.max_mps2[0],
            self.max_mps2[1],
            self.max_mps2[2]
        )
    }
}

/// The whole summary.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    pub rate_hz: f64,
    pub steps: usize,
    pub duration_s: f64,
    pub thresholds: Thresholds,
    pub channels: BTreeMap<&'static str, ChannelStats>,
    pub excursions: BTreeMap<&'static str, Excursion>,
    pub length_min_m: f64,
    pub length_max_m: f64,
    pub l_min_m: f64,
    pub l_max_m: f64,
    pub tilt_rate: TiltRate,
    /// Steps with braking active, `[x, y, z]`.
    pub braking_steps: [usize; 3],
    /// Steps where a limit other than braking acted (angle held, feasibility stage).
    pub limited_steps: usize,
    /// Steps the feasibility stage scaled (the limits holding by construction).
    pub feasibility_steps: usize,
    /// One-step changes of the felt specific force past [`JOLT_MPS2`].
    pub jolts: Jolts,
    pub violations: Violations,
}

/// Collects the steps of a replay. Reusable ([`FidelityRecorder::clear`] keeps the buffers),
/// and no allocation per step once [`FidelityRecorder::reserve`]d for the run.
#[derive(Debug, Clone)]
pub struct FidelityRecorder {
    rate_hz: f64,
    /// `1 / rate_hz`, s (divided once, not on every step).
    h: f64,
    l_range: (f64, f64),
    standard: StandardLimits,
    thresholds: Thresholds,
    tilt_limit: Option<f64>,
    limiter_params: LimiterParams,
    limiter: Option<Limiter>,
    /// The first step's lengths, until the replica limiter is seeded.
    first_lengths: Option<[f64; 6]>,
    /// The output-limiter count comes from the engine ([`Self::set_output_limiter_ticks`]).
    engine_limiter: bool,
    /// The replica of the output limiter runs (see [`Self::without_limiter_replica`]).
    replica: bool,
    input: [Vec<f64>; 6],
    felt: [Vec<f64>; 6],
    tilt: Vec<f64>,
    prev_pose: Option<[f64; 3]>,
    prev_vel: Option<[f64; 3]>,
    pose_min: [f64; 6],
    pose_max: [f64; 6],
    limit_neg: [f64; 6],
    limit_pos: [f64; 6],
    min_margin: [f64; 6],
    length_min: f64,
    length_max: f64,
    braking_steps: [usize; 3],
    limited_steps: usize,
    feasibility_steps: usize,
    violations: Violations,
}

impl FidelityRecorder {
    /// A recorder for a replay at `rate_hz` of a base with actuator range `l_range`, with
    /// the default thresholds and the daemon's default output-limiter settings.
    pub fn new(rate_hz: f64, l_range: (f64, f64), standard: StandardLimits) -> FidelityRecorder {
        let limiter_params = LimiterParams {
            lo_m: l_range.0 + DEFAULT_LENGTH_MARGIN_M,
            hi_m: l_range.1 - DEFAULT_LENGTH_MARGIN_M,
            velocity_limit_mps: LIMITER_VELOCITY_MPS,
            accel_limit_mps2: LIMITER_ACCEL_MPS2,
            dt_s: 1.0 / rate_hz,
        };
        let mut r = FidelityRecorder {
            rate_hz,
            h: 1.0 / rate_hz,
            l_range,
            standard,
            thresholds: Thresholds::default(),
            tilt_limit: None,
            limiter_params,
            limiter: None,
            first_lengths: None,
            engine_limiter: false,
            replica: true,
            input: Default::default(),
            felt: Default::default(),
            tilt: Vec::new(),
            prev_pose: None,
            prev_vel: None,
            pose_min: [0.0; 6],
            pose_max: [0.0; 6],
            limit_neg: [0.0; 6],
            limit_pos: [0.0; 6],
            min_margin: [0.0; 6],
            length_min: 0.0,
            length_max: 0.0,
            braking_steps: [0; 3],
            limited_steps: 0,
            feasibility_steps: 0,
            violations: Violations::default(),
        };
        r.clear();
        r
    }

    /// Other thresholds.
    pub fn with_thresholds(mut self, thresholds: Thresholds) -> FidelityRecorder {
        self.thresholds = thresholds;
        self
    }

    /// Count steps past this tilt-rate limit (the washout's `tilt_rate_limit_radps`).
    pub fn with_tilt_rate_limit(mut self, limit_radps: Option<f64>) -> FidelityRecorder {
        self.tilt_limit = limit_radps;
        self
    }

    /// As [`with_tilt_rate_limit`](Self::with_tilt_rate_limit), in place.
    pub fn set_tilt_rate_limit(&mut self, limit_radps: Option<f64>) {
        self.tilt_limit = limit_radps;
    }

    /// Other output-limiter settings (the `[safety]` of a configuration).
    pub fn with_limiter(mut self, params: LimiterParams) -> FidelityRecorder {
        self.limiter_params = params;
        self
    }

    /// The count of ticks in which the output limiter changed a command, taken from the
    /// engine that ran the flight (replay: the daemon's own limiter) instead of this
    /// recorder's replica, which starts at rest at the first recorded step and so cannot know
    /// the legs' velocity when the flight was entered from a trim.
    pub fn set_output_limiter_ticks(&mut self, ticks: u64) {
        self.violations.output_limiter = usize::try_from(ticks).unwrap_or(usize::MAX);
        self.engine_limiter = true;
    }

    /// No replica of the output limiter: the caller takes the count from the engine that ran
    /// the flight ([`Self::set_output_limiter_ticks`]; replay and the tuner do), so the
    /// replica's work per step (18 % of a tuner evaluation) is saved.
    pub fn without_limiter_replica(mut self) -> FidelityRecorder {
        self.replica = false;
        self
    }

    /// Make room for `steps` steps (then [`push`](Self::push) does not allocate).
    pub fn reserve(&mut self, steps: usize) {
        for v in self.input.iter_mut().chain(self.felt.iter_mut()) {
            v.reserve(steps.saturating_sub(v.len()));
        }
        self.tilt.reserve(steps.saturating_sub(self.tilt.len()));
    }

    /// The washout was reset (a host event or a lost host faded the cue out; the engine
    /// brought the base to neutral without a step): its next pose starts from rest at
    /// neutral, so the differencing of the commanded pose (Table I velocity, acceleration)
    /// and the replica limiter start over there instead of taking the reset for a step. The
    /// steps recorded are kept.
    pub fn restart_motion(&mut self) {
        self.prev_pose = None;
        self.prev_vel = None;
        self.limiter = None;
        self.first_lengths = None;
    }

    /// Forget the steps recorded, keeping the buffers.
    pub fn clear(&mut self) {
        for v in self.input.iter_mut().chain(self.felt.iter_mut()) {
            v.clear();
        }
        self.tilt.clear();
        let mut limit_neg = [f64::NEG_INFINITY; 6];
        let mut limit_pos = [f64::INFINITY; 6];
        for k in 3..6 {
            limit_neg[k] = self.standard.position[k].neg;
            limit_pos[k] = self.standard.position[k].pos;
        }
        self.limit_neg = limit_neg;
        self.limit_pos = limit_pos;
        self.limiter = None;
        self.first_lengths = None;
        self.engine_limiter = false;
        self.prev_pose = None;
        self.prev_vel = None;
        self.pose_min = [f64::INFINITY; 6];
        self.pose_max = [f64::NEG_INFINITY; 6];
        self.min_margin = [f64::INFINITY; 6];
        self.length_min = f64::INFINITY;
        self.length_max = f64::NEG_INFINITY;
        self.braking_steps = [0; 3];
        self.limited_steps = 0;
        self.feasibility_steps = 0;
        self.violations = Violations::default();
    }

    /// Steps recorded.
    pub fn steps(&self) -> usize {
        self.input[0].len()
    }

    /// The violations so far.
    pub fn violations(&self) -> &Violations {
        &self.violations
    }

    /// The recorded aircraft (centroid) and felt series of channel `k` ([`CHANNELS`] order).
    pub fn series(&self, k: usize) -> (&[f64], &[f64]) {
        (&self.input[k % 6], &self.felt[k % 6])
    }

    /// Record one step.
    pub fn push(&mut self, o: &PipelineOutput) {
        let c = &o.centroid;
        let f = &o.felt;
        for k in 0..3 {
            self.input[k].push(c.specific_force_mps2[k]);
            self.input[k + 3].push(c.rates_radps[k]);
            self.felt[k].push(f.specific_force_mps2[k]);
            self.felt[k + 3].push(f.rates_radps[k]);
        }
        let t = o.tilt_rates_radps[0].abs().max(o.tilt_rates_radps[1].abs());
        self.tilt.push(t);
        if let Some(limit) = self.tilt_limit {
            if t > limit * (1.0 + LIMIT_SLACK) + 1e-12 {
                self.violations.tilt_rate += 1;
            }
        }
        let pose = o.pose.to_array();
        let mut outside = false;
        let mut angle_out = false;
        for (k, &value) in pose.iter().enumerate() {
            self.pose_min[k] = self.pose_min[k].min(value);
            self.pose_max[k] = self.pose_max[k].max(value);
            let (neg, pos) = if k < 3 {
                (o.predicted_limits.neg[k], o.predicted_limits.pos[k])
            } else {
                (self.standard.position[k].neg, self.standard.position[k].pos)
            };
            if k < 3 {
                self.limit_neg[k] = self.limit_neg[k].max(neg);
                self.limit_pos[k] = self.limit_pos[k].min(pos);
            }
            let margin = (pos - value).min(value - neg);
            self.min_margin[k] = self.min_margin[k].min(margin);
            if margin < -1e-9 {
                if k < 3 {
                    outside = true;
                } else {
                    angle_out = true;
                }
            }
        }
        self.violations.predicted_limits += usize::from(outside);
        self.violations.angle_range += usize::from(angle_out);
        let (lmin, lmax) = self.l_range;
        let mut out_of_range = false;
        for &l in &o.lengths_m {
            self.length_min = self.length_min.min(l);
            self.length_max = self.length_max.max(l);
            out_of_range |= !(lmin..=lmax).contains(&l);
        }
        self.violations.length_range += usize::from(out_of_range);
        self.push_motion(o, &pose);
        self.push_limiter(o);
        self.violations.feasibility_fallback += usize::from(o.flags.feasibility_fallback);
        self.feasibility_steps += usize::from(o.flags.feasibility);
        self.limited_steps += usize::from(o.flags.limited());
    }

    /// Table I velocity and acceleration of the commanded translation, and braking steps.
    fn push_motion(&mut self, o: &PipelineOutput, pose: &[f64; 6]) {
        // Table I velocity and acceleration of the commanded pose, differenced (the base
        // starts at rest at the first pose).
        let h = self.h;
        let xyz = [pose[0], pose[1], pose[2]];
        let vel = self
            .prev_pose
            .map(|p| [0, 1, 2].map(|k| (xyz[k] - p[k]) / h))
            .unwrap_or([0.0; 3]);
        let prev_vel = self.prev_vel.unwrap_or([0.0; 3]);
        let (mut vel_bad, mut accel_bad) = (false, false);
        for k in 0..3 {
            let acc = (vel[k] - prev_vel[k]) / h;
            vel_bad |= vel[k].abs() > self.standard.velocity[k] * (1.0 + LIMIT_SLACK) + 1e-9;
            accel_bad |= acc.abs() > self.standard.acceleration[k] * (1.0 + LIMIT_SLACK) + 1e-9;
            if o.flags.braking[k] {
                self.braking_steps[k] += 1;
            }
        }
        self.prev_pose = Some(xyz);
        self.prev_vel = Some(vel);
        self.violations.velocity += usize::from(vel_bad);
        self.violations.acceleration += usize::from(accel_bad);
    }

    /// The replica of the daemon's output limiter (unless the engine's own count is used).
    fn push_limiter(&mut self, o: &PipelineOutput) {
        if !self.replica {
            return;
        }
        // The daemon's output limiter, seeded at the second step with the first two steps'
        // lengths and velocity (a flight entered from a trim is already moving), then
        // checking every further step.
        let params = self.limiter_params;
        let report = match (self.limiter.as_mut(), self.first_lengths) {
            (Some(limiter), _) => limiter.step(&o.lengths_m).1,
            (None, None) => {
                self.first_lengths = Some(o.lengths_m);
                LimiterReport::default()
            }
            (None, Some(l0)) => {
                let mut limiter = Limiter::new(params, o.lengths_m);
                let v = std::array::from_fn(|i| (o.lengths_m[i] - l0[i]) / params.dt_s);
                limiter.seed(o.lengths_m, v);
                self.limiter = Some(limiter);
                LimiterReport::default()
            }
        };
        if !self.engine_limiter {
            self.violations.output_limiter +=
                usize::from(report.limited_legs > 0 || report.non_finite_target || report.fallback);
        }
    }

    /// The statistics (delay included).
    pub fn summary(&self) -> Summary {
        self.summary_with(true)
    }

    /// The statistics; `with_delay = false` skips the cross-correlation delays (the only
    /// costly part, for the tuner's inner loop).
    pub fn summary_with(&self, with_delay: bool) -> Summary {
        let steps = self.steps();
        let mut channels = BTreeMap::new();
        for (k, name) in CHANNELS.iter().enumerate() {
            channels.insert(
                *name,
                channel_stats(
                    k,
                    &self.input[k],
                    &self.felt[k],
                    self.rate_hz,
                    &self.thresholds,
                    with_delay,
                ),
            );
        }
        let mut excursions = BTreeMap::new();
        for (k, name) in DOFS.iter().enumerate() {
            excursions.insert(
                *name,
                Excursion {
                    min: finite_or_zero(self.pose_min[k]),
                    max: finite_or_zero(self.pose_max[k]),
                    limit_neg: finite_or_zero(self.limit_neg[k]),
                    limit_pos: finite_or_zero(self.limit_pos[k]),
                    min_margin: finite_or_zero(self.min_margin[k]),
                },
            );
        }
        Summary {
            rate_hz: self.rate_hz,
            steps,
            duration_s: steps as f64 / self.rate_hz,
            thresholds: self.thresholds,
            channels,
            excursions,
            length_min_m: finite_or_zero(self.length_min),
            length_max_m: finite_or_zero(self.length_max),
            l_min_m: self.l_range.0,
            l_max_m: self.l_range.1,
            tilt_rate: TiltRate {
                p99_radps: quantile_of(&self.tilt, 0.99),
                max_radps: self.tilt.iter().copied().fold(0.0, f64::max),
                limit_radps: self.tilt_limit,
            },
            braking_steps: self.braking_steps,
            limited_steps: self.limited_steps,
            feasibility_steps: self.feasibility_steps,
            jolts: Jolts::of([&self.felt[0], &self.felt[1], &self.felt[2]]),
            violations: self.violations.clone(),
        }
    }
}

/// The `q` quantile (nearest rank) of `v`, 0 when empty. Sorts a copy (once per summary).
fn quantile_of(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return 0.0;
    }
    let mut s = v.to_vec();
    let rank = ((q * s.len() as f64).ceil() as usize).clamp(1, s.len()) - 1;
    let (_, x, _) = s.select_nth_unstable_by(rank, f64::total_cmp);
    *x
}

fn finite_or_zero(v: f64) -> f64 {
    if v.is_finite() {
        v
    } else {
        0.0
    }
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        0.0
    } else {
        v.iter().sum::<f64>() / v.len() as f64
    }
}

/// Pearson correlation; `None` if either series is constant or empty.
pub fn correlation(a: &[f64], b: &[f64]) -> Option<f64> {
    let n = a.len().min(b.len());
    if n < 2 {
        return None;
    }
    let (ma, mb) = (mean(&a[..n]), mean(&b[..n]));
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for i in 0..n {
        let (da, db) = (a[i] - ma, b[i] - mb);
        sab += da * db;
        saa += da * da;
        sbb += db * db;
    }
    let denom = (saa * sbb).sqrt();
    if denom > 1e-300 && (saa / n as f64) > 1e-24 && (sbb / n as f64) > 1e-24 {
        Some(sab / denom)
    } else {
        None
    }
}

/// The lag (s) of `felt` behind `input` maximising their cross-correlation, over ±
/// [`MAX_DELAY_S`], on both decimated to about [`DELAY_RATE_HZ`].
pub fn delay_s(input: &[f64], felt: &[f64], rate_hz: f64) -> Option<f64> {
    let stride = ((rate_hz / DELAY_RATE_HZ).round() as usize).max(1);
    let a: Vec<f64> = input.iter().step_by(stride).copied().collect();
    let b: Vec<f64> = felt.iter().step_by(stride).copied().collect();
    let n = a.len().min(b.len());
    if n < 4 {
        return None;
    }
    let (ma, mb) = (mean(&a[..n]), mean(&b[..n]));
    let step = stride as f64 / rate_hz;
    let max_lag = ((MAX_DELAY_S / step) as isize).min(n as isize / 2);
    let mut best: Option<(f64, isize)> = None;
    for lag in -max_lag..=max_lag {
        let mut s = 0.0;
        for i in 0..n as isize {
            let j = i + lag;
            if j < 0 || j >= n as isize {
                continue;
            }
            s += (a[i as usize] - ma) * (b[j as usize] - mb);
        }
        // Normalise by the overlap so long lags are not penalised by fewer terms.
        let s = s / (n as isize - lag.abs()) as f64;
        if best.is_none_or(|(v, _)| s > v) {
            best = Some((s, lag));
        }
    }
    correlation(&a[..n], &b[..n])?;
    best.map(|(_, lag)| lag as f64 * step)
}

/// The statistics of channel `k` ([`CHANNELS`] order: the reference of the wrong-sign test
/// is −g for f_z, 0 otherwise) from its aircraft and felt series at `rate_hz` (SI units).
pub fn channel_stats(
    k: usize,
    input: &[f64],
    felt: &[f64],
    rate_hz: f64,
    thresholds: &Thresholds,
    with_delay: bool,
) -> ChannelStats {
    let n = input.len().min(felt.len());
    let (a, f) = (&input[..n], &felt[..n]);
    let nf = n.max(1) as f64;
    let (ma, mf) = (mean(a), mean(f));
    let reference = if k == 2 { -G } else { 0.0 };
    let threshold = thresholds.perception[k % 6];
    let (mut saa, mut sff, mut saf, mut see) = (0.0, 0.0, 0.0, 0.0);
    let (mut max_error, mut max_error_i) = (0.0f64, 0usize);
    let mut wrong = 0usize;
    let mut peak = 0.0f64;
    // The sustained error: a running sum of felt − aircraft over the last `window` steps
    // (each term recomputed from the series as it leaves; no buffer).
    let window = ((SUSTAINED_WINDOW_S * rate_hz).round() as usize).clamp(1, n.max(1));
    let (mut run, mut sustained, mut sustained_i) = (0.0f64, 0.0f64, 0usize);
    for i in 0..n {
        let (da, df) = (a[i] - ma, f[i] - mf);
        saa += da * da;
        sff += df * df;
        saf += da * df;
        let e = f[i] - a[i];
        see += e * e;
        run += e;
        if i >= window {
            run -= f[i - window] - a[i - window];
        }
        if i + 1 >= window && (run / window as f64).abs() > sustained.abs() {
            sustained = run / window as f64;
            sustained_i = i;
        }
        if e.abs() > max_error.abs() {
            max_error = e;
            max_error_i = i;
        }
        let sign = (a[i] - reference).signum() * f64::from(u8::from(a[i] != reference));
        if (f[i] - reference) * sign < -threshold {
            wrong += 1;
        }
        peak = peak.max((f[i] - ma).abs());
    }
    let input_std = (saa / nf).sqrt();
    let felt_std = (sff / nf).sqrt();
    let rms_error = (see / nf).sqrt();
    let content = input_std > thresholds.content_std[k % 6];
    let min = |v: &[f64]| finite_or_zero(v.iter().copied().fold(f64::INFINITY, f64::min));
    let max = |v: &[f64]| finite_or_zero(v.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    let (input_min, input_max, felt_min, felt_max) = (min(a), max(a), min(f), max(f));
    let correlation = if content && felt_std > 1e-12 && input_std > 1e-12 {
        Some(saf / (saa * sff).sqrt())
    } else {
        None
    };
    ChannelStats {
        content,
        correlation,
        gain: content.then(|| saf / saa),
        rms_error,
        nrms_error: content.then(|| rms_error / input_std),
        delay_s: if content && with_delay {
            delay_s(a, f, rate_hz)
        } else {
            None
        },
        false_cue: (!content).then_some(FalseCue {
            felt_std,
            felt_peak: peak,
        }),
        wrong_sign_fraction: wrong as f64 / nf,
        max_error,
        max_error_t_s: max_error_i as f64 / rate_hz,
        sustained_error: sustained,
        sustained_error_t_s: sustained_i as f64 / rate_hz,
        range_excess: (felt_max - input_max).max(input_min - felt_min).max(0.0),
        input_std,
        felt_std,
        input_min,
        input_max,
        felt_min,
        felt_max,
    }
}

/// Scale of channel `k` for display: 1 for f (m/s²), 180/π for the rates (°/s).
pub fn display_scale(k: usize) -> f64 {
    if k < 3 {
        1.0
    } else {
        180.0 / std::f64::consts::PI
    }
}

fn opt(v: Option<f64>, width: usize, prec: usize) -> String {
    match v {
        Some(x) if x.is_finite() => format!("{x:>width$.prec$}"),
        _ => format!("{:>width$}", "-"),
    }
}

/// The per-channel table alone (one line per channel, f in m/s², rates in °/s), each line
/// starting with `prefix`.
pub fn write_channel_table(
    out: &mut impl std::io::Write,
    channels: &BTreeMap<&'static str, ChannelStats>,
    prefix: &str,
) -> std::io::Result<()> {
    writeln!(
        out,
        "{prefix}{:<8}{:>8}{:>7}{:>7}{:>8}{:>9}{:>10}{:>8}{:>9}{:>10}{:>10}{:>10}",
        "channel",
        "content",
        "corr",
        "gain",
        "nrms",
        "delay_s",
        "rms_err",
        "wrong%",
        "max_err",
        "sust_err",
        "false_std",
        "false_pk"
    )?;
    for (k, name) in CHANNELS.iter().enumerate() {
        let Some(c) = channels.get(name) else {
            continue;
        };
        let sc = display_scale(k);
        let fc = c.false_cue;
        writeln!(
            out,
            "{prefix}{:<8}{:>8}{}{}{}{}{:>10.4}{:>8.2}{:>9.3}{:>10.3}{}{}",
            name,
            if c.content { "yes" } else { "no" },
            opt(c.correlation, 7, 3),
            opt(c.gain, 7, 3),
            opt(c.nrms_error, 8, 3),
            opt(c.delay_s, 9, 2),
            c.rms_error * sc,
            c.wrong_sign_fraction * 100.0,
            c.max_error * sc,
            c.sustained_error * sc,
            opt(fc.map(|f| f.felt_std * sc), 10, 4),
            opt(fc.map(|f| f.felt_peak * sc), 10, 4),
        )?;
    }
    Ok(())
}

/// The whole summary as text (`motiond replay --summary`).
pub fn write_table(out: &mut impl std::io::Write, s: &Summary) -> std::io::Result<()> {
    let th = &s.thresholds;
    writeln!(
        out,
        "fidelity (aircraft at the centroid vs felt cue; f in m/s², rates in °/s; content: \
         aircraft std > {} m/s² / {:.2}°/s; wrong%: felt beyond the perception threshold \
         opposite to the aircraft; sust_err: felt − aircraft, the largest mean over 5 s):",
        th.content_std[0],
        th.content_std[3].to_degrees()
    )?;
    write_channel_table(out, &s.channels, "")?;
    writeln!(
        out,
        "excursions (m, rad; limits: Appendix A prediction for x, y, z, Table I for angles):"
    )?;
    writeln!(
        out,
        "{:<8}{:>10}{:>10}{:>11}{:>11}{:>12}",
        "dof", "min", "max", "limit_neg", "limit_pos", "min_margin"
    )?;
    for name in DOFS {
        if let Some(e) = s.excursions.get(name) {
            writeln!(
                out,
                "{:<8}{:>10.4}{:>10.4}{:>11.4}{:>11.4}{:>12.4}",
                name, e.min, e.max, e.limit_neg, e.limit_pos, e.min_margin
            )?;
        }
    }
    writeln!(
        out,
        "actuator lengths {:.4} … {:.4} m (range {:.4} … {:.4} m)",
        s.length_min_m, s.length_max_m, s.l_min_m, s.l_max_m
    )?;
    let limit = match s.tilt_rate.limit_radps {
        Some(l) => format!("{:.3}°/s", l.to_degrees()),
        None => "none".to_string(),
    };
    writeln!(
        out,
        "tilt rate p99 {:.3}°/s, max {:.3}°/s (limit {limit})",
        s.tilt_rate.p99_radps.to_degrees(),
        s.tilt_rate.max_radps.to_degrees()
    )?;
    writeln!(
        out,
        "braking steps x/y/z: {}/{}/{}; limited steps: {}; feasibility stage: {} steps",
        s.braking_steps[0],
        s.braking_steps[1],
        s.braking_steps[2],
        s.limited_steps,
        s.feasibility_steps
    )?;
    writeln!(out, "{}", s.jolts)?;
    let v = &s.violations;
    writeln!(
        out,
        "violations: predicted limits {}, length range {}, acceleration {}, velocity {}, \
         angle range {}, output limiter {}, feasibility fallback {}, tilt rate {}",
        v.predicted_limits,
        v.length_range,
        v.acceleration,
        v.velocity,
        v.angle_range,
        v.output_limiter,
        v.feasibility_fallback,
        v.tilt_rate
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_restart_starts_the_differencing_over_instead_of_taking_a_reset_for_a_step() {
        use motiond_core::centroid::CentroidOffsets;
        use motiond_core::pipeline::MotionPipeline;
        use motiond_core::washout::WashoutParams;
        use motiond_core::{AircraftState, Geometry};
        let geometry = Geometry::langley_default();
        let l_range = (geometry.l_min(), geometry.l_max());
        let new_pipeline = || {
            MotionPipeline::new(
                geometry.clone(),
                WashoutParams::default(),
                CentroidOffsets::default(),
                500.0,
            )
            .unwrap()
        };
        // A sustained surge carries the washout away from neutral; then it is reset (a host
        // event's fade) and steps on from rest at neutral.
        let mut surge = AircraftState::level();
        surge.specific_force_mps2.x = 3.0;
        let run = |restart: bool| {
            let mut rec = FidelityRecorder::new(500.0, l_range, StandardLimits::table_i());
            let mut p = new_pipeline();
            for _ in 0..1500 {
                rec.push(&p.step(&surge));
            }
            let away = p.step(&surge);
            rec.push(&away);
            if restart {
                rec.restart_motion();
            }
            let mut p = new_pipeline();
            for _ in 0..10 {
                rec.push(&p.step(&AircraftState::level()));
            }
            (away.pose.x, rec.summary_with(false).violations)
        };
        let (x, without) = run(false);
        let (_, with) = run(true);
        assert!(x.abs() > 0.05, "{x}");
        assert!(
            without.velocity >= 1 && without.acceleration >= 1,
            "{without:?}"
        );
        assert_eq!((with.velocity, with.acceleration), (0, 0), "{with:?}");
    }

    #[test]
    fn jolts_count_one_step_changes_past_the_threshold() {
        let smooth: Vec<f64> = (0..1000).map(|k| (k as f64 * 0.002).sin()).collect();
        let mut bumped = smooth.clone();
        bumped[300] += 0.8; // up and back down: two jolts
        bumped[700] -= 0.4; // 0.4 each way: none
        let j = Jolts::of([&smooth, &bumped, &[]]);
        assert_eq!(j.count, [0, 2, 0]);
        assert!(j.max_mps2[0] < 0.01);
        assert!((j.max_mps2[1] - 0.8).abs() < 0.01, "{:?}", j.max_mps2);
        assert_eq!(j.threshold_mps2, JOLT_MPS2);
    }

    #[test]
    fn delay_of_a_shifted_sine_is_found() {
        let rate = 500.0;
        let a: Vec<f64> = (0..30000).map(|k| (k as f64 / rate * 2.0).sin()).collect();
        let b: Vec<f64> = (0..30000)
            .map(|k| ((k as f64 / rate - 0.3) * 2.0).sin())
            .collect();
        let d = delay_s(&a, &b, rate).unwrap();
        assert!((d - 0.3).abs() <= 0.011, "{d}");
        assert!((correlation(&a, &a).unwrap() - 1.0).abs() < 1e-12);
        assert!(correlation(&a, &vec![1.0; 30000]).is_none());
    }

    /// 20 000 steps at 500 Hz: five whole periods of 8 s.
    fn sine(n: usize, amp: f64, offset: f64) -> Vec<f64> {
        let w = 2.0 * std::f64::consts::PI / 8.0;
        (0..n)
            .map(|k| offset + amp * (k as f64 / 500.0 * w).sin())
            .collect()
    }

    /// A cab left tilted: the felt cue follows the aircraft's sine exactly but for 8 s of a
    /// −2 m/s² offset (a lean) and one 10 m/s² step. Correlation stays near 1 and the spike
    /// is the largest error; the sustained error finds the lean, its size and when it ends.
    #[test]
    fn the_sustained_error_finds_a_lean_that_correlation_does_not() {
        let th = Thresholds::default();
        let a = sine(20_000, 1.0, 0.0);
        let mut f = a.clone();
        for v in &mut f[6_000..10_000] {
            *v -= 2.0;
        }
        f[15_000] += 10.0;
        let s = channel_stats(1, &a, &f, 500.0, &th, false);
        assert!((s.max_error - 10.0).abs() < 1e-12, "{}", s.max_error);
        assert!(
            (s.sustained_error + 2.0).abs() < 1e-9,
            "{}",
            s.sustained_error
        );
        // The first window wholly inside the lean (from t = 12 s) ends 5 s later, at its
        // last step (t = 16.998 s).
        assert!(
            (s.sustained_error_t_s - 16.998).abs() < 1e-9,
            "{}",
            s.sustained_error_t_s
        );
        // Without the lean, the spike alone: 10 m/s² over a 5 s window is 0.004.
        let mut g = a.clone();
        g[15_000] += 10.0;
        let s = channel_stats(1, &a, &g, 500.0, &th, false);
        assert!((s.sustained_error - 10.0 / 2_500.0).abs() < 1e-9);
        // Shorter than the window: the mean over the whole run.
        let s = channel_stats(1, &[0.0; 100], &[0.5; 100], 500.0, &th, false);
        assert!((s.sustained_error - 0.5).abs() < 1e-12);
    }

    #[test]
    fn gain_correlation_and_wrong_sign_of_a_scaled_and_a_reversed_cue() {
        let th = Thresholds::default();
        let a = sine(20_000, 1.0, 0.0);
        let half: Vec<f64> = a.iter().map(|v| 0.5 * v).collect();
        let s = channel_stats(0, &a, &half, 500.0, &th, true);
        assert!(s.content);
        assert!((s.correlation.unwrap() - 1.0).abs() < 1e-12);
        assert!((s.gain.unwrap() - 0.5).abs() < 1e-12);
        assert!(s.false_cue.is_none());
        assert_eq!(s.wrong_sign_fraction, 0.0);
        assert!(s.delay_s.is_some(), "computed where there is content");
        // RMS of 0.5·sin is 0.5/√2.
        assert!(
            (s.rms_error - 0.5 / 2f64.sqrt()).abs() < 1e-3,
            "{}",
            s.rms_error
        );
        assert!((s.nrms_error.unwrap() - 0.5).abs() < 1e-3);
        let reversed: Vec<f64> = a.iter().map(|v| -v).collect();
        let s = channel_stats(0, &a, &reversed, 500.0, &th, false);
        assert!((s.correlation.unwrap() + 1.0).abs() < 1e-12);
        assert!((s.gain.unwrap() + 1.0).abs() < 1e-12);
        assert!(s.delay_s.is_none(), "not computed");
        // Wrong by more than 0.063 where |sin| > 0.063: 1 − (2/π)·asin(0.063) of the time.
        let want = 1.0 - 2.0 / std::f64::consts::PI * 0.063f64.asin();
        assert!(
            (s.wrong_sign_fraction - want).abs() < 0.01,
            "{}",
            s.wrong_sign_fraction
        );
        assert!((s.max_error.abs() - 2.0).abs() < 1e-6);
        assert!((s.range_excess).abs() < 1e-6);
    }

    #[test]
    fn a_channel_without_content_reports_the_false_cue_about_one_g() {
        let th = Thresholds::default();
        // f_z: the aircraft at 1 g ± 0.05 (below 0.1 m/s² std), the cab heaving ± 0.4.
        let a = sine(20_000, 0.05, -G);
        let f = sine(20_000, 0.4, -G);
        let s = channel_stats(2, &a, &f, 500.0, &th, true);
        assert!(!s.content);
        assert!(s.correlation.is_none() && s.gain.is_none() && s.delay_s.is_none());
        assert!(s.nrms_error.is_none());
        let fc = s.false_cue.unwrap();
        assert!((fc.felt_std - 0.4 / 2f64.sqrt()).abs() < 2e-3, "{fc:?}");
        assert!((fc.felt_peak - 0.4).abs() < 1e-3, "{fc:?}");
        // In phase: never the wrong sign about 1 g.
        assert_eq!(s.wrong_sign_fraction, 0.0);
        assert!((s.range_excess - 0.35).abs() < 1e-3, "{}", s.range_excess);
        // A rate channel: 0.4°/s std is below 0.5°/s.
        let r = sine(20_000, 0.5f64.to_radians(), 0.0);
        assert!(!channel_stats(3, &r, &r, 500.0, &th, false).content);
        let r = sine(20_000, 1.0f64.to_radians(), 0.0);
        assert!(channel_stats(3, &r, &r, 500.0, &th, false).content);
    }

    #[test]
    fn default_thresholds_are_the_documented_ones() {
        let th = Thresholds::default();
        assert_eq!(&th.content_std[..3], &[0.1; 3]);
        for k in 3..6 {
            assert!((th.content_std[k] - 0.5f64.to_radians()).abs() < 1e-15);
        }
        assert_eq!(&th.perception[..3], &[0.063, 0.057, 0.154]);
        assert!((th.perception[3] - 2.04f64.to_radians()).abs() < 1e-15);
        assert!((th.perception[5] - 1.5f64.to_radians()).abs() < 1e-15);
        assert!((quantile_of(&[3.0, 1.0, 2.0, 4.0], 0.99) - 4.0).abs() < 1e-15);
        assert!((quantile_of(&[3.0, 1.0, 2.0, 4.0], 0.5) - 2.0).abs() < 1e-15);
    }
}

//! What the demo measures: the recording ([`Recorder`], the columns `motiond plot` reads),
//! tick-level checks against the limits ([`Checks`]), and the cue fidelity per channel
//! ([`fidelity`]).

use std::io::Write;
use std::path::Path;

use motiond_core::limits::standard::{Range, StandardLimits};
use motiond_core::pipeline::PipelineOutput;
use motiond_core::Pose;

use crate::flight::fidelity::{channel_stats, display_scale, ChannelStats, Thresholds};
use crate::plot::Table;

/// Columns of the recording, in order.
pub const COLUMNS: [&str; 44] = [
    "t",
    "phase",
    "fxc",
    "fyc",
    "fzc",
    "p",
    "q",
    "r",
    "x",
    "y",
    "z",
    "psi",
    "theta",
    "phi",
    "l1",
    "l2",
    "l3",
    "l4",
    "l5",
    "l6",
    "fx_felt",
    "fy_felt",
    "fz_felt",
    "p_felt",
    "q_felt",
    "r_felt",
    "x_meas",
    "y_meas",
    "z_meas",
    "psi_meas",
    "theta_meas",
    "phi_meas",
    "l1_meas",
    "l2_meas",
    "l3_meas",
    "l4_meas",
    "l5_meas",
    "l6_meas",
    "braking_x",
    "braking_y",
    "braking_z",
    "length_guard",
    "angle_held",
    "input_rejected",
];
const N: usize = COLUMNS.len();

/// Rows of the recording.
#[derive(Debug, Default, Clone)]
pub struct Recorder {
    rows: Vec<[f64; N]>,
}

fn flag(b: bool) -> f64 {
    if b {
        1.0
    } else {
        0.0
    }
}

impl Recorder {
    /// Append one row. `out` is the pipeline's output when it drove the base (NaN cues
    /// otherwise); `measured_pose` / `measured` are NaN when unavailable.
    #[allow(clippy::too_many_arguments)]
    pub fn push(
        &mut self,
        t: f64,
        phase: f64,
        out: Option<&PipelineOutput>,
        pose: &Pose,
        lengths: &[f64; 6],
        measured_pose: Option<&Pose>,
        measured: Option<&[f64; 6]>,
    ) {
        let mut row = [f64::NAN; N];
        row[0] = t;
        row[1] = phase;
        if let Some(o) = out {
            row[2..5].copy_from_slice(&o.centroid.specific_force_mps2);
            row[5..8].copy_from_slice(&o.centroid.rates_radps);
            row[20..23].copy_from_slice(&o.felt.specific_force_mps2);
            row[23..26].copy_from_slice(&o.felt.rates_radps);
            for k in 0..3 {
                row[38 + k] = flag(o.flags.braking[k]);
            }
            row[41] = flag(o.flags.feasibility);
            row[42] = flag(o.flags.angle_held.iter().any(|&b| b));
            row[43] = flag(o.flags.input_rejected);
        }
        row[8..14].copy_from_slice(&pose.to_array());
        row[14..20].copy_from_slice(lengths);
        if let Some(p) = measured_pose {
            row[26..32].copy_from_slice(&p.to_array());
        }
        if let Some(m) = measured {
            row[32..38].copy_from_slice(m);
        }
        self.rows.push(row);
    }

    /// The recording as named columns.
    pub fn table(&self) -> Table {
        Table::from_columns(
            COLUMNS
                .iter()
                .enumerate()
                .map(|(k, name)| (name.to_string(), self.rows.iter().map(|r| r[k]).collect()))
                .collect(),
        )
    }

    /// Write the recording as CSV (empty cells for missing values).
    pub fn write_csv(&self, path: &Path) -> std::io::Result<()> {
        let mut w = std::io::BufWriter::new(std::fs::File::create(path)?);
        writeln!(w, "{}", COLUMNS.join(","))?;
        let mut line = String::with_capacity(16 * N);
        for row in &self.rows {
            line.clear();
            for (k, v) in row.iter().enumerate() {
                if k > 0 {
                    line.push(',');
                }
                if v.is_finite() {
                    use std::fmt::Write as _;
                    let _ = write!(line, "{v:.6}");
                }
            }
            writeln!(w, "{line}")?;
        }
        w.flush()
    }
}

/// Rounding allowed on Table I's pose ranges, m or rad (as the replay's fidelity check and
/// the length range's 1e-9 m): a command the output limiter moved by less than its 1 µm
/// report threshold is solved back to a pose (Newton–Raphson) that can sit 3e-13 rad past a
/// range the washout's pose met exactly (seen at φ = 22° on an aggressive flight).
const POSE_RANGE_SLACK: f64 = 1e-9;

/// Limits the checks compare against.
#[derive(Debug, Clone, Copy)]
pub struct CheckLimits {
    /// Shortest and longest actuator, m.
    pub l_min: f64,
    /// Longest actuator, m.
    pub l_max: f64,
    /// Margin the daemon keeps from the stroke ends, m.
    pub margin: f64,
    /// Actuator velocity limit, m/s.
    pub velocity_mps: f64,
    /// Actuator acceleration limit, m/s².
    pub accel_mps2: f64,
    /// Following error threshold, m ...
    pub following_error_m: f64,
    /// ... for longer than this, s → fault.
    pub following_error_s: f64,
    /// Table I pose ranges (while engaged).
    pub standard: StandardLimits,
    /// Pipeline step, s (the smallest step used for the speed and acceleration).
    pub dt: f64,
}

/// Tick-level checks of the commanded and measured motion.
#[derive(Debug, Clone)]
pub struct Checks {
    limits: CheckLimits,
    prev_l: Option<(f64, [f64; 6])>,
    prev_v: Option<[f64; 6]>,
    over_since: Option<f64>,
    current_fe: f64,
    prev_fb: bool,
    /// Shortest and longest commanded length, m.
    pub length_range: (f64, f64),
    /// Largest commanded leg speed, m/s.
    pub max_leg_speed: f64,
    /// Largest commanded leg acceleration, m/s².
    pub max_leg_accel: f64,
    /// When the largest speed and acceleration occurred, s.
    pub max_at: (f64, f64),
    /// Smallest / largest commanded pose while engaged, per degree of freedom.
    pub pose_min: [f64; 6],
    /// See `pose_min`.
    pub pose_max: [f64; 6],
    /// Largest |commanded − measured| leg length, m.
    pub max_following_error: f64,
    /// When the following error fault would have tripped.
    pub following_fault_at: Option<f64>,
    /// Ticks whose command was not finite.
    pub non_finite_commands: u64,
    /// Ticks without feedback.
    pub missing_feedback: u64,
    /// Ticks whose measured lengths had no inverse solution.
    pub inverse_failures: u64,
    /// Ticks observed.
    pub ticks: u64,
}

impl Checks {
    /// Fresh checks against `limits`.
    pub fn new(limits: CheckLimits) -> Checks {
        Checks {
            limits,
            prev_l: None,
            prev_v: None,
            over_since: None,
            current_fe: 0.0,
            prev_fb: false,
            length_range: (f64::INFINITY, f64::NEG_INFINITY),
            max_leg_speed: 0.0,
            max_leg_accel: 0.0,
            max_at: (f64::NAN, f64::NAN),
            pose_min: [f64::INFINITY; 6],
            pose_max: [f64::NEG_INFINITY; 6],
            max_following_error: 0.0,
            following_fault_at: None,
            non_finite_commands: 0,
            missing_feedback: 0,
            inverse_failures: 0,
            ticks: 0,
        }
    }

    /// The limits checked.
    pub fn limits(&self) -> &CheckLimits {
        &self.limits
    }

    /// The following error of the last tick, m.
    pub fn current_following_error_m(&self) -> f64 {
        self.current_fe
    }

    /// One pipeline tick.
    pub fn observe(
        &mut self,
        t: f64,
        phase: f64,
        pose: &Pose,
        lengths: &[f64; 6],
        measured: Option<&[f64; 6]>,
        solved: bool,
    ) {
        self.ticks += 1;
        if !(lengths.iter().all(|l| l.is_finite()) && pose.is_finite()) {
            self.non_finite_commands += 1;
            return;
        }
        for &l in lengths {
            self.length_range.0 = self.length_range.0.min(l);
            self.length_range.1 = self.length_range.1.max(l);
        }
        if phase == super::in_process::phase::ENGAGED {
            for (k, v) in pose.to_array().into_iter().enumerate() {
                self.pose_min[k] = self.pose_min[k].min(v);
                self.pose_max[k] = self.pose_max[k].max(v);
            }
        }
        if let Some((t_prev, prev)) = self.prev_l {
            // The nominal step, or the actual one when rows are missing from a recording.
            let dt = (t - t_prev).max(self.limits.dt);
            let v: [f64; 6] = std::array::from_fn(|i| (lengths[i] - prev[i]) / dt);
            for &vi in &v {
                if vi.abs() > self.max_leg_speed {
                    self.max_leg_speed = vi.abs();
                    self.max_at.0 = t;
                }
            }
            // Across a gap in a recording (ticks skipped after a stall) the acceleration is
            // not observable: restart the difference after it.
            let gap = t - t_prev > 1.5 * self.limits.dt;
            if let (Some(pv), false) = (self.prev_v, gap) {
                for i in 0..6 {
                    let a = ((v[i] - pv[i]) / dt).abs();
                    if a > self.max_leg_accel {
                        self.max_leg_accel = a;
                        self.max_at.1 = t;
                    }
                }
            }
            self.prev_v = if gap { None } else { Some(v) };
        }
        self.prev_l = Some((t, *lengths));
        match measured {
            // Before the first feedback (a daemon recording starts before the driver answers)
            // a missing sample is not a fault.
            None if self.prev_fb => self.missing_feedback += 1,
            None => {}
            Some(m) => {
                self.prev_fb = true;
                if !solved {
                    self.inverse_failures += 1;
                }
                let fe = m
                    .iter()
                    .zip(lengths.iter())
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, |acc: f64, e| {
                        if e.is_finite() {
                            acc.max(e)
                        } else {
                            f64::INFINITY
                        }
                    });
                self.current_fe = fe;
                self.max_following_error = self.max_following_error.max(fe);
                if fe > self.limits.following_error_m {
                    let since = *self.over_since.get_or_insert(t);
                    if t - since > self.limits.following_error_s
                        && self.following_fault_at.is_none()
                    {
                        self.following_fault_at = Some(t);
                    }
                } else {
                    self.over_since = None;
                }
            }
        }
    }

    /// Limit violations of the commanded motion, one line each (empty: none).
    pub fn violations(&self) -> Vec<String> {
        let l = &self.limits;
        let mut v = Vec::new();
        if self.length_range.0 < l.l_min - 1e-9 || self.length_range.1 > l.l_max + 1e-9 {
            v.push(format!(
                "actuator length {:.4}…{:.4} m outside [{:.4}, {:.4}] m",
                self.length_range.0, self.length_range.1, l.l_min, l.l_max
            ));
        }
        if self.max_leg_speed > l.velocity_mps * 1.001 {
            v.push(format!(
                "actuator speed {:.3} m/s above {:.3} m/s",
                self.max_leg_speed, l.velocity_mps
            ));
        }
        if self.max_leg_accel > l.accel_mps2 * 1.001 {
            v.push(format!(
                "actuator acceleration {:.3} m/s² above {:.3} m/s²",
                self.max_leg_accel, l.accel_mps2
            ));
        }
        for (k, r) in l.standard.position.iter().enumerate() {
            if self.pose_min[k].is_finite()
                && (self.pose_min[k] < r.neg - POSE_RANGE_SLACK
                    || self.pose_max[k] > r.pos + POSE_RANGE_SLACK)
            {
                v.push(format!(
                    "{} excursion {:.4}…{:.4} outside Table I [{:.4}, {:.4}]",
                    DOF_NAMES[k], self.pose_min[k], self.pose_max[k], r.neg, r.pos
                ));
            }
        }
        v
    }

    /// Faults (empty: none).
    pub fn faults(&self) -> Vec<String> {
        let mut f = Vec::new();
        if self.non_finite_commands > 0 {
            f.push(format!("{} non-finite commands", self.non_finite_commands));
        }
        if let Some(t) = self.following_fault_at {
            f.push(format!(
                "following error above {:.3} m for more than {:.3} s (at t = {t:.2} s)",
                self.limits.following_error_m, self.limits.following_error_s
            ));
        }
        if self.missing_feedback > 0 {
            f.push(format!("{} ticks without feedback", self.missing_feedback));
        }
        if self.inverse_failures > 0 {
            f.push(format!(
                "{} ticks whose measured lengths had no inverse solution",
                self.inverse_failures
            ));
        }
        f
    }
}

const DOF_NAMES: [&str; 6] = ["x", "y", "z", "psi", "theta", "phi"];

/// Fidelity of one cue channel while engaged (the statistics of
/// [`crate::flight::fidelity`], the same as `motiond replay --summary`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Fidelity {
    /// Channel name.
    pub name: &'static str,
    /// Unit of the RMS figures.
    pub unit: &'static str,
    /// Correlation of aircraft and felt cue (NaN without content or when felt is constant).
    pub correlation: f64,
    /// RMS of the aircraft cue's variation about its mean (its standard deviation), in `unit`.
    pub aircraft_rms: f64,
    /// RMS of (felt − aircraft), in `unit`.
    pub error_rms: f64,
    /// The whole statistics, SI units (m/s², rad/s).
    pub stats: ChannelStats,
    /// From SI to `unit`.
    pub scale: f64,
}

/// Per-channel fidelity from the recording's engaged rows (phase column 2, or every row with
/// both values when there is no phase column).
pub fn fidelity(table: &Table) -> Vec<Fidelity> {
    let channels = [
        ("f_x", "fxc", "fx_felt", "m/s²", 0),
        ("f_y", "fyc", "fy_felt", "m/s²", 1),
        ("f_z", "fzc", "fz_felt", "m/s²", 2),
        ("p", "p", "p_felt", "deg/s", 3),
        ("q", "q", "q_felt", "deg/s", 4),
        ("r", "r", "r_felt", "deg/s", 5),
    ];
    let phase = table.get("phase");
    let rate_hz = table
        .get("t")
        .filter(|t| t.len() > 1 && t[t.len() - 1] > t[0])
        .map(|t| (t.len() - 1) as f64 / (t[t.len() - 1] - t[0]))
        .unwrap_or(500.0);
    let thresholds = Thresholds::default();
    let mut out = Vec::new();
    for (name, a, f, unit, k) in channels {
        let (Some(a), Some(f)) = (table.get(a), table.get(f)) else {
            continue;
        };
        let (aircraft, felt): (Vec<f64>, Vec<f64>) = a
            .iter()
            .zip(f.iter())
            .enumerate()
            .filter(|(i, (x, y))| {
                x.is_finite()
                    && y.is_finite()
                    && phase.is_none_or(|p| p[*i] == super::in_process::phase::ENGAGED)
            })
            .map(|(_, (x, y))| (*x, *y))
            .unzip();
        if aircraft.is_empty() {
            continue;
        }
        let stats = channel_stats(k, &aircraft, &felt, rate_hz, &thresholds, true);
        let scale = display_scale(k);
        out.push(Fidelity {
            name,
            unit,
            correlation: stats.correlation.unwrap_or(f64::NAN),
            aircraft_rms: stats.input_std * scale,
            error_rms: stats.rms_error * scale,
            stats,
            scale,
        });
    }
    out
}

/// Table I position ranges in printable units (m, deg).
pub fn range_display(k: usize, r: &Range) -> (f64, f64, &'static str) {
    if k < 3 {
        (r.neg, r.pos, "m")
    } else {
        (r.neg.to_degrees(), r.pos.to_degrees(), "deg")
    }
}

/// The name of degree of freedom `k`.
pub fn dof_name(k: usize) -> &'static str {
    DOF_NAMES[k]
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> CheckLimits {
        CheckLimits {
            l_min: 2.6,
            l_max: 4.1,
            margin: 0.01,
            velocity_mps: 0.61,
            accel_mps2: 5.88,
            following_error_m: 0.05,
            following_error_s: 0.25,
            standard: StandardLimits::table_i(),
            dt: 0.01,
        }
    }

    #[test]
    fn checks_find_speed_and_following_faults() {
        let mut c = Checks::new(limits());
        let pose = Pose::NEUTRAL;
        // 1 m/s for a few ticks: a speed violation; measured 0.1 m behind for 0.3 s: a fault.
        for k in 0..40 {
            let l = 3.0 + 0.01 * k as f64;
            let m = [l - 0.1; 6];
            c.observe(k as f64 * 0.01, 2.0, &pose, &[l; 6], Some(&m), true);
        }
        assert!((c.max_leg_speed - 1.0).abs() < 1e-9);
        assert!(c.max_leg_accel < 1e-6);
        assert_eq!(c.violations().len(), 1, "{:?}", c.violations());
        assert!((c.max_following_error - 0.1).abs() < 1e-9);
        let at = c.following_fault_at.unwrap();
        assert!((at - 0.26).abs() < 1e-9, "{at}");
        assert_eq!(c.faults().len(), 1);
        // A 0.2 s gap in the rows (skipped ticks) is no acceleration.
        let mut g = Checks::new(limits());
        for (k, t) in [0.0, 0.01, 0.02, 0.22, 0.23, 0.24].into_iter().enumerate() {
            let l = if k < 3 { 3.0 } else { 3.1 + 0.001 * k as f64 };
            g.observe(t, 2.0, &pose, &[l; 6], None, true);
        }
        assert!(g.max_leg_accel < 1e-6, "{}", g.max_leg_accel);
        // 0.103 m over the 0.2 s gap.
        assert!(
            (g.max_leg_speed - 0.515).abs() < 1e-9,
            "{}",
            g.max_leg_speed
        );
        c.observe(0.5, 2.0, &pose, &[f64::NAN; 6], None, false);
        assert_eq!(c.faults().len(), 2);
    }

    #[test]
    fn a_pose_on_a_table_i_bound_passes_to_rounding_and_fails_past_it() {
        let phi_max = StandardLimits::table_i().position[5].pos;
        let at = |phi: f64| {
            let mut c = Checks::new(limits());
            let pose = Pose {
                phi,
                ..Pose::NEUTRAL
            };
            c.observe(0.0, 2.0, &pose, &[3.0; 6], None, true);
            c.violations()
        };
        assert!(at(phi_max + 3e-13).is_empty(), "{:?}", at(phi_max + 3e-13));
        assert_eq!(at(phi_max + 1e-6).len(), 1, "{:?}", at(phi_max + 1e-6));
        assert!(at(-phi_max - 3e-13).is_empty());
    }

    #[test]
    fn fidelity_of_identical_and_scaled_cues() {
        let t: Vec<f64> = (0..1000).map(|k| k as f64 * 0.01).collect();
        let a: Vec<f64> = t.iter().map(|v| v.sin()).collect();
        let half: Vec<f64> = a.iter().map(|v| 0.5 * v).collect();
        let table = Table::from_columns(vec![
            ("t".into(), t.clone()),
            ("fxc".into(), a.clone()),
            ("fx_felt".into(), a.clone()),
            ("fyc".into(), a.clone()),
            ("fy_felt".into(), half),
        ]);
        let f = fidelity(&table);
        assert_eq!(f.len(), 2);
        assert!((f[0].correlation - 1.0).abs() < 1e-12);
        assert!(f[0].error_rms < 1e-12);
        assert!((f[1].correlation - 1.0).abs() < 1e-9);
        let expected = (a.iter().map(|v| 0.25 * v * v).sum::<f64>() / a.len() as f64).sqrt();
        assert!((f[1].error_rms - expected).abs() < 1e-12);
    }

    #[test]
    fn recorder_round_trips_through_csv() {
        let mut r = Recorder::default();
        r.push(
            0.0,
            0.0,
            None,
            &Pose::NEUTRAL,
            &[3.0; 6],
            None,
            Some(&[3.1; 6]),
        );
        let dir = std::env::temp_dir().join(format!("motiond-rec-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("rec.csv");
        r.write_csv(&path).unwrap();
        let t = Table::read(&path).unwrap();
        assert_eq!(t.rows(), 1);
        assert_eq!(t.get("l3").unwrap()[0], 3.0);
        assert_eq!(t.get("l3_meas").unwrap()[0], 3.1);
        assert!(t.get("fxc").unwrap()[0].is_nan());
        assert!(t.get("x_meas").unwrap()[0].is_nan());
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

//! The engine's settings: the configuration's own sections, taken whole (one conversion from
//! [`Config`], no field-by-field copies), and what the supervisor and the limiter derive
//! from them (ticks on the fixed grid, the park pose, the command range).

use motiond_config::{Config, ConfigError, HostWatchdogSection, SafetySection};
use motiond_core::centroid::CentroidOffsets;
use motiond_core::cueing::{Algorithm, SelectedParamsError};
use motiond_core::kinematics;
use motiond_core::washout::{ParamsError, WashoutParams};
use motiond_core::{Geometry, Pose};

use crate::{LimiterParams, SupervisorParams};

/// Measured lengths may lie this far outside `[l_min, l_max]` (sensor noise at the end
/// stops) before the measured-length fault, m; the same tolerance as the inverse transform's.
pub const MEASURED_TOLERANCE_M: f64 = 5e-3;

/// Settings of the engine: the sections of a validated configuration that it reads.
#[derive(Debug, Clone, PartialEq)]
pub struct EngineParams {
    /// `pipeline.rate_hz`, Hz.
    pub rate_hz: f64,
    pub geometry: Geometry,
    /// `[cueing] algorithm`: the cueing algorithm the engine runs.
    pub cueing: Algorithm,
    /// `[washout]`: the Langley washout's parameters.
    pub washout: WashoutParams,
    /// Lever arms of the centroid transformation (`[centroid]`).
    pub offsets: CentroidOffsets,
    /// `[safety]`: command margin, limiter limits, following error, ramp times.
    pub safety: SafetySection,
    /// `[host_watchdog]`: host-loss timeout and cue fade.
    pub host_watchdog: HostWatchdogSection,
    /// `driver.feedback_timeout_ms`.
    pub feedback_timeout_ms: u64,
    /// `pipeline.overrun_fault_streak`.
    pub overrun_fault_streak: u32,
}

impl EngineParams {
    /// The settings of a validated configuration.
    pub fn from_config(c: &Config) -> Result<EngineParams, ConfigError> {
        Ok(EngineParams {
            rate_hz: f64::from(c.pipeline.rate_hz),
            geometry: c.geometry()?,
            cueing: c.cueing.algorithm,
            washout: c.washout,
            offsets: c.centroid,
            safety: c.safety.clone(),
            host_watchdog: c.host_watchdog.clone(),
            feedback_timeout_ms: c.driver.feedback_timeout_ms,
            overrun_fault_streak: c.pipeline.overrun_fault_streak,
        })
    }

    /// The Langley base of the seed (Table I limits, Table V washout) at 500 Hz with the
    /// default safety settings, 1 s ramps and a 0.5 s fade: what the unit tests and the
    /// allocation benchmark build on.
    pub fn example() -> EngineParams {
        EngineParams {
            rate_hz: 500.0,
            geometry: Geometry::langley_default(),
            cueing: Algorithm::Langley,
            washout: WashoutParams::table_v(),
            offsets: CentroidOffsets::default(),
            safety: SafetySection {
                engage_s: 1.0,
                park_s: 1.0,
                ..SafetySection::default()
            },
            host_watchdog: HostWatchdogSection {
                fade_s: 0.5,
                ..HostWatchdogSection::default()
            },
            feedback_timeout_ms: 200,
            overrun_fault_streak: 50,
        }
    }

    /// Ticks of the fixed grid in `seconds` (at least one).
    pub fn ticks(&self, seconds: f64) -> u64 {
        let t = (seconds * self.rate_hz).round();
        if t.is_finite() && t >= 1.0 {
            t as u64
        } else {
            1
        }
    }

    /// Ticks in `ms` milliseconds (at least one).
    pub fn ticks_ms(&self, ms: u64) -> u64 {
        self.ticks(ms as f64 / 1000.0)
    }

    /// The fixed step, s.
    pub fn dt_s(&self) -> f64 {
        1.0 / self.rate_hz
    }

    /// Host samples older than this are lost, s.
    pub fn host_timeout_s(&self) -> f64 {
        self.host_watchdog.timeout_ms as f64 / 1000.0
    }

    /// Feedback older than this is lost, s.
    pub fn feedback_timeout_s(&self) -> f64 {
        self.feedback_timeout_ms as f64 / 1000.0
    }

    /// The limiter's range and limits.
    pub fn limiter(&self) -> LimiterParams {
        LimiterParams {
            lo_m: self.geometry.l_min() + self.safety.length_margin_m,
            hi_m: self.geometry.l_max() - self.safety.length_margin_m,
            velocity_limit_mps: self.safety.velocity_limit_mps,
            accel_limit_mps2: self.safety.accel_limit_mps2,
            dt_s: self.dt_s(),
        }
    }

    /// The lowest allowed command range around `[l_min, l_max]` that measured lengths may
    /// span before the measured-length fault, m.
    pub fn measured_range_m(&self) -> (f64, f64) {
        (
            self.geometry.l_min() - MEASURED_TOLERANCE_M,
            self.geometry.l_max() + MEASURED_TOLERANCE_M,
        )
    }

    /// The park pose: every leg at the lowest allowed command.
    pub fn park_pose(&self) -> Pose {
        park_pose_at(&self.geometry, self.limiter().lo_m)
    }

    /// The supervisor's settings, in ticks.
    pub fn supervisor(&self) -> SupervisorParams {
        let s = &self.safety;
        SupervisorParams {
            engage_ticks: self.ticks(s.engage_s),
            park_ticks: self.ticks(s.park_s),
            park_coast_ticks: self.ticks(crate::supervisor::PARK_COAST_S),
            park_pose: self.park_pose(),
            feedback_timeout_ticks: self.ticks_ms(self.feedback_timeout_ms),
            following_error_m: s.following_error_m,
            following_error_ticks: self.ticks_ms(s.following_error_ms),
            overrun_fault_streak: u64::from(self.overrun_fault_streak).max(1),
            measured_range_m: self.measured_range_m(),
        }
    }

    /// Ticks of the host-loss cue fade.
    pub fn fade_ticks(&self) -> u64 {
        self.ticks(self.host_watchdog.fade_s)
    }
}

/// Why an engine cannot be built.
#[derive(Debug, thiserror::Error)]
pub enum EngineError {
    #[error("limiter settings are not usable: {0:?}")]
    Limiter(LimiterParams),
    #[error("washout: {0}")]
    Washout(#[from] ParamsError),
    /// The cueing algorithm given to `Engine::with_cueing` runs at another rate or for
    /// another base than the engine's settings.
    #[error("the cueing algorithm's {0} is not the engine's")]
    CueingMismatch(&'static str),
    /// The selected cueing algorithm refused its parameters (another than the washout).
    #[error("cueing: {0}")]
    Cueing(SelectedParamsError),
}

impl From<SelectedParamsError> for EngineError {
    fn from(e: SelectedParamsError) -> EngineError {
        match e {
            SelectedParamsError::Langley(e) => EngineError::Washout(e),
            other => EngineError::Cueing(other),
        }
    }
}

/// The park pose with every leg at `lo` (the lowest allowed command): straight below
/// neutral, found by bisection along heave between neutral and the `l_min` park pose.
pub fn park_pose_at(geometry: &Geometry, lo: f64) -> Pose {
    let shortest = |z: f64| {
        kinematics::lengths(geometry, &Pose { z, ..Pose::NEUTRAL })
            .iter()
            .fold(f64::INFINITY, |a, &b| a.min(b))
    };
    let (mut a, mut b) = (0.0, geometry.park_pose().z);
    if shortest(a) <= lo {
        return Pose::NEUTRAL;
    }
    for _ in 0..80 {
        let m = 0.5 * (a + b);
        if shortest(m) > lo {
            a = m;
        } else {
            b = m;
        }
    }
    Pose {
        z: a,
        ..Pose::NEUTRAL
    }
}

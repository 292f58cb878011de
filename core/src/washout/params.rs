//! Washout parameters: one typed struct, defaults = the seed's Table V in SI units.
//!
//! Units are in the field names or their doc comments. Table V's `b_1..b_3` are printed in
//! rad/sec but multiply position, so their unit is 1/s² (seed-notes.md, correction 5).
//!
//! Fields the seed uses but Table V does not list (the trim iteration's `τ`, the filtered
//! difference for `ṗ, q̇, ṙ`, and the two switches below) carry `#[serde(default)]`, so a
//! file with only Table V's entries still loads.
//!
//! [`WashoutParams::validate`] checks what does not depend on the step (finite, signs, every
//! filter and the tilt loop stable); [`WashoutParams::validate_for_rate`] adds the checks that
//! the fixed-step integration is stable at the chosen rate.

use serde::{Deserialize, Serialize};

use crate::G;

/// Why a parameter set is rejected.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamsError {
    /// A value is NaN or infinite.
    #[error("washout parameter `{field}` is not finite ({value})")]
    NotFinite { field: &'static str, value: f64 },
    /// A value that must be > 0 is not.
    #[error("washout parameter `{field}` must be positive, got {value}")]
    NotPositive { field: &'static str, value: f64 },
    /// A value that must be ≥ 0 is negative.
    #[error("washout parameter `{field}` must not be negative, got {value}")]
    Negative { field: &'static str, value: f64 },
    /// A scale factor on the position limits below 1 would brake beyond the predicted limit.
    #[error(
        "washout parameter `{field}` must be ≥ 1 (it divides the predicted limits), got {value}"
    )]
    LimitFactorBelowOne { field: &'static str, value: f64 },
    /// The tilt loop of one signal-shaping channel is unstable (Routh–Hurwitz).
    #[error(
        "signal-shaping channel `{channel}` is unstable: the tilt loop s³ + k1·g·k2 s² + k1·g s + \
         k1·g·k3 needs k1·g·k2 > k3 (k1·g·k2 = {lhs}, k3 = {k3})"
    )]
    UnstableShaping {
        channel: &'static str,
        lhs: f64,
        k3: f64,
    },
    /// A value lies outside its bounds.
    #[error("washout parameter `{field}` = {value} is outside [{min}, {max}]")]
    OutOfRange {
        field: &'static str,
        value: f64,
        min: f64,
        max: f64,
    },
    /// The pipeline rate is not a positive finite number inside the supported range.
    #[error("pipeline rate {rate_hz} Hz is outside the supported range [{min}, {max}] Hz")]
    BadRate { rate_hz: f64, min: f64, max: f64 },
    /// A block's fastest time scale is too short for the fixed step (explicit integration
    /// would lose accuracy or stability).
    #[error(
        "`{block}` is too fast for the step h = {step_s} s: its rate × h = {product:.3} exceeds {bound}"
    )]
    StepTooLarge {
        block: &'static str,
        step_s: f64,
        product: f64,
        bound: f64,
    },
}

/// Lowest and highest pipeline rates accepted by [`WashoutParams::validate_for_rate`], Hz.
pub const RATE_RANGE_HZ: (f64, f64) = (1.0, 20_000.0);

/// Largest `ω·h` accepted for any second-order block integrated by semi-implicit Euler
/// (it is stable up to ω·h = 2; 0.5 keeps the phase error small).
pub const MAX_OMEGA_STEP: f64 = 0.5;

/// Second-order high-pass on the vertical specific force about 1 g (Appendix B, "High-pass
/// filter"): `f_c,z = (k_z,1 f_s,z − 2 ξ_z,1 ω_n,z,1 ∫f_c,z − ω²_n,z,1 ∬f_c,z) / k_z,2`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VerticalHighPass {
    /// `k_z,1`, input gain (dimensionless).
    pub k_z1: f64,
    /// `k_z,2`, output divisor (dimensionless).
    pub k_z2: f64,
    /// `ξ_z,1`, damping ratio.
    pub xi_z1: f64,
    /// `ω_n,z,1`, natural frequency, rad/s.
    pub omega_n_z1_radps: f64,
}

/// Second-order low-pass on one horizontal specific-force channel (Appendix B, "Low-pass
/// filter"): `f̈* = k_1 ω_n² f_s − 2 ξ ω_n ḟ* − ω_n² f*`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LowPass {
    /// `k_θ,1` / `k_φ,1`, steady-state gain (dimensionless).
    pub k1: f64,
    /// `k_θ,2` / `k_φ,2`: listed in Table V (0.04) but used by no equation of Appendix B;
    /// kept so a Table V file round-trips, and documented as unused.
    pub k2: f64,
    /// `ξ_θ` / `ξ_φ`, damping ratio.
    pub xi: f64,
    /// `ω_n,θ` / `ω_n,φ`, natural frequency, rad/s.
    pub omega_n_radps: f64,
}

/// One channel of the signal-shaping network (Appendix B): `k1·(k2·e + ∫e + k3·∬e)` on its
/// error signal `e` (seed-notes.md, correction 4).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ShapingChannel {
    /// `k_·,1`, overall gain, (rad/s) per (m/s²)·s⁻¹, i.e. rad·s/m ("per m" in Table V).
    pub k1: f64,
    /// `k_·,2`, proportional time constant, s.
    pub k2_s: f64,
    /// `k_·,3`, double-integral gain, 1/s.
    pub k3_per_s: f64,
}

/// A classical-washout high-pass path for one horizontal specific-force channel (departure
/// from the seed, opt-in): `f_hp = gain · s² / (s² + 2ξω s + ω²) · f_c`, transformed to the
/// inertial frame and added to the translational acceleration command (before the
/// translational washout and braking), so onsets faster than the low-pass tilt are cued by
/// translation. `gain = 0` (the seed, `table-v`) switches it off exactly.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TranslationalHighPass {
    /// Gain (dimensionless); 0 = off.
    pub gain: f64,
    /// Damping ratio.
    pub xi: f64,
    /// Natural frequency, rad/s.
    pub omega_n_radps: f64,
}

impl TranslationalHighPass {
    /// The path switched off (the seed).
    pub const OFF: TranslationalHighPass = TranslationalHighPass {
        gain: 0.0,
        xi: 1.0,
        omega_n_radps: 1.0,
    };

    /// Whether the path contributes (gain > 0).
    pub fn is_on(&self) -> bool {
        self.gain > 0.0
    }

    /// As the equivalent vertical-channel block (the same second-order high-pass).
    pub fn as_high_pass(&self) -> VerticalHighPass {
        VerticalHighPass {
            k_z1: self.gain,
            k_z2: 1.0,
            xi_z1: self.xi,
            omega_n_z1_radps: self.omega_n_radps,
        }
    }
}

impl Default for TranslationalHighPass {
    fn default() -> TranslationalHighPass {
        TranslationalHighPass::OFF
    }
}

/// The full parameter set of the coordinated washout.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WashoutParams {
    /// The preset this set starts from (`"table-v"` or `"motiond-1"`): a configuration
    /// file's `[washout]` keys override that preset's values. Informational inside the
    /// pipeline.
    #[serde(default)]
    pub preset: Preset,
    /// Vertical channel high-pass (`k_z,1`, `ξ_z,1`, `ω_n,z,1`, `k_z,2`).
    pub vertical_high_pass: VerticalHighPass,
    /// Longitudinal low-pass (`k_θ,1`, `k_θ,2`, `ξ_θ`, `ω_n,θ`).
    pub low_pass_x: LowPass,
    /// Lateral low-pass (`k_φ,1`, `k_φ,2`, `ξ_φ`, `ω_n,φ`).
    pub low_pass_y: LowPass,
    /// Signal shaping, pitch channel on `f*_i,x` (`k_q,T,1..3`).
    pub shaping_pitch: ShapingChannel,
    /// Signal shaping, roll channel on `f*_i,y` (`k_p,T,1..3`).
    pub shaping_roll: ShapingChannel,
    /// Signal shaping, yaw channel on `f''_i,z = −gψ` (`k_r,1..3`).
    pub shaping_yaw: ShapingChannel,
    /// Aircraft angular-rate scale factors `[k_p, k_q, k_r]`.
    pub rate_scale: [f64; 3],
    /// Break frequencies `[ω_p, ω_q, ω_r]` of a first-order high-pass (rate washout) on the
    /// scaled aircraft rates, rad/s (departure, not in the seed; 0 = off, the seed). In the
    /// seed the scaled rate is integrated into the cab's angle and only the signal-shaping
    /// tilt loop brings it back; with a tilt-rate limit that loop returns at most that rate,
    /// so a sustained aircraft rate above it (an F-16's 8°/s pull) runs the angle into its
    /// range and the legs into their stroke, where the feasibility stage cuts it again and
    /// again (a ratchet at ≈ 1 Hz). The high-pass keeps the onset and bounds the angle a
    /// sustained rate adds to `k·ω_a/ω`.
    #[serde(default)]
    pub rate_washout_radps: [f64; 3],
    /// Translational washout damping `[a_1, a_2, a_3]`, 1/s.
    pub washout_a_per_s: [f64; 3],
    /// Translational washout stiffness `[b_1, b_2, b_3]`, 1/s² (Table V prints rad/sec).
    pub washout_b_per_s2: [f64; 3],
    /// Braking acceleration limits `[ẍ_l, ÿ_l, z̈_l]`, m/s².
    pub brake_accel_limit_mps2: [f64; 3],
    /// Braking gains `[C_1, C_2, C_3]`, 1/s.
    pub brake_gain_per_s: [f64; 3],
    /// Braking velocity limit `V_ℓ`, m/s: the position–velocity boundary is capped at
    /// `min(computed, V_ℓ)` (seed-notes.md, correction 9).
    pub brake_velocity_limit_mps: f64,
    /// Smooth braking's velocity band, m/s (departure, opt-in; 0 = the seed's law, every
    /// preset): while braking, the outward part of the acceleration demand fades out as the
    /// velocity passes the boundary by up to this much, so the soft limit is reached slowly
    /// and nothing is cut there in one step (`washout::braking`, "Smooth braking").
    #[serde(default)]
    pub brake_band_mps: f64,
    /// Smooth braking's boundary deceleration, m/s² (departure, opt-in; 0 = the braking
    /// acceleration limit, the seed): the position–velocity boundary `√(2 a (x_l − x_d))`
    /// uses `min(this, ẍ_l)`, so it bends down early and the approach to a limit is gentle.
    #[serde(default)]
    pub brake_boundary_accel_mps2: f64,
    /// `[x_LF, y_LF, z_LF]`, "LF scale factors on position limits" (see the braking module
    /// for the interpretation).
    pub limit_factor: [f64; 3],
    /// Translational lead, acceleration terms `[A_1, A_2, A_3]`, s².
    pub lead_accel_s2: [f64; 3],
    /// Translational lead, velocity terms `[B_1, B_2, B_3]`, s.
    pub lead_velocity_s: [f64; 3],
    /// Angular lead `[k_ψ,l, k_θ,l, k_φ,l]`, s.
    pub lead_angle_s: [f64; 3],
    /// Include the `f*_c,x`, `f*_c,y` contributions to `f_i,z` (the third row of
    /// `T·(f*_c,x, f*_c,y, ·)`). The seed neglects them ("because of the low-frequency
    /// content of these contributions"): default `false`. With a sustained tilt they add a
    /// low-frequency bias that the z washout (b_3) then has to absorb.
    #[serde(default)]
    pub include_low_pass_in_vertical: bool,
    /// Tilt coordination target. `false` (the seed): the low-frequency body vector is
    /// `(f*_c,x, f*_c,y, −g)`, so a sustained `f_x` is matched at `θ = atan(f_x/g)` (felt
    /// `g·sin θ`, 1.1 % short at 0.15 g). `true` (departure, opt-in): the vertical component
    /// is `−√(g² − f*_c,x² − f*_c,y²)`, so the tilt converges to `θ = asin(f_x/g)` and the
    /// felt horizontal force equals `f*_c` exactly.
    #[serde(default)]
    pub exact_tilt_coordination: bool,
    /// Trim option (hold mode) step parameter `τ`, m/s (seed symbol list: "parameter for trim
    /// option, m/sec"): `θ_j+1 = θ_j + f*_i,x·h/τ`. Not in Table V; the iteration is a
    /// first-order lag of time constant `τ/g` (2.0 s for the default 20 m/s), so the trim tilt
    /// rate starts at `f*_i,x/τ` (4.2 °/s for 0.15 g) and is independent of the rate.
    #[serde(default = "default_trim_tau")]
    pub trim_tau_mps: f64,
    /// The hold-mode iteration has converged when `|f*_i,x|` and `|f*_i,y|` are below this,
    /// m/s².
    #[serde(default = "default_trim_tolerance")]
    pub trim_tolerance_mps2: f64,
    /// Time constant of the filtered difference that derives `ṗ, q̇, ṙ` when the host does
    /// not send them, s (see `core::derivative`).
    #[serde(default = "default_rate_derivative_tau")]
    pub rate_derivative_tau_s: f64,
    /// Which translational limits braking works against (see [`LimitPrediction`]).
    #[serde(default)]
    pub limit_prediction: LimitPrediction,
    /// Limit on the tilt-coordination rates `|θ̇_T|`, `|φ̇_T|` of the signal-shaping network,
    /// rad/s (departure, not in the seed; `None` = no limit, the seed). The default preset
    /// uses 3°/s, the tilt rate that goes unnoticed (Groen & Bles 2004). While a channel is
    /// at the limit its integrators stop winding further in that direction. In a file:
    /// a number, or `"none"` (a missing key keeps the preset's value).
    #[serde(default, with = "super::optional_limit")]
    pub tilt_rate_limit_radps: Option<f64>,
    /// Tilt-loop decoupling time constant, s (departure, opt-in; 0 = the seed, every preset):
    /// the signal-shaping network's error signals see the attitude the rotational channel adds
    /// to the loop's own tilt through a first-order lag of this time constant, so the loop no
    /// longer cancels pitch- and roll-rate cues faster than that (`washout::tilt_decoupling`).
    #[serde(default)]
    pub rotation_decoupling_s: f64,
    /// Time constant of the first-order input filter on the host's specific force, rates
    /// and rate derivatives, s (departure; 0 = off, the seed). Removes the staircase of a
    /// 30–120 Hz host at the cost of `τ` of delay.
    #[serde(default)]
    pub input_filter_tau_s: f64,
    /// Longitudinal high-pass translational path (departure; off in the seed).
    #[serde(default)]
    pub high_pass_x: TranslationalHighPass,
    /// Lateral high-pass translational path (departure; off in the seed).
    #[serde(default)]
    pub high_pass_y: TranslationalHighPass,
}

/// A named, versioned parameter set. Any key set in a configuration file overrides its
/// preset's value.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub enum Preset {
    /// The seed's Table V and structure, bit-exact (no tilt-rate limit, no high-pass path):
    /// "by no means values that are recommended for motion simulation" (the seed), kept for
    /// reproducing it.
    #[serde(rename = "table-v")]
    TableV,
    /// motiond's first default (see [`WashoutParams::motiond_1`]): hand-searched, kept so
    /// that a configuration naming it keeps its motion.
    #[serde(rename = "motiond-1")]
    Motiond1,
    /// motiond's default (see [`WashoutParams::motiond_2`]): the output of one `motiond
    /// tune` command from `motiond-1` (README.md, "The washout's presets and the default").
    #[default]
    #[serde(rename = "motiond-2")]
    Motiond2,
}

impl Preset {
    /// Every preset, for listings.
    pub const ALL: [Preset; 3] = [Preset::TableV, Preset::Motiond1, Preset::Motiond2];

    /// The name used in configuration files.
    pub fn name(self) -> &'static str {
        match self {
            Preset::TableV => "table-v",
            Preset::Motiond1 => "motiond-1",
            Preset::Motiond2 => "motiond-2",
        }
    }

    /// The preset's version (bumped whenever its values change).
    pub fn version(self) -> u32 {
        match self {
            Preset::TableV => 1,
            Preset::Motiond1 => 1,
            Preset::Motiond2 => 1,
        }
    }

    /// From its name (`"default"` names the default preset).
    pub fn from_name(name: &str) -> Option<Preset> {
        match name {
            "table-v" => Some(Preset::TableV),
            "motiond-1" => Some(Preset::Motiond1),
            "motiond-2" | "default" => Some(Preset::Motiond2),
            _ => None,
        }
    }

    /// Its parameters.
    pub fn params(self) -> WashoutParams {
        match self {
            Preset::TableV => WashoutParams::table_v(),
            Preset::Motiond1 => WashoutParams::motiond_1(),
            Preset::Motiond2 => WashoutParams::motiond_2(),
        }
    }
}

/// The source of the translational position limits that braking uses at every step.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum LimitPrediction {
    /// The seed's Appendix A prediction from the longest and the shortest leg
    /// (`limits::predict_both`, ≈ 100 ns). It can be optimistic when a third leg reaches its
    /// end first (measured on the Langley base: up to 0.32 m near neutral, 2.4 m at the edge
    /// of the workspace); the LF divisors, the length guard and the daemon's output limiter
    /// absorb that.
    #[default]
    AppendixA,
    /// The exact first crossing of every leg along each axis (`limits::translation_limits`,
    /// ≈ 500 ns): never optimistic. A departure from the seed, opt-in.
    AllLegs,
}

fn default_trim_tau() -> f64 {
    20.0
}

fn default_trim_tolerance() -> f64 {
    1e-4
}

fn default_rate_derivative_tau() -> f64 {
    0.05
}

impl WashoutParams {
    /// Table V of the seed, in SI units.
    pub fn table_v() -> WashoutParams {
        WashoutParams {
            preset: Preset::TableV,
            vertical_high_pass: VerticalHighPass {
                k_z1: 0.8,
                k_z2: 1.0,
                xi_z1: 0.7,
                omega_n_z1_radps: 2.0,
            },
            low_pass_x: LowPass {
                k1: 1.0,
                k2: 0.04,
                xi: 0.028,
                omega_n_radps: 1.0,
            },
            low_pass_y: LowPass {
                k1: 1.0,
                k2: 0.04,
                xi: 0.028,
                omega_n_radps: 1.0,
            },
            shaping_pitch: ShapingChannel {
                k1: 0.105,
                k2_s: 3.8,
                k3_per_s: 0.01,
            },
            shaping_roll: ShapingChannel {
                k1: 0.105,
                k2_s: 3.8,
                k3_per_s: 0.01,
            },
            shaping_yaw: ShapingChannel {
                k1: 0.0131,
                k2_s: 3.8,
                k3_per_s: 0.05,
            },
            rate_scale: [0.7, 0.5, 0.5],
            rate_washout_radps: [0.0; 3],
            washout_a_per_s: [0.14, 0.14, 0.14],
            washout_b_per_s2: [0.01, 0.01, 0.01],
            brake_accel_limit_mps2: [5.8840, 5.8840, 7.8453],
            brake_gain_per_s: [2.0, 1.0, 2.0],
            brake_velocity_limit_mps: 0.3048,
            brake_band_mps: 0.0,
            brake_boundary_accel_mps2: 0.0,
            limit_factor: [2.5, 2.5, 3.0],
            lead_accel_s2: [0.0; 3],
            lead_velocity_s: [0.0; 3],
            lead_angle_s: [0.0; 3],
            include_low_pass_in_vertical: false,
            exact_tilt_coordination: false,
            trim_tau_mps: default_trim_tau(),
            trim_tolerance_mps2: default_trim_tolerance(),
            rate_derivative_tau_s: default_rate_derivative_tau(),
            limit_prediction: LimitPrediction::AppendixA,
            tilt_rate_limit_radps: None,
            rotation_decoupling_s: 0.0,
            input_filter_tau_s: 0.0,
            high_pass_x: TranslationalHighPass::OFF,
            high_pass_y: TranslationalHighPass::OFF,
        }
    }

    /// The default preset's parameters ([`Preset::default`]).
    pub fn motiond_default() -> WashoutParams {
        Preset::default().params()
    }

    /// The preset `motiond-1`: the seed's structure with damped filters, a 3°/s tilt-rate
    /// limit, the input filter and the classical high-pass translational path (lateral),
    /// hand-searched on the flights in `data/` (README.md says how).
    pub fn motiond_1() -> WashoutParams {
        // Found by a seeded random search (perturbations of the best so far, 100 candidates
        // × the six flights in `data/`, objective of README.md "The default washout") from
        // Table V with ξ = 0.7 and the departures switched on; values rounded to 3 digits.
        let mut p = WashoutParams::table_v();
        p.preset = Preset::Motiond1;
        p.rate_scale = [0.816, 0.736, 0.806];
        p.washout_a_per_s = [0.1, 0.1, 0.1];
        p.washout_b_per_s2 = [0.0279, 0.0279, 0.0279];
        p.limit_factor = [2.93, 2.93, 2.31];
        p.low_pass_x.xi = 0.594;
        p.low_pass_x.omega_n_radps = 3.0;
        p.low_pass_y.xi = 0.977;
        p.low_pass_y.omega_n_radps = 1.05;
        p.vertical_high_pass.k_z1 = 0.311;
        p.vertical_high_pass.omega_n_z1_radps = 0.397;
        p.vertical_high_pass.xi_z1 = 0.962;
        p.shaping_pitch.k1 = 0.4;
        p.shaping_pitch.k2_s = 1.27;
        p.shaping_roll.k1 = 0.0592;
        p.shaping_roll.k2_s = 2.68;
        p.tilt_rate_limit_radps = Some(crate::units::deg(3.0));
        p.input_filter_tau_s = 0.02;
        p.high_pass_x = TranslationalHighPass::OFF;
        p.high_pass_y = TranslationalHighPass {
            gain: 0.69,
            xi: 1.44,
            omega_n_radps: 0.3,
        };
        p
    }

    /// The preset `motiond-2` (the default): every value is the output of the `motiond tune`
    /// command in README.md ("The washout's presets and the default"), written to
    /// `config/presets/motiond-2.toml` with its objective and fidelity tables; a test checks
    /// that this function and that file agree, value for value.
    pub fn motiond_2() -> WashoutParams {
        WashoutParams {
            preset: Preset::Motiond2,
            vertical_high_pass: VerticalHighPass {
                k_z1: 0.17540499181334773,
                xi_z1: 1.4272769902107538,
                omega_n_z1_radps: 0.21381224876757213,
                k_z2: 1.0,
            },
            low_pass_x: LowPass {
                k1: 0.5820746371433647,
                k2: 0.04,
                xi: 1.0240812280288885,
                omega_n_radps: 3.4810330452763347,
            },
            low_pass_y: LowPass {
                k1: 1.1320976310319757,
                k2: 0.04,
                xi: 0.7684485626706807,
                omega_n_radps: 3.1150374476853946,
            },
            shaping_pitch: ShapingChannel {
                k1: 0.5925138978431033,
                k2_s: 9.453672796550592,
                k3_per_s: 0.06692315660716386,
            },
            shaping_roll: ShapingChannel {
                k1: 0.010924781812517246,
                k2_s: 7.756348183207763,
                k3_per_s: 0.01675790420056192,
            },
            shaping_yaw: ShapingChannel {
                k1: 0.0024310097730220236,
                k2_s: 11.608169635187208,
                k3_per_s: 0.0012654260603456474,
            },
            rate_scale: [0.7375680736886692, 0.6361491573523288, 1.0029301659714687],
            rate_washout_radps: [
                0.009184395552333573,
                0.028277633631207166,
                0.018336540578892446,
            ],
            washout_a_per_s: [
                0.07329556087434269,
                0.06422587707967466,
                0.07006229784998513,
            ],
            washout_b_per_s2: [
                0.003928240244061818,
                0.169702504792831,
                0.0025256212902815016,
            ],
            brake_accel_limit_mps2: [5.884, 5.884, 7.8453],
            brake_gain_per_s: [2.0, 1.0, 2.0],
            brake_velocity_limit_mps: 0.3048,
            brake_band_mps: 0.0,
            brake_boundary_accel_mps2: 0.0,
            limit_factor: [3.865319689632763, 3.6255920211057315, 2.5463433158194153],
            lead_accel_s2: [0.0, 0.0, 0.0],
            lead_velocity_s: [0.0, 0.0, 0.0],
            lead_angle_s: [0.0, 0.0, 0.0],
            include_low_pass_in_vertical: false,
            exact_tilt_coordination: false,
            trim_tau_mps: 20.0,
            trim_tolerance_mps2: 0.0001,
            rate_derivative_tau_s: 0.05,
            limit_prediction: LimitPrediction::AppendixA,
            tilt_rate_limit_radps: Some(0.05235987755982989),
            rotation_decoupling_s: 0.0,
            input_filter_tau_s: 0.02,
            high_pass_x: TranslationalHighPass {
                gain: 0.07550608833475082,
                xi: 1.841009460209885,
                omega_n_radps: 0.2705347136156541,
            },
            high_pass_y: TranslationalHighPass {
                gain: 0.7177121436977602,
                xi: 1.0556887824166445,
                omega_n_radps: 0.44059043026999983,
            },
        }
    }

    /// Checks that do not depend on the step: every value finite; gains, frequencies, damping
    /// ratios and limits positive; each filter stable; each signal-shaping tilt loop stable.
    pub fn validate(&self) -> Result<(), ParamsError> {
        let hp = &self.vertical_high_pass;
        finite("vertical_high_pass.k_z1", hp.k_z1)?;
        non_negative("vertical_high_pass.k_z1", hp.k_z1)?;
        // High-pass k_z,1 s²/(k_z,2 s² + 2ξω s + ω²): stable iff all coefficients > 0.
        positive("vertical_high_pass.k_z2", hp.k_z2)?;
        positive("vertical_high_pass.xi_z1", hp.xi_z1)?;
        positive("vertical_high_pass.omega_n_z1_radps", hp.omega_n_z1_radps)?;
        for lp in [&self.low_pass_x, &self.low_pass_y] {
            finite("low_pass.k1", lp.k1)?;
            non_negative("low_pass.k1", lp.k1)?;
            finite("low_pass.k2", lp.k2)?;
            positive("low_pass.xi", lp.xi)?;
            positive("low_pass.omega_n_radps", lp.omega_n_radps)?;
        }
        for (name, ch) in [
            ("shaping_pitch", &self.shaping_pitch),
            ("shaping_roll", &self.shaping_roll),
            ("shaping_yaw", &self.shaping_yaw),
        ] {
            positive("shaping.k1", ch.k1)?;
            positive("shaping.k2_s", ch.k2_s)?;
            finite("shaping.k3_per_s", ch.k3_per_s)?;
            non_negative("shaping.k3_per_s", ch.k3_per_s)?;
            // Linearised about level, e ≈ −g·angle, so the loop is
            // s³ + k1 g k2 s² + k1 g s + k1 g k3 = 0: Routh–Hurwitz needs k1 g k2 > k3.
            let lhs = ch.k1 * G * ch.k2_s;
            if lhs <= ch.k3_per_s {
                return Err(ParamsError::UnstableShaping {
                    channel: name,
                    lhs,
                    k3: ch.k3_per_s,
                });
            }
        }
        for v in self.rate_scale {
            finite("rate_scale", v)?;
            non_negative("rate_scale", v)?;
        }
        for v in self.rate_washout_radps {
            finite("rate_washout_radps", v)?;
            non_negative("rate_washout_radps", v)?;
        }
        // Zero is allowed (no translational washout on that axis: e.g. a heave channel that
        // is a pure high-pass); braking and the feasibility stage still hold the limits.
        for v in self.washout_a_per_s {
            finite("washout_a_per_s", v)?;
            non_negative("washout_a_per_s", v)?;
        }
        for v in self.washout_b_per_s2 {
            finite("washout_b_per_s2", v)?;
            non_negative("washout_b_per_s2", v)?;
        }
        for v in self.brake_accel_limit_mps2 {
            positive("brake_accel_limit_mps2", v)?;
        }
        for v in self.brake_gain_per_s {
            positive("brake_gain_per_s", v)?;
        }
        positive("brake_velocity_limit_mps", self.brake_velocity_limit_mps)?;
        finite("brake_band_mps", self.brake_band_mps)?;
        non_negative("brake_band_mps", self.brake_band_mps)?;
        finite("brake_boundary_accel_mps2", self.brake_boundary_accel_mps2)?;
        non_negative("brake_boundary_accel_mps2", self.brake_boundary_accel_mps2)?;
        for v in self.limit_factor {
            finite("limit_factor", v)?;
            if v < 1.0 {
                return Err(ParamsError::LimitFactorBelowOne {
                    field: "limit_factor",
                    value: v,
                });
            }
        }
        for v in self.lead_accel_s2 {
            finite("lead_accel_s2", v)?;
            non_negative("lead_accel_s2", v)?;
        }
        for v in self.lead_velocity_s {
            finite("lead_velocity_s", v)?;
            non_negative("lead_velocity_s", v)?;
        }
        for v in self.lead_angle_s {
            finite("lead_angle_s", v)?;
            non_negative("lead_angle_s", v)?;
        }
        positive("trim_tau_mps", self.trim_tau_mps)?;
        positive("trim_tolerance_mps2", self.trim_tolerance_mps2)?;
        positive("rate_derivative_tau_s", self.rate_derivative_tau_s)?;
        finite("input_filter_tau_s", self.input_filter_tau_s)?;
        non_negative("input_filter_tau_s", self.input_filter_tau_s)?;
        if self.input_filter_tau_s > 1.0 {
            return Err(ParamsError::OutOfRange {
                field: "input_filter_tau_s",
                value: self.input_filter_tau_s,
                min: 0.0,
                max: 1.0,
            });
        }
        finite("rotation_decoupling_s", self.rotation_decoupling_s)?;
        non_negative("rotation_decoupling_s", self.rotation_decoupling_s)?;
        if let Some(v) = self.tilt_rate_limit_radps {
            positive("tilt_rate_limit_radps", v)?;
        }
        for (name, hp) in [
            ("high_pass_x", &self.high_pass_x),
            ("high_pass_y", &self.high_pass_y),
        ] {
            finite(name, hp.gain)?;
            non_negative(name, hp.gain)?;
            positive(name, hp.xi)?;
            positive(name, hp.omega_n_radps)?;
        }
        self.check_bounds()
    }

    /// Every parameter against its plausible range, naming its key: a value outside cannot
    /// come from a sane configuration (e.g. `rate_scale[0] = 1e300` or a braking limit of
    /// 1e300 m/s² would be accepted as finite and positive, and leave the base at neutral
    /// with no cue).
    fn check_bounds(&self) -> Result<(), ParamsError> {
        let s = self;
        let (hp, lx, ly) = (&s.vertical_high_pass, &s.low_pass_x, &s.low_pass_y);
        let (sp, sr, sy) = (&s.shaping_pitch, &s.shaping_roll, &s.shaping_yaw);
        let bounds: [(&'static str, f64, f64, f64); 45] = [
            ("vertical_high_pass.k_z1", hp.k_z1, 0.0, 5.0),
            ("vertical_high_pass.k_z2", hp.k_z2, 0.05, 20.0),
            ("vertical_high_pass.xi_z1", hp.xi_z1, 0.0, 10.0),
            (
                "vertical_high_pass.omega_n_z1_radps",
                hp.omega_n_z1_radps,
                0.0,
                100.0,
            ),
            ("low_pass_x.k1", lx.k1, 0.0, 5.0),
            ("low_pass_x.k2", lx.k2, -1e3, 1e3),
            ("low_pass_x.xi", lx.xi, 0.0, 10.0),
            ("low_pass_x.omega_n_radps", lx.omega_n_radps, 0.0, 100.0),
            ("low_pass_y.k1", ly.k1, 0.0, 5.0),
            ("low_pass_y.k2", ly.k2, -1e3, 1e3),
            ("low_pass_y.xi", ly.xi, 0.0, 10.0),
            ("low_pass_y.omega_n_radps", ly.omega_n_radps, 0.0, 100.0),
            ("shaping_pitch.k1", sp.k1, 0.0, 10.0),
            ("shaping_pitch.k2_s", sp.k2_s, 0.0, 100.0),
            ("shaping_pitch.k3_per_s", sp.k3_per_s, 0.0, 100.0),
            ("shaping_roll.k1", sr.k1, 0.0, 10.0),
            ("shaping_roll.k2_s", sr.k2_s, 0.0, 100.0),
            ("shaping_roll.k3_per_s", sr.k3_per_s, 0.0, 100.0),
            ("shaping_yaw.k1", sy.k1, 0.0, 10.0),
            ("shaping_yaw.k2_s", sy.k2_s, 0.0, 100.0),
            ("shaping_yaw.k3_per_s", sy.k3_per_s, 0.0, 100.0),
            (
                "brake_velocity_limit_mps",
                s.brake_velocity_limit_mps,
                0.0,
                10.0,
            ),
            ("brake_band_mps", s.brake_band_mps, 0.0, 10.0),
            ("rotation_decoupling_s", s.rotation_decoupling_s, 0.0, 100.0),
            (
                "brake_boundary_accel_mps2",
                s.brake_boundary_accel_mps2,
                0.0,
                4.0 * G,
            ),
            ("trim_tau_mps", s.trim_tau_mps, 0.1, 1e3),
            ("trim_tolerance_mps2", s.trim_tolerance_mps2, 0.0, 1.0),
            ("rate_derivative_tau_s", s.rate_derivative_tau_s, 1e-3, 1.0),
            ("high_pass_x.gain", s.high_pass_x.gain, 0.0, 5.0),
            ("high_pass_x.xi", s.high_pass_x.xi, 0.0, 10.0),
            (
                "high_pass_x.omega_n_radps",
                s.high_pass_x.omega_n_radps,
                0.0,
                100.0,
            ),
            ("high_pass_y.gain", s.high_pass_y.gain, 0.0, 5.0),
            ("high_pass_y.xi", s.high_pass_y.xi, 0.0, 10.0),
            (
                "high_pass_y.omega_n_radps",
                s.high_pass_y.omega_n_radps,
                0.0,
                100.0,
            ),
            ("input_filter_tau_s", s.input_filter_tau_s, 0.0, 1.0),
            (
                "tilt_rate_limit_radps",
                s.tilt_rate_limit_radps.unwrap_or(0.1),
                0.0,
                1.0,
            ),
            ("rate_scale[0]", s.rate_scale[0], 0.0, 5.0),
            ("rate_scale[1]", s.rate_scale[1], 0.0, 5.0),
            ("rate_scale[2]", s.rate_scale[2], 0.0, 5.0),
            ("rate_washout_radps[0]", s.rate_washout_radps[0], 0.0, 10.0),
            ("rate_washout_radps[1]", s.rate_washout_radps[1], 0.0, 10.0),
            ("rate_washout_radps[2]", s.rate_washout_radps[2], 0.0, 10.0),
            ("limit_factor[0]", s.limit_factor[0], 1.0, 100.0),
            ("limit_factor[1]", s.limit_factor[1], 1.0, 100.0),
            ("limit_factor[2]", s.limit_factor[2], 1.0, 100.0),
        ];
        let arrays: [(&'static [&'static str; 3], [f64; 3], f64, f64); 7] = [
            (
                &[
                    "washout_a_per_s[0]",
                    "washout_a_per_s[1]",
                    "washout_a_per_s[2]",
                ],
                s.washout_a_per_s,
                0.0,
                100.0,
            ),
            (
                &[
                    "washout_b_per_s2[0]",
                    "washout_b_per_s2[1]",
                    "washout_b_per_s2[2]",
                ],
                s.washout_b_per_s2,
                0.0,
                100.0,
            ),
            (
                &[
                    "brake_accel_limit_mps2[0]",
                    "brake_accel_limit_mps2[1]",
                    "brake_accel_limit_mps2[2]",
                ],
                s.brake_accel_limit_mps2,
                0.0,
                4.0 * G,
            ),
            (
                &[
                    "brake_gain_per_s[0]",
                    "brake_gain_per_s[1]",
                    "brake_gain_per_s[2]",
                ],
                s.brake_gain_per_s,
                0.0,
                1e3,
            ),
            (
                &["lead_accel_s2[0]", "lead_accel_s2[1]", "lead_accel_s2[2]"],
                s.lead_accel_s2,
                0.0,
                1.0,
            ),
            (
                &[
                    "lead_velocity_s[0]",
                    "lead_velocity_s[1]",
                    "lead_velocity_s[2]",
                ],
                s.lead_velocity_s,
                0.0,
                1.0,
            ),
            (
                &["lead_angle_s[0]", "lead_angle_s[1]", "lead_angle_s[2]"],
                s.lead_angle_s,
                0.0,
                1.0,
            ),
        ];
        let flat = arrays
            .iter()
            .flat_map(|(keys, v, lo, hi)| (0..3).map(move |i| (keys[i], v[i], *lo, *hi)));
        for (field, value, min, max) in bounds.into_iter().chain(flat) {
            if !value.is_finite() {
                return Err(ParamsError::NotFinite { field, value });
            }
            if value < min || value > max {
                return Err(ParamsError::OutOfRange {
                    field,
                    value,
                    min,
                    max,
                });
            }
        }
        Ok(())
    }

    /// [`validate`](Self::validate) plus the checks for a fixed step `h = 1/rate_hz`: the rate
    /// inside [`RATE_RANGE_HZ`]; `ω·h ≤ 0.5` for the high-pass, the low-passes and the
    /// translational washouts; `k1·g·k2·h ≤ 0.5` for each tilt loop; `C·h ≤ 0.5` for braking;
    /// `g·h/τ ≤ 1` for the trim iteration (monotone convergence).
    pub fn validate_for_rate(&self, rate_hz: f64) -> Result<(), ParamsError> {
        self.validate()?;
        let (min, max) = RATE_RANGE_HZ;
        if !(rate_hz.is_finite() && (min..=max).contains(&rate_hz)) {
            return Err(ParamsError::BadRate { rate_hz, min, max });
        }
        let h = 1.0 / rate_hz;
        let hp = &self.vertical_high_pass;
        // Fastest root of k2 s² + 2ξω s + ω² (for ξ > 1 the fast root is above ω).
        let hp_fast = second_order_fastest(hp.omega_n_z1_radps, hp.xi_z1) / hp.k_z2.min(1.0);
        step_check("vertical_high_pass", hp_fast, h, MAX_OMEGA_STEP)?;
        for (name, lp) in [
            ("low_pass_x", &self.low_pass_x),
            ("low_pass_y", &self.low_pass_y),
        ] {
            step_check(
                name,
                second_order_fastest(lp.omega_n_radps, lp.xi),
                h,
                MAX_OMEGA_STEP,
            )?;
        }
        for (name, ch) in [
            ("shaping_pitch", &self.shaping_pitch),
            ("shaping_roll", &self.shaping_roll),
            ("shaping_yaw", &self.shaping_yaw),
        ] {
            step_check(name, ch.k1 * G * ch.k2_s, h, MAX_OMEGA_STEP)?;
        }
        for k in 0..3 {
            let (a, b) = (self.washout_a_per_s[k], self.washout_b_per_s2[k]);
            // Roots of s² + a s + b; with b = 0 the fast one is −a.
            let fast = if b > 0.0 {
                second_order_fastest(b.sqrt(), a / (2.0 * b.sqrt()))
            } else {
                a
            };
            step_check("translational washout", fast, h, MAX_OMEGA_STEP)?;
            step_check("braking gain", self.brake_gain_per_s[k], h, MAX_OMEGA_STEP)?;
        }
        step_check("trim iteration (g/τ)", G / self.trim_tau_mps, h, 1.0)?;
        for (name, hp) in [
            ("high_pass_x", &self.high_pass_x),
            ("high_pass_y", &self.high_pass_y),
        ] {
            step_check(
                name,
                second_order_fastest(hp.omega_n_radps, hp.xi),
                h,
                MAX_OMEGA_STEP,
            )?;
        }
        Ok(())
    }
}

/// Magnitude of the fastest root of `s² + 2ξω s + ω²`, rad/s.
fn second_order_fastest(omega: f64, xi: f64) -> f64 {
    if xi > 1.0 {
        omega * (xi + (xi * xi - 1.0).sqrt())
    } else {
        omega
    }
}

fn finite(field: &'static str, value: f64) -> Result<(), ParamsError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(ParamsError::NotFinite { field, value })
    }
}

fn positive(field: &'static str, value: f64) -> Result<(), ParamsError> {
    finite(field, value)?;
    if value > 0.0 {
        Ok(())
    } else {
        Err(ParamsError::NotPositive { field, value })
    }
}

fn non_negative(field: &'static str, value: f64) -> Result<(), ParamsError> {
    if value >= 0.0 {
        Ok(())
    } else {
        Err(ParamsError::Negative { field, value })
    }
}

fn step_check(block: &'static str, rate: f64, h: f64, bound: f64) -> Result<(), ParamsError> {
    let product = rate * h;
    if product <= bound {
        Ok(())
    } else {
        Err(ParamsError::StepTooLarge {
            block,
            step_s: h,
            product,
            bound,
        })
    }
}

/// The default preset's parameters ([`Preset::default`]).
impl Default for WashoutParams {
    fn default() -> WashoutParams {
        Preset::default().params()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn table_v_is_valid_from_30_hz_to_2_khz() {
        let p = WashoutParams::table_v();
        for rate in [30.0, 32.0, 60.0, 500.0, 1000.0, 2000.0] {
            assert_eq!(p.validate_for_rate(rate), Ok(()), "rate {rate}");
        }
    }

    #[test]
    fn rejects_bad_values_with_typed_errors() {
        let mut p = WashoutParams::table_v();
        p.low_pass_x.xi = f64::NAN;
        assert!(matches!(p.validate(), Err(ParamsError::NotFinite { .. })));
        let mut p = WashoutParams::table_v();
        p.vertical_high_pass.xi_z1 = -0.1;
        assert!(matches!(p.validate(), Err(ParamsError::NotPositive { .. })));
        let mut p = WashoutParams::table_v();
        p.limit_factor[2] = 0.5;
        assert!(matches!(
            p.validate(),
            Err(ParamsError::LimitFactorBelowOne { .. })
        ));
        let mut p = WashoutParams::table_v();
        p.shaping_pitch.k3_per_s = 10.0; // k1 g k2 = 3.91 < 10: unstable tilt loop
        assert!(matches!(
            p.validate(),
            Err(ParamsError::UnstableShaping {
                channel: "shaping_pitch",
                ..
            })
        ));
        let mut p = WashoutParams::table_v();
        p.lead_angle_s[0] = -1.0;
        assert!(matches!(p.validate(), Err(ParamsError::Negative { .. })));
        let p = WashoutParams::table_v();
        assert!(matches!(
            p.validate_for_rate(0.0),
            Err(ParamsError::BadRate { .. })
        ));
        assert!(matches!(
            p.validate_for_rate(f64::INFINITY),
            Err(ParamsError::BadRate { .. })
        ));
        let mut p = WashoutParams::table_v();
        p.vertical_high_pass.omega_n_z1_radps = 40.0; // ω h = 1.33 at 30 Hz
        assert!(matches!(
            p.validate_for_rate(30.0),
            Err(ParamsError::StepTooLarge { .. })
        ));
        assert_eq!(p.validate_for_rate(500.0), Ok(()));
    }

    #[test]
    fn absurd_values_are_refused_naming_their_key() {
        type Set = fn(&mut WashoutParams);
        let cases: [(&str, Set); 5] = [
            ("rate_scale[0]", |p| p.rate_scale[0] = 1e300),
            ("brake_accel_limit_mps2[1]", |p| {
                p.brake_accel_limit_mps2[1] = 1e300
            }),
            ("lead_angle_s[0]", |p| p.lead_angle_s[0] = 1e300),
            ("rate_derivative_tau_s", |p| {
                p.rate_derivative_tau_s = 1e-300
            }),
            ("high_pass_y.gain", |p| p.high_pass_y.gain = 50.0),
        ];
        for (key, set) in cases {
            let mut p = WashoutParams::default();
            set(&mut p);
            let e = p.validate().unwrap_err();
            assert!(e.to_string().contains(key), "{key}: {e}");
        }
        for p in Preset::ALL {
            assert_eq!(p.params().validate_for_rate(500.0), Ok(()), "{}", p.name());
        }
    }

    #[test]
    fn a_table_v_only_toml_still_loads_with_defaults_for_new_fields() {
        let mut v = toml::Table::try_from(WashoutParams::table_v()).unwrap();
        for k in [
            "include_low_pass_in_vertical",
            "exact_tilt_coordination",
            "trim_tau_mps",
            "trim_tolerance_mps2",
            "rate_derivative_tau_s",
        ] {
            assert!(v.remove(k).is_some(), "{k}");
        }
        let back: WashoutParams = toml::Value::Table(v).try_into().unwrap();
        assert_eq!(back, WashoutParams::table_v());
    }
}

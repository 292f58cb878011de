//! The search space: the washout parameters that matter, each with its bounds and scale.
//!
//! The optimizer works on one coordinate `u ∈ [0, 1]` per parameter (values outside are
//! reflected back, so the search is unconstrained); `u` maps to the value linearly or
//! logarithmically between the bounds. The bounds keep every parameter positive where the
//! washout needs it and inside the ranges where the filters are stable at 500 Hz; what the
//! bounds cannot express alone (the Routh–Hurwitz condition `k1·g·k2 > k3` of a tilt loop,
//! `ω·h ≤ 0.5` of a fast filter at a low rate) is checked on every candidate by
//! [`WashoutParams::validate_for_rate`], and a candidate that fails is rejected.

use motiond_core::washout::WashoutParams;

/// How a coordinate maps to the value.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Scale {
    /// `lo + u·(hi − lo)`.
    Linear,
    /// `lo·(hi/lo)^u` (both bounds > 0).
    Log,
}

/// One tunable parameter.
#[derive(Debug, Clone, Copy)]
pub struct Param {
    /// Its key in a parameter file (`low_pass_x.xi`, `rate_scale[0]`).
    pub name: &'static str,
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    pub scale: Scale,
    /// What it is, for `--list`.
    pub what: &'static str,
    get: fn(&WashoutParams) -> f64,
    set: fn(&mut WashoutParams, f64),
}

impl Param {
    /// Its value in `p`.
    pub fn get(&self, p: &WashoutParams) -> f64 {
        (self.get)(p)
    }

    /// Set it in `p`.
    pub fn set(&self, p: &mut WashoutParams, v: f64) {
        (self.set)(p, v)
    }

    /// The value of coordinate `u` (reflected into [0, 1]).
    pub fn value(&self, u: f64) -> f64 {
        let t = reflect(u);
        let v = match self.scale {
            Scale::Linear => self.lo + t * (self.hi - self.lo),
            Scale::Log => self.lo * (self.hi / self.lo).powf(t),
        };
        v.clamp(self.lo, self.hi)
    }

    /// The coordinate of value `v` (clamped into the bounds).
    pub fn coordinate(&self, v: f64) -> f64 {
        let v = if v.is_finite() {
            v.clamp(self.lo, self.hi)
        } else {
            self.lo
        };
        match self.scale {
            Scale::Linear => (v - self.lo) / (self.hi - self.lo),
            Scale::Log => (v / self.lo).ln() / (self.hi / self.lo).ln(),
        }
    }
}

/// `u` folded into [0, 1] by reflection at 0 and 1 (a triangle wave of period 2).
pub fn reflect(u: f64) -> f64 {
    if !u.is_finite() {
        return 0.5;
    }
    let r = u.rem_euclid(2.0);
    if r > 1.0 {
        2.0 - r
    } else {
        r
    }
}

macro_rules! param {
    ($name:literal, $lo:expr, $hi:expr, $scale:ident, $what:literal, $($field:tt)+) => {
        Param {
            name: $name,
            lo: $lo,
            hi: $hi,
            scale: Scale::$scale,
            what: $what,
            get: |p| p.$($field)+,
            set: |p, v| p.$($field)+ = v,
        }
    };
}

/// The default space, in `--list` order. Not tuned: the braking law and its limits (the
/// feasibility stage holds the real limits; smooth braking is [`opt_in`]), the lead (zero),
/// the tilt-rate limit (a perception limit, not a taste), the trim and derivative settings.
pub fn all() -> Vec<Param> {
    [
        &heave_and_tilt_filters()[..],
        &shaping_filters()[..],
        &rate_scales_and_translational_washout()[..],
        &rate_washouts()[..],
        &limit_factors_and_high_passes()[..],
    ]
    .concat()
}

/// Opt-in parameters: not in the default space (so a tune command's result does not change
/// with them), tuned only when named with `--param` (with `default` for the rest of the
/// space). Each is 0 (off, the seed) in every preset.
pub fn opt_in() -> Vec<Param> {
    vec![
        param!(
            "brake_band_mps",
            0.0,
            0.3,
            Linear,
            "smooth braking: band over which the outward demand fades past the boundary, m/s (0 = the seed's law)",
            brake_band_mps
        ),
        param!(
            "brake_boundary_accel_mps2",
            0.0,
            5.884,
            Linear,
            "smooth braking: deceleration of the braking boundary, m/s² (0 = the acceleration limit, the seed)",
            brake_boundary_accel_mps2
        ),
        param!(
            "rotation_decoupling_s",
            0.0,
            5.0,
            Linear,
            "tilt-loop decoupling: lag through which the shaping network sees the rotation cue, s (0 = the seed)",
            rotation_decoupling_s
        ),
    ]
}

/// The rate washout's break frequencies (0 = off: the scaled rate passes unchanged, and the
/// filter's response is continuous in ω down to 0, so the search can switch it off).
fn rate_washouts() -> [Param; 3] {
    [
        param!(
            "rate_washout_radps[0]",
            0.0,
            1.0,
            Linear,
            "roll rate washout ω_p, rad/s (0 = off)",
            rate_washout_radps[0]
        ),
        param!(
            "rate_washout_radps[1]",
            0.0,
            1.0,
            Linear,
            "pitch rate washout ω_q, rad/s (0 = off)",
            rate_washout_radps[1]
        ),
        param!(
            "rate_washout_radps[2]",
            0.0,
            1.0,
            Linear,
            "yaw rate washout ω_r, rad/s (0 = off)",
            rate_washout_radps[2]
        ),
    ]
}

/// The heave high-pass and the surge and sway tilt low-passes.
fn heave_and_tilt_filters() -> [Param; 9] {
    [
        param!(
            "vertical_high_pass.k_z1",
            0.1,
            1.5,
            Linear,
            "heave high-pass gain",
            vertical_high_pass.k_z1
        ),
        param!(
            "vertical_high_pass.xi_z1",
            0.3,
            2.0,
            Log,
            "heave high-pass damping",
            vertical_high_pass.xi_z1
        ),
        param!(
            "vertical_high_pass.omega_n_z1_radps",
            0.2,
            8.0,
            Log,
            "heave high-pass ω_n, rad/s",
            vertical_high_pass.omega_n_z1_radps
        ),
        param!(
            "low_pass_x.k1",
            0.2,
            1.2,
            Linear,
            "surge tilt low-pass gain",
            low_pass_x.k1
        ),
        param!(
            "low_pass_x.xi",
            0.02,
            2.0,
            Log,
            "surge tilt low-pass damping",
            low_pass_x.xi
        ),
        param!(
            "low_pass_x.omega_n_radps",
            0.2,
            6.0,
            Log,
            "surge tilt low-pass ω_n, rad/s",
            low_pass_x.omega_n_radps
        ),
        param!(
            "low_pass_y.k1",
            0.2,
            1.2,
            Linear,
            "sway tilt low-pass gain",
            low_pass_y.k1
        ),
        param!(
            "low_pass_y.xi",
            0.02,
            2.0,
            Log,
            "sway tilt low-pass damping",
            low_pass_y.xi
        ),
        param!(
            "low_pass_y.omega_n_radps",
            0.2,
            6.0,
            Log,
            "sway tilt low-pass ω_n, rad/s",
            low_pass_y.omega_n_radps
        ),
    ]
}

/// The pitch, roll and yaw rate-shaping filters.
fn shaping_filters() -> [Param; 9] {
    [
        param!(
            "shaping_pitch.k1",
            0.01,
            1.0,
            Log,
            "pitch tilt loop gain, rad·s/m",
            shaping_pitch.k1
        ),
        param!(
            "shaping_pitch.k2_s",
            0.3,
            12.0,
            Log,
            "pitch tilt loop proportional, s",
            shaping_pitch.k2_s
        ),
        param!(
            "shaping_pitch.k3_per_s",
            0.001,
            0.3,
            Log,
            "pitch tilt loop double integral, 1/s",
            shaping_pitch.k3_per_s
        ),
        param!(
            "shaping_roll.k1",
            0.01,
            1.0,
            Log,
            "roll tilt loop gain, rad·s/m",
            shaping_roll.k1
        ),
        param!(
            "shaping_roll.k2_s",
            0.3,
            12.0,
            Log,
            "roll tilt loop proportional, s",
            shaping_roll.k2_s
        ),
        param!(
            "shaping_roll.k3_per_s",
            0.001,
            0.3,
            Log,
            "roll tilt loop double integral, 1/s",
            shaping_roll.k3_per_s
        ),
        param!(
            "shaping_yaw.k1",
            0.002,
            0.2,
            Log,
            "yaw loop gain, rad·s/m",
            shaping_yaw.k1
        ),
        param!(
            "shaping_yaw.k2_s",
            0.3,
            12.0,
            Log,
            "yaw loop proportional, s",
            shaping_yaw.k2_s
        ),
        param!(
            "shaping_yaw.k3_per_s",
            0.001,
            0.3,
            Log,
            "yaw loop double integral, 1/s",
            shaping_yaw.k3_per_s
        ),
    ]
}

/// The rate scales and the translational washout.
fn rate_scales_and_translational_washout() -> [Param; 9] {
    [
        param!(
            "rate_scale[0]",
            0.05,
            1.2,
            Linear,
            "roll rate scale k_p",
            rate_scale[0]
        ),
        param!(
            "rate_scale[1]",
            0.05,
            1.2,
            Linear,
            "pitch rate scale k_q",
            rate_scale[1]
        ),
        param!(
            "rate_scale[2]",
            0.05,
            1.2,
            Linear,
            "yaw rate scale k_r",
            rate_scale[2]
        ),
        param!(
            "washout_a_per_s[0]",
            0.02,
            4.0,
            Log,
            "x washout damping a_1, 1/s",
            washout_a_per_s[0]
        ),
        param!(
            "washout_a_per_s[1]",
            0.02,
            4.0,
            Log,
            "y washout damping a_2, 1/s",
            washout_a_per_s[1]
        ),
        param!(
            "washout_a_per_s[2]",
            0.02,
            4.0,
            Log,
            "z washout damping a_3, 1/s",
            washout_a_per_s[2]
        ),
        param!(
            "washout_b_per_s2[0]",
            0.002,
            4.0,
            Log,
            "x washout stiffness b_1, 1/s²",
            washout_b_per_s2[0]
        ),
        param!(
            "washout_b_per_s2[1]",
            0.002,
            4.0,
            Log,
            "y washout stiffness b_2, 1/s²",
            washout_b_per_s2[1]
        ),
        param!(
            "washout_b_per_s2[2]",
            0.002,
            4.0,
            Log,
            "z washout stiffness b_3, 1/s²",
            washout_b_per_s2[2]
        ),
    ]
}

/// The limit factors and the surge and sway high-passes.
fn limit_factors_and_high_passes() -> [Param; 9] {
    [
        param!(
            "limit_factor[0]",
            1.0,
            4.0,
            Linear,
            "x LF divisor of the predicted limits",
            limit_factor[0]
        ),
        param!(
            "limit_factor[1]",
            1.0,
            4.0,
            Linear,
            "y LF divisor of the predicted limits",
            limit_factor[1]
        ),
        param!(
            "limit_factor[2]",
            1.0,
            4.0,
            Linear,
            "z LF divisor of the predicted limits",
            limit_factor[2]
        ),
        param!(
            "high_pass_x.gain",
            0.0,
            1.2,
            Linear,
            "surge high-pass path gain (0 = off)",
            high_pass_x.gain
        ),
        param!(
            "high_pass_x.xi",
            0.3,
            2.0,
            Log,
            "surge high-pass damping",
            high_pass_x.xi
        ),
        param!(
            "high_pass_x.omega_n_radps",
            0.2,
            6.0,
            Log,
            "surge high-pass ω_n, rad/s",
            high_pass_x.omega_n_radps
        ),
        param!(
            "high_pass_y.gain",
            0.0,
            1.2,
            Linear,
            "sway high-pass path gain (0 = off)",
            high_pass_y.gain
        ),
        param!(
            "high_pass_y.xi",
            0.3,
            2.0,
            Log,
            "sway high-pass damping",
            high_pass_y.xi
        ),
        param!(
            "high_pass_y.omega_n_radps",
            0.2,
            6.0,
            Log,
            "sway high-pass ω_n, rad/s",
            high_pass_y.omega_n_radps
        ),
    ]
}

/// The chosen subset of the space (`names` empty: the default space [`all`]; `default`
/// names it too, next to [`opt_in`] parameters), or the first unknown name.
pub fn select(names: &[String]) -> Result<Vec<Param>, String> {
    let default = all();
    if names.is_empty() {
        return Ok(default);
    }
    let known = [&default[..], &opt_in()[..]].concat();
    let mut out = Vec::new();
    for n in names.iter().flat_map(|n| n.split(',')).map(str::trim) {
        if n.is_empty() {
            continue;
        }
        // `default` is the default space; a group name (`low_pass_x`) selects its members.
        let matching: Vec<Param> = if n == "default" {
            default.clone()
        } else {
            known
                .iter()
                .filter(|p| {
                    p.name == n
                        || p.name.starts_with(&format!("{n}."))
                        || p.name.starts_with(&format!("{n}["))
                })
                .copied()
                .collect()
        };
        if matching.is_empty() {
            return Err(n.to_string());
        }
        for p in matching {
            if !out.iter().any(|q: &Param| q.name == p.name) {
                out.push(p);
            }
        }
    }
    Ok(out)
}

/// The parameters of coordinates `u` on top of `base`.
pub fn apply(space: &[Param], base: &WashoutParams, u: &[f64]) -> WashoutParams {
    let mut p = *base;
    for (param, &x) in space.iter().zip(u) {
        param.set(&mut p, param.value(x));
    }
    p
}

/// The coordinates of `p`.
pub fn coordinates(space: &[Param], p: &WashoutParams) -> Vec<f64> {
    space.iter().map(|q| q.coordinate(q.get(p))).collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn coordinates_round_trip_and_reflect_into_the_bounds() {
        let space = [all(), opt_in()].concat();
        for preset in [WashoutParams::table_v(), WashoutParams::motiond_default()] {
            for q in &space {
                let v = q.get(&preset);
                assert!(
                    (q.lo..=q.hi).contains(&v),
                    "{}: {v} outside [{}, {}]",
                    q.name,
                    q.lo,
                    q.hi
                );
                let back = q.value(q.coordinate(v));
                assert!((back - v).abs() <= 1e-12 * v.abs().max(1.0), "{}", q.name);
            }
            let u = coordinates(&space, &preset);
            let back = apply(&space, &preset, &u);
            for q in &space {
                let (a, b) = (q.get(&back), q.get(&preset));
                assert!((a - b).abs() <= 1e-12 * b.abs().max(1.0), "{}", q.name);
            }
            assert_eq!(back.brake_gain_per_s, preset.brake_gain_per_s);
        }
        assert_eq!(reflect(1.25), 0.75);
        assert_eq!(reflect(-0.25), 0.25);
        assert_eq!(reflect(2.5), 0.5);
        assert_eq!(reflect(f64::NAN), 0.5);
        for q in &space {
            for u in [-3.7, -0.1, 0.0, 0.3, 1.0, 1.9, 7.2] {
                let v = q.value(u);
                assert!((q.lo..=q.hi).contains(&v), "{} at {u}: {v}", q.name);
            }
        }
    }

    #[test]
    fn every_bound_alone_is_valid_at_500_hz_from_both_presets() {
        for preset in [WashoutParams::table_v(), WashoutParams::motiond_default()] {
            for q in [all(), opt_in()].concat() {
                for v in [q.lo, q.hi] {
                    let mut p = preset;
                    q.set(&mut p, v);
                    // The tilt loops' Routh–Hurwitz condition couples k1, k2, k3: a corner can
                    // fail it (checked per candidate); every other bound alone is valid.
                    if q.name.starts_with("shaping_") {
                        continue;
                    }
                    assert_eq!(p.validate_for_rate(500.0), Ok(()), "{} = {v}", q.name);
                }
            }
        }
    }

    #[test]
    fn selection_by_name_and_group_and_unknown_names() {
        assert_eq!(select(&[]).unwrap().len(), all().len());
        let s = select(&["low_pass_x".into(), "rate_scale[2]".into()]).unwrap();
        let names: Vec<&str> = s.iter().map(|p| p.name).collect();
        assert_eq!(
            names,
            [
                "low_pass_x.k1",
                "low_pass_x.xi",
                "low_pass_x.omega_n_radps",
                "rate_scale[2]"
            ]
        );
        assert_eq!(select(&["rate_scale".into()]).unwrap().len(), 3);
        assert_eq!(select(&["low_pass_z".into()]).unwrap_err(), "low_pass_z");
        // Opt-in parameters only by name; `default` is the default space.
        assert!(all().iter().all(|p| !p.name.starts_with("brake_")));
        let s = select(&["default,brake_band_mps".into()]).unwrap();
        assert_eq!(s.len(), all().len() + 1);
        assert_eq!(s.last().map(|p| p.name), Some("brake_band_mps"));
        let s = select(&["brake_boundary_accel_mps2".into()]).unwrap();
        assert_eq!(s.len(), 1);
    }
}

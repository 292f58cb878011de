//! The inverse actuator extension transformation: six measured actuator lengths → pose, by
//! Newton–Raphson (seed, "Motion base position monitoring", and its ref. 1; the forward map
//! is eq. A1 with `T` of eq. A2).
//!
//! Each iteration evaluates eq. (A1) at the current estimate, forms the residual
//! `r_i = l_i(pose) − l_i,measured` and the Jacobian `J = ∂l/∂pose` (see
//! [`super::extension::jacobian`]), and takes the Newton step `J·Δ = −r`. Convergence is
//! declared when the **length** residual is within the tolerance (`max |r_i| ≤ tolerance_m`),
//! always measured at the pose that is returned (the solver never hands back a pose whose
//! lengths it has not checked), **and** the remaining pose error, estimated as `|J⁻¹·r|` with
//! the last factorization, is within the same tolerance in m and rad; if it is not, that
//! (chord) correction is applied and the lengths checked again.
//!
//! Speed (this runs every tick on the measured lengths): no allocation; the 6×6 system is
//! solved by a hand-written column-major LU with partial pivoting on plain arrays, fully
//! unrolled (one const-generic function per elimination step) with the row exchanges done by
//! selects, so the matrix stays addressed by constants; once the residual is below
//! `CHORD_BELOW_M` the step reuses the last factorization (a chord step) instead of
//! building and factoring a new Jacobian, and the final pose-error check reuses it too; the
//! Euler sines and cosines are updated by the angle-addition formulas with a short series for
//! the (small) Newton step instead of three `sin_cos` calls per iteration. Warm-started from
//! the previous tick's pose the solver takes 2–3 iterations to 1e-9 m.
//!
//! [`InverseTracker`] extrapolates the start from the last three solutions and carries the
//! last Jacobian factorization into the next tick: its iterations are chord steps (six
//! lengths and one back substitution each) as long as each shrinks the residual by at least
//! `CHORD_CONTRACTION`; a chord step that does not is followed by a Newton step with a
//! fresh factorization, and the carried one is dropped when the guess is more than
//! `REUSE_RADIUS` from where it was formed, after `REUSE_MAX_TICKS` ticks, on a reset
//! and after any error. The stopping rule is the same as for [`solve`] (the pose-error
//! estimate then uses the factorization in hand, whose chord contraction has been checked).
//!
//! Departures from the seed: ref. 1 does not give a stopping rule; here there are typed
//! errors for non-finite input, measured lengths outside the stroke, a near-singular Jacobian
//! (estimated from the pivots), divergence (the residual 2-norm failing to decrease) and the
//! iteration cap. A 6-6 base has several assembly modes for one set of lengths; Newton
//! converges to the one nearest the guess, which is why the guess must be the last solution
//! (the property tests show convergence to the right pose from 0.1 m / 5° away).

// Index loops over the fixed 6-vectors and 6×6 columns read like the equations they code.
#![allow(clippy::needless_range_loop)]

use crate::geometry::Geometry;
use crate::pose::Pose;
use crate::rotation::EulerTrig;

/// Settings of the Newton–Raphson iteration.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonOptions {
    /// Converged when every length residual is at most this (m) and the estimated remaining
    /// pose error is at most this in every component (m, rad).
    pub tolerance_m: f64,
    /// Newton steps allowed before [`InverseError::IterationLimit`].
    pub max_iterations: u32,
    /// Largest acceptable condition estimate of the Jacobian (ratio of the largest to the
    /// smallest pivot magnitude of its LU factorization); above it
    /// [`InverseError::NearSingular`].
    pub max_condition: f64,
    /// Largest translation change in one step, m; a longer step is scaled down (whole
    /// step, direction kept).
    pub max_step_m: f64,
    /// Largest attitude change in one step, rad; as for `max_step_m`.
    pub max_step_rad: f64,
    /// How far a measured length may lie outside `[l_min, l_max]` (sensor noise at the end
    /// stops) before [`InverseError::LengthOutOfRange`], m.
    pub length_margin_m: f64,
}

impl Default for NewtonOptions {
    fn default() -> NewtonOptions {
        NewtonOptions {
            tolerance_m: 1e-9,
            max_iterations: 10,
            max_condition: 1e6,
            max_step_m: 0.5,
            max_step_rad: 0.35,
            length_margin_m: 5e-3,
        }
    }
}

/// A converged solution.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InverseSolution {
    /// The pose whose lengths match the measured ones.
    pub pose: Pose,
    /// Newton steps taken (0 when the guess already matched).
    pub iterations: u32,
    /// `max_i |l_i(pose) − measured_i|` at `pose`, m.
    pub residual_m: f64,
}

/// Why no pose is returned.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum InverseError {
    #[error("{what} is not finite")]
    NotFinite { what: &'static str },
    #[error("invalid Newton options: {what}")]
    InvalidOptions { what: &'static str },
    #[error(
        "measured length of leg {leg} is {length} m, outside [{l_min}, {l_max}] m \
         (margin {margin} m)"
    )]
    LengthOutOfRange {
        leg: usize,
        length: f64,
        l_min: f64,
        l_max: f64,
        margin: f64,
    },
    #[error(
        "Jacobian near-singular at iteration {iteration} (condition estimate {condition:.3e})"
    )]
    NearSingular { iteration: u32, condition: f64 },
    #[error("Newton iteration diverged at iteration {iteration} (residual {residual_m:.3e} m)")]
    Diverged { iteration: u32, residual_m: f64 },
    #[error("no convergence in {iterations} iterations (residual {residual_m:.3e} m)")]
    IterationLimit { iterations: u32, residual_m: f64 },
}

/// Below this length residual (m) a step reuses the last Jacobian factorization (chord
/// step) instead of forming and factoring a new one.
const CHORD_BELOW_M: f64 = 1e-7;

/// A chord step is taken again only if the last one shrank the length residual (max norm)
/// by at least this factor; otherwise the Jacobian is formed and factored afresh.
const CHORD_CONTRACTION: f64 = 10.0;

/// Solve eq. (A1) backwards: the pose at which the six actuator lengths equal `measured`
/// (m), starting from `guess` (normally the previous solution).
pub fn solve(
    geometry: &Geometry,
    measured: &[f64; 6],
    guess: &Pose,
    options: &NewtonOptions,
) -> Result<InverseSolution, InverseError> {
    solve_with(
        geometry,
        measured,
        guess,
        options,
        &mut Factorization::default(),
    )
}

/// A Jacobian factorization carried from one solve to the next ([`InverseTracker`]).
#[derive(Debug, Clone, Default, PartialEq)]
struct Factorization {
    lu: Lu,
    /// `lu` holds the factored Jacobian at `at`.
    valid: bool,
    /// The pose at which the Jacobian in `lu` was formed.
    at: [f64; 6],
}

/// [`solve`], starting with the factorization `f` when it is valid (a chord step from the
/// first iteration), and leaving the last factorization in `f`.
fn solve_with(
    geometry: &Geometry,
    measured: &[f64; 6],
    guess: &Pose,
    options: &NewtonOptions,
    f: &mut Factorization,
) -> Result<InverseSolution, InverseError> {
    check_options(options)?;
    if !measured.iter().all(|l| l.is_finite()) {
        return Err(InverseError::NotFinite {
            what: "a measured length",
        });
    }
    if !guess.is_finite() {
        return Err(InverseError::NotFinite {
            what: "the starting pose",
        });
    }
    let (lo, hi) = (
        geometry.l_min() - options.length_margin_m,
        geometry.l_max() + options.length_margin_m,
    );
    for (i, &l) in measured.iter().enumerate() {
        if !(lo..=hi).contains(&l) {
            return Err(InverseError::LengthOutOfRange {
                leg: i + 1,
                length: l,
                l_min: geometry.l_min(),
                l_max: geometry.l_max(),
                margin: options.length_margin_m,
            });
        }
    }

    let joints = Joints::new(geometry);
    let mut x = guess.to_array();
    let mut trig = EulerTrig::new(x[3], x[4], x[5]);
    let mut eval = Eval::default();
    joints.evaluate(&x, &trig, &mut eval);
    let mut previous_r2 = f64::INFINITY;
    let mut previous_r_inf = f64::INFINITY;
    let mut iterations = 0u32;
    // The factorization of the last Jacobian, reused for chord steps and to estimate the
    // pose error at the end; a carried one (`f.valid` on entry) starts with a chord step.
    let carried = f.valid;
    let mut last_was_chord = false;
    loop {
        let mut r = [0.0; 6];
        let mut r_inf = 0.0f64;
        let mut r2 = 0.0;
        for i in 0..6 {
            r[i] = eval.lengths[i] - measured[i];
            r_inf = r_inf.max(r[i].abs());
            r2 += r[i] * r[i];
        }
        if !r2.is_finite() {
            return Err(InverseError::Diverged {
                iteration: iterations,
                residual_m: r_inf,
            });
        }
        let step = if r_inf <= options.tolerance_m {
            // Converged in length. The pose is within ≈ |J⁻¹·r| of the exact solution: with
            // the last factorization (a chord estimate, no new Jacobian) check that this is
            // within the tolerance too (m and rad), else take that step and check again.
            if r_inf == 0.0 {
                return Ok(converged(x, iterations, r_inf));
            }
            if !f.valid {
                refactor(f, &x, &eval, &trig, iterations, options)?;
            }
            let correction = f.lu.solve(&r);
            if correction.iter().all(|c| c.abs() <= options.tolerance_m) {
                return Ok(converged(x, iterations, r_inf));
            }
            if iterations >= options.max_iterations {
                return Err(InverseError::IterationLimit {
                    iterations,
                    residual_m: r_inf,
                });
            }
            last_was_chord = true;
            correction.map(|c| -c)
        } else {
            // A chord step that did not reduce the residual is retried as a Newton step; a
            // Newton step that did not is divergence.
            let chord_failed = last_was_chord && r2 >= previous_r2;
            if r2 >= previous_r2 && !chord_failed {
                return Err(InverseError::Diverged {
                    iteration: iterations,
                    residual_m: r_inf,
                });
            }
            if iterations >= options.max_iterations {
                return Err(InverseError::IterationLimit {
                    iterations,
                    residual_m: r_inf,
                });
            }
            // Newton step J·Δ = −r; with the previous Jacobian's factorization instead (a
            // chord step: the Jacobian has moved by O(previous step), so the step still
            // contracts by far more than needed) close to the solution (residual ≤
            // CHORD_BELOW_M), on the first step with a carried factorization, and after a
            // chord step that shrank the residual by at least CHORD_CONTRACTION.
            let chord = f.valid
                && !chord_failed
                && (r_inf <= CHORD_BELOW_M
                    || (carried && iterations == 0)
                    || (last_was_chord && r_inf * CHORD_CONTRACTION <= previous_r_inf));
            if !chord {
                refactor(f, &x, &eval, &trig, iterations, options)?;
            }
            last_was_chord = chord;
            limit_step(f.lu.solve(&r).map(|v| -v), options)
        };
        previous_r2 = r2;
        previous_r_inf = r_inf;
        for k in 0..6 {
            x[k] += step[k];
        }
        trig = advanced_trig(&trig, &x, &step);
        iterations += 1;
        joints.evaluate(&x, &trig, &mut eval);
    }
}

/// Largest extrapolated change (m or rad, any component) that [`InverseTracker`] adds to the
/// last solution; beyond it a lower-order guess is used (see [`InverseTracker`]).
pub const MAX_EXTRAPOLATION: f64 = 0.1;

/// [`InverseTracker`] starts from the last tick's Jacobian factorization (chord steps) only
/// while the guess is within this (m or rad, every component) of the pose it was formed at.
const REUSE_RADIUS: f64 = 0.05;

/// … and for at most this many ticks; then the first step forms a new one.
const REUSE_MAX_TICKS: u32 = 64;

/// The inverse transformation run tick after tick on the measured lengths: each solve starts
/// from the previous solution extrapolated quadratically from the last three
/// (`3·p[k−1] − 3·p[k−2] + p[k−3]`, i.e. the last change plus its change), which leaves a
/// third-order error (≈ jerk·dt³) instead of the second-order one of a linear extrapolation
/// (≈ a·dt², 0.6 mm at 0.6 g and 32 Hz) or the first-order one of the last pose (v·dt,
/// 19 mm at 0.61 m/s). When that extrapolation exceeds [`MAX_EXTRAPOLATION`] the linear one
/// is used, and when that does too, the last solution itself. The solve starts with chord
/// steps on the factorization carried from the previous ticks (see the module notes): 2–4
/// of them reach 1e-9 m at 32 Hz, 1–2 at 500 Hz.
///
/// After an error the extrapolation and the carried factorization are dropped and the next
/// tick starts from the last good solution.
#[derive(Debug, Clone, PartialEq)]
pub struct InverseTracker {
    options: NewtonOptions,
    last: Pose,
    change: Option<[f64; 6]>,
    /// The change before `change`.
    previous_change: Option<[f64; 6]>,
    /// The last Jacobian factorization, carried into the next tick.
    factorization: Factorization,
    /// Ticks since `factorization` was formed.
    age: u32,
}

impl InverseTracker {
    /// A tracker whose first solve starts from `start` (e.g. the park pose or neutral).
    pub fn new(start: Pose, options: NewtonOptions) -> InverseTracker {
        InverseTracker {
            options,
            last: start,
            change: None,
            previous_change: None,
            factorization: Factorization::default(),
            age: 0,
        }
    }

    /// Solve this tick's measured lengths.
    pub fn step(
        &mut self,
        geometry: &Geometry,
        measured: &[f64; 6],
    ) -> Result<InverseSolution, InverseError> {
        let last = self.last.to_array();
        let small = |d: &[f64; 6]| d.iter().all(|v| v.abs() <= MAX_EXTRAPOLATION);
        let extrapolation = match (self.change, self.previous_change) {
            (Some(d1), Some(d2)) => {
                let d: [f64; 6] = std::array::from_fn(|k| 2.0 * d1[k] - d2[k]);
                Some(if small(&d) { d } else { d1 })
            }
            (d1, _) => d1,
        };
        let guess = match extrapolation {
            Some(d) if small(&d) => Pose::from_array(std::array::from_fn(|k| last[k] + d[k])),
            _ => self.last,
        };
        // The carried factorization is used only near where it was formed, and for a
        // bounded number of ticks; the chord contraction test in the iteration decides
        // whether it is still good enough.
        let g = guess.to_array();
        let f = &mut self.factorization;
        f.valid = f.valid
            && self.age < REUSE_MAX_TICKS
            && (0..6).all(|k| (g[k] - f.at[k]).abs() <= REUSE_RADIUS);
        let before = f.at;
        let result = solve_with(geometry, measured, &guess, &self.options, f);
        self.age = if f.at == before { self.age + 1 } else { 0 };
        match result {
            Ok(s) => {
                let now = s.pose.to_array();
                self.previous_change = self.change;
                self.change = Some(std::array::from_fn(|k| now[k] - last[k]));
                self.last = s.pose;
                Ok(s)
            }
            Err(e) => {
                self.change = None;
                self.previous_change = None;
                self.factorization.valid = false;
                Err(e)
            }
        }
    }

    /// Take `pose` as this tick's solution without solving (the caller knows the lengths are
    /// its own, e.g. a command that is exactly the target's): the next solve extrapolates
    /// from it and may still reuse the carried factorization (it ages by one tick).
    pub fn accept(&mut self, pose: Pose) {
        let (now, last) = (pose.to_array(), self.last.to_array());
        self.previous_change = self.change;
        self.change = Some(std::array::from_fn(|k| now[k] - last[k]));
        self.last = pose;
        self.age = self.age.saturating_add(1);
    }

    /// Start again from `pose`, without extrapolation or a carried factorization.
    pub fn reset(&mut self, pose: Pose) {
        self.last = pose;
        self.change = None;
        self.previous_change = None;
        self.factorization.valid = false;
    }

    /// The last good solution (or the start pose).
    pub fn last(&self) -> Pose {
        self.last
    }
}

#[inline]
fn converged(x: [f64; 6], iterations: u32, residual_m: f64) -> InverseSolution {
    InverseSolution {
        pose: Pose::from_array(x),
        iterations,
        residual_m,
    }
}

/// Factor the Jacobian at the current estimate into `lu`, or the near-singularity error.
#[inline]
fn refactor(
    f: &mut Factorization,
    x: &[f64; 6],
    eval: &Eval,
    trig: &EulerTrig,
    iteration: u32,
    options: &NewtonOptions,
) -> Result<(), InverseError> {
    f.valid = false;
    f.at = *x;
    eval.jacobian(trig, &mut f.lu.a);
    match f.lu.factor() {
        Some(condition) if condition <= options.max_condition => {
            f.valid = true;
            Ok(())
        }
        Some(condition) => Err(InverseError::NearSingular {
            iteration,
            condition,
        }),
        None => Err(InverseError::NearSingular {
            iteration,
            condition: f64::INFINITY,
        }),
    }
}

fn check_options(o: &NewtonOptions) -> Result<(), InverseError> {
    let bad = |what| Err(InverseError::InvalidOptions { what });
    if !(o.tolerance_m.is_finite() && o.tolerance_m > 0.0) {
        return bad("tolerance_m must be positive and finite");
    }
    if o.max_condition.is_nan() || o.max_condition <= 1.0 {
        return bad("max_condition must exceed 1");
    }
    if !(o.max_step_m.is_finite() && o.max_step_m > 0.0) {
        return bad("max_step_m must be positive and finite");
    }
    if !(o.max_step_rad.is_finite() && o.max_step_rad > 0.0) {
        return bad("max_step_rad must be positive and finite");
    }
    if !(o.length_margin_m.is_finite() && o.length_margin_m >= 0.0) {
        return bad("length_margin_m must be non-negative and finite");
    }
    Ok(())
}

/// Scale the whole step down so no translation exceeds `max_step_m` and no angle
/// `max_step_rad`.
#[inline]
fn limit_step(step: [f64; 6], o: &NewtonOptions) -> [f64; 6] {
    let mut scale = 1.0f64;
    for (k, s) in step.iter().enumerate() {
        let cap = if k < 3 { o.max_step_m } else { o.max_step_rad };
        if s.abs() > cap {
            scale = scale.min(cap / s.abs());
        }
    }
    if scale < 1.0 {
        step.map(|s| s * scale)
    } else {
        step
    }
}

/// The joints as plain arrays (upper `D_i`, lower `F_i`).
struct Joints {
    upper: [[f64; 3]; 6],
    lower: [[f64; 3]; 6],
}

impl Joints {
    #[inline]
    fn new(g: &Geometry) -> Joints {
        Joints {
            upper: g.upper().map(|v| [v.x, v.y, v.z]),
            lower: g.lower().map(|v| [v.x, v.y, v.z]),
        }
    }

    /// Eq. (A1) at pose `x` with the sines and cosines `t` of its angles, into `out`.
    /// Always inlined: the caller then reads the lengths from registers rather than
    /// reloading, as vectors, what was just stored element by element.
    #[inline(always)]
    fn evaluate(&self, x: &[f64; 6], t: &EulerTrig, out: &mut Eval) {
        let m = t.rows();
        for i in 0..6 {
            let d = &self.upper[i];
            let f = &self.lower[i];
            // b_i = T·D_i (eq. A2 matrix), l⃗_i = b_i + R − F_i (eq. A1).
            let b = [
                m[0][0] * d[0] + m[0][1] * d[1] + m[0][2] * d[2],
                m[1][0] * d[0] + m[1][1] * d[1] + m[1][2] * d[2],
                m[2][0] * d[0] + m[2][1] * d[1] + m[2][2] * d[2],
            ];
            let l = [b[0] + x[0] - f[0], b[1] + x[1] - f[1], b[2] + x[2] - f[2]];
            out.lengths[i] = (l[0] * l[0] + l[1] * l[1] + l[2] * l[2]).sqrt();
            out.legs[i] = l;
            out.rotated[i] = b;
        }
    }
}

/// Legs at one estimate: lengths, leg vectors `l⃗_i`, rotated upper joints `T·D_i`.
#[derive(Default)]
struct Eval {
    lengths: [f64; 6],
    legs: [[f64; 3]; 6],
    rotated: [[f64; 3]; 6],
}

impl Eval {
    /// The Jacobian rows `[u_iᵀ, (b_i × u_i)·(e_ψ, e_θ, e_φ)]` (as in
    /// [`super::extension::jacobian`]), into `a` by columns (`a[dof][leg]`).
    #[inline]
    fn jacobian(&self, t: &EulerTrig, a: &mut [[f64; 6]; 6]) {
        // Inertial axes of the three Euler rotations: e_ψ = e_z, e_θ = Rz(ψ)·e_y,
        // e_φ = T·e_x.
        let e_theta = [-t.spsi, t.cpsi];
        let e_phi = [t.cpsi * t.cth, t.spsi * t.cth, -t.sth];
        for i in 0..6 {
            let inv = 1.0 / self.lengths[i];
            let l = &self.legs[i];
            let u = [l[0] * inv, l[1] * inv, l[2] * inv];
            let b = &self.rotated[i];
            let m = [
                b[1] * u[2] - b[2] * u[1],
                b[2] * u[0] - b[0] * u[2],
                b[0] * u[1] - b[1] * u[0],
            ];
            a[0][i] = u[0];
            a[1][i] = u[1];
            a[2][i] = u[2];
            a[3][i] = m[2];
            a[4][i] = m[0] * e_theta[0] + m[1] * e_theta[1];
            a[5][i] = m[0] * e_phi[0] + m[1] * e_phi[1] + m[2] * e_phi[2];
        }
    }
}

/// Steps below this (rad) update the sines and cosines by angle addition with a series;
/// larger ones compute them afresh.
const SERIES_MAX_RAD: f64 = 0.02;

/// The trig of `x` (= the previous pose + `step`): by angle addition when the angular
/// step is small (series to d⁷: error below 1e-19 for |d| ≤ 0.02), else afresh.
#[inline]
fn advanced_trig(t: &EulerTrig, x: &[f64; 6], step: &[f64; 6]) -> EulerTrig {
    if step[3].abs() > SERIES_MAX_RAD
        || step[4].abs() > SERIES_MAX_RAD
        || step[5].abs() > SERIES_MAX_RAD
    {
        return EulerTrig::new(x[3], x[4], x[5]);
    }
    let add = |s: f64, c: f64, d: f64| {
        // Multiplications by the reciprocals: no division on this path.
        let d2 = d * d;
        let sd =
            d * (1.0 - d2 * (1.0 / 6.0) * (1.0 - d2 * (1.0 / 20.0) * (1.0 - d2 * (1.0 / 42.0))));
        let cd = 1.0 - d2 * 0.5 * (1.0 - d2 * (1.0 / 12.0) * (1.0 - d2 * (1.0 / 30.0)));
        (s * cd + c * sd, c * cd - s * sd)
    };
    let (spsi, cpsi) = add(t.spsi, t.cpsi, step[3]);
    let (sth, cth) = add(t.sth, t.cth, step[4]);
    let (sphi, cphi) = add(t.sphi, t.cphi, step[5]);
    EulerTrig {
        spsi,
        cpsi,
        sth,
        cth,
        sphi,
        cphi,
    }
}

/// An in-place LU factorization with partial pivoting of a 6×6 matrix, stored by columns
/// (`a[col][row]`) like LAPACK's `getf2`, so the pivot search, the scaling and the
/// rank-one updates all run down contiguous columns. Rows are exchanged physically;
/// `swaps[k]` is the row exchanged with row `k` at step `k`.
#[derive(Debug, Clone, Default, PartialEq)]
struct Lu {
    a: [[f64; 6]; 6],
    swaps: [usize; 6],
    /// `1 / U[k][k]`: the back substitution multiplies instead of dividing.
    inv_diag: [f64; 6],
}

impl Lu {
    /// Factor `self.a` (column-major). Returns the condition estimate
    /// `max|pivot| / min|pivot|`, or `None` when a pivot is zero or not finite.
    ///
    /// One elimination step per column `K` as a const-generic function, so every loop has
    /// constant bounds and is unrolled completely, and the row exchange is done by selects
    /// rather than by indexing with the pivot row: every element is then addressed by
    /// constants, the matrix is kept in registers, and there are no stores of single
    /// elements that wider loads would have to wait for.
    #[inline]
    fn factor(&mut self) -> Option<f64> {
        let mut a = self.a;
        let mut max_pivot = 0.0f64;
        let mut min_pivot = f64::INFINITY;
        let ok = self.eliminate::<0>(&mut a, &mut max_pivot, &mut min_pivot)
            & self.eliminate::<1>(&mut a, &mut max_pivot, &mut min_pivot)
            & self.eliminate::<2>(&mut a, &mut max_pivot, &mut min_pivot)
            & self.eliminate::<3>(&mut a, &mut max_pivot, &mut min_pivot)
            & self.eliminate::<4>(&mut a, &mut max_pivot, &mut min_pivot)
            & self.eliminate::<5>(&mut a, &mut max_pivot, &mut min_pivot);
        self.a = a;
        // A failed step leaves a zero or non-finite pivot; the later steps then run on
        // garbage but cannot fault, and the result is discarded here.
        ok.then_some(max_pivot / min_pivot)
    }

    /// Step `K` of the LU factorization of `a`: pivot search down column `K`, row exchange,
    /// the multipliers, the rank-one update of the trailing columns. `false` when the pivot
    /// is zero or not finite.
    #[inline(always)]
    fn eliminate<const K: usize>(
        &mut self,
        a: &mut [[f64; 6]; 6],
        max_pivot: &mut f64,
        min_pivot: &mut f64,
    ) -> bool {
        let mut p = K;
        let mut best = a[K][K].abs();
        for row in (K + 1)..6 {
            let v = a[K][row].abs();
            if v > best {
                best = v;
                p = row;
            }
        }
        self.swaps[K] = p;
        // Exchange rows K and p in every column, by selects.
        for column in a.iter_mut() {
            let top = column[K];
            let mut picked = top;
            for row in (K + 1)..6 {
                let v = column[row];
                picked = if p == row { v } else { picked };
                column[row] = if p == row { top } else { v };
            }
            column[K] = picked;
        }
        // `!(best > 0)` also catches NaN; an infinite pivot is no better.
        let ok = best > 0.0 && best.is_finite();
        *max_pivot = max_pivot.max(best);
        *min_pivot = min_pivot.min(best);
        let inv = 1.0 / a[K][K];
        self.inv_diag[K] = inv;
        for row in (K + 1)..6 {
            a[K][row] *= inv;
        }
        let pivot_column = a[K];
        for col in (K + 1)..6 {
            let u = a[col][K];
            for row in (K + 1)..6 {
                a[col][row] -= u * pivot_column[row];
            }
        }
        ok
    }

    /// `A⁻¹·b`: the exchanges, then `L·y = P·b`, then `U·x = y` (unrolled and exchanged by
    /// selects like [`Lu::factor`]). Always inlined, so the result stays in registers.
    #[inline(always)]
    fn solve(&self, b: &[f64; 6]) -> [f64; 6] {
        let mut x = *b;
        self.exchange::<0>(&mut x);
        self.exchange::<1>(&mut x);
        self.exchange::<2>(&mut x);
        self.exchange::<3>(&mut x);
        self.exchange::<4>(&mut x);
        self.forward::<0>(&mut x);
        self.forward::<1>(&mut x);
        self.forward::<2>(&mut x);
        self.forward::<3>(&mut x);
        self.forward::<4>(&mut x);
        self.backward::<5>(&mut x);
        self.backward::<4>(&mut x);
        self.backward::<3>(&mut x);
        self.backward::<2>(&mut x);
        self.backward::<1>(&mut x);
        self.backward::<0>(&mut x);
        x
    }

    /// Step `K`'s row exchange applied to `x`, by selects (as in [`Lu::eliminate`]).
    #[inline(always)]
    fn exchange<const K: usize>(&self, x: &mut [f64; 6]) {
        let p = self.swaps[K];
        let top = x[K];
        let mut picked = top;
        for row in (K + 1)..6 {
            let v = x[row];
            picked = if p == row { v } else { picked };
            x[row] = if p == row { top } else { v };
        }
        x[K] = picked;
    }

    /// Forward substitution, column `K` of the unit lower triangle.
    #[inline(always)]
    fn forward<const K: usize>(&self, x: &mut [f64; 6]) {
        let v = x[K];
        for row in (K + 1)..6 {
            x[row] -= self.a[K][row] * v;
        }
    }

    /// Back substitution, column `K` of the upper triangle.
    #[inline(always)]
    fn backward<const K: usize>(&self, x: &mut [f64; 6]) {
        x[K] *= self.inv_diag[K];
        let v = x[K];
        for row in 0..K {
            x[row] -= self.a[K][row] * v;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematics::extension::{jacobian, lengths};

    fn pose() -> Pose {
        Pose {
            x: 0.21,
            y: -0.13,
            z: -0.2,
            psi: 0.08,
            theta: 0.11,
            phi: -0.07,
        }
    }

    #[test]
    fn gaussian_elimination_matches_nalgebra() {
        let g = Geometry::langley_default();
        let j = jacobian(&g, &pose());
        let b = [0.1, -0.2, 0.3, 0.05, -0.01, 0.2];
        let mut lu = Lu {
            a: std::array::from_fn(|col| std::array::from_fn(|row| j[(row, col)])),
            swaps: [0; 6],
            inv_diag: [0.0; 6],
        };
        let cond = lu.factor().unwrap();
        let x = lu.solve(&b);
        let reference = j.lu().solve(&nalgebra::Vector6::from(b)).unwrap();
        for k in 0..6 {
            assert!((x[k] - reference[k]).abs() < 1e-12);
        }
        assert!(cond > 1.0 && cond < 100.0, "condition estimate {cond}");
    }

    #[test]
    fn solves_from_neutral_and_reports_residual() {
        let g = Geometry::langley_default();
        let target = pose();
        let measured = lengths(&g, &target);
        let s = solve(&g, &measured, &Pose::NEUTRAL, &NewtonOptions::default()).unwrap();
        assert!(s.residual_m <= 1e-9);
        assert!(s.iterations >= 2 && s.iterations <= 6, "{}", s.iterations);
        for (a, b) in s.pose.to_array().iter().zip(target.to_array()) {
            assert!((a - b).abs() < 1e-9);
        }
        let check = lengths(&g, &s.pose);
        for i in 0..6 {
            assert!((check[i] - measured[i]).abs() <= s.residual_m + 1e-15);
        }
    }

    #[test]
    fn exact_guess_takes_no_iteration() {
        let g = Geometry::langley_default();
        let measured = lengths(&g, &pose());
        let s = solve(&g, &measured, &pose(), &NewtonOptions::default()).unwrap();
        assert_eq!(s.iterations, 0);
    }

    #[test]
    fn warm_start_from_previous_tick_takes_at_most_three_iterations() {
        let g = Geometry::langley_default();
        // 0.61 m/s and 15°/s (Table I velocity limits) for one 1/32 s tick.
        let dt = 1.0 / 32.0;
        let prev = pose();
        let next = Pose {
            x: prev.x + 0.61 * dt,
            y: prev.y - 0.61 * dt,
            z: prev.z + 0.61 * dt,
            psi: prev.psi + 15f64.to_radians() * dt,
            theta: prev.theta - 15f64.to_radians() * dt,
            phi: prev.phi + 15f64.to_radians() * dt,
        };
        let s = solve(&g, &lengths(&g, &next), &prev, &NewtonOptions::default()).unwrap();
        assert!(s.iterations <= 3, "{} iterations", s.iterations);
    }

    #[test]
    fn tracker_follows_a_trajectory_in_few_chord_iterations() {
        let g = Geometry::langley_default();
        let o = NewtonOptions::default();
        let pose_at = |k: usize| {
            let t = k as f64 / 32.0;
            Pose {
                x: 0.3 * (2.0 * t).sin(),
                y: 0.2 * (1.5 * t).cos(),
                z: -0.1 * (3.0 * t).sin(),
                psi: 0.1 * (1.2 * t).sin(),
                theta: 0.15 + 0.05 * (2.5 * t).sin(),
                phi: 0.08 * (1.7 * t).cos(),
            }
        };
        let mut tracker = InverseTracker::new(pose_at(0), o);
        let mut worst = 0;
        for k in 1..200 {
            let s = tracker.step(&g, &lengths(&g, &pose_at(k))).unwrap();
            for (a, b) in s.pose.to_array().iter().zip(pose_at(k).to_array()) {
                assert!((a - b).abs() <= 1e-9);
            }
            if k > 2 {
                worst = worst.max(s.iterations);
            }
        }
        // Chord steps on the carried factorization: more, cheaper iterations than Newton.
        assert!(worst <= 6, "worst {worst} iterations");
        // A bad tick is an error, and the tracker carries on from the last good pose.
        let mut bad = lengths(&g, &pose_at(200));
        bad[0] = f64::NAN;
        assert!(tracker.step(&g, &bad).is_err());
        assert!((tracker.last().x - pose_at(199).x).abs() <= 1e-9);
        let s = tracker.step(&g, &lengths(&g, &pose_at(200))).unwrap();
        assert!((s.pose.x - pose_at(200).x).abs() <= 1e-9);
    }

    /// Tick `k` at 500 Hz of a washout-like motion: sinusoids of 0.1–0.25 m and 0.05–0.1 rad
    /// on every axis, around a 0.15 rad pitch.
    fn washout_like_pose(k: usize) -> Pose {
        let t = k as f64 / 500.0;
        Pose {
            x: 0.25 * (3.1 * t).sin(),
            y: 0.2 * (2.5 * t + 1.0).sin(),
            z: -0.1 * (4.4 * t).sin(),
            psi: 0.1 * (1.9 * t).sin(),
            theta: 0.15 + 0.05 * (1.3 * t).sin(),
            phi: 0.1 * (3.8 * t).cos(),
        }
    }

    #[test]
    fn tracker_reuses_its_factorization_at_500_hz() {
        // 2 s at 500 Hz of a washout-like sinusoid: the Jacobian is formed afresh on few
        // ticks (the chord path does the work), and every pose is right to 1e-9.
        let g = Geometry::langley_default();
        let pose_at = washout_like_pose;
        let mut tracker = InverseTracker::new(pose_at(0), NewtonOptions::default());
        let mut fresh = 0;
        for k in 1..1000 {
            let s = tracker.step(&g, &lengths(&g, &pose_at(k))).unwrap();
            for (a, b) in s.pose.to_array().iter().zip(pose_at(k).to_array()) {
                assert!((a - b).abs() <= 1e-9);
            }
            if tracker.age == 0 {
                fresh += 1;
            }
        }
        assert!(fresh <= 50, "{fresh} of 999 ticks formed a new Jacobian");
        // A reset drops the carried factorization.
        tracker.reset(pose_at(999));
        assert!(!tracker.factorization.valid);
    }

    #[test]
    fn accepted_poses_keep_the_extrapolation_and_the_factorization() {
        // The engine's commanded-pose tracker: most ticks' poses are known (accepted), an
        // odd tick is solved, to 1e-13 m, warm from the accepted ones.
        let g = Geometry::langley_default();
        let pose_at = washout_like_pose;
        let o = NewtonOptions {
            tolerance_m: 1e-13,
            max_iterations: 20,
            ..NewtonOptions::default()
        };
        let mut tracker = InverseTracker::new(pose_at(0), o);
        let (mut solved, mut fresh, mut worst) = (0, 0, 0);
        for k in 1..1000 {
            if k % 7 != 0 {
                tracker.accept(pose_at(k));
                assert_eq!(tracker.last(), pose_at(k));
                continue;
            }
            let s = tracker.step(&g, &lengths(&g, &pose_at(k))).unwrap();
            for (a, b) in s.pose.to_array().iter().zip(pose_at(k).to_array()) {
                assert!((a - b).abs() <= 1e-12, "{a} {b}");
            }
            solved += 1;
            fresh += usize::from(tracker.age == 0);
            worst = worst.max(s.iterations);
        }
        assert_eq!(solved, 142);
        // The factorization is carried over the accepted ticks (it ages with them: a new
        // one every 64 ticks, about 1 in 9 solves, or when the chord steps stall); a reset
        // instead would form one for every solve.
        assert!(
            fresh <= 30,
            "{fresh} of {solved} solves formed a new Jacobian"
        );
        assert!(worst <= 6, "worst {worst} iterations");
    }

    #[test]
    fn typed_errors() {
        let g = Geometry::langley_default();
        let o = NewtonOptions::default();
        let good = lengths(&g, &pose());
        let mut nan = good;
        nan[2] = f64::NAN;
        assert!(matches!(
            solve(&g, &nan, &Pose::NEUTRAL, &o),
            Err(InverseError::NotFinite { .. })
        ));
        let bad_guess = Pose {
            x: f64::INFINITY,
            ..Pose::NEUTRAL
        };
        assert!(matches!(
            solve(&g, &good, &bad_guess, &o),
            Err(InverseError::NotFinite { .. })
        ));
        let mut long = good;
        long[4] = g.l_max() + 0.01;
        assert!(matches!(
            solve(&g, &long, &Pose::NEUTRAL, &o),
            Err(InverseError::LengthOutOfRange { leg: 5, .. })
        ));
        let capped = NewtonOptions {
            max_iterations: 1,
            ..o
        };
        assert!(matches!(
            solve(&g, &good, &Pose::NEUTRAL, &capped),
            Err(InverseError::IterationLimit { iterations: 1, .. })
        ));
        let strict = NewtonOptions {
            max_condition: 1.0 + 1e-9,
            ..o
        };
        assert!(matches!(
            solve(&g, &good, &Pose::NEUTRAL, &strict),
            Err(InverseError::NearSingular { iteration: 0, .. })
        ));
        let silly = NewtonOptions {
            tolerance_m: 0.0,
            ..o
        };
        assert!(matches!(
            solve(&g, &good, &Pose::NEUTRAL, &silly),
            Err(InverseError::InvalidOptions { .. })
        ));
    }

    #[test]
    fn wild_guesses_fail_with_typed_errors_never_a_wrong_pose() {
        // Random lengths in the stroke, random guesses far off (±2 m, ±1 rad): whatever is
        // returned as Ok must reproduce the lengths; the rest must be typed errors, and some
        // of them must fail (so this test can tell a solver that never reports failure).
        let g = Geometry::langley_default();
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64
        };
        let (mut ok, mut failed) = (0, 0);
        for _ in 0..400 {
            let l: [f64; 6] = std::array::from_fn(|_| g.l_min() + rnd() * g.stroke());
            let guess = Pose {
                x: 4.0 * (rnd() - 0.5),
                y: 4.0 * (rnd() - 0.5),
                z: 2.0 * (rnd() - 0.5),
                psi: 2.0 * (rnd() - 0.5),
                theta: 2.0 * (rnd() - 0.5),
                phi: 2.0 * (rnd() - 0.5),
            };
            match solve(&g, &l, &guess, &NewtonOptions::default()) {
                Ok(s) => {
                    ok += 1;
                    let c = lengths(&g, &s.pose);
                    for i in 0..6 {
                        assert!((c[i] - l[i]).abs() <= 1e-9);
                    }
                }
                Err(
                    InverseError::Diverged { .. }
                    | InverseError::IterationLimit { .. }
                    | InverseError::NearSingular { .. },
                ) => failed += 1,
                Err(e) => panic!("unexpected {e}"),
            }
        }
        assert!(ok > 300 && failed > 5, "ok {ok}, failed {failed}");
    }
}

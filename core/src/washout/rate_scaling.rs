//! Figure 4 blocks "scale airplane angular rates" and "sum of airplane and tilt rates".
//!
//! Seed Appendix B: `p'' = k_p p_a`, `q'' = k_q q_a`, `r'' = k_r r_a`; then
//! `p = p'' + p'`, `q = q'' + q'`, `r = r'' + r'`.
//!
//! Departure (opt-in, `rate_washout_radps`): [`RateWashout`], a first-order high-pass on the
//! scaled rates before the sum.

use nalgebra::Vector3;

/// `(p'', q'', r'') = (k_p p_a, k_q q_a, k_r r_a)`, rad/s.
#[inline]
pub fn scale_rates(k: [f64; 3], aircraft_rates: &Vector3<f64>) -> Vector3<f64> {
    // Seed Appendix B, scale airplane angular rates.
    Vector3::new(
        k[0] * aircraft_rates.x,
        k[1] * aircraft_rates.y,
        k[2] * aircraft_rates.z,
    )
}

/// First-order high-pass `ω_w` per axis on the scaled rates (departure, not in the seed):
/// `y_k = a·(y_{k−1} + x_k − x_{k−1})`, `a = 1/(1 + ω_w·h)` (backward Euler of
/// `s/(s + ω_w)`: stable for every `ω_w ≥ 0` and `h > 0`). An axis with `ω_w = 0` passes its
/// rate through unchanged, bit for bit (the seed).
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct RateWashout {
    last_in: [f64; 3],
    out: [f64; 3],
}

impl RateWashout {
    /// At rest: the next step's input is taken as a change from zero.
    pub fn reset(&mut self) {
        *self = RateWashout::default();
    }

    /// At the steady state of a constant input `x` (output zero on the axes that are on).
    pub fn set_steady(&mut self, x: &Vector3<f64>) {
        self.last_in = [x.x, x.y, x.z];
        self.out = [0.0; 3];
    }

    /// One step of the filter on the scaled rates `x`.
    #[inline]
    pub fn step(&mut self, omega_w: [f64; 3], x: &Vector3<f64>, h: f64) -> Vector3<f64> {
        let mut y = [x.x, x.y, x.z];
        for i in 0..3 {
            if omega_w[i] > 0.0 {
                let a = 1.0 / (1.0 + omega_w[i] * h);
                y[i] = a * (self.out[i] + y[i] - self.last_in[i]);
            }
        }
        self.last_in = [x.x, x.y, x.z];
        self.out = y;
        Vector3::new(y[0], y[1], y[2])
    }
}

/// Commanded cab body rates `(p, q, r) = (p'', q'', r'') + (p', q', r')`, rad/s.
#[inline]
pub fn sum_rates(scaled: &Vector3<f64>, tilt_body: &Vector3<f64>) -> Vector3<f64> {
    // Seed Appendix B, sum of airplane and tilt rates.
    scaled + tilt_body
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn off_is_the_identity_bit_for_bit() {
        let mut w = RateWashout::default();
        for k in 0..100 {
            let x = Vector3::new(0.1 * k as f64, -0.3, 1e-3 * (k * k) as f64);
            assert_eq!(w.step([0.0; 3], &x, 0.002), x);
        }
    }

    #[test]
    fn a_sustained_rate_decays_with_the_break_frequency_and_its_integral_is_bounded() {
        let (h, omega) = (0.002, 0.5);
        let mut w = RateWashout::default();
        let x = Vector3::new(0.0, 0.14, 0.0);
        let (mut angle, mut y) = (0.0, 0.0);
        for k in 0..(20.0 / h) as usize {
            y = w.step([0.0, omega, 0.0], &x, h).y;
            angle += y * h;
            if k == (2.0 / h) as usize - 1 {
                // e^{−ω t} at t = 2 s, to the backward-Euler discretisation.
                assert!((y / 0.14 - (-omega * 2.0f64).exp()).abs() < 1e-3, "{y}");
            }
        }
        assert!(y.abs() < 0.14 * 1e-4 * 1.0e2, "{y}");
        // ∫ x·e^{−ωt} dt → x/ω.
        assert!(
            (angle - 0.14 / omega).abs() < 0.01 * 0.14 / omega,
            "{angle}"
        );
    }
}

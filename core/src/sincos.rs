//! `sin` and `cos` of one angle, fast on the angles a motion base reaches.
//!
//! Written by hand because no maintained crate offers it: `f64::sin_cos` calls glibc's
//! `sincos` (≈ 9 ns here, with argument reduction valid for any angle), and every pose of
//! the kinematics needs three of them, which was half of the actuator extension
//! transformation's time. A base's Euler angles stay far inside ±π/4 (the Langley base
//! reaches about ±35° in ψ and ±30° in θ and φ), where no argument reduction is needed and the
//! fdlibm kernels `__kernel_sin`/`__kernel_cos` (Sun Microsystems, freely redistributable;
//! the same ones musl and the `libm` crate use after their reduction) are within one unit in
//! the last place. Outside ±π/4, or for non-finite input, this falls back to the standard
//! library, so the result is always as accurate as `f64::sin_cos` to about 1 ulp.

// The coefficients below are fdlibm's literals digit for digit (so they can be checked against
// k_sin.c and k_cos.c), more digits than an f64 holds.
#![allow(clippy::excessive_precision)]

/// The kernels' domain: |x| ≤ π/4.
const KERNEL_MAX: f64 = std::f64::consts::FRAC_PI_4;

/// Below 2⁻²⁷, `sin x = x` and `cos x = 1` to the last bit (fdlibm's shortcut; it also keeps
/// the sign of −0).
const TINY: f64 = 7.450_580_596_923_828e-9;

// fdlibm k_sin.c: sin(x) ≈ x + x³·(S1 + x²·(S2 + … + x²·S6)) on |x| ≤ π/4.
const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

// fdlibm k_cos.c: cos(x) ≈ 1 − x²/2 + x⁴·(C1 + x²·(C2 + … + x²·C6)) on |x| ≤ π/4.
const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// `(sin x, cos x)`: the fdlibm kernels on |x| ≤ π/4, `f64::sin_cos` elsewhere.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // NaN fails the comparison and goes to the standard library too.
    let ax = x.abs();
    if ax < TINY {
        (x, 1.0)
    } else if ax <= KERNEL_MAX {
        (kernel_sin(x), kernel_cos(x))
    } else {
        x.sin_cos()
    }
}

/// fdlibm `__kernel_sin(x, 0, 0)`.
#[inline(always)]
fn kernel_sin(x: f64) -> f64 {
    let z = x * x;
    let v = z * x;
    let r = S2 + z * (S3 + z * (S4 + z * (S5 + z * S6)));
    x + v * (S1 + z * r)
}

/// fdlibm `__kernel_cos(x, 0)`, with its split of `1 − x²/2` that keeps the result within
/// one ulp for |x| ≥ 0.3.
#[inline(always)]
fn kernel_cos(x: f64) -> f64 {
    let z = x * x;
    let r = z * (C1 + z * (C2 + z * (C3 + z * (C4 + z * (C5 + z * C6)))));
    let ax = x.abs();
    if ax < 0.3 {
        1.0 - (0.5 * z - z * r)
    } else {
        // qx: x/4 with the low 32 bits of its significand cleared, so `1 − qx` is exact.
        let qx = if ax > 0.78125 {
            0.28125
        } else {
            f64::from_bits((ax * 0.25).to_bits() & 0xFFFF_FFFF_0000_0000)
        };
        let hz = 0.5 * z - qx;
        let a = 1.0 - qx;
        a - (hz - z * r)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    /// Distance in units in the last place.
    fn ulps(a: f64, b: f64) -> u64 {
        if a == b {
            return 0;
        }
        let (a, b) = (a.to_bits() as i64, b.to_bits() as i64);
        a.abs_diff(b)
    }

    #[test]
    fn kernel_domain_within_one_ulp_of_the_standard_library() {
        // A dense sweep of the kernels' domain, both signs, and the domain's ends.
        let n = 200_000;
        let mut worst = (0u64, 0u64);
        for k in 0..=n {
            let x = -KERNEL_MAX + 2.0 * KERNEL_MAX * k as f64 / n as f64;
            let (s, c) = sin_cos(x);
            let (sr, cr) = x.sin_cos();
            worst.0 = worst.0.max(ulps(s, sr));
            worst.1 = worst.1.max(ulps(c, cr));
            assert!(
                (s - sr).abs() <= 2.3e-16 && (c - cr).abs() <= 2.3e-16,
                "x = {x}"
            );
        }
        assert!(
            worst.0 <= 1 && worst.1 <= 1,
            "worst ulps (sin, cos) {worst:?}"
        );
    }

    #[test]
    fn exact_at_zero_and_signs_follow_the_angle() {
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
        assert_eq!(sin_cos(-0.0).0.to_bits(), (-0.0f64).to_bits());
        let (s, c) = sin_cos(-0.5);
        assert!(s < 0.0 && c > 0.0);
    }

    #[test]
    fn outside_the_kernel_and_non_finite_use_the_standard_library() {
        for x in [1.0, -2.5, 10.0, 1e6, KERNEL_MAX * 1.000_001] {
            assert_eq!(sin_cos(x), x.sin_cos(), "x = {x}");
        }
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
        let (s, c) = sin_cos(f64::INFINITY);
        assert!(s.is_nan() && c.is_nan());
    }

    proptest! {
        #[test]
        fn pythagoras_holds(x in -1.0f64..1.0) {
            let (s, c) = sin_cos(x);
            prop_assert!((s * s + c * c - 1.0).abs() <= 4.5e-16);
        }
    }
}

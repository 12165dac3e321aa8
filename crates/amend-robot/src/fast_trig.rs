//! `sin_cos` for joint angles, about four times faster than `f64::sin_cos` here.
//!
//! Why by hand: forward kinematics needs one sine and cosine per joint, and `f64::sin_cos`
//! (two libm calls, about 20 ns per pair on the benchmark machine) alone would spend most of the
//! 150 ns budget for tip pose plus Jacobian. `amend bench kinematics` measures both.
//!
//! Method: Cody-Waite reduction by pi/2 with a three-part constant (each part has at most 33
//! significant bits, so `k * part` is exact for |k| < 2^20), then the fdlibm minimax polynomials
//! for sin and cos on [-pi/4, pi/4] (their published coefficients). Beyond |x| = 1e5 rad, where
//! the reduction would lose digits, it falls back to the standard library. Agreement with
//! `f64::sin_cos` is tested to 4e-16 absolute.

// The constants are kept digit for digit as fdlibm prints them.
#![allow(clippy::excessive_precision)]

const FRAC_2_PI: f64 = std::f64::consts::FRAC_2_PI;
// pi/2 = PIO2_1 + PIO2_2 + PIO2_3 (fdlibm's split).
const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00;
const PIO2_2: f64 = 6.077_100_506_303_965_976_60e-11;
const PIO2_3: f64 = 2.022_266_248_711_166_455_80e-21;

const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

const ROUNDING: f64 = 6_755_399_441_055_744.0;

/// Above this |x| the reduction is not exact enough; use the standard library.
const REDUCTION_LIMIT: f64 = 1e5;

/// Returns `(sin x, cos x)`.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    // NaN and infinities go to the standard library.
    if x.is_nan() || x.abs() >= REDUCTION_LIMIT {
        return x.sin_cos();
    }
    let (k, sin, cos) = kernel(x);
    match (k as i64) & 3 {
        0 => (sin, cos),
        1 => (cos, -sin),
        2 => (-sin, -cos),
        _ => (-cos, sin),
    }
}

/// The reduction and both polynomials: (k, sin y, cos y) with x = k pi/2 + y, |y| <= pi/4.
#[inline(always)]
fn kernel(x: f64) -> (f64, f64, f64) {
    // Round to nearest by the 1.5 * 2^52 trick: `f64::round` is a libm call on baseline x86-64.
    let k = (x * FRAC_2_PI + ROUNDING) - ROUNDING;
    let y = ((x - k * PIO2_1) - k * PIO2_2) - k * PIO2_3;
    // Estrin's scheme: shorter dependency chains than Horner's, same polynomials.
    let z = y * y;
    let z2 = z * z;
    let z4 = z2 * z2;
    let sin_poly = (S1 + z * S2) + z2 * (S3 + z * S4) + z4 * (S5 + z * S6);
    let cos_poly = (C1 + z * C2) + z2 * (C3 + z * C4) + z4 * (C5 + z * C6);
    let sin = y + y * z * sin_poly;
    let hz = 0.5 * z;
    let w = 1.0 - hz;
    let cos = w + (((1.0 - w) - hz) + z2 * cos_poly);
    (k, sin, cos)
}

/// The sines and cosines of eight values at once.
///
/// Branch-free for arguments below 1e5 rad, so that the compiler keeps the lanes in vector
/// registers: four per instruction when inlined into a function compiled for AVX2 (as the
/// kinematics' AVX2 backend is), about twice as fast as one value at a time. The answers are
/// bit-identical either way, since no operation is fused or reordered.
#[inline(always)]
pub fn sin_cos_8(xs: &[f64; 8]) -> ([f64; 8], [f64; 8]) {
    // NaN fails this comparison too. All eight are compared (no early exit), which the
    // compiler does in two vector comparisons.
    if xs
        .iter()
        .fold(true, |ok, x| ok & (x.abs() < REDUCTION_LIMIT))
    {
        return sin_cos_lanes(*xs);
    }
    let (mut sines, mut cosines) = ([0.0; 8], [0.0; 8]);
    for ((x, s), c) in xs.iter().zip(&mut sines).zip(&mut cosines) {
        (*s, *c) = sin_cos(*x);
    }
    (sines, cosines)
}

/// The kernel of [`sin_cos`] on `L` lanes in lockstep, with no data-dependent branch, so that
/// the compiler can keep the lanes in one vector register. Requires |x| < 1e5.
#[inline(always)]
fn sin_cos_lanes<const L: usize>(x: [f64; L]) -> ([f64; L], [f64; L]) {
    let mut sines = [0.0; L];
    let mut cosines = [0.0; L];
    for l in 0..L {
        let x = x[l];
        let (k, sin, cos) = kernel(x);
        // The quadrant k mod 4 as m = k - 4 round(k / 4) in {-2, ..., 2}, in floating point
        // (an integer conversion per lane would not vectorise).
        let m = k - 4.0 * ((k * 0.25 + ROUNDING) - ROUNDING);
        let odd = m * m == 1.0;
        let a = if odd { cos } else { sin };
        let b = if odd { sin } else { cos };
        sines[l] = if m >= 2.0 || m <= -1.0 { -a } else { a };
        cosines[l] = if m >= 1.0 || m <= -2.0 { -b } else { b };
    }
    (sines, cosines)
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    fn assert_close(x: f64) {
        let (s, c) = sin_cos(x);
        let (s0, c0) = x.sin_cos();
        assert!((s - s0).abs() <= 4e-16, "sin({x}) = {s}, std {s0}");
        assert!((c - c0).abs() <= 4e-16, "cos({x}) = {c}, std {c0}");
    }

    #[test]
    fn agrees_with_the_standard_library() {
        let mut rng = ChaCha8Rng::seed_from_u64(1);
        for _ in 0..200_000 {
            assert_close(rng.random_range(-20.0..20.0));
        }
        for _ in 0..20_000 {
            assert_close(rng.random_range(-9e4..9e4));
        }
        for k in -64..=64 {
            let x = k as f64 * std::f64::consts::FRAC_PI_4;
            assert_close(x);
            assert_close(x + 1e-9);
            assert_close(x - 1e-9);
        }
        for x in [0.0, -0.0, 1e-300, 1e5, -2e7, 1e300] {
            assert_close(x);
        }
    }

    #[test]
    fn eight_at_once_agree_bit_for_bit_with_one_at_a_time() {
        let mut rng = ChaCha8Rng::seed_from_u64(2);
        for _ in 0..20_000 {
            let xs: [f64; 8] = std::array::from_fn(|_| rng.random_range(-50.0..50.0));
            let (s, c) = sin_cos_8(&xs);
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                // As the kinematics' AVX2 backend compiles it.
                #[target_feature(enable = "avx2,fma")]
                fn with_avx2(xs: &[f64; 8]) -> ([f64; 8], [f64; 8]) {
                    sin_cos_8(xs)
                }
                // SAFETY: AVX2 and FMA are available, checked just above.
                assert_eq!((s, c), unsafe { with_avx2(&xs) });
            }
            for i in 0..8 {
                assert_eq!((s[i], c[i]), sin_cos(xs[i]), "x = {}", xs[i]);
            }
        }
        let mut xs = [0.5; 8];
        xs[3] = 3e6;
        xs[5] = f64::NAN;
        let (s, c) = sin_cos_8(&xs);
        assert_eq!((s[3], c[3]), 3e6f64.sin_cos());
        assert!(s[5].is_nan() && c[5].is_nan());
        assert_eq!((s[0], c[0]), sin_cos(0.5));
    }

    #[test]
    fn non_finite_input_gives_nan() {
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan());
        }
    }
}

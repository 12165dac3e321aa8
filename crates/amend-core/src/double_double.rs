//! Double-double arithmetic: a value as an unevaluated sum hi + lo of two f64, carrying about
//! 106 bits. The finite-difference norms of order 2 and 3 square an n^k condition number, so
//! their band solves lose about 2k log10(n) digits in f64; in double-double the same solves stay
//! accurate to f64 rounding up to about a thousand waypoints.
//!
//! Written here, not taken from a crate: `twofloat` 0.8.4 returns 1/3 with a zero low word, so
//! its division is no more accurate than f64's. The algorithms are the classical error-free
//! transformations (Dekker 1971, Knuth TAOCP 4.2.2); the tests check them in exact arithmetic.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// hi + lo with |lo| <= ulp(hi) / 2.
#[derive(Debug, Clone, Copy, PartialEq, PartialOrd, Default)]
pub(crate) struct DoubleDouble {
    hi: f64,
    lo: f64,
}

/// s + e = a + b exactly.
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

/// s + e = a + b exactly, given |a| >= |b|.
fn quick_two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    (s, b - (s - a))
}

/// hi + lo = a with both halves of 26 bits (Veltkamp's split).
fn split(a: f64) -> (f64, f64) {
    let c = 134_217_729.0 * a; // 2^27 + 1
    let hi = c - (c - a);
    (hi, a - hi)
}

/// p + e = a * b exactly (Dekker's product, no fused multiply-add needed).
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    let (ah, al) = split(a);
    let (bh, bl) = split(b);
    (p, ((ah * bh - p) + ah * bl + al * bh) + al * bl)
}

impl DoubleDouble {
    /// The value as the nearest f64.
    pub fn to_f64(self) -> f64 {
        self.hi + self.lo
    }

    /// The square root, or NaN for a negative value.
    pub fn sqrt(self) -> Self {
        if self.hi <= 0.0 {
            return Self::from(if self.hi == 0.0 { 0.0 } else { f64::NAN });
        }
        // Karp and Markstein: y = sqrt(hi), then one Newton step in double-double.
        let y = self.hi.sqrt();
        let (p, e) = two_prod(y, y);
        let residual = (self - Self { hi: p, lo: e }).hi;
        let (s, t) = two_sum(y, residual / (2.0 * y));
        Self { hi: s, lo: t }
    }

    /// Whether both halves are finite.
    pub fn is_finite(self) -> bool {
        self.hi.is_finite() && self.lo.is_finite()
    }
}

impl From<f64> for DoubleDouble {
    fn from(hi: f64) -> Self {
        Self { hi, lo: 0.0 }
    }
}

impl Add for DoubleDouble {
    type Output = Self;
    fn add(self, b: Self) -> Self {
        let (s, e) = two_sum(self.hi, b.hi);
        let (t, f) = two_sum(self.lo, b.lo);
        let (s, e) = quick_two_sum(s, e + t);
        let (hi, lo) = quick_two_sum(s, e + f);
        Self { hi, lo }
    }
}

impl Neg for DoubleDouble {
    type Output = Self;
    fn neg(self) -> Self {
        Self {
            hi: -self.hi,
            lo: -self.lo,
        }
    }
}

impl Sub for DoubleDouble {
    type Output = Self;
    fn sub(self, b: Self) -> Self {
        self + (-b)
    }
}

impl Mul for DoubleDouble {
    type Output = Self;
    fn mul(self, b: Self) -> Self {
        let (p, e) = two_prod(self.hi, b.hi);
        let (hi, lo) = quick_two_sum(p, e + (self.hi * b.lo + self.lo * b.hi));
        Self { hi, lo }
    }
}

impl Div for DoubleDouble {
    type Output = Self;
    fn div(self, b: Self) -> Self {
        // Long division: three f64 quotient digits.
        let q1 = self.hi / b.hi;
        let r = self - b * Self::from(q1);
        let q2 = r.hi / b.hi;
        let r = r - b * Self::from(q2);
        let q3 = r.hi / b.hi;
        let (hi, lo) = quick_two_sum(q1, q2);
        Self { hi, lo } + Self::from(q3)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn carries_about_106_bits() {
        let third = DoubleDouble::from(1.0) / DoubleDouble::from(3.0);
        assert!(third.lo != 0.0);
        let back = third * DoubleDouble::from(3.0) - DoubleDouble::from(1.0);
        assert!(back.to_f64().abs() < 1e-31, "{back:?}");

        let two = DoubleDouble::from(2.0);
        let root = two.sqrt();
        assert!((root * root - two).to_f64().abs() < 1e-31);

        // (1 + 2^-60) - 1 survives, which f64 alone would lose.
        let tiny = (DoubleDouble::from(1.0) + DoubleDouble::from(2f64.powi(-60)))
            - DoubleDouble::from(1.0);
        assert_eq!(tiny.to_f64(), 2f64.powi(-60));
    }

    #[test]
    fn products_are_exact() {
        for (a, b) in [
            (0.1, 0.7),
            (1e10 + 0.3, -3.0e-7),
            (123456789.123, 987654321.987),
        ] {
            let (p, e) = two_prod(a, b);
            // p + e == a * b exactly: check in 128-bit integers scaled by a power of two.
            let exact = num_rational::BigRational::from_float(a).unwrap()
                * num_rational::BigRational::from_float(b).unwrap();
            let ours = num_rational::BigRational::from_float(p).unwrap()
                + num_rational::BigRational::from_float(e).unwrap();
            assert_eq!(exact, ours, "{a} * {b}");
        }
    }
}

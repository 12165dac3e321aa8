//! 3-vectors in four lanes, with two backends: plain arrays everywhere, and AVX2 registers on
//! x86-64 CPUs that have AVX2 and FMA (detected at run time).
//!
//! Why by hand: forward kinematics is a chain of small 3-vector products, and with plain
//! `f64` code (or `[f64; 4]` arrays) the compiler narrows each vector to two lanes plus one
//! and shuffles between them; `amend bench kinematics` measures the AVX2 version against the
//! `k` crate. SIMD crates that choose their instructions when they are compiled (`wide`, by
//! `-C target-cpu`) cannot give AVX2 code to a binary built for every x86-64.
//!
//! The two backends give bit-identical answers, so that a run is the same on every machine:
//! every lane operation is the same IEEE operation in the same order, and a fused
//! multiply-add ([`Lanes::mul_add`]) is fused in both (`f64::mul_add` in the portable one).
//! Tested. The price: on an x86-64 CPU without FMA (made before about 2013), `f64::mul_add` is
//! a software routine, and the kinematics run several times slower than on the same CPU
//! without fusing.

use std::ops::{Add, Mul, Sub};

use nalgebra::Vector3;

/// A 3-vector in four lanes (the last one unused), and the operations the kinematics need.
pub(crate) trait Lanes:
    Copy + Add<Output = Self> + Sub<Output = Self> + Mul<f64, Output = Self>
{
    /// (v.x, v.y, v.z, 0).
    fn from_vector(v: &Vector3<f64>) -> Self;
    /// The first three lanes.
    fn vector(self) -> Vector3<f64>;
    /// self * a + b with one rounding (fused multiply-add).
    fn mul_add(self, a: f64, b: Self) -> Self;
    /// All four lanes (the last one unused).
    fn array(self) -> [f64; 4];
    /// The cross product of the first three lanes, in the order of `Vector3::cross`.
    fn cross(self, o: Self) -> Self;
}

/// The portable backend.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Portable([f64; 4]);

impl Lanes for Portable {
    #[inline(always)]
    fn from_vector(v: &Vector3<f64>) -> Self {
        Portable([v.x, v.y, v.z, 0.0])
    }

    #[inline(always)]
    fn vector(self) -> Vector3<f64> {
        Vector3::new(self.0[0], self.0[1], self.0[2])
    }

    #[inline(always)]
    fn array(self) -> [f64; 4] {
        self.0
    }

    #[inline(always)]
    fn mul_add(self, a: f64, b: Self) -> Self {
        Portable(std::array::from_fn(|i| self.0[i].mul_add(a, b.0[i])))
    }

    #[inline(always)]
    fn cross(self, o: Self) -> Self {
        Portable::from_vector(&self.vector().cross(&o.vector()))
    }
}

impl Add for Portable {
    type Output = Portable;
    #[inline(always)]
    fn add(self, o: Portable) -> Portable {
        Portable(std::array::from_fn(|i| self.0[i] + o.0[i]))
    }
}

impl Sub for Portable {
    type Output = Portable;
    #[inline(always)]
    fn sub(self, o: Portable) -> Portable {
        Portable(std::array::from_fn(|i| self.0[i] - o.0[i]))
    }
}

impl Mul<f64> for Portable {
    type Output = Portable;
    #[inline(always)]
    fn mul(self, s: f64) -> Portable {
        Portable(self.0.map(|a| a * s))
    }
}

/// Calls `portable()` or, on a CPU with AVX2 and FMA, `avx2()`, a function compiled with both
/// enabled (see [`avx2::Avx2`]); the check is two loads after the first call.
macro_rules! dispatch {
    (avx2: $avx2:expr, portable: $portable:expr $(,)?) => {{
        #[cfg(target_arch = "x86_64")]
        let answer = if std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: AVX2 and FMA are available on this CPU, checked just above.
            unsafe { $avx2 }
        } else {
            $portable
        };
        #[cfg(not(target_arch = "x86_64"))]
        let answer = $portable;
        answer
    }};
}
pub(crate) use dispatch;

#[cfg(target_arch = "x86_64")]
pub(crate) mod avx2 {
    //! The AVX2 backend. An [`Avx2`] value exists only inside functions compiled with
    //! `#[target_feature(enable = "avx2,fma")]`, which are called only after the CPU was
    //! checked (by [`super::dispatch`]); that is what makes its `unsafe` blocks sound.

    use std::arch::x86_64::{
        __m256d, _mm256_add_pd, _mm256_fmadd_pd, _mm256_mul_pd, _mm256_permute4x64_pd,
        _mm256_set1_pd, _mm256_setr_pd, _mm256_storeu_pd, _mm256_sub_pd,
    };
    use std::ops::{Add, Mul, Sub};

    use nalgebra::Vector3;

    use super::Lanes;

    /// Four lanes in one AVX2 register.
    #[derive(Clone, Copy)]
    pub(crate) struct Avx2(__m256d);

    impl Lanes for Avx2 {
        #[inline(always)]
        fn from_vector(v: &Vector3<f64>) -> Self {
            // SAFETY (this and every block below): see the module documentation.
            Avx2(unsafe { _mm256_setr_pd(v.x, v.y, v.z, 0.0) })
        }

        #[inline(always)]
        fn vector(self) -> Vector3<f64> {
            let mut lanes = [0.0; 4];
            // SAFETY: `lanes` has room for four values.
            unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), self.0) };
            Vector3::new(lanes[0], lanes[1], lanes[2])
        }

        #[inline(always)]
        fn mul_add(self, a: f64, b: Self) -> Self {
            Avx2(unsafe { _mm256_fmadd_pd(self.0, _mm256_set1_pd(a), b.0) })
        }

        #[inline(always)]
        fn array(self) -> [f64; 4] {
            let mut lanes = [0.0; 4];
            // SAFETY: `lanes` has room for four values.
            unsafe { _mm256_storeu_pd(lanes.as_mut_ptr(), self.0) };
            lanes
        }

        #[inline(always)]
        fn cross(self, o: Self) -> Self {
            // a.yzx b.zxy - a.zxy b.yzx in the first three lanes: the terms and the order of
            // `Vector3::cross`.
            const YZX: i32 = 0b11_00_10_01;
            const ZXY: i32 = 0b11_01_00_10;
            unsafe {
                let left = _mm256_mul_pd(
                    _mm256_permute4x64_pd::<YZX>(self.0),
                    _mm256_permute4x64_pd::<ZXY>(o.0),
                );
                let right = _mm256_mul_pd(
                    _mm256_permute4x64_pd::<ZXY>(self.0),
                    _mm256_permute4x64_pd::<YZX>(o.0),
                );
                Avx2(_mm256_sub_pd(left, right))
            }
        }
    }

    impl Add for Avx2 {
        type Output = Avx2;
        #[inline(always)]
        fn add(self, o: Avx2) -> Avx2 {
            Avx2(unsafe { _mm256_add_pd(self.0, o.0) })
        }
    }

    impl Sub for Avx2 {
        type Output = Avx2;
        #[inline(always)]
        fn sub(self, o: Avx2) -> Avx2 {
            Avx2(unsafe { _mm256_sub_pd(self.0, o.0) })
        }
    }

    impl Mul<f64> for Avx2 {
        type Output = Avx2;
        #[inline(always)]
        fn mul(self, s: f64) -> Avx2 {
            Avx2(unsafe { _mm256_mul_pd(self.0, _mm256_set1_pd(s)) })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn arithmetic<L: Lanes>() -> Vec<Vector3<f64>> {
        let a = L::from_vector(&Vector3::new(1.0, 2.0, 3.0));
        let b = L::from_vector(&Vector3::new(-4.0, 0.5, 8.0));
        // (1 + e)^2 - (1 + 2e) = e^2 exactly, with e = 2^-30; without the single rounding
        // the product rounds to 1 + 2e and the answer is 0.
        let e = 2f64.powi(-30);
        let one_e = L::from_vector(&Vector3::repeat(1.0 + e));
        let minus_one_2e = L::from_vector(&Vector3::repeat(-(1.0 + 2.0 * e)));
        vec![
            (a + b).vector(),
            (a - b).vector(),
            (a * 2.0).vector(),
            a.cross(b).vector(),
            Vector3::from_row_slice(&(a * 2.0).array()[..3]),
            one_e.mul_add(1.0 + e, minus_one_2e).vector(),
        ]
    }

    #[test]
    fn both_backends_do_the_arithmetic() {
        let e2 = 2f64.powi(-60);
        let expected = vec![
            Vector3::new(-3.0, 2.5, 11.0),
            Vector3::new(5.0, 1.5, -5.0),
            Vector3::new(2.0, 4.0, 6.0),
            Vector3::new(14.5, -20.0, 8.5),
            Vector3::new(2.0, 4.0, 6.0),
            Vector3::repeat(e2),
        ];
        assert_eq!(arithmetic::<Portable>(), expected);
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            #[target_feature(enable = "avx2,fma")]
            fn with_avx2() -> Vec<Vector3<f64>> {
                arithmetic::<avx2::Avx2>()
            }
            // SAFETY: AVX2 and FMA are available, checked just above.
            assert_eq!(unsafe { with_avx2() }, expected);
        }
    }
}

//! What the standard library's prelude and `f64` methods give, for the `no_std` build.
//!
//! With the default `std` feature this module is empty and every `f64` function is
//! std's: the arithmetic of the std build is exactly that of the platform. Without it,
//! a module that needs them writes `#[cfg(not(feature = "std"))] use crate::nostd::*;`
//! and gets `Vec`, `String`, `ToString`, `vec!`, `format!` from `alloc` and the
//! [`Float`] methods below from the `libm` crate (a port of musl's libm).
//!
//! Numerics: `sqrt` is correctly rounded in both builds (IEEE 754), `powi` is the same
//! binary powering as the compiler's `__powidf2`, `floor`/`ceil` are exact;
//! `sin`, `cos`, `atan`, `atan2`, `acos`, `ln`, `exp`, `exp_m1` are within one ulp of the platform's and
//! may differ from it in the last bit. The per-sample path uses only `sqrt` and the
//! crate's own kernels ([`crate::control::acos`], [`crate::model::sin_cos`] for half a
//! wrapped yaw), so a no_std flight is the std flight bit for bit (with the disturbance observer
//! on, its `exp` per sample may differ in the last bit) (`nostd-check/tests/paper.rs`).

pub use alloc::string::{String, ToString};
pub use alloc::vec::Vec;
pub use alloc::{format, vec};

/// The `f64` methods of std that `core` lacks, by `libm`.
pub trait Float: Sized {
    fn sqrt(self) -> Self;
    fn powi(self, n: i32) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn sin_cos(self) -> (Self, Self);
    fn atan(self) -> Self;
    fn atan2(self, x: Self) -> Self;
    fn acos(self) -> Self;
    fn asin(self) -> Self;
    fn ln(self) -> Self;
    fn exp(self) -> Self;
    fn exp_m1(self) -> Self;
    fn floor(self) -> Self;
    fn ceil(self) -> Self;
    fn rem_euclid(self, rhs: Self) -> Self;
    fn fract(self) -> Self;
}

impl Float for f64 {
    #[inline]
    fn sqrt(self) -> f64 {
        libm::sqrt(self)
    }
    /// Binary powering as compiler-rt's `__powidf2` (what std's `powi` lowers to).
    #[inline]
    fn powi(self, n: i32) -> f64 {
        let (mut a, mut b, mut r) = (self, n, 1.0);
        loop {
            if b & 1 != 0 {
                r *= a;
            }
            b /= 2;
            if b == 0 {
                break;
            }
            a *= a;
        }
        if n < 0 {
            1.0 / r
        } else {
            r
        }
    }
    #[inline]
    fn sin(self) -> f64 {
        libm::sin(self)
    }
    #[inline]
    fn cos(self) -> f64 {
        libm::cos(self)
    }
    #[inline]
    fn sin_cos(self) -> (f64, f64) {
        libm::sincos(self)
    }
    #[inline]
    fn atan(self) -> f64 {
        libm::atan(self)
    }
    #[inline]
    fn atan2(self, x: f64) -> f64 {
        libm::atan2(self, x)
    }
    #[inline]
    fn asin(self) -> f64 {
        libm::asin(self)
    }
    #[inline]
    fn acos(self) -> f64 {
        libm::acos(self)
    }
    #[inline]
    fn ln(self) -> f64 {
        libm::log(self)
    }
    #[inline]
    fn exp(self) -> f64 {
        libm::exp(self)
    }
    #[inline]
    fn exp_m1(self) -> f64 {
        libm::expm1(self)
    }
    #[inline]
    fn floor(self) -> f64 {
        libm::floor(self)
    }
    #[inline]
    fn ceil(self) -> f64 {
        libm::ceil(self)
    }
    /// As std: `self % rhs` made non-negative.
    #[inline]
    fn rem_euclid(self, rhs: f64) -> f64 {
        let r = libm::fmod(self, rhs);
        if r < 0.0 {
            r + rhs.abs()
        } else {
            r
        }
    }
    /// As std: `self - self.trunc()`.
    #[inline]
    fn fract(self) -> f64 {
        self - libm::trunc(self)
    }
}

//! The float type the online solver runs in: `f64` on a host, `f32` on a Cortex-M4F.
//!
//! Only what the kernels need, with `libm` for the square root so the crate stays `no_std`.

use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real number type the solver is generic over (implemented for `f32` and `f64`).
pub trait Real:
    Copy
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + Default
    + core::fmt::Debug
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// The machine epsilon (the gap between 1 and the next value).
    const EPSILON: Self;
    /// Whether the target has two-lane vector arithmetic for this type (SSE2 on x86-64, NEON
    /// on AArch64). There a kernel may run a triangle's rows in pairs of entries: the few
    /// entries it computes and does not need cost less than the lanes it gains. A
    /// Cortex-M4F has no such lanes and runs the exact triangle.
    const PAIRS: bool = cfg!(any(target_arch = "x86_64", target_arch = "aarch64"));
    /// Converts a generator constant (rounding to nearest for `f32`).
    fn of(x: f64) -> Self;
    /// Widens to `f64` (exact for both types).
    fn to_f64(self) -> f64;
    /// Square root (`libm`, correctly rounded).
    fn sqrt(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self {
        if self < Self::ZERO {
            -self
        } else {
            self
        }
    }
    /// True unless NaN or infinite.
    fn is_finite(self) -> bool;
    /// The larger of two values (the other one when `self` is NaN).
    #[allow(clippy::eq_op)] // `x != x` is the NaN test
    fn max(self, other: Self) -> Self {
        if self > other || other != other {
            self
        } else {
            other
        }
    }
    /// The smaller of two values (the other one when `self` is NaN).
    #[allow(clippy::eq_op)] // `x != x` is the NaN test
    fn min(self, other: Self) -> Self {
        if self < other || other != other {
            self
        } else {
            other
        }
    }
    /// `self` limited to `[lo, hi]` (`lo` wins when the interval is empty; NaN gives `lo`).
    fn clamp_to(self, lo: Self, hi: Self) -> Self {
        if self > hi {
            hi.max(lo)
        } else if self >= lo {
            self
        } else {
            lo
        }
    }
}

impl Real for f64 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const EPSILON: Self = f64::EPSILON;
    fn of(x: f64) -> Self {
        x
    }
    fn to_f64(self) -> f64 {
        self
    }
    fn sqrt(self) -> Self {
        libm::sqrt(self)
    }
    fn abs(self) -> Self {
        // The core method: one instruction, where the compare of the default may branch.
        f64::abs(self)
    }
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
}

impl Real for f32 {
    const ZERO: Self = 0.0;
    const ONE: Self = 1.0;
    const EPSILON: Self = f32::EPSILON;
    fn of(x: f64) -> Self {
        x as f32
    }
    fn to_f64(self) -> f64 {
        self as f64
    }
    fn sqrt(self) -> Self {
        libm::sqrtf(self)
    }
    fn abs(self) -> Self {
        f32::abs(self)
    }
    fn is_finite(self) -> bool {
        f32::is_finite(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clamp_and_nan_handling() {
        assert_eq!(2.0f64.clamp_to(-1.0, 1.0), 1.0);
        assert_eq!((-2.0f64).clamp_to(-1.0, 1.0), -1.0);
        assert_eq!(f64::NAN.clamp_to(-1.0, 1.0), -1.0);
        assert_eq!(0.5f32.clamp_to(-1.0, 1.0), 0.5);
        assert_eq!(Real::sqrt(4.0f32), 2.0);
        assert_eq!(Real::max(f64::NAN, 1.0), 1.0);
    }
}

//! The scalar interface the differentiable code is written over.

use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A real number type: `f32`, `f64` or a number with derivatives ([`super::Dual2`]).
/// Comparisons (`PartialOrd`, native for the floats) read the value: a branch taken on a value holds its discrete choice
/// fixed and the derivative is that branch's (what "the discrete choices of the path held
/// fixed" means for the replay). Constants enter through [`Real::c`], since foreign
/// operators such as `f32 * f64` cannot be added.
pub trait Real:
    Copy
    + Send
    + 'static
    + PartialOrd
    + std::fmt::Debug
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
{
    /// Whether the type carries derivatives (code that only shapes derivatives, such as
    /// the Newton steps of an implicit function at its root, is skipped for plain floats).
    const DIFFERENTIABLE: bool = false;
    /// A constant (derivatives zero).
    fn c(x: f64) -> Self;
    /// Input number `i` of the differentiated function at value `x`: a plain float is the
    /// value, a [`super::Dual2`] has gradient e_i (a constant where `i` is past its inputs).
    fn input(x: f64, _i: usize) -> Self {
        Self::c(x)
    }
    /// The number's value, derivatives dropped.
    fn value(self) -> f64;
    fn sqrt(self) -> Self;
    fn exp(self) -> Self;
    fn ln(self) -> Self;
    fn sin(self) -> Self;
    fn cos(self) -> Self;
    fn tan(self) -> Self;
    fn acos(self) -> Self;
    fn asin(self) -> Self;
    /// atan2(self, x), the angle of (x, self).
    fn atan2(self, x: Self) -> Self;
    /// self^p for a constant exponent (self > 0 where p is not an integer).
    fn powf(self, p: f64) -> Self;
    fn recip(self) -> Self {
        Self::c(1.0) / self
    }
    /// |self|, the derivative the value's sign times self's (zero's sign +).
    fn abs(self) -> Self {
        if self < Self::c(0.0) { -self } else { self }
    }
    /// The larger by value, with that operand's derivatives.
    fn max(self, o: Self) -> Self {
        if o > self { o } else { self }
    }
    /// The smaller by value, with that operand's derivatives.
    fn min(self, o: Self) -> Self {
        if o < self { o } else { self }
    }
    fn sqr(self) -> Self {
        self * self
    }
    /// Whether the value is finite.
    fn is_finite(self) -> bool {
        self.value().is_finite()
    }
    /// sqrt(self^2 + o^2) (for plain floats without undue overflow, as `f64::hypot`).
    fn hypot(self, o: Self) -> Self {
        (self * self + o * o).sqrt()
    }
}

macro_rules! float_real {
    ($t:ty) => {
        impl Real for $t {
            #[inline]
            fn c(x: f64) -> Self {
                x as $t
            }
            #[inline]
            fn value(self) -> f64 {
                self as f64
            }
            #[inline]
            fn sqrt(self) -> Self {
                <$t>::sqrt(self)
            }
            #[inline]
            fn exp(self) -> Self {
                <$t>::exp(self)
            }
            #[inline]
            fn ln(self) -> Self {
                <$t>::ln(self)
            }
            #[inline]
            fn sin(self) -> Self {
                <$t>::sin(self)
            }
            #[inline]
            fn cos(self) -> Self {
                <$t>::cos(self)
            }
            #[inline]
            fn tan(self) -> Self {
                <$t>::tan(self)
            }
            #[inline]
            fn acos(self) -> Self {
                <$t>::acos(self)
            }
            #[inline]
            fn asin(self) -> Self {
                <$t>::asin(self)
            }
            #[inline]
            fn atan2(self, x: Self) -> Self {
                <$t>::atan2(self, x)
            }
            #[inline]
            fn powf(self, p: f64) -> Self {
                <$t>::powf(self, p as $t)
            }
            #[inline]
            fn recip(self) -> Self {
                <$t>::recip(self)
            }
            #[inline]
            fn abs(self) -> Self {
                <$t>::abs(self)
            }
            #[inline]
            fn max(self, o: Self) -> Self {
                <$t>::max(self, o)
            }
            #[inline]
            fn min(self, o: Self) -> Self {
                <$t>::min(self, o)
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            #[inline]
            fn hypot(self, o: Self) -> Self {
                <$t>::hypot(self, o)
            }
        }
    };
}

float_real!(f32);
float_real!(f64);

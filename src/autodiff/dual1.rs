//! Forward-mode first-order numbers: a value with its gradient.

use super::Real;
use super::rules::forward_mode;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A value with its gradient g with respect to N inputs: what the Langevin step needs,
/// at 8 (N + 1) bytes and O(N) per operation where [`super::Dual2`] costs O(N^2). The
/// chain rules are [`super::Dual2`]'s with the second-order terms dropped (one set of
/// elementary functions for both, `rules.rs`).
#[derive(Clone, Copy, Debug)]
pub struct Dual1<const N: usize> {
    pub v: f64,
    pub g: [f64; N],
}

impl<const N: usize> Dual1<N> {
    /// A constant: zero gradient.
    pub fn constant(v: f64) -> Self {
        Self { v, g: [0.0; N] }
    }

    /// Input number `i` at value `v`: g = e_i.
    pub fn variable(v: f64, i: usize) -> Self {
        let mut d = Self::constant(v);
        d.g[i] = 1.0;
        d
    }

    /// f(self) from f's value and first derivative at self's value (f2 unused).
    #[inline]
    pub fn chain(self, f0: f64, f1: f64, _f2: f64) -> Self {
        let mut r = Self::constant(f0);
        for i in 0..N {
            r.g[i] = f1 * self.g[i];
        }
        r
    }

    /// f(a, b) from f's value and first partial derivatives (the second ones unused).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn chain2(
        a: Self,
        b: Self,
        f0: f64,
        fa: f64,
        fb: f64,
        _faa: f64,
        _fbb: f64,
        _fab: f64,
    ) -> Self {
        let mut r = Self::constant(f0);
        for i in 0..N {
            r.g[i] = fa * a.g[i] + fb * b.g[i];
        }
        r
    }

    fn zip(self, o: Self, s: f64) -> Self {
        let mut r = self;
        r.v += s * o.v;
        for i in 0..N {
            r.g[i] += s * o.g[i];
        }
        r
    }
}

forward_mode!(Dual1);

//! Forward-mode second-order numbers: a value with its gradient and Hessian.

use super::Real;
use super::rules::forward_mode;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A value with its gradient g and Hessian H with respect to N inputs. Only the upper
/// triangle of H (`h[i][j]`, j >= i) is kept: every rule below is symmetric, so the
/// lower one would repeat it at twice the cost; [`Dual2::hess`] reads either. Equality
/// and order compare values only, as a branch of the differentiated code reads them.
#[derive(Clone, Copy, Debug)]
pub struct Dual2<const N: usize> {
    pub v: f64,
    pub g: [f64; N],
    pub h: [[f64; N]; N],
    /// Known constant (zero derivatives): the rules skip its loops, and most of a path's
    /// operations have a constant operand (the scene's geometry, the BSDF's parameters).
    pub k: bool,
}

impl<const N: usize> Dual2<N> {
    /// A constant: zero derivatives.
    pub fn constant(v: f64) -> Self {
        Self {
            v,
            g: [0.0; N],
            h: [[0.0; N]; N],
            k: true,
        }
    }

    /// Input number `i` at value `v`: g = e_i, H = 0.
    pub fn variable(v: f64, i: usize) -> Self {
        let mut d = Self::constant(v);
        d.g[i] = 1.0;
        d.k = false;
        d
    }

    /// The N inputs at `x`, each its own variable.
    pub fn variables(x: [f64; N]) -> [Self; N] {
        std::array::from_fn(|i| Self::variable(x[i], i))
    }

    /// d^2 / dx_i dx_j.
    pub fn hess(&self, i: usize, j: usize) -> f64 {
        self.h[i.min(j)][i.max(j)]
    }

    /// The whole symmetric Hessian.
    pub fn hessian(&self) -> [[f64; N]; N] {
        std::array::from_fn(|i| std::array::from_fn(|j| self.hess(i, j)))
    }

    /// f(self) from f's value and first two derivatives at self's value:
    /// g = f1 a', H = f1 a'' + f2 a' a'^T.
    #[inline]
    pub fn chain(self, f0: f64, f1: f64, f2: f64) -> Self {
        let mut r = Self::constant(f0);
        if self.k {
            return r;
        }
        r.k = false;
        for i in 0..N {
            r.g[i] = f1 * self.g[i];
            for j in i..N {
                r.h[i][j] = f1 * self.h[i][j] + f2 * self.g[i] * self.g[j];
            }
        }
        r
    }

    /// f(a, b) from f's value and partial derivatives at (a, b): g = fa a' + fb b',
    /// H = fa a'' + fb b'' + faa a' a'^T + fbb b' b'^T + fab (a' b'^T + b' a'^T).
    #[inline]
    #[allow(clippy::too_many_arguments)]
    pub fn chain2(
        a: Self,
        b: Self,
        f0: f64,
        fa: f64,
        fb: f64,
        faa: f64,
        fbb: f64,
        fab: f64,
    ) -> Self {
        if b.k {
            return a.chain(f0, fa, faa);
        }
        if a.k {
            return b.chain(f0, fb, fbb);
        }
        let mut r = Self::constant(f0);
        r.k = false;
        for i in 0..N {
            r.g[i] = fa * a.g[i] + fb * b.g[i];
            for j in i..N {
                r.h[i][j] = fa * a.h[i][j]
                    + fb * b.h[i][j]
                    + faa * a.g[i] * a.g[j]
                    + fbb * b.g[i] * b.g[j]
                    + fab * (a.g[i] * b.g[j] + b.g[i] * a.g[j]);
            }
        }
        r
    }

    fn zip(self, o: Self, s: f64) -> Self {
        if o.k {
            let mut r = self;
            r.v += s * o.v;
            return r;
        }
        if self.k {
            return o.chain(self.v + s * o.v, s, 0.0);
        }
        let mut r = self;
        r.v += s * o.v;
        for i in 0..N {
            r.g[i] += s * o.g[i];
            for j in i..N {
                r.h[i][j] += s * o.h[i][j];
            }
        }
        r
    }
}

forward_mode!(Dual2);

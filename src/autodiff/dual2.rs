//! Forward-mode second-order numbers: a value with its gradient and Hessian.

use super::Real;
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
}

impl<const N: usize> Dual2<N> {
    /// A constant: zero derivatives.
    pub fn constant(v: f64) -> Self {
        Self {
            v,
            g: [0.0; N],
            h: [[0.0; N]; N],
        }
    }

    /// Input number `i` at value `v`: g = e_i, H = 0.
    pub fn variable(v: f64, i: usize) -> Self {
        let mut d = Self::constant(v);
        d.g[i] = 1.0;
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
        let mut r = Self::constant(f0);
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

impl<const N: usize> PartialEq for Dual2<N> {
    fn eq(&self, o: &Self) -> bool {
        self.v == o.v
    }
}

impl<const N: usize> PartialOrd for Dual2<N> {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        self.v.partial_cmp(&o.v)
    }
}

impl<const N: usize> Add for Dual2<N> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        self.zip(o, 1.0)
    }
}

impl<const N: usize> Sub for Dual2<N> {
    type Output = Self;
    #[inline]
    fn sub(self, o: Self) -> Self {
        self.zip(o, -1.0)
    }
}

impl<const N: usize> Neg for Dual2<N> {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        self.chain(-self.v, -1.0, 0.0)
    }
}

impl<const N: usize> Mul for Dual2<N> {
    type Output = Self;
    /// (a b)'' = a b'' + b a'' + a' b'^T + b' a'^T.
    #[inline]
    fn mul(self, o: Self) -> Self {
        Self::chain2(self, o, self.v * o.v, o.v, self.v, 0.0, 0.0, 1.0)
    }
}

impl<const N: usize> Div for Dual2<N> {
    type Output = Self;
    /// a / b: fa = 1 / b, fb = -a / b^2, fbb = 2 a / b^3, fab = -1 / b^2.
    #[inline]
    fn div(self, o: Self) -> Self {
        let (a, b) = (self.v, o.v);
        let ib = 1.0 / b;
        let q = a * ib;
        Self::chain2(self, o, q, ib, -q * ib, 0.0, 2.0 * q * ib * ib, -ib * ib)
    }
}

impl<const N: usize> AddAssign for Dual2<N> {
    fn add_assign(&mut self, o: Self) {
        *self = *self + o;
    }
}

impl<const N: usize> SubAssign for Dual2<N> {
    fn sub_assign(&mut self, o: Self) {
        *self = *self - o;
    }
}

impl<const N: usize> MulAssign for Dual2<N> {
    fn mul_assign(&mut self, o: Self) {
        *self = *self * o;
    }
}

impl<const N: usize> Real for Dual2<N> {
    fn c(x: f64) -> Self {
        Self::constant(x)
    }
    fn value(self) -> f64 {
        self.v
    }
    fn sqrt(self) -> Self {
        let s = self.v.sqrt();
        self.chain(s, 0.5 / s, -0.25 / (s * self.v))
    }
    fn exp(self) -> Self {
        let e = self.v.exp();
        self.chain(e, e, e)
    }
    fn ln(self) -> Self {
        let r = 1.0 / self.v;
        self.chain(self.v.ln(), r, -r * r)
    }
    fn sin(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(s, c, -s)
    }
    fn cos(self) -> Self {
        let (s, c) = self.v.sin_cos();
        self.chain(c, -s, -c)
    }
    fn tan(self) -> Self {
        let t = self.v.tan();
        let d = 1.0 + t * t;
        self.chain(t, d, 2.0 * t * d)
    }
    fn acos(self) -> Self {
        let w = 1.0 - self.v * self.v;
        let r = 1.0 / w.sqrt();
        self.chain(self.v.acos(), -r, -self.v * r / w)
    }
    fn asin(self) -> Self {
        let w = 1.0 - self.v * self.v;
        let r = 1.0 / w.sqrt();
        self.chain(self.v.asin(), r, self.v * r / w)
    }
    /// theta = atan2(y, x): d/dy = x / r^2, d/dx = -y / r^2, d2/dy2 = -2xy / r^4 =
    /// -d2/dx2, d2/dxdy = (y^2 - x^2) / r^4.
    fn atan2(self, x: Self) -> Self {
        let (a, b) = (self.v, x.v);
        let r2 = a * a + b * b;
        let r4 = r2 * r2;
        let (fyy, fxy) = (-2.0 * a * b / r4, (a * a - b * b) / r4);
        Self::chain2(self, x, a.atan2(b), b / r2, -a / r2, fyy, -fyy, fxy)
    }
    fn powf(self, p: f64) -> Self {
        let v = self.v;
        self.chain(
            v.powf(p),
            p * v.powf(p - 1.0),
            p * (p - 1.0) * v.powf(p - 2.0),
        )
    }
    fn recip(self) -> Self {
        let r = 1.0 / self.v;
        self.chain(r, -r * r, 2.0 * r * r * r)
    }
}

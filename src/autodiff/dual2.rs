//! Forward-mode second-order numbers: a value with its gradient and Hessian.

use super::Real;
use super::rules::forward_mode;
use std::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// The Hessian's storage for N inputs: its upper triangle packed row by row, N (N + 1) / 2
/// numbers (stable Rust cannot compute that length from N, so each N names its array).
pub trait Packed {
    type H: Copy + Send + std::fmt::Debug + AsRef<[f64]> + AsMut<[f64]>;
    const ZERO: Self::H;
}

/// The size marker [`Packed`] is implemented for (N = 1..=16).
pub struct Tri<const N: usize>;

macro_rules! packed {
    ($($n:literal => $m:literal),*) => {$(
        impl Packed for Tri<$n> {
            type H = [f64; $m];
            const ZERO: [f64; $m] = [0.0; $m];
        }
    )*};
}

packed!(1 => 1, 2 => 3, 3 => 6, 4 => 10, 5 => 15, 6 => 21, 7 => 28, 8 => 36, 9 => 45,
    10 => 55, 11 => 66, 12 => 78, 13 => 91, 14 => 105, 15 => 120, 16 => 136);

/// A value with its gradient g and Hessian H with respect to N inputs. Only the upper
/// triangle of H is kept, packed row by row (`h[p(i, j)]`, j >= i): every rule below is
/// symmetric, so the lower one would repeat it, and the full square doubled the bytes each
/// operation moves (measured: a third of H2MC's time was memmove and memset of them);
/// [`Dual2::hess`] reads either triangle. Equality and order compare values only, as a
/// branch of the differentiated code reads them.
#[derive(Clone, Copy, Debug)]
pub struct Dual2<const N: usize>
where
    Tri<N>: Packed,
{
    pub v: f64,
    pub g: [f64; N],
    pub h: <Tri<N> as Packed>::H,
    /// Known constant (zero derivatives): the rules skip its loops, and most of a path's
    /// operations have a constant operand (the scene's geometry, the BSDF's parameters).
    pub k: bool,
}

impl<const N: usize> Dual2<N>
where
    Tri<N>: Packed,
{
    /// A constant: zero derivatives.
    pub fn constant(v: f64) -> Self {
        Self {
            v,
            g: [0.0; N],
            h: <Tri<N> as Packed>::ZERO,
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
        let (i, j) = (i.min(j), i.max(j));
        self.h.as_ref()[i * N - i * (i.saturating_sub(1)) / 2 + j - i]
    }

    /// The whole symmetric Hessian.
    pub fn hessian(&self) -> [[f64; N]; N] {
        std::array::from_fn(|i| std::array::from_fn(|j| self.hess(i, j)))
    }

    /// f(self) from f's value and first two derivatives at self's value:
    /// g = f1 a', H = f1 a'' + f2 a' a'^T, in place (no zeroed copy to fill).
    #[inline]
    pub fn chain(self, f0: f64, f1: f64, f2: f64) -> Self {
        let mut r = self;
        r.v = f0;
        if r.k {
            return r;
        }
        let g = self.g;
        let mut p = 0;
        let h = r.h.as_mut();
        for i in 0..N {
            let row = &mut h[p..p + N - i];
            let gi = f2 * g[i];
            for (hv, gj) in row.iter_mut().zip(&g[i..]) {
                *hv = f1 * *hv + gi * gj;
            }
            p += N - i;
        }
        for gi in r.g.iter_mut() {
            *gi *= f1;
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
        let mut r = a;
        r.v = f0;
        let (ag, bg) = (a.g, b.g);
        let mut p = 0;
        let (h, bh) = (r.h.as_mut(), b.h.as_ref());
        for i in 0..N {
            let (row, brow) = (&mut h[p..p + N - i], &bh[p..p + N - i]);
            let (ai, bi) = (ag[i], bg[i]);
            let (ca, cb) = (faa * ai + fab * bi, fbb * bi + fab * ai);
            for (((hv, bv), aj), bj) in row.iter_mut().zip(brow).zip(&ag[i..]).zip(&bg[i..]) {
                *hv = fa * *hv + fb * bv + ca * aj + cb * bj;
            }
            p += N - i;
        }
        for (gi, bi) in r.g.iter_mut().zip(&bg) {
            *gi = fa * *gi + fb * bi;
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
        for (gi, oi) in r.g.iter_mut().zip(&o.g) {
            *gi += s * oi;
        }
        for (hv, ov) in r.h.as_mut().iter_mut().zip(o.h.as_ref()) {
            *hv += s * ov;
        }
        r
    }
}

forward_mode!(Dual2 where Tri<N>: Packed);

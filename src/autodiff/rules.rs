//! The arithmetic and elementary functions of a forward-mode number, written once from its
//! `chain` (unary) and `chain2` (binary) rules and `zip` (a linear combination), for
//! [`super::Dual1`] and [`super::Dual2`].

/// `impl Real` and the operators for `$t<N>` (with an optional `where` bound), which has `v`, `constant`, `variable`,
/// `chain(f0, f1, f2)`, `chain2(a, b, f0, fa, fb, faa, fbb, fab)` and `zip(o, s)`.
macro_rules! forward_mode {
    ($t:ident) => {
        forward_mode!($t where);
    };
    ($t:ident where $($bound:tt)*) => {
        impl<const N: usize> PartialEq for $t<N> where $($bound)* {
            fn eq(&self, o: &Self) -> bool {
                self.v == o.v
            }
        }

        impl<const N: usize> PartialOrd for $t<N> where $($bound)* {
            fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
                self.v.partial_cmp(&o.v)
            }
        }

        impl<const N: usize> Add for $t<N> where $($bound)* {
            type Output = Self;
            #[inline]
            fn add(self, o: Self) -> Self {
                self.zip(o, 1.0)
            }
        }

        impl<const N: usize> Sub for $t<N> where $($bound)* {
            type Output = Self;
            #[inline]
            fn sub(self, o: Self) -> Self {
                self.zip(o, -1.0)
            }
        }

        impl<const N: usize> Neg for $t<N> where $($bound)* {
            type Output = Self;
            #[inline]
            fn neg(self) -> Self {
                self.chain(-self.v, -1.0, 0.0)
            }
        }

        impl<const N: usize> Mul for $t<N> where $($bound)* {
            type Output = Self;
            /// (a b)'' = a b'' + b a'' + a' b'^T + b' a'^T.
            #[inline]
            fn mul(self, o: Self) -> Self {
                Self::chain2(self, o, self.v * o.v, o.v, self.v, 0.0, 0.0, 1.0)
            }
        }

        impl<const N: usize> Div for $t<N> where $($bound)* {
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

        impl<const N: usize> AddAssign for $t<N> where $($bound)* {
            fn add_assign(&mut self, o: Self) {
                *self = *self + o;
            }
        }

        impl<const N: usize> SubAssign for $t<N> where $($bound)* {
            fn sub_assign(&mut self, o: Self) {
                *self = *self - o;
            }
        }

        impl<const N: usize> MulAssign for $t<N> where $($bound)* {
            fn mul_assign(&mut self, o: Self) {
                *self = *self * o;
            }
        }

        impl<const N: usize> Real for $t<N> where $($bound)* {
            const DIFFERENTIABLE: bool = true;
            fn c(x: f64) -> Self {
                Self::constant(x)
            }
            fn input(x: f64, i: usize) -> Self {
                if i < N {
                    Self::variable(x, i)
                } else {
                    Self::constant(x)
                }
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
    };
}

pub(crate) use forward_mode;

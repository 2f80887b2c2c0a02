//! Microfacet normal distributions (Beckmann and GGX / Trowbridge-Reitz), anisotropic, with
//! the Smith masking function and sampling of the distribution of visible normals.
//!
//! All vectors are in the local shading frame (z = macro-surface normal). The masking term is
//! the separable Smith form G(wo, wi) = G1(wo) G1(wi) (Walter et al. 2007, eq. 23), as in
//! Tungsten and Mitsuba, whose renders are our references; pbrt-v4's height-correlated form
//! differs by under 1% of the albedo at the roughnesses those scenes use.
//!
//! Visible normals (Heitz 2018, "Sampling the GGX distribution of visible normals"; Heitz and
//! d'Eon 2014 for Beckmann) have density D_wo(m) = G1(wo) max(0, wo.m) D(m) / |wo.z| in
//! solid angle of m (Heitz 2014, eq. 38), which integrates to one exactly because G1 is the
//! exact Smith function for each distribution.

use crate::autodiff::{Real, V3};
use glam::{Vec2, Vec3};
use std::f32::consts::PI;

/// Below this roughness a microfacet lobe is treated as a smooth (delta) interface: f32
/// cannot resolve D any more, and the delta code path is exact there (as pbrt-v4).
pub const MIN_ALPHA: f32 = 1e-3;

/// Which normal distribution function.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Distribution {
    Beckmann,
    Ggx,
}

/// A microfacet distribution with roughness `alpha_x`, `alpha_y` along the shading frame's
/// tangent and bitangent (alpha = RMS slope for Beckmann; the GGX width parameter).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Microfacet {
    pub distribution: Distribution,
    pub alpha_x: f32,
    pub alpha_y: f32,
}

impl Microfacet {
    pub fn isotropic(distribution: Distribution, alpha: f32) -> Self {
        Self {
            distribution,
            alpha_x: alpha,
            alpha_y: alpha,
        }
    }

    /// True when the lobe is so narrow that it should be rendered as a delta.
    pub fn effectively_smooth(&self) -> bool {
        self.alpha_x.max(self.alpha_y) < MIN_ALPHA
    }

    /// The normal distribution D(m), solid-angle density of micronormals per unit projected
    /// macro-surface area: integral of D(m) m.z dm = 1 (Walter et al. 2007, eqs. 25, 33).
    /// The f32 instance of [`d_r`].
    pub fn d(&self, m: Vec3) -> f32 {
        d_r(self, V3::from(m))
    }

    /// Smith's Lambda(w) for the distribution (Heitz 2014, eqs. 72 and 86): G1 = 1 / (1 +
    /// Lambda). The f32 instance of [`lambda_r`].
    pub fn lambda(&self, w: Vec3) -> f32 {
        lambda_r(self, V3::from(w))
    }

    /// Smith's masking function G1(w) = 1 / (1 + Lambda(w)), symmetric in w and -w.
    pub fn g1(&self, w: Vec3) -> f32 {
        g1_r(self, V3::from(w))
    }

    /// The separable masking-shadowing term G1(wo) G1(wi).
    pub fn g(&self, wo: Vec3, wi: Vec3) -> f32 {
        g_r(self, V3::from(wo), V3::from(wi))
    }

    /// Density of [`Microfacet::sample_visible`]: D_w(m) = G1(w) max(0, w.m) D(m) / |w.z|
    /// (solid angle of m), with w flipped to the upper hemisphere first ([`pdf_visible_r`]).
    pub fn pdf_visible(&self, w: Vec3, m: Vec3) -> f32 {
        pdf_visible_r(self, V3::from(w), V3::from(m))
    }

    /// Sample a micronormal m (upper hemisphere) from the visible normals seen from `w` (which
    /// may lie below the surface; it is flipped). `None` only for degenerate input
    /// ([`sample_visible_r`]).
    pub fn sample_visible(&self, w: Vec3, u: Vec2) -> Option<Vec3> {
        sample_visible_r(self, V3::from(w), [u.x, u.y]).map(V3::vec3)
    }

    /// The inverse of [`Microfacet::sample_visible`]: the sample that gives micronormal `m`
    /// (upper hemisphere) seen from `w`; `None` for a normal that `w` cannot see (the
    /// forward map never returns it) or degenerate input. Its Jacobian is
    /// 1 / [`Microfacet::pdf_visible`] (solid angle of m per unit square).
    pub fn sample_visible_inverse(&self, w: Vec3, m: Vec3) -> Option<Vec2> {
        let w = if w.z < 0.0 { -w } else { w };
        if m.z <= 0.0 || w.dot(m) <= 0.0 {
            return None;
        }
        let ws = Vec3::new(self.alpha_x * w.x, self.alpha_y * w.y, w.z).try_normalize()?;
        // Stretch the normal back (the inverse of the unstretch above).
        let mu = Vec3::new(m.x / self.alpha_x, m.y / self.alpha_y, m.z);
        match self.distribution {
            Distribution::Ggx => ggx_visible_unit_inverse(ws, mu.try_normalize()?),
            Distribution::Beckmann => Some(beckmann_visible_slopes_inverse(
                ws,
                -mu.x / mu.z,
                -mu.y / mu.z,
            )),
        }
    }
}

/// The inverse of [`ggx_visible_unit`]: project the unit-roughness normal `m` onto the view
/// frame, undo the warp of the hidden half, and read the disk point's polar coordinates.
/// `None` when `m` falls outside the visible projected disk (not visible from `v`).
fn ggx_visible_unit_inverse(v: Vec3, m: Vec3) -> Option<Vec2> {
    let (t1, t2) = view_frame(V3::from(v));
    let (t1, t2) = (t1.vec3(), t2.vec3());
    let (p1, p2) = (m.dot(t1), m.dot(t2));
    // s >= 1/2 for v in the upper hemisphere, so the warp inverts.
    let s = 0.5 * (1.0 + v.z);
    let disk_y = (p2 - (1.0 - s) * (1.0 - p1 * p1).max(0.0).sqrt()) / s;
    let r2 = p1 * p1 + disk_y * disk_y;
    if r2 > 1.0 + 1e-4 {
        return None;
    }
    let mut phi = disk_y.atan2(p1);
    if phi < 0.0 {
        phi += 2.0 * PI;
    }
    Some(
        Vec2::new(r2, phi / (2.0 * PI))
            .clamp(Vec2::ZERO, Vec2::splat(crate::sampling::ONE_MINUS_EPSILON)),
    )
}

/// The inverse of [`beckmann_visible_slopes`]: rotate the slopes into the view azimuth's
/// frame, then u.x is the slope CDF along the view azimuth (the forward Newton iteration's
/// equation, evaluated) and u.y the Gaussian CDF of the other slope; seen from the normal,
/// the polar form of the 2-D Gaussian.
fn beckmann_visible_slopes_inverse(v: Vec3, sx: f32, sy: f32) -> Vec2 {
    let len = f64::from(v.x).hypot(f64::from(v.y));
    let (cos_p, sin_p) = if len > 0.0 {
        (f64::from(v.x) / len, f64::from(v.y) / len)
    } else {
        (1.0, 0.0)
    };
    let (x, y) = (f64::from(sx), f64::from(sy));
    let (sx, sy) = (cos_p * x + sin_p * y, -sin_p * x + cos_p * y);
    let cos_t = f64::from(v.z).clamp(0.0, 1.0);
    let (u1, u2) = if cos_t > 0.9999 {
        let mut phi = sy.atan2(sx);
        if phi < 0.0 {
            phi += 2.0 * std::f64::consts::PI;
        }
        (
            -(-(sx * sx + sy * sy)).exp_m1(),
            phi / (2.0 * std::f64::consts::PI),
        )
    } else {
        let sin_t = (1.0 - cos_t * cos_t).sqrt();
        let (tan_t, cot_t) = (sin_t / cos_t, cos_t / sin_t);
        let inv_sqrt_pi = 1.0 / std::f64::consts::PI.sqrt();
        let norm = 1.0 / (1.0 + erf(cot_t) + inv_sqrt_pi * tan_t * (-cot_t * cot_t).exp());
        (
            norm * (1.0 + erf(sx) + inv_sqrt_pi * tan_t * (-sx * sx).exp()),
            0.5 * (1.0 + erf(sy)),
        )
    };
    Vec2::new(u1 as f32, u2 as f32)
        .clamp(Vec2::ZERO, Vec2::splat(crate::sampling::ONE_MINUS_EPSILON))
}

fn zero<T: Real>() -> T {
    T::c(0.0)
}

/// D(m) over any [`Real`] (what [`Microfacet::d`] evaluates): the exponent of both
/// distributions is tan^2(theta) (cos^2 phi / ax^2 + sin^2 phi / ay^2) =
/// (x^2/ax^2 + y^2/ay^2) / z^2.
pub fn d_r<T: Real>(mf: &Microfacet, m: V3<T>) -> T {
    if m.z <= zero() {
        return zero();
    }
    let (ax, ay) = (T::c(mf.alpha_x as f64), T::c(mf.alpha_y as f64));
    let cos4 = (m.z * m.z) * (m.z * m.z);
    let e = ((m.x / ax).sqr() + (m.y / ay).sqr()) / (m.z * m.z);
    let k = T::c(std::f64::consts::PI) * ax * ay * cos4;
    let d = match mf.distribution {
        Distribution::Beckmann => (-e).exp() / k,
        Distribution::Ggx => (k * (T::c(1.0) + e).sqr()).recip(),
    };
    if d.is_finite() { d } else { zero() }
}

/// Smith's Lambda(w) over any [`Real`] ([`Microfacet::lambda`]). Beckmann's two terms cancel
/// at grazing angles, so for a plain float they are evaluated in f64.
pub fn lambda_r<T: Real>(mf: &Microfacet, w: V3<T>) -> T {
    let z2 = w.z * w.z;
    let xy2 = (w.x * T::c(mf.alpha_x as f64)).sqr() + (w.y * T::c(mf.alpha_y as f64)).sqr();
    if xy2 == zero() {
        return zero();
    }
    if z2 == zero() {
        return T::c(f64::INFINITY);
    }
    // alpha tan(theta) in the direction's azimuth.
    let alpha_tan2 = xy2 / z2;
    match mf.distribution {
        Distribution::Ggx => T::c(0.5) * ((T::c(1.0) + alpha_tan2).sqrt() - T::c(1.0)),
        Distribution::Beckmann if !T::DIFFERENTIABLE => T::c(beckmann_lambda(alpha_tan2.value())),
        Distribution::Beckmann => beckmann_lambda(alpha_tan2),
    }
}

/// Beckmann's Lambda from alpha^2 tan^2(theta) (Heitz 2014, eq. 72), clamped at zero.
fn beckmann_lambda<T: Real>(alpha_tan2: T) -> T {
    let a = alpha_tan2.sqrt().recip();
    let l = T::c(0.5) * ((-(a * a)).exp() / (a * T::c(std::f64::consts::PI.sqrt())) - erfc_r(a));
    l.max(zero())
}

/// G1(w) = 1 / (1 + Lambda(w)) over any [`Real`].
pub fn g1_r<T: Real>(mf: &Microfacet, w: V3<T>) -> T {
    (T::c(1.0) + lambda_r(mf, w)).recip()
}

/// G1(wo) G1(wi) over any [`Real`].
pub fn g_r<T: Real>(mf: &Microfacet, wo: V3<T>, wi: V3<T>) -> T {
    g1_r(mf, wo) * g1_r(mf, wi)
}

/// D_w(m) over any [`Real`] ([`Microfacet::pdf_visible`]).
pub fn pdf_visible_r<T: Real>(mf: &Microfacet, w: V3<T>, m: V3<T>) -> T {
    let w = if w.z < zero() { -w } else { w };
    if w.z == zero() {
        return zero();
    }
    g1_r(mf, w) * w.dot(m).max(zero()) * d_r(mf, m) / w.z
}

/// A visible micronormal over any [`Real`] ([`Microfacet::sample_visible`]).
pub fn sample_visible_r<T: Real>(mf: &Microfacet, w: V3<T>, u: [T; 2]) -> Option<V3<T>> {
    let w = if w.z < zero() { -w } else { w };
    let (ax, ay) = (T::c(mf.alpha_x as f64), T::c(mf.alpha_y as f64));
    // Stretch to the configuration with unit roughness (Heitz 2014, section 5.3).
    let ws = V3::new(ax * w.x, ay * w.y, w.z).try_normalize()?;
    let m = match mf.distribution {
        Distribution::Ggx => {
            let m = ggx_visible_unit(ws, u);
            V3::new(m.x, m.y, m.z.max(zero()))
        }
        Distribution::Beckmann => {
            let (sx, sy) = beckmann_visible_slopes(ws, u);
            V3::new(-sx, -sy, T::c(1.0))
        }
    };
    // Unstretch: normals transform with the inverse transpose of the stretch.
    let m = V3::new(ax * m.x, ay * m.y, m.z).try_normalize()?;
    (m.z > zero()).then_some(m)
}

/// The view frame of Heitz 2018's listing 1: t1 horizontal and perpendicular to `v`,
/// t2 = v x t1 (any horizontal t1 at normal incidence).
fn view_frame<T: Real>(v: V3<T>) -> (V3<T>, V3<T>) {
    let len2 = v.x * v.x + v.y * v.y;
    let t1 = if len2 > zero() {
        V3::new(-v.y, v.x, zero()) / len2.sqrt()
    } else {
        V3::new(T::c(1.0), zero(), zero())
    };
    (t1, v.cross(t1))
}

/// Visible normal of the unit-roughness GGX (a hemisphere of normals projected onto the view
/// plane), Heitz 2018, listing 1: sample the projected disk, warp its half hidden by the view
/// direction, lift back to the hemisphere.
fn ggx_visible_unit<T: Real>(v: V3<T>, u: [T; 2]) -> V3<T> {
    let (t1, t2) = view_frame(v);
    let one = T::c(1.0);
    let r = u[0].sqrt();
    let phi = T::c(2.0 * std::f64::consts::PI) * u[1];
    let p1 = r * phi.cos();
    let s = T::c(0.5) * (one + v.z);
    let p2 = (one - s) * (one - p1 * p1).max(zero()).sqrt() + s * r * phi.sin();
    let p3 = (one - p1 * p1 - p2 * p2).max(zero()).sqrt();
    t1 * p1 + t2 * p2 + v * p3
}

/// Two Newton steps on g(x) = 0 from its root `x0` computed in f64: the value stays the
/// root and the derivatives become the implicit function's. At a root Newton's map N has
/// dN/dx = 0, so the first step gives x' = -g_u / g_x and the second, through
/// N_xx x'^2 + 2 N_xu x' + N_uu, the exact second derivatives.
fn implicit_root<T: Real>(x0: f64, g: impl Fn(T) -> (T, T)) -> T {
    let mut x = T::c(x0);
    for _ in 0..2 {
        let (v, d) = g(x);
        x -= v / d;
    }
    x
}

/// Slopes of a visible normal of the unit-roughness Beckmann distribution seen from the unit
/// direction `v` (Heitz and d'Eon 2014, "Importance sampling microfacet-based BSDFs using the
/// distribution of visible normals", section 4 and appendix): the slope along the view
/// azimuth by inverting its CDF with a safeguarded Newton iteration ([`beckmann_slope_x`]),
/// the other slope from a Gaussian, then rotated by the view azimuth. For a plain float in
/// f64 (the CDF inversion cancels); for a differentiable one the f64 roots are the values
/// and [`implicit_root`] gives their derivatives.
fn beckmann_visible_slopes<T: Real>(v: V3<T>, u: [T; 2]) -> (T, T) {
    if T::DIFFERENTIABLE {
        return beckmann_slopes_core(v, u);
    }
    let v64 = V3::new(v.x.value(), v.y.value(), v.z.value());
    let (sx, sy) = beckmann_slopes_core::<f64>(v64, [u[0].value(), u[1].value()]);
    (T::c(sx), T::c(sy))
}

fn beckmann_slopes_core<T: Real>(v: V3<T>, u: [T; 2]) -> (T, T) {
    let u1 = u[0].max(T::c(1e-7));
    let u2 = u[1].max(T::c(1e-7)).min(T::c(1.0 - 1e-7));
    let one = T::c(1.0);
    let cos_t = v.z.max(zero()).min(one);
    let (sx, sy) = if cos_t.value() > 0.9999 {
        // Seen from the normal, the visible slopes are the slopes: a 2D Gaussian of variance 1/2.
        let r = (-(one - u1).ln()).sqrt();
        let phi = T::c(2.0 * std::f64::consts::PI) * u2;
        (r * phi.cos(), r * phi.sin())
    } else if !T::DIFFERENTIABLE {
        (
            T::c(beckmann_slope_x(cos_t.value(), u1.value())),
            T::c(erfinv(2.0 * u2.value() - 1.0)),
        )
    } else {
        beckmann_slopes_implicit(cos_t, u1, u2)
    };
    // Rotate from the view azimuth's frame into the tangent frame.
    let len = v.x.hypot(v.y);
    let (cos_p, sin_p) = if len > zero() {
        (v.x / len, v.y / len)
    } else {
        (one, zero())
    };
    (cos_p * sx - sin_p * sy, sin_p * sx + cos_p * sy)
}

/// The two slope roots of [`beckmann_slopes_core`] with their implicit derivatives.
fn beckmann_slopes_implicit<T: Real>(cos_t: T, u1: T, u2: T) -> (T, T) {
    let one = T::c(1.0);
    let isp = 1.0 / std::f64::consts::PI.sqrt();
    let sin_t = (one - cos_t * cos_t).sqrt();
    let (tan_t, cot_t) = (sin_t / cos_t, cos_t / sin_t);
    let norm = (one + erf_r(cot_t) + T::c(isp) * tan_t * (-(cot_t * cot_t)).exp()).recip();
    let sx = implicit_root(beckmann_slope_x(cos_t.value(), u1.value()), |x: T| {
        let e = (-(x * x)).exp();
        let c = norm * (one + erf_r(x) + T::c(isp) * tan_t * e) - u1;
        (c, norm * T::c(2.0 * isp) * e * (one - x * tan_t))
    });
    let target = T::c(2.0) * u2 - one;
    let sy = implicit_root(erfinv(target.value()), |y: T| {
        (erf_r(y) - target, T::c(2.0 * isp) * (-(y * y)).exp())
    });
    (sx, sy)
}

/// The slope along the view azimuth of a visible Beckmann normal (unit roughness) seen at
/// incidence cosine `cos_t` < 0.9999, from u1 in (0, 1): the root x of
/// C(x) = norm (1 + erf(x) + tan/sqrt(pi) exp(-x^2)) = u1, by a safeguarded Newton iteration
/// on b = erf(x) from the paper's polynomial first guess (Heitz and d'Eon 2014, appendix).
/// The replay differentiates the same root by two more Newton steps over its scalar
/// ([`super::generic`]).
pub fn beckmann_slope_x(cos_t: f64, u1: f64) -> f64 {
    let sin_t = (1.0 - cos_t * cos_t).sqrt();
    let tan_t = sin_t / cos_t;
    let cot_t = cos_t / sin_t;
    let inv_sqrt_pi = 1.0 / std::f64::consts::PI.sqrt();
    // CDF of the slope x along the view azimuth, in terms of b = erf(x):
    // C(b) = norm (1 + b + tan/sqrt(pi) exp(-erfinv(b)^2)), C(-1) = 0, C(erf(cot)) = 1.
    let norm = 1.0 / (1.0 + erf(cot_t) + inv_sqrt_pi * tan_t * (-cot_t * cot_t).exp());
    let (mut lo, mut hi) = (-1.0f64, erf(cot_t));
    // The paper's polynomial fit of the inverse as the first guess.
    let theta = cos_t.acos();
    let fit = 1.0 + theta * (-0.876 + theta * (0.4265 - 0.0594 * theta));
    let mut b = hi - (1.0 + hi) * (1.0 - u1).powf(fit);
    for _ in 0..20 {
        if !(b >= lo && b <= hi) {
            b = 0.5 * (lo + hi);
        }
        let x = erfinv(b);
        let value = norm * (1.0 + b + inv_sqrt_pi * tan_t * (-x * x).exp()) - u1;
        if value.abs() < 1e-9 {
            break;
        }
        if value > 0.0 {
            hi = b;
        } else {
            lo = b;
        }
        let derivative = norm * (1.0 - x * tan_t);
        b -= value / derivative;
    }
    erfinv(b)
}

/// The error function, via [`erfc`] (relative error of erfc below 1.2e-7, so absolute
/// error of erf below 2.4e-7).
pub fn erf(x: f64) -> f64 {
    1.0 - erfc(x)
}

/// The complementary error function erfc(x) = 1 - erf(x), relative error below 1.2e-7
/// everywhere (Numerical Recipes, 2nd ed., `erfcc`).
pub fn erfc(x: f64) -> f64 {
    erfc_r(x)
}

/// [`erfc`] over any [`Real`] (the same Horner scheme).
pub fn erfc_r<T: Real>(x: T) -> T {
    let z = x.abs();
    let t = (T::c(1.0) + T::c(0.5) * z).recip();
    let k = [
        -0.82215223,
        1.48851587,
        -1.13520398,
        0.27886807,
        -0.18628806,
        0.09678418,
        0.37409196,
        1.00002368,
    ];
    let mut p = T::c(0.17087277);
    for c in k {
        p = T::c(c) + t * p;
    }
    let poly = -(z * z) - T::c(1.26551223) + t * p;
    let r = t * poly.exp();
    if x >= zero() { r } else { T::c(2.0) - r }
}

/// [`erf`] over any [`Real`].
pub fn erf_r<T: Real>(x: T) -> T {
    T::c(1.0) - erfc_r(x)
}

/// The inverse error function on (-1, 1): Giles' single-precision approximation as the first
/// guess, polished by two Newton steps on [`erf`] so that it inverts our `erf` exactly enough
/// for the Newton iteration above to converge.
pub fn erfinv(y: f64) -> f64 {
    let y = y.clamp(-1.0 + 1e-15, 1.0 - 1e-15);
    let w = -((1.0 - y) * (1.0 + y)).ln();
    let mut x = if w < 5.0 {
        let w = w - 2.5;
        let mut p = 2.810_226_36e-08;
        p = 3.432_739_39e-07 + p * w;
        p = -3.523_387_7e-06 + p * w;
        p = -4.391_506_54e-06 + p * w;
        p = 0.000_218_580_87 + p * w;
        p = -0.001_253_725_03 + p * w;
        p = -0.004_177_681_64 + p * w;
        p = 0.246_640_727 + p * w;
        p = 1.501_409_41 + p * w;
        p * y
    } else {
        let w = w.sqrt() - 3.0;
        let mut p = -0.000_200_214_257;
        p = 0.000_100_950_558 + p * w;
        p = 0.001_349_343_22 + p * w;
        p = -0.003_673_428_44 + p * w;
        p = 0.005_739_507_73 + p * w;
        p = -0.007_622_461_3 + p * w;
        p = 0.009_438_870_47 + p * w;
        p = 1.001_674_06 + p * w;
        p = 2.832_976_82 + p * w;
        p * y
    };
    for _ in 0..2 {
        let err = erf(x) - y;
        x -= err / (2.0 / std::f64::consts::PI.sqrt() * (-x * x).exp());
    }
    x
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn erf_inverts() {
        for i in 1..200 {
            let y = -1.0 + i as f64 / 100.0;
            assert!((erf(erfinv(y)) - y).abs() < 1e-9, "{y}");
        }
        assert!((erf(0.5) - 0.520_499_877_813_046_5).abs() < 2e-7);
    }
}

//! The BSDFs over any [`Real`]: what the replay of an mmlt technique (issue 30,
//! `papers/h2mc.md`) differentiates. Every function here follows its f32 counterpart in
//! this module's siblings term by term, with the discrete choices (which lobe, which side)
//! read from values, so that a branch holds its choice and the derivative is that branch's.
//! The f64 replay's value equals the renderer's to rounding on paths of six scenes
//! (`tests/replay.rs`), which is what keeps the two in step.
//!
//! Colours are [`V3`] (r, g, b). Delta lobes return their sampled direction with the lobe's
//! throughput f |cos| / pdf, as the walks use them.

use super::microfacet::{Distribution, Microfacet, beckmann_slope_x, erfinv};
use super::{Bsdf, ConductorFresnel, SurfaceBsdf, TransportMode};
use crate::autodiff::{Real, V3};
use crate::color::Rgb;
use crate::geometry::Frame;
use crate::sampling::cosine_hemisphere_r;

/// An f32 colour as a constant [`V3`].
pub fn rgb<T: Real>(c: Rgb) -> V3<T> {
    V3::new(T::c(c.r as f64), T::c(c.g as f64), T::c(c.b as f64))
}

fn zero<T: Real>() -> T {
    T::c(0.0)
}

/// An orthonormal frame over a [`Real`] ([`Frame`]'s).
#[derive(Clone, Copy, Debug)]
pub struct FrameR<T> {
    pub s: V3<T>,
    pub t: V3<T>,
    pub n: V3<T>,
}

impl<T: Real> FrameR<T> {
    /// [`Frame::from_z`] (Duff et al. 2017), the sign read from the value.
    pub fn from_z(n: V3<T>) -> Self {
        let sign = T::c(if n.z.value().is_sign_negative() {
            -1.0
        } else {
            1.0
        });
        let a = -(sign + n.z).recip();
        let b = n.x * n.y * a;
        let one = T::c(1.0);
        let s = V3::new(one + sign * n.x * n.x * a, sign * b, -sign * n.x);
        let t = V3::new(b, sign + n.y * n.y * a, -n.y);
        Self { s, t, n }
    }

    /// The frame with first axis along the constant tangent `dpdu` projected into the
    /// plane of `n` (the scene's uv frame of anisotropic BSDFs).
    pub fn from_tangent(n: V3<T>, dpdu: glam::Vec3) -> Option<Self> {
        let d = V3::from_vec3(dpdu);
        let s = (d - n * n.dot(d)).try_normalize()?;
        Some(Self {
            s,
            t: n.cross(s),
            n,
        })
    }

    pub fn constant(f: &Frame) -> Self {
        Self {
            s: V3::from_vec3(f.s),
            t: V3::from_vec3(f.t),
            n: V3::from_vec3(f.n),
        }
    }

    pub fn to_local(&self, v: V3<T>) -> V3<T> {
        V3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    pub fn to_world(&self, v: V3<T>) -> V3<T> {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// [`super::microfacet::erfc`] over a [`Real`].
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

pub fn erf_r<T: Real>(x: T) -> T {
    T::c(1.0) - erfc_r(x)
}

/// D(m) ([`Microfacet::d`]).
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
    if d.value().is_finite() { d } else { zero() }
}

/// Smith's Lambda(w) ([`Microfacet::lambda`]). Beckmann's is evaluated in f64 for a
/// plain float (its two terms cancel at grazing angles), over the scalar for a
/// differentiable one.
pub fn lambda_r<T: Real>(mf: &Microfacet, w: V3<T>) -> T {
    if mf.distribution == Distribution::Beckmann && !T::DIFFERENTIABLE {
        let w64 = V3::new(w.x.value(), w.y.value(), w.z.value());
        return T::c(lambda_core::<f64>(mf, w64));
    }
    lambda_core(mf, w)
}

fn lambda_core<T: Real>(mf: &Microfacet, w: V3<T>) -> T {
    let z2 = w.z * w.z;
    let xy2 = (w.x * T::c(mf.alpha_x as f64)).sqr() + (w.y * T::c(mf.alpha_y as f64)).sqr();
    if xy2 == zero() {
        return zero();
    }
    if z2 == zero() {
        return T::c(f64::INFINITY);
    }
    let alpha_tan2 = xy2 / z2;
    match mf.distribution {
        Distribution::Ggx => T::c(0.5) * ((T::c(1.0) + alpha_tan2).sqrt() - T::c(1.0)),
        Distribution::Beckmann => {
            let a = alpha_tan2.sqrt().recip();
            let l = T::c(0.5)
                * ((-(a * a)).exp() / (a * T::c(std::f64::consts::PI.sqrt())) - erfc_r(a));
            l.max(zero())
        }
    }
}

pub fn g1_r<T: Real>(mf: &Microfacet, w: V3<T>) -> T {
    (T::c(1.0) + lambda_r(mf, w)).recip()
}

/// D_w(m) ([`Microfacet::pdf_visible`]).
pub fn pdf_visible_r<T: Real>(mf: &Microfacet, w: V3<T>, m: V3<T>) -> T {
    let w = if w.z < zero() { -w } else { w };
    if w.z == zero() {
        return zero();
    }
    g1_r(mf, w) * w.dot(m).max(zero()) * d_r(mf, m) / w.z
}

/// [`Microfacet::sample_visible`].
pub fn sample_visible_r<T: Real>(mf: &Microfacet, w: V3<T>, u: [T; 2]) -> Option<V3<T>> {
    let w = if w.z < zero() { -w } else { w };
    let (ax, ay) = (T::c(mf.alpha_x as f64), T::c(mf.alpha_y as f64));
    let ws = V3::new(ax * w.x, ay * w.y, w.z).try_normalize()?;
    let m = match mf.distribution {
        Distribution::Ggx => {
            let m = ggx_visible_unit_r(ws, u);
            V3::new(m.x, m.y, m.z.max(zero()))
        }
        Distribution::Beckmann => {
            let (sx, sy) = beckmann_visible_slopes_r(ws, u);
            V3::new(-sx, -sy, T::c(1.0))
        }
    };
    let m = V3::new(ax * m.x, ay * m.y, m.z).try_normalize()?;
    (m.z > zero()).then_some(m)
}

fn view_frame_r<T: Real>(v: V3<T>) -> (V3<T>, V3<T>) {
    let len2 = v.x * v.x + v.y * v.y;
    let t1 = if len2 > zero() {
        V3::new(-v.y, v.x, zero()) * len2.sqrt().recip()
    } else {
        V3::new(T::c(1.0), zero(), zero())
    };
    (t1, v.cross(t1))
}

/// Heitz 2018's listing 1 ([`super::microfacet`]'s `ggx_visible_unit`).
fn ggx_visible_unit_r<T: Real>(v: V3<T>, u: [T; 2]) -> V3<T> {
    let (t1, t2) = view_frame_r(v);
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

/// The visible slopes of the unit-roughness Beckmann distribution
/// ([`super::microfacet`]'s `beckmann_visible_slopes`): the roots of the slope CDFs found
/// in f64 by the renderer's own solver, differentiated by [`implicit_root`].
fn beckmann_visible_slopes_r<T: Real>(v: V3<T>, u: [T; 2]) -> (T, T) {
    let u1 = u[0].max(T::c(1e-7));
    let u2 = u[1].max(T::c(1e-7)).min(T::c(1.0 - 1e-7));
    let one = T::c(1.0);
    let cos_t = v.z.max(zero()).min(one);
    let two_pi = T::c(2.0 * std::f64::consts::PI);
    let isp = 1.0 / std::f64::consts::PI.sqrt();
    let (sx, sy) = if cos_t.value() > 0.9999 {
        let r = (-(one - u1).ln()).sqrt();
        let phi = two_pi * u2;
        (r * phi.cos(), r * phi.sin())
    } else if !T::DIFFERENTIABLE {
        (
            T::c(beckmann_slope_x(cos_t.value(), u1.value())),
            T::c(erfinv(2.0 * u2.value() - 1.0)),
        )
    } else {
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
    };
    let len2 = v.x * v.x + v.y * v.y;
    let (cos_p, sin_p) = if len2 > zero() {
        let r = len2.sqrt().recip();
        (v.x * r, v.y * r)
    } else {
        (one, zero())
    };
    (cos_p * sx - sin_p * sy, sin_p * sx + cos_p * sy)
}

/// [`super::fresnel_conductor`] of one channel.
pub fn fresnel_conductor_r<T: Real>(cos_i: T, eta: f64, k: f64) -> T {
    let c = cos_i.abs().min(T::c(1.0));
    let c2 = c * c;
    let s2 = T::c(1.0) - c2;
    let t0 = T::c(eta * eta - k * k) - s2;
    let a2b2 = (t0 * t0 + T::c(4.0 * eta * eta * k * k)).sqrt();
    let a = (T::c(0.5) * (a2b2 + t0)).max(zero()).sqrt();
    let t1 = a2b2 + c2;
    let t2 = T::c(2.0) * c * a;
    let rs = (t1 - t2) / (t1 + t2);
    let t3 = c2 * a2b2 + s2 * s2;
    let t4 = t2 * s2;
    let rp = rs * (t3 - t4) / (t3 + t4);
    let f = T::c(0.5) * (rs + rp);
    if f.value().is_finite() {
        f.max(zero()).min(T::c(1.0))
    } else {
        T::c(1.0)
    }
}

fn conductor_fresnel_r<T: Real>(fr: ConductorFresnel, cos_i: T) -> V3<T> {
    match fr {
        ConductorFresnel::One => V3::splat(T::c(1.0)),
        // In f64 for a plain float, as the renderer always evaluated it.
        ConductorFresnel::Complex { eta, k } if !T::DIFFERENTIABLE => {
            let c = cos_i.value();
            let f = |e: f32, k: f32| T::c(fresnel_conductor_r::<f64>(c, e as f64, k as f64));
            V3::new(f(eta.r, k.r), f(eta.g, k.g), f(eta.b, k.b))
        }
        ConductorFresnel::Complex { eta, k } => V3::new(
            fresnel_conductor_r(cos_i, eta.r as f64, k.r as f64),
            fresnel_conductor_r(cos_i, eta.g as f64, k.g as f64),
            fresnel_conductor_r(cos_i, eta.b as f64, k.b as f64),
        ),
    }
}

/// [`super::fresnel_dielectric`].
pub fn fresnel_dielectric_r<T: Real>(cos_i: T, eta: f64) -> T {
    let (cos_i, eta) = if cos_i < zero() {
        (-cos_i, 1.0 / eta)
    } else {
        (cos_i, eta)
    };
    let one = T::c(1.0);
    let cos_i = cos_i.min(one);
    let sin2_i = (one - cos_i * cos_i).max(zero());
    let sin2_t = sin2_i * T::c(1.0 / (eta * eta));
    if sin2_t >= one {
        return one;
    }
    let cos_t = (one - sin2_t).max(zero()).sqrt();
    let e = T::c(eta);
    let r_parl = (e * cos_i - cos_t) / (e * cos_i + cos_t);
    let r_perp = (cos_i - e * cos_t) / (cos_i + e * cos_t);
    T::c(0.5) * (r_parl * r_parl + r_perp * r_perp)
}

/// Refraction of `wo` through the micronormal `n` on its side ([`super::refract`] with
/// n = ±z, and the rough dielectric's `refract_about`).
fn refract_about_r<T: Real>(wo: V3<T>, n: V3<T>, etap: f64) -> Option<V3<T>> {
    let cos_i = wo.dot(n);
    let sin2_t = (T::c(1.0) - cos_i * cos_i).max(zero()) * T::c(1.0 / (etap * etap));
    if sin2_t >= T::c(1.0) {
        return None;
    }
    let cos_t = (T::c(1.0) - sin2_t).sqrt();
    (wo * T::c(-1.0 / etap) + n * (cos_i * T::c(1.0 / etap) - cos_t)).try_normalize()
}

fn mirror<T: Real>(w: V3<T>) -> V3<T> {
    V3::new(-w.x, -w.y, w.z)
}

fn upper<T: Real>(wo: V3<T>, wi: V3<T>) -> (V3<T>, V3<T>) {
    if wo.z < zero() { (-wo, -wi) } else { (wo, wi) }
}

/// The rough dielectric's pair terms (etap, h, cos_oh, cos_ih, F), as its `Pair::new`.
fn dielectric_pair<T: Real>(eta: f64, wo: V3<T>, wi: V3<T>) -> Option<(f64, V3<T>, T, T, T)> {
    if wo.z == zero() || wi.z == zero() {
        return None;
    }
    let reflect = wo.z * wi.z > zero();
    let etap = if reflect {
        1.0
    } else if wo.z > zero() {
        eta
    } else {
        1.0 / eta
    };
    let h = (wo + wi * T::c(etap)).try_normalize()?;
    let h = if h.z < zero() { -h } else { h };
    if wo.dot(h) * wo.z <= zero() || wi.dot(h) * wi.z <= zero() {
        return None;
    }
    let (cos_oh, cos_ih) = (wo.dot(h), wi.dot(h));
    Some((etap, h, cos_oh, cos_ih, fresnel_dielectric_r(cos_oh, eta)))
}

/// [`Bsdf::eval_local`].
pub fn eval_local_r<T: Real>(b: &Bsdf, wo: V3<T>, wi: V3<T>, mode: TransportMode) -> V3<T> {
    let black = V3::splat(zero());
    match *b {
        Bsdf::Diffuse { r } => {
            if wo.z * wi.z > zero() {
                rgb::<T>(r).scale(std::f64::consts::FRAC_1_PI)
            } else {
                black
            }
        }
        Bsdf::RoughConductor { r, fresnel, mf } => {
            let (wo, wi) = upper(wo, wi);
            if wo.z <= zero() || wi.z <= zero() {
                return black;
            }
            let Some(h) = (wo + wi).try_normalize() else {
                return black;
            };
            let d = d_r(&mf, h);
            if d == zero() {
                return black;
            }
            let scale = d * g1_r(&mf, wo) * g1_r(&mf, wi) / (T::c(4.0) * wo.z * wi.z);
            rgb::<T>(r).mul_elem(conductor_fresnel_r(fresnel, wo.dot(h))) * scale
        }
        Bsdf::RoughDielectric { eta, mf } => {
            let Some((etap, h, cos_oh, cos_ih, f)) = dielectric_pair(eta as f64, wo, wi) else {
                return black;
            };
            let d = d_r(&mf, h);
            if d == zero() {
                return black;
            }
            let g = g1_r(&mf, wo) * g1_r(&mf, wi);
            let v = if etap == 1.0 && wo.z * wi.z > zero() {
                f * d * g / (T::c(4.0) * (wo.z * wi.z).abs())
            } else {
                let denom = (cos_ih + cos_oh * T::c(1.0 / etap)).sqr() * wo.z * wi.z;
                let mut t = (T::c(1.0) - f) * d * g * (cos_ih * cos_oh / denom).abs();
                if mode == TransportMode::Radiance {
                    t *= T::c(1.0 / (etap * etap));
                }
                t
            };
            if v.value().is_finite() {
                V3::splat(v)
            } else {
                black
            }
        }
        Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } => black,
    }
}

/// [`Bsdf::pdf_local`].
pub fn pdf_local_r<T: Real>(b: &Bsdf, wo: V3<T>, wi: V3<T>) -> T {
    match *b {
        Bsdf::Diffuse { .. } => {
            if wo.z * wi.z > zero() {
                wi.z.abs() * T::c(std::f64::consts::FRAC_1_PI)
            } else {
                zero()
            }
        }
        Bsdf::RoughConductor { mf, .. } => {
            let (wo, wi) = upper(wo, wi);
            if wo.z <= zero() || wi.z <= zero() {
                return zero();
            }
            let Some(h) = (wo + wi).try_normalize() else {
                return zero();
            };
            let cos_oh = wo.dot(h);
            if cos_oh <= zero() {
                return zero();
            }
            pdf_visible_r(&mf, wo, h) / (T::c(4.0) * cos_oh)
        }
        Bsdf::RoughDielectric { eta, mf } => {
            let Some((etap, h, cos_oh, cos_ih, f)) = dielectric_pair(eta as f64, wo, wi) else {
                return zero();
            };
            let p = pdf_visible_r(&mf, wo, h);
            let v = if wo.z * wi.z > zero() {
                p / (T::c(4.0) * cos_oh.abs()) * f
            } else {
                p * cos_ih.abs() / (cos_ih + cos_oh * T::c(1.0 / etap)).sqr() * (T::c(1.0) - f)
            };
            if v.value().is_finite() { v } else { zero() }
        }
        Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } => zero(),
    }
}

/// A sampled local direction and, for a delta lobe, its (f, probability).
pub type LocalSample<T> = (V3<T>, Option<(V3<T>, T)>);

/// The direction [`Bsdf::sample_local`] returns from `u` when it chooses the lobe that
/// reflects (`reflect`) or transmits, the lobe held fixed; with, for a delta lobe, its
/// f and its probability (the walk's weight is f |cos| / pdf), `None` for a non-delta one
/// (its value and density are [`eval_local_r`] and [`pdf_local_r`]).
pub fn sample_local_r<T: Real>(
    b: &Bsdf,
    wo: V3<T>,
    u: [T; 2],
    reflect: bool,
    mode: TransportMode,
) -> Option<LocalSample<T>> {
    let one = T::c(1.0);
    match *b {
        Bsdf::Diffuse { .. } => {
            let mut wi = cosine_hemisphere_r(u);
            if wo.z < zero() {
                wi.z = -wi.z;
            }
            Some((wi, None))
        }
        Bsdf::RoughConductor { mf, .. } => {
            let sign = if wo.z < zero() { -one } else { one };
            let wo_up = wo * sign;
            let h = sample_visible_r(&mf, wo_up, u)?;
            let cos_oh = wo_up.dot(h);
            if cos_oh <= zero() {
                return None;
            }
            let wi_up = h * (T::c(2.0) * cos_oh) - wo_up;
            Some((wi_up * sign, None))
        }
        Bsdf::RoughDielectric { eta, mf } => {
            let h = sample_visible_r(&mf, wo, u)?;
            let hs = if wo.z < zero() { -h } else { h };
            let cos_oh = wo.dot(hs);
            if cos_oh <= zero() {
                return None;
            }
            let wi = if reflect {
                hs * (T::c(2.0) * cos_oh) - wo
            } else {
                let etap = if wo.z > zero() { eta } else { 1.0 / eta };
                refract_about_r(wo, hs, etap as f64)?
            };
            Some((wi, None))
        }
        Bsdf::Conductor { r, fresnel } => {
            if !reflect {
                return None;
            }
            let wi = mirror(wo);
            let f = rgb::<T>(r).mul_elem(conductor_fresnel_r(fresnel, wo.z)) * wi.z.abs().recip();
            Some((wi, Some((f, one))))
        }
        Bsdf::Dielectric { eta } => {
            let f = fresnel_dielectric_r(wo.z, eta as f64);
            if reflect {
                let wi = mirror(wo);
                return Some((wi, Some((V3::splat(f / wi.z.abs()), f))));
            }
            let etap = if wo.z > zero() { eta } else { 1.0 / eta } as f64;
            let n = V3::new(zero(), zero(), if wo.z > zero() { one } else { -one });
            let wi = refract_about_r(wo, n, etap)?;
            let mut ft = (one - f) / wi.z.abs();
            if mode == TransportMode::Radiance {
                ft *= T::c(1.0 / (etap * etap));
            }
            Some((wi, Some((V3::splat(ft), one - f))))
        }
    }
}

/// A [`SurfaceBsdf`] over a [`Real`]: the BSDF's parameters (textures looked up at the
/// renderer's hit, held fixed) in a frame that moves with the shading normal.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceBsdfR<T> {
    pub bsdf: Bsdf,
    pub shading: FrameR<T>,
    pub ng: V3<T>,
    pub one_sided: bool,
}

impl<T: Real> SurfaceBsdfR<T> {
    /// The renderer's `b` in `shading`.
    pub fn new(b: &SurfaceBsdf, shading: FrameR<T>) -> Self {
        Self {
            bsdf: b.bsdf,
            shading,
            ng: V3::from_vec3(b.ng),
            one_sided: b.one_sided,
        }
    }

    fn shading_correction(&self, wo: V3<T>, wi: V3<T>, mode: TransportMode) -> T {
        if mode == TransportMode::Radiance {
            return T::c(1.0);
        }
        let num = wo.dot(self.shading.n).abs() * wi.dot(self.ng).abs();
        let den = wo.dot(self.ng).abs() * wi.dot(self.shading.n).abs();
        if den == zero() { zero() } else { num / den }
    }

    fn sides_agree(&self, wo: V3<T>, wi: V3<T>, lo: V3<T>, li: V3<T>) -> bool {
        let geometric = (wo.dot(self.ng) * wi.dot(self.ng)).value();
        let shading = (lo.z * li.z).value();
        geometric != 0.0 && shading != 0.0 && (geometric > 0.0) == (shading > 0.0)
    }

    fn back(&self, wo: V3<T>) -> bool {
        self.one_sided && wo.dot(self.ng) <= zero()
    }

    /// [`SurfaceBsdf::f`].
    pub fn f(&self, wo: V3<T>, wi: V3<T>, mode: TransportMode) -> V3<T> {
        let (lo, li) = (self.shading.to_local(wo), self.shading.to_local(wi));
        if self.back(wo) || !self.sides_agree(wo, wi, lo, li) {
            return V3::splat(zero());
        }
        eval_local_r(&self.bsdf, lo, li, mode) * self.shading_correction(wo, wi, mode)
    }

    /// [`SurfaceBsdf::pdf`].
    pub fn pdf(&self, wo: V3<T>, wi: V3<T>) -> T {
        let (lo, li) = (self.shading.to_local(wo), self.shading.to_local(wi));
        if self.back(wo) || !self.sides_agree(wo, wi, lo, li) {
            return zero();
        }
        pdf_local_r(&self.bsdf, lo, li)
    }

    /// [`SurfaceBsdf::sample`] with the lobe held (`reflect`): the world direction and the
    /// walk's throughput factor f |wi.ns| / pdf.
    pub fn sample(
        &self,
        wo: V3<T>,
        u: [T; 2],
        reflect: bool,
        mode: TransportMode,
    ) -> Option<(V3<T>, V3<T>)> {
        let lo = self.shading.to_local(wo);
        if lo.z == zero() || self.back(wo) {
            return None;
        }
        let (li, delta) = sample_local_r(&self.bsdf, lo, u, reflect, mode)?;
        let wi = self.shading.to_world(li).normalize();
        if !self.sides_agree(wo, wi, lo, li) {
            return None;
        }
        let (f, pdf) = match delta {
            Some(fp) => fp,
            None => (
                eval_local_r(&self.bsdf, lo, li, mode),
                pdf_local_r(&self.bsdf, lo, li),
            ),
        };
        if !(pdf > zero()) {
            return None;
        }
        let w = self.shading_correction(wo, wi, mode) * wi.dot(self.shading.n).abs() / pdf;
        Some((wi, f * w))
    }
}

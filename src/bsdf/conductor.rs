//! Conductors: Fresnel reflectance of a complex index of refraction, the smooth conductor
//! (a delta lobe) and the rough conductor (Cook-Torrance microfacet reflection, Walter et
//! al. 2007 eq. 20, sampled from visible normals).
//!
//! Both reflect on either side of the surface (the side of `wo`); Mitsuba's one-sidedness is
//! applied by [`super::SurfaceBsdf`].

use super::generic::{SampleR, rgb};
use super::microfacet::{Microfacet, d_r, g_r, pdf_visible_r, sample_visible_r};
use crate::autodiff::{Real, V3};
use crate::color::Rgb;
use glam::{Vec2, Vec3};

/// The complex relative index of refraction eta + i k of a conductor, per channel. `k = 0`,
/// `eta = 0` is not physical; [`ConductorFresnel::One`] is the perfect mirror.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum ConductorFresnel {
    /// F = 1 at every angle.
    One,
    Complex {
        eta: Rgb,
        k: Rgb,
    },
}

impl ConductorFresnel {
    /// Unpolarised Fresnel reflectance at incidence cosine `cos_i` (pbrt-v3 eq. 8.3 /
    /// `FrConductor`, the exact expression for a dielectric-conductor interface).
    pub fn eval(&self, cos_i: f32) -> Rgb {
        match *self {
            ConductorFresnel::One => Rgb::ONE,
            ConductorFresnel::Complex { eta, k } => Rgb::new(
                fresnel_conductor(cos_i, eta.r, k.r),
                fresnel_conductor(cos_i, eta.g, k.g),
                fresnel_conductor(cos_i, eta.b, k.b),
            ),
        }
    }

    /// A named metal (Mitsuba's names): RGB fits of the measured spectral eta and k of gold,
    /// silver, copper, aluminium and chromium, relative to vacuum; "none" is the mirror.
    pub fn named(name: &str) -> Option<Self> {
        let (eta, k) = match name {
            "none" => return Some(ConductorFresnel::One),
            "Au" => ([0.143119, 0.374957, 1.44248], [3.98316, 2.38572, 1.60322]),
            "Ag" => ([0.155265, 0.116723, 0.138342], [4.82835, 3.12225, 2.14696]),
            "Cu" => ([0.200438, 0.924033, 1.10221], [3.91295, 2.45285, 2.14219]),
            "Al" => ([1.65746, 0.880369, 0.521229], [9.22387, 6.26952, 4.837]),
            "Cr" => ([4.36968, 2.9167, 1.6547], [5.20643, 4.23136, 3.75495]),
            _ => return None,
        };
        Some(ConductorFresnel::Complex {
            eta: Rgb::from_array(eta),
            k: Rgb::from_array(k),
        })
    }

    /// The same interface seen from a medium of index `ext` instead of vacuum.
    pub fn relative_to(self, ext: f32) -> Self {
        match self {
            ConductorFresnel::One => self,
            ConductorFresnel::Complex { eta, k } => ConductorFresnel::Complex {
                eta: eta / ext,
                k: k / ext,
            },
        }
    }
}

/// Fresnel reflectance of one channel: |r_s|^2 and |r_p|^2 averaged, with a^2 + b^2 the
/// squared modulus of the complex cosine of refraction (pbrt-v3 section 8.2.1). The f32
/// renderer evaluates it in f64 ([`fresnel_conductor_r`]).
pub fn fresnel_conductor(cos_i: f32, eta: f32, k: f32) -> f32 {
    fresnel_conductor_r::<f64>(cos_i as f64, eta as f64, k as f64) as f32
}

/// [`fresnel_conductor`] over any [`Real`].
#[inline]
pub fn fresnel_conductor_r<T: Real>(cos_i: T, eta: f64, k: f64) -> T {
    let c = cos_i.abs().min(T::c(1.0));
    let c2 = c * c;
    let s2 = T::c(1.0) - c2;
    let t0 = T::c(eta * eta - k * k) - s2;
    let a2b2 = (t0 * t0 + T::c(4.0 * eta * eta * k * k)).sqrt();
    let a = (T::c(0.5) * (a2b2 + t0)).max(T::c(0.0)).sqrt();
    let t1 = a2b2 + c2;
    let t2 = T::c(2.0) * c * a;
    let rs = (t1 - t2) / (t1 + t2);
    let t3 = c2 * a2b2 + s2 * s2;
    let t4 = t2 * s2;
    let rp = rs * (t3 - t4) / (t3 + t4);
    let f = T::c(0.5) * (rs + rp);
    if f.is_finite() {
        f.max(T::c(0.0)).min(T::c(1.0))
    } else {
        T::c(1.0)
    }
}

/// [`ConductorFresnel::eval`] over any [`Real`]: for a plain float in f64, as the renderer
/// has always evaluated it.
#[inline]
pub fn conductor_fresnel_r<T: Real>(fr: ConductorFresnel, cos_i: T) -> V3<T> {
    match fr {
        ConductorFresnel::One => V3::splat(T::c(1.0)),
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

/// Smooth conductor: mirror direction with weight r F(cos) (a delta lobe of probability 1).
#[inline]
pub fn sample_smooth_r<T: Real>(r: Rgb, fresnel: ConductorFresnel, wo: V3<T>) -> SampleR<T> {
    let wi = V3::new(-wo.x, -wo.y, wo.z);
    SampleR {
        wi,
        f: rgb::<T>(r).mul_elem(conductor_fresnel_r(fresnel, wo.z)) / wi.z.abs(),
        pdf: T::c(1.0),
        delta: true,
    }
}

/// Flip a pair to the upper hemisphere when `wo` is below: the BSDF is mirrored on the back.
#[inline]
fn upper<T: Real>(wo: V3<T>, wi: V3<T>) -> (V3<T>, V3<T>) {
    if wo.z < T::c(0.0) {
        (-wo, -wi)
    } else {
        (wo, wi)
    }
}

/// The rough conductor's BRDF f = r F(wo.h) D(h) G(wo, wi) / (4 |wo.z| |wi.z|) with h the
/// half vector (solid angle), zero unless both directions are on the same side.
pub fn eval_rough_r<T: Real>(
    r: Rgb,
    fresnel: ConductorFresnel,
    mf: &Microfacet,
    wo: V3<T>,
    wi: V3<T>,
) -> V3<T> {
    let zero = T::c(0.0);
    let (wo, wi) = upper(wo, wi);
    if wo.z <= zero || wi.z <= zero {
        return V3::splat(zero);
    }
    let Some(h) = (wo + wi).try_normalize() else {
        return V3::splat(zero);
    };
    let d = d_r(mf, h);
    if d == zero {
        return V3::splat(zero);
    }
    let scale = d * g_r(mf, wo, wi) / (T::c(4.0) * wo.z * wi.z);
    rgb::<T>(r).mul_elem(conductor_fresnel_r(fresnel, wo.dot(h))) * scale
}

/// Solid-angle density of [`sample_rough_r`]: D_wo(h) / (4 wo.h), the Jacobian of reflection
/// about h (Walter et al. 2007, eq. 14).
pub fn pdf_rough_r<T: Real>(mf: &Microfacet, wo: V3<T>, wi: V3<T>) -> T {
    let zero = T::c(0.0);
    let (wo, wi) = upper(wo, wi);
    if wo.z <= zero || wi.z <= zero {
        return zero;
    }
    let Some(h) = (wo + wi).try_normalize() else {
        return zero;
    };
    let cos_oh = wo.dot(h);
    if cos_oh <= zero {
        return zero;
    }
    pdf_visible_r(mf, wo, h) / (T::c(4.0) * cos_oh)
}

/// The inverse of [`sample_rough`]: the sample whose visible micronormal, the half vector
/// of (wo, wi), reflects `wo` into `wi`; `None` for a pair it never samples.
pub fn sample_rough_inverse(mf: &Microfacet, wo: Vec3, wi: Vec3) -> Option<Vec2> {
    let (wo, wi) = upper(V3::from(wo), V3::from(wi));
    let (wo, wi) = (wo.vec3(), wi.vec3());
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return None;
    }
    mf.sample_visible_inverse(wo, (wo + wi).try_normalize()?)
}

/// Sample a visible micronormal and reflect about it; `None` when the reflection points
/// below the surface (the sample is lost: that mass is what `pdf_rough_r` does not cover).
pub fn sample_rough_r<T: Real>(
    r: Rgb,
    fresnel: ConductorFresnel,
    mf: &Microfacet,
    wo: V3<T>,
    u: [T; 2],
) -> Option<SampleR<T>> {
    let zero = T::c(0.0);
    let sign = T::c(if wo.z < zero { -1.0 } else { 1.0 });
    let wo_up = wo * sign;
    let h = sample_visible_r(mf, wo_up, u)?;
    let cos_oh = wo_up.dot(h);
    if cos_oh <= zero {
        return None;
    }
    let wi_up = h * (T::c(2.0) * cos_oh) - wo_up;
    if wi_up.z <= zero {
        return None;
    }
    let pdf = pdf_visible_r(mf, wo_up, h) / (T::c(4.0) * cos_oh);
    let f = eval_rough_r(r, fresnel, mf, wo_up, wi_up);
    (pdf > zero && pdf.is_finite()).then_some(SampleR {
        wi: wi_up * sign,
        f,
        pdf,
        delta: false,
    })
}

//! Rough dielectric interface (Walter et al. 2007, "Microfacet models for refraction through
//! rough surfaces"): microfacet reflection and transmission, sampled by choosing a visible
//! micronormal, then reflection with probability F and refraction otherwise.
//!
//! `eta` is the index behind the normal (inside) over the index in front. For a pair (wo, wi)
//! on opposite sides, etap is the index on wi's side over wo's side, and the generalised half
//! vector is h = normalize(wo + etap wi) turned to +z (Walter eq. 16).

use super::TransportMode;
use super::generic::SampleR;
use super::microfacet::{Microfacet, d_r, g_r, pdf_visible_r, sample_visible_r};
use super::specular::{fresnel_dielectric_r, lobe_interval, refract_about_r};
use crate::autodiff::{Real, V3};
use crate::sampling::Interval;
use glam::{Vec2, Vec3};

/// What eval and pdf share for a pair (wo, wi): the index ratio across it, its half vector
/// (upper hemisphere), the cosines with it and the Fresnel reflectance F(wo.h).
struct Pair<T> {
    etap: T,
    h: V3<T>,
    cos_oh: T,
    cos_ih: T,
    fresnel: T,
}

impl<T: Real> Pair<T> {
    /// `None` when the configuration is degenerate or one of the directions faces the back
    /// of the micronormal.
    #[inline]
    fn new(eta: T, wo: V3<T>, wi: V3<T>) -> Option<Self> {
        let zero = T::c(0.0);
        if wo.z == zero || wi.z == zero {
            return None;
        }
        let reflect = wo.z * wi.z > zero;
        let etap = if reflect {
            T::c(1.0)
        } else if wo.z > zero {
            eta
        } else {
            T::c(1.0) / eta
        };
        let h = (wo + wi * etap).try_normalize()?;
        let h = if h.z < zero { -h } else { h };
        // Each direction must see the micronormal from its own side of the macro-surface.
        if wo.dot(h) * wo.z <= zero || wi.dot(h) * wi.z <= zero {
            return None;
        }
        let (cos_oh, cos_ih) = (wo.dot(h), wi.dot(h));
        Some(Self {
            etap,
            h,
            cos_oh,
            cos_ih,
            fresnel: fresnel_dielectric_r(cos_oh, eta),
        })
    }

    /// f(wo, wi) (Walter eqs. 20 and 21), see [`eval_r`].
    #[inline]
    fn value(&self, mf: &Microfacet, wo: V3<T>, wi: V3<T>, mode: TransportMode) -> T {
        let zero = T::c(0.0);
        let d = d_r(mf, self.h);
        if d == zero {
            return zero;
        }
        let (etap, f, cos_oh, cos_ih) = (self.etap, self.fresnel, self.cos_oh, self.cos_ih);
        let g = g_r(mf, wo, wi);
        let value = if etap == T::c(1.0) && wo.z * wi.z > zero {
            f * d * g / (T::c(4.0) * (wo.z * wi.z).abs())
        } else {
            let denom = (cos_ih + cos_oh / etap).sqr() * wo.z * wi.z;
            let mut t = (T::c(1.0) - f) * d * g * (cos_ih * cos_oh / denom).abs();
            if mode == TransportMode::Radiance {
                t = t / (etap * etap);
            }
            t
        };
        if value.is_finite() { value } else { zero }
    }

    /// The solid-angle density of [`sample_r`], see [`pdf_r`].
    #[inline]
    fn density(&self, mf: &Microfacet, wo: V3<T>, wi: V3<T>) -> T {
        let (f, cos_oh, cos_ih) = (self.fresnel, self.cos_oh, self.cos_ih);
        let p = pdf_visible_r(mf, wo, self.h);
        let value = if wo.z * wi.z > T::c(0.0) {
            p / (T::c(4.0) * cos_oh.abs()) * f
        } else {
            p * cos_ih.abs() / (cos_ih + cos_oh / self.etap).sqr() * (T::c(1.0) - f)
        };
        if value.is_finite() { value } else { T::c(0.0) }
    }
}

/// f(wo, wi) in solid angle (Walter eqs. 20 and 21). Transmitted radiance is divided by
/// etap^2 in [`TransportMode::Radiance`]; the importance-mode value is the adjoint
/// f*(wo, wi) = f(wi, wo), which has no such factor (Veach thesis, section 5.2).
#[inline]
pub fn eval_r<T: Real>(eta: T, mf: &Microfacet, wo: V3<T>, wi: V3<T>, mode: TransportMode) -> T {
    Pair::new(eta, wo, wi).map_or(T::c(0.0), |pair| pair.value(mf, wo, wi, mode))
}

/// Solid-angle density of [`sample_r`]: D_wo(h) times the Jacobian dh/dwi of reflection
/// (1 / (4 |wo.h|)) or refraction (|wi.h| / (wi.h + wo.h / etap)^2, Walter eq. 17), times
/// the probability F or 1 - F of choosing that lobe.
#[inline]
pub fn pdf_r<T: Real>(eta: T, mf: &Microfacet, wo: V3<T>, wi: V3<T>) -> T {
    Pair::new(eta, wo, wi).map_or(T::c(0.0), |pair| pair.density(mf, wo, wi))
}

/// Choose a visible micronormal h with `u`, then reflect about it when `reflect(F(wo.h))`
/// (the renderer: `uc < F`) or refract through it.
#[inline]
pub fn sample_r<T: Real>(
    eta: T,
    mf: &Microfacet,
    wo: V3<T>,
    reflect: impl FnOnce(T) -> bool,
    u: [T; 2],
    mode: TransportMode,
) -> Option<SampleR<T>> {
    let zero = T::c(0.0);
    if wo.z == zero {
        return None;
    }
    let h = sample_visible_r(mf, wo, u)?;
    // Work with the micronormal on wo's side, as the smooth interface does.
    let hs = if wo.z < zero { -h } else { h };
    let cos_oh = wo.dot(hs);
    if cos_oh <= zero {
        return None;
    }
    let wi = if reflect(fresnel_dielectric_r(wo.dot(h), eta)) {
        let wi = hs * (T::c(2.0) * cos_oh) - wo;
        if wi.z * wo.z <= zero {
            return None;
        }
        wi
    } else {
        let etap = if wo.z > zero { eta } else { T::c(1.0) / eta };
        let wi = refract_about_r(wo, hs, etap)?;
        if wi.z * wo.z >= zero {
            return None;
        }
        wi
    };
    // The density and value of the sampled pair, from one set of shared terms.
    let pair = Pair::new(eta, wo, wi)?;
    let pdf = pair.density(mf, wo, wi);
    if !(pdf > zero) {
        return None;
    }
    Some(SampleR {
        wi,
        f: V3::splat(pair.value(mf, wo, wi, mode)),
        pdf,
        delta: false,
    })
}

/// The inverse of [`sample_r`] (the renderer choosing the lobe by `uc < F`): the lobe numbers uc (reflection `[0, F)`, refraction
/// `[F, 1)`, F at the pair's half vector) and the visible-normal sample of that half vector;
/// `None` for a pair it never samples.
pub fn sample_inverse(eta: f32, mf: &Microfacet, wo: Vec3, wi: Vec3) -> Option<(Interval, Vec2)> {
    let pair = Pair::new(eta, V3::from(wo), V3::from(wi))?;
    let uc = lobe_interval(pair.fresnel, wo.z * wi.z > 0.0)?;
    Some((uc, mf.sample_visible_inverse(wo, pair.h.vec3())?))
}

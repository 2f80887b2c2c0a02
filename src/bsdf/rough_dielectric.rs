//! Rough dielectric interface (Walter et al. 2007, "Microfacet models for refraction through
//! rough surfaces"): microfacet reflection and transmission, sampled by choosing a visible
//! micronormal, then reflection with probability F and refraction otherwise.
//!
//! `eta` is the index behind the normal (inside) over the index in front. For a pair (wo, wi)
//! on opposite sides, etap is the index on wi's side over wo's side, and the generalised half
//! vector is h = normalize(wo + etap wi) turned to +z (Walter eq. 16).

use super::microfacet::Microfacet;
use super::specular::fresnel_dielectric;
use super::{BsdfSample, TransportMode};
use crate::color::Rgb;
use glam::{Vec2, Vec3};

/// The index ratio across the pair and its half vector (upper hemisphere), or `None` when the
/// configuration is degenerate or one of the directions faces the back of the micronormal.
fn half_vector(eta: f32, wo: Vec3, wi: Vec3) -> Option<(f32, Vec3)> {
    if wo.z == 0.0 || wi.z == 0.0 {
        return None;
    }
    let reflect = wo.z * wi.z > 0.0;
    let etap = if reflect {
        1.0
    } else if wo.z > 0.0 {
        eta
    } else {
        1.0 / eta
    };
    let h = (wo + wi * etap).try_normalize()?;
    let h = if h.z < 0.0 { -h } else { h };
    // Each direction must see the micronormal from its own side of the macro-surface.
    if wo.dot(h) * wo.z <= 0.0 || wi.dot(h) * wi.z <= 0.0 {
        return None;
    }
    Some((etap, h))
}

/// f(wo, wi) in solid angle (Walter eqs. 20 and 21). Transmitted radiance is divided by
/// etap^2 in [`TransportMode::Radiance`]; the importance-mode value is the adjoint
/// f*(wo, wi) = f(wi, wo), which has no such factor (Veach thesis, section 5.2).
pub fn eval(eta: f32, mf: &Microfacet, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
    let Some((etap, h)) = half_vector(eta, wo, wi) else {
        return Rgb::ZERO;
    };
    let d = mf.d(h);
    if d == 0.0 {
        return Rgb::ZERO;
    }
    let (cos_oh, cos_ih) = (wo.dot(h), wi.dot(h));
    let f = fresnel_dielectric(cos_oh, eta);
    let g = mf.g(wo, wi);
    let value = if etap == 1.0 && wo.z * wi.z > 0.0 {
        f * d * g / (4.0 * (wo.z * wi.z).abs())
    } else {
        let denom = (cos_ih + cos_oh / etap).powi(2) * wo.z * wi.z;
        let mut t = (1.0 - f) * d * g * (cos_ih * cos_oh / denom).abs();
        if mode == TransportMode::Radiance {
            t /= etap * etap;
        }
        t
    };
    if value.is_finite() {
        Rgb::splat(value)
    } else {
        Rgb::ZERO
    }
}

/// Solid-angle density of [`sample`]: D_wo(h) times the Jacobian dh/dwi of reflection
/// (1 / (4 |wo.h|)) or refraction (|wi.h| / (wi.h + wo.h / etap)^2, Walter eq. 17), times
/// the probability F or 1 - F of choosing that lobe.
pub fn pdf(eta: f32, mf: &Microfacet, wo: Vec3, wi: Vec3) -> f32 {
    let Some((etap, h)) = half_vector(eta, wo, wi) else {
        return 0.0;
    };
    let (cos_oh, cos_ih) = (wo.dot(h), wi.dot(h));
    let f = fresnel_dielectric(cos_oh, eta);
    let p = mf.pdf_visible(wo, h);
    let value = if wo.z * wi.z > 0.0 {
        p / (4.0 * cos_oh.abs()) * f
    } else {
        p * cos_ih.abs() / (cos_ih + cos_oh / etap).powi(2) * (1.0 - f)
    };
    if value.is_finite() { value } else { 0.0 }
}

/// Choose a visible micronormal h with `u`, then reflect about it with probability
/// F(wo.h) (`uc < F`) or refract through it.
pub fn sample(
    eta: f32,
    mf: &Microfacet,
    wo: Vec3,
    uc: f32,
    u: Vec2,
    mode: TransportMode,
) -> Option<BsdfSample> {
    if wo.z == 0.0 {
        return None;
    }
    let h = mf.sample_visible(wo, u)?;
    // Work with the micronormal on wo's side, as the smooth interface does.
    let hs = if wo.z < 0.0 { -h } else { h };
    let cos_oh = wo.dot(hs);
    if cos_oh <= 0.0 {
        return None;
    }
    let f = fresnel_dielectric(wo.dot(h), eta);
    let wi = if uc < f {
        let wi = 2.0 * cos_oh * hs - wo;
        if wi.z * wo.z <= 0.0 {
            return None;
        }
        wi
    } else {
        let etap = if wo.z > 0.0 { eta } else { 1.0 / eta };
        let wi = refract_about(wo, hs, etap)?;
        if wi.z * wo.z >= 0.0 {
            return None;
        }
        wi
    };
    let pdf = pdf(eta, mf, wo, wi);
    if !(pdf > 0.0) {
        return None;
    }
    Some(BsdfSample {
        wi,
        f: eval(eta, mf, wo, wi, mode),
        pdf,
        delta: false,
    })
}

/// Refract `wo` through a micronormal `n` on its side (wo.n > 0); `etap` = transmitted index
/// over incident index. `None` under total internal reflection.
fn refract_about(wo: Vec3, n: Vec3, etap: f32) -> Option<Vec3> {
    let cos_i = wo.dot(n);
    let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (etap * etap);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    (-wo / etap + n * (cos_i / etap - cos_t)).try_normalize()
}

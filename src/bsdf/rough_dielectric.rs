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
use crate::sampling::Interval;
use glam::{Vec2, Vec3};

/// What eval and pdf share for a pair (wo, wi): the index ratio across it, its half vector
/// (upper hemisphere), the cosines with it and the Fresnel reflectance F(wo.h).
struct Pair {
    etap: f32,
    h: Vec3,
    cos_oh: f32,
    cos_ih: f32,
    fresnel: f32,
}

impl Pair {
    /// `None` when the configuration is degenerate or one of the directions faces the back
    /// of the micronormal.
    fn new(eta: f32, wo: Vec3, wi: Vec3) -> Option<Self> {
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
        let (cos_oh, cos_ih) = (wo.dot(h), wi.dot(h));
        Some(Self {
            etap,
            h,
            cos_oh,
            cos_ih,
            fresnel: fresnel_dielectric(cos_oh, eta),
        })
    }

    /// f(wo, wi) (Walter eqs. 20 and 21), see [`eval`].
    fn value(&self, mf: &Microfacet, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        let d = mf.d(self.h);
        if d == 0.0 {
            return Rgb::ZERO;
        }
        let (etap, f, cos_oh, cos_ih) = (self.etap, self.fresnel, self.cos_oh, self.cos_ih);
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

    /// The solid-angle density of [`sample`], see [`pdf`].
    fn density(&self, mf: &Microfacet, wo: Vec3, wi: Vec3) -> f32 {
        let (f, cos_oh, cos_ih) = (self.fresnel, self.cos_oh, self.cos_ih);
        let p = mf.pdf_visible(wo, self.h);
        let value = if wo.z * wi.z > 0.0 {
            p / (4.0 * cos_oh.abs()) * f
        } else {
            p * cos_ih.abs() / (cos_ih + cos_oh / self.etap).powi(2) * (1.0 - f)
        };
        if value.is_finite() { value } else { 0.0 }
    }
}

/// f(wo, wi) in solid angle (Walter eqs. 20 and 21). Transmitted radiance is divided by
/// etap^2 in [`TransportMode::Radiance`]; the importance-mode value is the adjoint
/// f*(wo, wi) = f(wi, wo), which has no such factor (Veach thesis, section 5.2).
pub fn eval(eta: f32, mf: &Microfacet, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
    Pair::new(eta, wo, wi).map_or(Rgb::ZERO, |pair| pair.value(mf, wo, wi, mode))
}

/// Solid-angle density of [`sample`]: D_wo(h) times the Jacobian dh/dwi of reflection
/// (1 / (4 |wo.h|)) or refraction (|wi.h| / (wi.h + wo.h / etap)^2, Walter eq. 17), times
/// the probability F or 1 - F of choosing that lobe.
pub fn pdf(eta: f32, mf: &Microfacet, wo: Vec3, wi: Vec3) -> f32 {
    Pair::new(eta, wo, wi).map_or(0.0, |pair| pair.density(mf, wo, wi))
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
    // The density and value of the sampled pair, from one set of shared terms.
    let pair = Pair::new(eta, wo, wi)?;
    let pdf = pair.density(mf, wo, wi);
    if !(pdf > 0.0) {
        return None;
    }
    Some(BsdfSample {
        wi,
        f: pair.value(mf, wo, wi, mode),
        pdf,
        delta: false,
    })
}

/// The inverse of [`sample`]: the lobe numbers uc (reflection `[0, F)`, refraction
/// `[F, 1)`, F at the pair's half vector) and the visible-normal sample of that half vector;
/// `None` for a pair it never samples.
pub fn sample_inverse(eta: f32, mf: &Microfacet, wo: Vec3, wi: Vec3) -> Option<(Interval, Vec2)> {
    let pair = Pair::new(eta, wo, wi)?;
    let uc = super::specular::lobe_interval(pair.fresnel, wo.z * wi.z > 0.0)?;
    Some((uc, mf.sample_visible_inverse(wo, pair.h)?))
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

//! The perfectly smooth dielectric interface (delta lobes), and the Fresnel and refraction
//! geometry that the rough dielectric shares.

use super::{BsdfSample, TransportMode};
use crate::color::Rgb;
use glam::Vec3;

/// Unpolarised Fresnel reflectance of a dielectric interface (Veach thesis eq. 5.26 / pbrt
/// eq. 9.6). `cos_i` is measured against the normal on the outside; `eta` = inside/outside.
/// Negative `cos_i` means the incident side is the inside. Returns 1 under total internal
/// reflection.
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    let (cos_i, eta) = if cos_i < 0.0 {
        (-cos_i, 1.0 / eta)
    } else {
        (cos_i, eta)
    };
    let cos_i = cos_i.min(1.0);
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= 1.0 {
        return 1.0;
    }
    let cos_t = (1.0 - sin2_t).max(0.0).sqrt();
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    0.5 * (r_parl * r_parl + r_perp * r_perp)
}

/// Refract `wo` (local frame) through an interface with normal ±z; `etap` is the index on the
/// transmitted side over the index on `wo`'s side. `None` under total internal reflection.
pub fn refract(wo: Vec3, etap: f32) -> Option<Vec3> {
    let n = if wo.z > 0.0 { Vec3::Z } else { -Vec3::Z };
    let cos_i = wo.z.abs();
    let sin2_i = (1.0 - cos_i * cos_i).max(0.0);
    let sin2_t = sin2_i / (etap * etap);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some((-wo / etap + n * (cos_i / etap - cos_t)).normalize())
}

/// Reflect with probability F, refract with 1 - F. In radiance transport the transmitted
/// value is divided by etap^2 (radiance is compressed on entering a denser medium, Veach
/// thesis section 5.2); importance is not.
pub fn sample_dielectric(eta: f32, wo: Vec3, uc: f32, mode: TransportMode) -> Option<BsdfSample> {
    let f = fresnel_dielectric(wo.z, eta);
    if uc < f {
        let wi = Vec3::new(-wo.x, -wo.y, wo.z);
        return Some(BsdfSample {
            wi,
            f: Rgb::splat(f / wi.z.abs()),
            pdf: f,
            delta: true,
        });
    }
    let etap = if wo.z > 0.0 { eta } else { 1.0 / eta };
    let wi = refract(wo, etap)?;
    let mut ft = (1.0 - f) / wi.z.abs();
    if mode == TransportMode::Radiance {
        ft /= etap * etap;
    }
    Some(BsdfSample {
        wi,
        f: Rgb::splat(ft),
        pdf: 1.0 - f,
        delta: true,
    })
}

/// The numbers uc with which [`sample_dielectric`] (and the rough interface, per micronormal)
/// picks reflection (`[0, F)`) or refraction (`[F, 1)`) for Fresnel reflectance `f`; `None`
/// for a lobe of probability zero.
pub fn lobe_interval(f: f32, reflect: bool) -> Option<crate::sampling::Interval> {
    let i = if reflect {
        crate::sampling::Interval::new(0.0, f)
    } else {
        crate::sampling::Interval::new(f, 1.0)
    };
    (i.width() > 0.0).then_some(i)
}

/// One chosen lobe of the smooth dielectric (`reflect` or refract), as a sample whose `pdf` is
/// the probability [`sample_dielectric`] gives that lobe: the Veach mutations evaluate a kept
/// or retraced specular vertex lobe by lobe. `None` when the lobe has probability zero.
pub fn dielectric_lobe(
    eta: f32,
    wo: Vec3,
    reflect: bool,
    mode: TransportMode,
) -> Option<BsdfSample> {
    let f = fresnel_dielectric(wo.z, eta);
    if reflect {
        if !(f > 0.0) {
            return None;
        }
        return sample_dielectric(eta, wo, 0.0, mode);
    }
    if !(f < 1.0) {
        return None;
    }
    sample_dielectric(eta, wo, 1.0, mode)
}

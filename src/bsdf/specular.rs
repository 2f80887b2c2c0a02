//! The perfectly smooth dielectric interface (delta lobes), and the Fresnel and refraction
//! geometry that the rough dielectric shares.

use super::generic::SampleR;
use super::{BsdfSample, TransportMode};
use crate::autodiff::{Real, V3};
use glam::Vec3;

/// Unpolarised Fresnel reflectance of a dielectric interface (Veach thesis eq. 5.26 / pbrt
/// eq. 9.6). `cos_i` is measured against the normal on the outside; `eta` = inside/outside.
/// Negative `cos_i` means the incident side is the inside. Returns 1 under total internal
/// reflection.
pub fn fresnel_dielectric(cos_i: f32, eta: f32) -> f32 {
    fresnel_dielectric_r(cos_i, eta)
}

/// [`fresnel_dielectric`] over any [`Real`].
#[inline]
pub fn fresnel_dielectric_r<T: Real>(cos_i: T, eta: T) -> T {
    let (zero, one) = (T::c(0.0), T::c(1.0));
    let (cos_i, eta) = if cos_i < zero {
        (-cos_i, one / eta)
    } else {
        (cos_i, eta)
    };
    let cos_i = cos_i.min(one);
    let sin2_i = (one - cos_i * cos_i).max(zero);
    let sin2_t = sin2_i / (eta * eta);
    if sin2_t >= one {
        return one;
    }
    let cos_t = (one - sin2_t).max(zero).sqrt();
    let r_parl = (eta * cos_i - cos_t) / (eta * cos_i + cos_t);
    let r_perp = (cos_i - eta * cos_t) / (cos_i + eta * cos_t);
    T::c(0.5) * (r_parl * r_parl + r_perp * r_perp)
}

/// Refract `wo` (local frame) through an interface with normal ±z; `etap` is the index on the
/// transmitted side over the index on `wo`'s side. `None` under total internal reflection.
pub fn refract(wo: Vec3, etap: f32) -> Option<Vec3> {
    refract_z_r(V3::from(wo), etap).map(V3::vec3)
}

/// [`refract_about_r`] about the normal ±z on `wo`'s side, written out (a product with a
/// zero component cannot be folded away in IEEE arithmetic).
#[inline]
pub fn refract_z_r<T: Real>(wo: V3<T>, etap: T) -> Option<V3<T>> {
    let one = T::c(1.0);
    let nz = if wo.z > T::c(0.0) { one } else { -one };
    let cos_i = wo.z.abs();
    let sin2_t = (one - cos_i * cos_i).max(T::c(0.0)) / (etap * etap);
    if sin2_t >= one {
        return None;
    }
    let cos_t = (one - sin2_t).sqrt();
    let k = cos_i / etap - cos_t;
    V3::new(-wo.x / etap, -wo.y / etap, -wo.z / etap + nz * k).try_normalize()
}

/// Refract `wo` through a (micro)normal `n` on its side (wo.n > 0); `etap` = transmitted
/// index over incident index. `None` under total internal reflection.
#[inline]
pub fn refract_about_r<T: Real>(wo: V3<T>, n: V3<T>, etap: T) -> Option<V3<T>> {
    let one = T::c(1.0);
    let cos_i = wo.dot(n);
    let sin2_t = (one - cos_i * cos_i).max(T::c(0.0)) / (etap * etap);
    if sin2_t >= one {
        return None;
    }
    let cos_t = (one - sin2_t).sqrt();
    (-wo / etap + n * (cos_i / etap - cos_t)).try_normalize()
}

/// Reflect with probability F, refract with 1 - F. In radiance transport the transmitted
/// value is divided by etap^2 (radiance is compressed on entering a denser medium, Veach
/// thesis section 5.2); importance is not.
pub fn sample_dielectric(eta: f32, wo: Vec3, uc: f32, mode: TransportMode) -> Option<BsdfSample> {
    sample_dielectric_r(eta, V3::from(wo), move |f| uc < f, mode).map(SampleR::bsdf_sample)
}

/// [`sample_dielectric`] over any [`Real`], the lobe chosen by `reflect(F)`.
#[inline]
pub fn sample_dielectric_r<T: Real>(
    eta: T,
    wo: V3<T>,
    reflect: impl FnOnce(T) -> bool,
    mode: TransportMode,
) -> Option<SampleR<T>> {
    let (zero, one) = (T::c(0.0), T::c(1.0));
    let f = fresnel_dielectric_r(wo.z, eta);
    if reflect(f) {
        let wi = V3::new(-wo.x, -wo.y, wo.z);
        return Some(SampleR {
            wi,
            f: V3::splat(f / wi.z.abs()),
            pdf: f,
            delta: true,
        });
    }
    let (etap, nz) = if wo.z > zero {
        (eta, one)
    } else {
        (one / eta, -one)
    };
    let wi = refract_about_r(wo, V3::new(zero, zero, nz), etap)?;
    let mut ft = (one - f) / wi.z.abs();
    if mode == TransportMode::Radiance {
        ft = ft / (etap * etap);
    }
    Some(SampleR {
        wi,
        f: V3::splat(ft),
        pdf: one - f,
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

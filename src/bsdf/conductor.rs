//! Conductors: Fresnel reflectance of a complex index of refraction, the smooth conductor
//! (a delta lobe) and the rough conductor (Cook-Torrance microfacet reflection, Walter et
//! al. 2007 eq. 20, sampled from visible normals).
//!
//! Both reflect on either side of the surface (the side of `wo`); Mitsuba's one-sidedness is
//! applied by [`super::SurfaceBsdf`].

use super::BsdfSample;
use super::microfacet::Microfacet;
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
/// squared modulus of the complex cosine of refraction (pbrt-v3 section 8.2.1).
pub fn fresnel_conductor(cos_i: f32, eta: f32, k: f32) -> f32 {
    let c = f64::from(cos_i.abs().min(1.0));
    let (eta, k) = (f64::from(eta), f64::from(k));
    let c2 = c * c;
    let s2 = 1.0 - c2;
    let t0 = eta * eta - k * k - s2;
    let a2b2 = (t0 * t0 + 4.0 * eta * eta * k * k).sqrt();
    let a = (0.5 * (a2b2 + t0)).max(0.0).sqrt();
    let t1 = a2b2 + c2;
    let t2 = 2.0 * c * a;
    let rs = (t1 - t2) / (t1 + t2);
    let t3 = c2 * a2b2 + s2 * s2;
    let t4 = t2 * s2;
    let rp = rs * (t3 - t4) / (t3 + t4);
    let f = 0.5 * (rs + rp);
    if f.is_finite() {
        f.clamp(0.0, 1.0) as f32
    } else {
        1.0
    }
}

/// Smooth conductor: mirror direction with weight r F(cos).
pub fn sample_smooth(r: Rgb, fresnel: ConductorFresnel, wo: Vec3) -> Option<BsdfSample> {
    let wi = Vec3::new(-wo.x, -wo.y, wo.z);
    Some(BsdfSample {
        wi,
        f: r * fresnel.eval(wo.z) / wi.z.abs(),
        pdf: 1.0,
        delta: true,
    })
}

/// Flip a pair to the upper hemisphere when `wo` is below: the BSDF is mirrored on the back.
fn upper(wo: Vec3, wi: Vec3) -> (Vec3, Vec3) {
    if wo.z < 0.0 { (-wo, -wi) } else { (wo, wi) }
}

/// The rough conductor's BRDF f = r F(wo.h) D(h) G(wo, wi) / (4 |wo.z| |wi.z|) with h the
/// half vector (solid angle), zero unless both directions are on the same side.
pub fn eval_rough(r: Rgb, fresnel: ConductorFresnel, mf: &Microfacet, wo: Vec3, wi: Vec3) -> Rgb {
    let (wo, wi) = upper(wo, wi);
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return Rgb::ZERO;
    }
    let Some(h) = (wo + wi).try_normalize() else {
        return Rgb::ZERO;
    };
    let d = mf.d(h);
    if d == 0.0 {
        return Rgb::ZERO;
    }
    let scale = d * mf.g(wo, wi) / (4.0 * wo.z * wi.z);
    r * fresnel.eval(wo.dot(h)) * scale
}

/// Solid-angle density of [`sample_rough`]: D_wo(h) / (4 wo.h), the Jacobian of reflection
/// about h (Walter et al. 2007, eq. 14).
pub fn pdf_rough(mf: &Microfacet, wo: Vec3, wi: Vec3) -> f32 {
    let (wo, wi) = upper(wo, wi);
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return 0.0;
    }
    let Some(h) = (wo + wi).try_normalize() else {
        return 0.0;
    };
    let cos_oh = wo.dot(h);
    if cos_oh <= 0.0 {
        return 0.0;
    }
    mf.pdf_visible(wo, h) / (4.0 * cos_oh)
}

/// The inverse of [`sample_rough`]: the sample whose visible micronormal, the half vector
/// of (wo, wi), reflects `wo` into `wi`; `None` for a pair it never samples.
pub fn sample_rough_inverse(mf: &Microfacet, wo: Vec3, wi: Vec3) -> Option<Vec2> {
    let (wo, wi) = upper(wo, wi);
    if wo.z <= 0.0 || wi.z <= 0.0 {
        return None;
    }
    mf.sample_visible_inverse(wo, (wo + wi).try_normalize()?)
}

/// Sample a visible micronormal and reflect about it; `None` when the reflection points
/// below the surface (the sample is lost: that mass is what `pdf_rough` does not cover).
pub fn sample_rough(
    r: Rgb,
    fresnel: ConductorFresnel,
    mf: &Microfacet,
    wo: Vec3,
    u: Vec2,
) -> Option<BsdfSample> {
    let sign = if wo.z < 0.0 { -1.0 } else { 1.0 };
    let wo_up = wo * sign;
    let h = mf.sample_visible(wo_up, u)?;
    let cos_oh = wo_up.dot(h);
    if cos_oh <= 0.0 {
        return None;
    }
    let wi_up = 2.0 * cos_oh * h - wo_up;
    if wi_up.z <= 0.0 {
        return None;
    }
    let pdf = mf.pdf_visible(wo_up, h) / (4.0 * cos_oh);
    let f = eval_rough(r, fresnel, mf, wo_up, wi_up);
    (pdf > 0.0 && pdf.is_finite()).then_some(BsdfSample {
        wi: wi_up * sign,
        f,
        pdf,
        delta: false,
    })
}

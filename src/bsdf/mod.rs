//! BSDFs in the local shading frame (z = shading normal), and [`SurfaceBsdf`], which places
//! one at a surface point and makes it correct in both transport directions.
//!
//! Conventions (as pbrt): `wo` points towards the previous vertex of the walk (the camera side
//! in [`TransportMode::Radiance`], the light side in [`TransportMode::Importance`]) and `wi`
//! towards the next. `f` is the BSDF value in solid-angle measure; delta lobes have `f = 0` in
//! `eval`, and `sample` returns them with `pdf` equal to the discrete probability of the lobe
//! and `f` chosen so that `f |cos wi| / pdf` is the lobe's weight.

mod conductor;
mod diffuse;
pub mod generic;
pub mod microfacet;
mod rough_dielectric;
mod specular;

pub use conductor::{ConductorFresnel, fresnel_conductor};
pub use microfacet::{Distribution, Microfacet};
pub use specular::{fresnel_dielectric, refract};

use crate::autodiff::V3;
use crate::color::Rgb;
use crate::geometry::Frame;
use crate::sampling::{Interval, cosine_hemisphere_inverse};
use generic::{SampleR, SurfaceBsdfR};
use glam::{Vec2, Vec3};

/// Which quantity a walk carries: radiance (from the camera) or importance (from a light).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum TransportMode {
    Radiance,
    Importance,
}

/// A sampled direction with its BSDF value and density (solid angle, or discrete for delta).
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub struct BsdfSample {
    pub wi: Vec3,
    pub f: Rgb,
    pub pdf: f32,
    pub delta: bool,
}

impl BsdfSample {
    /// The throughput factor f |cos| / pdf, given the cosine with the shading normal.
    pub fn weight(&self, cos_wi: f32) -> Rgb {
        self.f * (cos_wi.abs() / self.pdf)
    }
}

/// The numbers (uc, u) with which [`Bsdf::sample_local`] returns a given direction: `uc` any
/// number of its interval (the chosen lobe's share; [`Interval::UNIT`] for a one-lobe BSDF,
/// which ignores it), `u` the one point of the square where the direction depends on it, and
/// `None` where any u gives the direction (a delta lobe ignores u). The u part's Jacobian
/// (solid angle of wi per unit square) is uc's width over the BSDF's `pdf`, which is how the
/// tests check it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BsdfPreimage {
    pub uc: Interval,
    pub u: Option<Vec2>,
}

/// A BSDF with its parameters resolved at one surface point (textures already looked up).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Bsdf {
    /// Lambertian, f = r / pi, reflecting on both sides.
    Diffuse { r: Rgb },
    /// Smooth conductor (a mirror when `fresnel` is [`ConductorFresnel::One`]): reflectance
    /// r F(cos) along the mirror direction.
    Conductor { r: Rgb, fresnel: ConductorFresnel },
    /// Rough conductor: microfacet reflection r F D G / (4 cos_o cos_i).
    RoughConductor {
        r: Rgb,
        fresnel: ConductorFresnel,
        mf: Microfacet,
    },
    /// Smooth dielectric; `eta` = index inside (behind the normal) over outside.
    Dielectric { eta: f32 },
    /// Rough dielectric interface (Walter et al. 2007); `eta` as for `Dielectric`.
    RoughDielectric { eta: f32, mf: Microfacet },
}

impl Bsdf {
    /// True when every lobe is a Dirac delta (no `eval`/`pdf`, no connection possible).
    pub fn is_delta(&self) -> bool {
        matches!(self, Bsdf::Conductor { .. } | Bsdf::Dielectric { .. })
    }

    /// f(wo, wi) in the local frame, solid-angle measure. In importance mode this is the
    /// adjoint f*(wo, wi) = f(wi, wo) (it differs only across refraction).
    pub fn eval_local(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        generic::to_rgb(generic::eval_local_r(self, wo.into(), wi.into(), mode))
    }

    /// Solid-angle density with which [`Bsdf::sample_local`] returns `wi`.
    pub fn pdf_local(&self, wo: Vec3, wi: Vec3) -> f32 {
        generic::pdf_local_r(self, wo.into(), wi.into())
    }

    /// Sample wi given wo; `uc` chooses a lobe (the reflecting one when `uc` is below its
    /// probability), `u` the direction within it.
    pub fn sample_local(
        &self,
        wo: Vec3,
        uc: f32,
        u: Vec2,
        mode: TransportMode,
    ) -> Option<BsdfSample> {
        self.sample_local_f32(V3::from(wo), [u.x, u.y], uc, mode)
            .map(SampleR::bsdf_sample)
    }

    /// [`Bsdf::sample_local`] as the generic sample, what [`SurfaceBsdf::sample`] places.
    /// The two cheapest samplers inline here; the microfacet ones stay out of line, so that
    /// their stack frame is not paid by every call (measured: 20-27% of the diffuse and
    /// smooth dielectric samplers' time otherwise).
    #[inline]
    fn sample_local_f32(
        &self,
        wo: V3<f32>,
        u: [f32; 2],
        uc: f32,
        mode: TransportMode,
    ) -> Option<SampleR<f32>> {
        let lobe = move |p| uc < p;
        match self {
            Bsdf::Diffuse { r } => diffuse::sample_r(*r, wo, u),
            Bsdf::Dielectric { eta } => specular::sample_dielectric_r(*eta, wo, lobe, mode),
            _ => self.sample_local_outlined(wo, u, uc, mode),
        }
    }

    #[inline(never)]
    fn sample_local_outlined(
        &self,
        wo: V3<f32>,
        u: [f32; 2],
        uc: f32,
        mode: TransportMode,
    ) -> Option<SampleR<f32>> {
        generic::sample_local_r(self, wo, u, move |p| uc < p, mode)
    }

    /// The inverse of [`Bsdf::sample_local`] in the local frame: the numbers that sample `wi`
    /// from `wo` ([`BsdfPreimage`]), `None` where none does. For a delta BSDF only the side
    /// of `wi` is read (which lobe); the caller knows `wi` is that lobe's direction. The
    /// lobe choice does not depend on the transport mode, so neither does the inverse.
    pub fn sample_inverse_local(&self, wo: Vec3, wi: Vec3) -> Option<BsdfPreimage> {
        let reflect = wo.z * wi.z > 0.0;
        let one = |u: Option<Vec2>| {
            Some(BsdfPreimage {
                uc: Interval::UNIT,
                u,
            })
        };
        match self {
            Bsdf::Diffuse { .. } if reflect => one(Some(cosine_hemisphere_inverse(wi))),
            Bsdf::Conductor { .. } if reflect => one(None),
            Bsdf::RoughConductor { mf, .. } => {
                one(Some(conductor::sample_rough_inverse(mf, wo, wi)?))
            }
            Bsdf::Dielectric { eta } => {
                let uc = specular::lobe_interval(fresnel_dielectric(wo.z, *eta), reflect)?;
                Some(BsdfPreimage { uc, u: None })
            }
            Bsdf::RoughDielectric { eta, mf } => {
                let (uc, u) = rough_dielectric::sample_inverse(*eta, mf, wo, wi)?;
                Some(BsdfPreimage { uc, u: Some(u) })
            }
            _ => None,
        }
    }

    /// The delta lobe of a smooth BSDF that reflects (`reflect`) or transmits, with `pdf` the
    /// probability that [`Bsdf::sample_local`] picks it; `None` for non-delta BSDFs and for
    /// a lobe that cannot occur (transmission through a conductor, refraction under total
    /// internal reflection).
    pub fn delta_lobe_local(
        &self,
        wo: Vec3,
        reflect: bool,
        mode: TransportMode,
    ) -> Option<BsdfSample> {
        match self {
            Bsdf::Conductor { r, fresnel } if reflect => {
                Some(conductor::sample_smooth_r(*r, *fresnel, wo.into()).bsdf_sample())
            }
            Bsdf::Dielectric { eta } => specular::dielectric_lobe(*eta, wo, reflect, mode),
            _ => None,
        }
    }

    /// A bound on the fraction of energy one scattering event keeps, independent of the
    /// directions: the survival probability of BDPT's Russian roulette, which must be a
    /// function of the vertex alone so that both walk directions agree on it.
    pub fn continuation_albedo(&self) -> f32 {
        match self {
            Bsdf::Diffuse { r } | Bsdf::Conductor { r, .. } | Bsdf::RoughConductor { r, .. } => {
                r.max_component().min(1.0)
            }
            Bsdf::Dielectric { .. } | Bsdf::RoughDielectric { .. } => 1.0,
        }
    }

    /// True when the roughness differs along the two tangent axes (the shading frame's
    /// orientation then matters).
    pub fn is_anisotropic(&self) -> bool {
        match self {
            Bsdf::RoughConductor { mf, .. } | Bsdf::RoughDielectric { mf, .. } => {
                mf.alpha_x != mf.alpha_y
            }
            _ => false,
        }
    }

    /// True for the interfaces that transmit (always two-sided, whatever the material says).
    pub fn transmits(&self) -> bool {
        matches!(self, Bsdf::Dielectric { .. } | Bsdf::RoughDielectric { .. })
    }
}

/// A BSDF placed at a surface point: shading frame, geometric normal, and the corrections
/// that make it usable in either transport direction.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceBsdf {
    pub bsdf: Bsdf,
    pub shading: Frame,
    pub ng: Vec3,
    /// Black when seen from behind the geometric normal (Mitsuba's one-sided BSDFs).
    pub one_sided: bool,
}

impl SurfaceBsdf {
    /// This BSDF over f32 as the generic code has it.
    fn r(&self) -> SurfaceBsdfR<f32> {
        SurfaceBsdfR::constant(self)
    }

    /// f(wo, wi) in world space for transport `mode`, solid-angle measure
    /// ([`SurfaceBsdfR::f`]).
    pub fn f(&self, wo: Vec3, wi: Vec3, mode: TransportMode) -> Rgb {
        generic::to_rgb(self.r().f(wo.into(), wi.into(), mode))
    }

    /// Solid-angle density of sampling `wi` from `wo` ([`SurfaceBsdfR::pdf`]).
    pub fn pdf(&self, wo: Vec3, wi: Vec3) -> f32 {
        self.r().pdf(wo.into(), wi.into())
    }

    /// Sample an outgoing direction; `None` when the sample is lost (absorbed, or below
    /// the geometric surface).
    pub fn sample(&self, wo: Vec3, uc: f32, u: Vec2, mode: TransportMode) -> Option<BsdfSample> {
        let local = |lo| self.bsdf.sample_local_f32(lo, [u.x, u.y], uc, mode);
        Some(self.r().place(wo.into(), mode, local)?.bsdf_sample())
    }

    pub fn is_delta(&self) -> bool {
        self.bsdf.is_delta()
    }

    /// The inverse of [`SurfaceBsdf::sample`]: the numbers that sample world direction `wi`
    /// from `wo` (see [`Bsdf::sample_inverse_local`]), `None` where `sample` cannot return it
    /// (the one-sided back, a direction the side checks reject).
    pub fn sample_inverse(&self, wo: Vec3, wi: Vec3) -> Option<BsdfPreimage> {
        if self.one_sided && wo.dot(self.ng) <= 0.0 {
            return None;
        }
        let (lo, li) = (self.shading.to_local(wo), self.shading.to_local(wi));
        if lo.z == 0.0
            || !self
                .r()
                .sides_agree(wo.into(), wi.into(), lo.into(), li.into())
        {
            return None;
        }
        self.bsdf.sample_inverse_local(lo, li)
    }

    /// The delta lobe that reflects (`reflect`) or transmits `wo`, in world space, with the
    /// same side checks and adjoint correction as [`SurfaceBsdf::sample`]: its `wi` is where a
    /// specular chain continues, `f |wi.ns|` the lobe's throughput and `pdf` the probability of
    /// choosing it (Veach's perturbations retrace the same lobes and so leave that out).
    pub fn delta_lobe(&self, wo: Vec3, reflect: bool, mode: TransportMode) -> Option<BsdfSample> {
        let local =
            |lo: V3<f32>| Some(self.bsdf.delta_lobe_local(lo.vec3(), reflect, mode)?.into());
        Some(self.r().place(wo.into(), mode, local)?.bsdf_sample())
    }
}

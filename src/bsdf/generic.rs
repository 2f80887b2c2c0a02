//! The BSDFs over any [`Real`]: one definition that the f32 renderer instantiates at f32
//! (`Bsdf::eval_local`, `pdf_local`, `sample_local` and `SurfaceBsdf`'s world-space methods
//! are these functions) and the replay of an mmlt technique (issue 30, `papers/h2mc.md`)
//! at f64 and at dual numbers. Each BSDF's terms live in its own module (`diffuse`,
//! `conductor`, `specular`, `rough_dielectric`, `microfacet`); this one dispatches on the
//! [`Bsdf`] and places a lobe at a surface. Discrete choices (which lobe, which side) are
//! read from values, so that a branch holds its choice and the derivative is that
//! branch's; the lobe is chosen by a closure given the lobe's probability, which the
//! renderer answers with its random number and the replay with the lobe the path took.
//!
//! Colours are [`V3`] (r, g, b).

use super::{Bsdf, BsdfSample, SurfaceBsdf, TransportMode};
use super::{conductor, diffuse, rough_dielectric, specular};
use crate::autodiff::{Real, V3};
use crate::color::Rgb;
use crate::geometry::Frame;

/// An f32 colour as a constant [`V3`].
#[inline]
pub fn rgb<T: Real>(c: Rgb) -> V3<T> {
    V3::new(T::c(c.r as f64), T::c(c.g as f64), T::c(c.b as f64))
}

#[inline]
fn zero<T: Real>() -> T {
    T::c(0.0)
}

/// The renderer's colour from a [`V3`] of f32.
pub fn to_rgb(c: V3<f32>) -> Rgb {
    Rgb::new(c.x, c.y, c.z)
}

/// A sampled direction with its BSDF value and density ([`BsdfSample`] over a [`Real`]):
/// solid angle, or for a delta lobe the lobe's probability with `f` chosen so that
/// f |cos wi| / pdf is the lobe's weight.
#[derive(Clone, Copy, Debug)]
#[repr(C)]
pub struct SampleR<T> {
    pub wi: V3<T>,
    pub f: V3<T>,
    pub pdf: T,
    pub delta: bool,
}

impl From<BsdfSample> for SampleR<f32> {
    fn from(s: BsdfSample) -> Self {
        Self {
            wi: s.wi.into(),
            f: V3::new(s.f.r, s.f.g, s.f.b),
            pdf: s.pdf,
            delta: s.delta,
        }
    }
}

impl SampleR<f32> {
    /// The renderer's sample.
    #[inline]
    pub fn bsdf_sample(self) -> BsdfSample {
        BsdfSample {
            wi: self.wi.vec3(),
            f: to_rgb(self.f),
            pdf: self.pdf,
            delta: self.delta,
        }
    }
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
    #[inline]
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

    #[inline]
    pub fn constant(f: &Frame) -> Self {
        Self {
            s: V3::from_vec3(f.s),
            t: V3::from_vec3(f.t),
            n: V3::from_vec3(f.n),
        }
    }

    #[inline]
    pub fn to_local(&self, v: V3<T>) -> V3<T> {
        V3::new(v.dot(self.s), v.dot(self.t), v.dot(self.n))
    }

    #[inline]
    pub fn to_world(&self, v: V3<T>) -> V3<T> {
        self.s * v.x + self.t * v.y + self.n * v.z
    }
}

/// [`Bsdf::eval_local`] over any [`Real`].
#[inline]
pub fn eval_local_r<T: Real>(b: &Bsdf, wo: V3<T>, wi: V3<T>, mode: TransportMode) -> V3<T> {
    match b {
        Bsdf::Diffuse { r } => diffuse::eval_r(*r, wo, wi),
        Bsdf::RoughConductor { r, fresnel, mf } => {
            conductor::eval_rough_r(*r, *fresnel, mf, wo, wi)
        }
        Bsdf::RoughDielectric { eta, mf } => V3::splat(rough_dielectric::eval_r(
            T::c(*eta as f64),
            mf,
            wo,
            wi,
            mode,
        )),
        Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } => V3::splat(zero()),
    }
}

/// [`Bsdf::pdf_local`] over any [`Real`].
#[inline]
pub fn pdf_local_r<T: Real>(b: &Bsdf, wo: V3<T>, wi: V3<T>) -> T {
    match b {
        Bsdf::Diffuse { .. } => diffuse::pdf_r(wo, wi),
        Bsdf::RoughConductor { mf, .. } => conductor::pdf_rough_r(mf, wo, wi),
        Bsdf::RoughDielectric { eta, mf } => rough_dielectric::pdf_r(T::c(*eta as f64), mf, wo, wi),
        Bsdf::Conductor { .. } | Bsdf::Dielectric { .. } => zero(),
    }
}

/// [`Bsdf::sample_local`] over any [`Real`]: `u` places the direction within the lobe and
/// `reflect(p)`, given the probability p of the reflecting lobe, chooses it (a one-lobe BSDF
/// does not ask).
#[inline]
pub fn sample_local_r<T: Real>(
    b: &Bsdf,
    wo: V3<T>,
    u: [T; 2],
    reflect: impl FnOnce(T) -> bool,
    mode: TransportMode,
) -> Option<SampleR<T>> {
    match b {
        Bsdf::Diffuse { r } => diffuse::sample_r(*r, wo, u),
        Bsdf::Conductor { r, fresnel } => Some(conductor::sample_smooth_r(*r, *fresnel, wo)),
        Bsdf::RoughConductor { r, fresnel, mf } => {
            conductor::sample_rough_r(*r, *fresnel, mf, wo, u)
        }
        Bsdf::Dielectric { eta } => {
            specular::sample_dielectric_r(T::c(*eta as f64), wo, reflect, mode)
        }
        Bsdf::RoughDielectric { eta, mf } => {
            rough_dielectric::sample_r(T::c(*eta as f64), mf, wo, reflect, u, mode)
        }
    }
}

/// A [`SurfaceBsdf`] over a [`Real`]: the BSDF's parameters (textures looked up at the
/// renderer's hit, held fixed) in a frame that may move with the shading normal.
#[derive(Clone, Copy, Debug)]
pub struct SurfaceBsdfR<T> {
    pub bsdf: Bsdf,
    pub shading: FrameR<T>,
    pub ng: V3<T>,
    pub one_sided: bool,
}

impl<T: Real> SurfaceBsdfR<T> {
    /// The renderer's `b` in `shading`.
    #[inline]
    pub fn new(b: &SurfaceBsdf, shading: FrameR<T>) -> Self {
        Self {
            bsdf: b.bsdf,
            shading,
            ng: V3::from_vec3(b.ng),
            one_sided: b.one_sided,
        }
    }

    /// The renderer's `b` as it is.
    #[inline]
    pub fn constant(b: &SurfaceBsdf) -> Self {
        Self::new(b, FrameR::constant(&b.shading))
    }

    /// Veach's adjoint BSDF correction for shading normals (thesis eq. 5.20): in importance
    /// transport f*(wo, wi) = f(wi, wo) |wo.ns| |wi.ng| / (|wo.ng| |wi.ns|), so that the
    /// throughput f* |wi.ns| is reciprocal to the radiance one.
    #[inline]
    fn shading_correction(&self, wo: V3<T>, wi: V3<T>, mode: TransportMode) -> T {
        if mode == TransportMode::Radiance {
            return T::c(1.0);
        }
        let num = wo.dot(self.shading.n).abs() * wi.dot(self.ng).abs();
        let den = wo.dot(self.ng).abs() * wi.dot(self.shading.n).abs();
        if den == zero() { zero() } else { num / den }
    }

    /// A scattering event is allowed only if the geometric and the shading normal agree on
    /// whether it is a reflection; otherwise light would leak through the surface.
    #[inline]
    pub(super) fn sides_agree(&self, wo: V3<T>, wi: V3<T>, lo: V3<T>, li: V3<T>) -> bool {
        let geometric = wo.dot(self.ng) * wi.dot(self.ng);
        let shading = lo.z * li.z;
        geometric != zero() && shading != zero() && (geometric > zero()) == (shading > zero())
    }

    /// Black when seen from behind the geometric normal (Mitsuba's one-sided BSDFs).
    #[inline]
    fn back(&self, wo: V3<T>) -> bool {
        self.one_sided && wo.dot(self.ng) <= zero()
    }

    /// f(wo, wi) in world space for transport `mode`, solid-angle measure.
    #[inline]
    pub fn f(&self, wo: V3<T>, wi: V3<T>, mode: TransportMode) -> V3<T> {
        if self.back(wo) {
            return V3::splat(zero());
        }
        let (lo, li) = (self.shading.to_local(wo), self.shading.to_local(wi));
        if !self.sides_agree(wo, wi, lo, li) {
            return V3::splat(zero());
        }
        eval_local_r(&self.bsdf, lo, li, mode) * self.shading_correction(wo, wi, mode)
    }

    /// Solid-angle density of sampling `wi` from `wo`.
    #[inline]
    pub fn pdf(&self, wo: V3<T>, wi: V3<T>) -> T {
        if self.back(wo) {
            return zero();
        }
        let (lo, li) = (self.shading.to_local(wo), self.shading.to_local(wi));
        if !self.sides_agree(wo, wi, lo, li) {
            return zero();
        }
        pdf_local_r(&self.bsdf, lo, li)
    }

    /// A local-frame sample `local(wo in the local frame)` taken to world space, with the
    /// side checks and the adjoint correction every world-space sample needs; `None` when
    /// the sample is lost (absorbed, or below the geometric surface).
    #[inline]
    pub fn place(
        &self,
        wo: V3<T>,
        mode: TransportMode,
        local: impl FnOnce(V3<T>) -> Option<SampleR<T>>,
    ) -> Option<SampleR<T>> {
        let lo = self.shading.to_local(wo);
        if lo.z == zero() || self.back(wo) {
            return None;
        }
        let mut s = local(lo)?;
        let li = s.wi;
        s.wi = self.shading.to_world(li).normalize();
        if !self.sides_agree(wo, s.wi, lo, li) || !(s.pdf > zero()) {
            return None;
        }
        s.f = s.f * self.shading_correction(wo, s.wi, mode);
        Some(s)
    }

    /// [`SurfaceBsdf::sample`], the lobe chosen by `reflect` (see [`sample_local_r`]).
    #[inline]
    pub fn sample(
        &self,
        wo: V3<T>,
        u: [T; 2],
        reflect: impl FnOnce(T) -> bool,
        mode: TransportMode,
    ) -> Option<SampleR<T>> {
        self.place(wo, mode, |lo| {
            sample_local_r(&self.bsdf, lo, u, reflect, mode)
        })
    }

    /// The replay's step: [`SurfaceBsdfR::sample`] with the lobe held (`reflect`), as the
    /// world direction and the walk's throughput factor f |wi.ns| / pdf.
    #[inline]
    pub fn sample_held(
        &self,
        wo: V3<T>,
        u: [T; 2],
        reflect: bool,
        mode: TransportMode,
    ) -> Option<(V3<T>, V3<T>)> {
        let s = self.sample(wo, u, |_| reflect, mode)?;
        Some((s.wi, s.f * (s.wi.dot(self.shading.n).abs() / s.pdf)))
    }
}

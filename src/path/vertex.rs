//! Path vertices shared by BDPT and every Metropolis mode (Veach thesis chapter 10; the
//! vertex abstraction of Mitsuba's libbidir and pbrt-v3's BDPT).
//!
//! Densities are stored in **area measure**: `pdf_fwd` is the density with which the walk
//! that built this vertex generated it (from its predecessor on that walk), `pdf_rev` the
//! density with which a walk from the other end would generate it (from its successor).
//! Two exceptions follow pbrt-v4: an environment vertex is a direction, so its densities are
//! in solid angle; a point light's position is a delta, so its `pdf_fwd` is the selection
//! probability alone. They are never patched in place for MIS: `mis.rs` copies them into
//! flat arrays.

use super::mis::Origin;
use crate::bsdf::{SurfaceBsdf, TransportMode};
use crate::color::Rgb;
use crate::geometry::SpawnPoint;
use crate::light::{Emission, Light, LightPoint};
use crate::sampling::UNIFORM_SPHERE_PDF;
use crate::scene::{Scene, SurfaceHit};
use glam::Vec3;

/// What a vertex is.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VertexKind {
    /// x_0 of a camera subpath: a point on the lens.
    Camera,
    /// y_0 of a light subpath on an area light (`light` is its index).
    AreaLight,
    /// y_0 at a point light: a delta in position, no normal (`ng` = `ns` = 0).
    PointLight,
    /// A direction towards the environment: y_0 of a light subpath, or the end of a camera
    /// subpath whose ray escaped. `ng` = `ns` = the unit direction from the scene towards the
    /// environment; `p` is only a stand-in point along it, never used by transport. Its
    /// densities are in solid angle (pbrt-v4 `Vertex::IsInfiniteLight`).
    Environment,
    /// A scattering point on a surface.
    Surface,
}
/// One vertex of a light or camera subpath.
#[derive(Clone, Copy, Debug)]
pub struct Vertex {
    pub kind: VertexKind,
    pub p: Vec3,
    pub p_err: Vec3,
    /// Geometric normal (front side); zero for a pinhole.
    pub ng: Vec3,
    /// Shading normal.
    pub ns: Vec3,
    /// Present on surface vertices.
    pub bsdf: Option<SurfaceBsdf>,
    /// Light index when the vertex lies on an emitter (light endpoint, or a surface hit on
    /// an emissive triangle), else `u32::MAX`.
    pub light: u32,
    /// Throughput of the subpath up to and including this vertex (Veach's alpha).
    pub beta: Rgb,
    /// Area density of generating this vertex by its own walk.
    pub pdf_fwd: f32,
    /// Area density of generating it by the reverse walk.
    pub pdf_rev: f32,
    /// Scattering here is a Dirac delta: no connection may end at this vertex.
    pub delta: bool,
    /// The triangle a surface vertex lies on (`u32::MAX` on other vertices): what its
    /// differential geometry comes from ([`Scene::differential`], the manifold walk's).
    pub tri: u32,
}

impl Vertex {
    pub fn camera(p: Vec3, n: Vec3) -> Self {
        Self {
            kind: VertexKind::Camera,
            p,
            p_err: Vec3::ZERO,
            ng: n,
            ns: n,
            bsdf: None,
            light: u32::MAX,
            beta: Rgb::ONE,
            pdf_fwd: 0.0,
            pdf_rev: 0.0,
            delta: false,
            tri: u32::MAX,
        }
    }

    /// A light endpoint of `kind` (see [`VertexKind`] for what `p` and `n` mean).
    #[allow(clippy::too_many_arguments)]
    pub fn light_endpoint(
        kind: VertexKind,
        light: u32,
        p: Vec3,
        p_err: Vec3,
        n: Vec3,
        beta: Rgb,
        pdf_fwd: f32,
    ) -> Self {
        Self {
            kind,
            p,
            p_err,
            ng: n,
            ns: n,
            bsdf: None,
            light,
            beta,
            pdf_fwd,
            pdf_rev: 0.0,
            delta: false,
            tri: u32::MAX,
        }
    }

    /// The environment vertex in unit direction `w` (from the scene towards it) of light
    /// `light`, `p` a point on the way (see [`VertexKind::Environment`]).
    pub fn environment(light: u32, p: Vec3, w: Vec3, beta: Rgb, pdf_fwd: f32) -> Self {
        Self::light_endpoint(
            VertexKind::Environment,
            light,
            p,
            Vec3::ZERO,
            w,
            beta,
            pdf_fwd,
        )
    }

    /// The light endpoint y_0 at a sampled emission: beta_0 = Le / p(y_0), the emitter's
    /// value before its directional factor (radiance for area lights and the environment,
    /// intensity for a point light); pdf_fwd = p(y_0) in the emission's measure (area; the
    /// selection probability of a delta position; solid angle).
    pub fn from_light_point(scene: &Scene, lp: &LightPoint) -> Self {
        let (kind, p, p_err, n, le) = match (&scene.lights.lights[lp.light as usize], lp.at) {
            (Light::Area(l), Emission::Surface { p, p_err, n }) => {
                (VertexKind::AreaLight, p, p_err, n, l.le)
            }
            (Light::Point(l), Emission::Point { p }) => (
                VertexKind::PointLight,
                p,
                Vec3::ZERO,
                Vec3::ZERO,
                l.intensity,
            ),
            (Light::Constant(l), Emission::Direction { w }) => (
                VertexKind::Environment,
                l.far_point(w),
                Vec3::ZERO,
                w,
                l.radiance,
            ),
            _ => unreachable!("an emission comes from a light of its kind"),
        };
        Self::light_endpoint(kind, lp.light, p, p_err, n, le / lp.pdf, lp.pdf)
    }

    /// The inverse of [`Vertex::from_light_point`]: the emission a light endpoint stands for,
    /// with density `pdf` (what the caller needs it to be); `None` for other vertices.
    pub fn as_light_point(&self, pdf: f32) -> Option<LightPoint> {
        let at = match self.kind {
            VertexKind::AreaLight => Emission::Surface {
                p: self.p,
                p_err: self.p_err,
                n: self.ng,
            },
            VertexKind::PointLight => Emission::Point { p: self.p },
            VertexKind::Environment => Emission::Direction { w: self.ng },
            _ => return None,
        };
        Some(LightPoint {
            light: self.light,
            at,
            pdf,
        })
    }

    pub fn surface(scene: &Scene, hit: &SurfaceHit, beta: Rgb, pdf_fwd: f32) -> Self {
        Self {
            kind: VertexKind::Surface,
            p: hit.p,
            p_err: hit.p_err,
            ng: hit.ng,
            ns: hit.ns,
            bsdf: Some(scene.bsdf(hit)),
            light: hit.light.unwrap_or(u32::MAX),
            beta,
            pdf_fwd,
            pdf_rev: 0.0,
            delta: false,
            tri: hit.tri,
        }
    }

    /// The survival probability basis of Russian roulette at this vertex
    /// ([`crate::bsdf::Bsdf::continuation_albedo`]; 1 at endpoints).
    pub fn rr_albedo(&self) -> f32 {
        self.bsdf.map_or(1.0, |b| b.bsdf.continuation_albedo())
    }

    pub fn spawn_point(&self) -> SpawnPoint {
        SpawnPoint {
            p: self.p,
            p_err: self.p_err,
            ng: self.ng,
        }
    }

    pub fn is_emitter(&self) -> bool {
        self.light != u32::MAX
    }

    /// A light subpath's endpoint y_0 (of any emitter kind).
    pub fn is_light(&self) -> bool {
        matches!(
            self.kind,
            VertexKind::AreaLight | VertexKind::PointLight | VertexKind::Environment
        )
    }

    /// Can a connection end here? Not at a delta BSDF; not at a point light or the
    /// environment either: the strategies joining those to a chosen vertex (light tracing
    /// straight into the lens, a light subpath to an escaped camera ray) have no density. A
    /// point light is therefore never seen directly, as in pbrt, Mitsuba and our `pt`.
    pub fn connectible(&self) -> bool {
        match self.kind {
            VertexKind::Surface => !self.bsdf.is_some_and(|b| b.is_delta()),
            VertexKind::Camera | VertexKind::AreaLight => true,
            VertexKind::PointLight | VertexKind::Environment => false,
        }
    }

    /// What this vertex is as x_0 of a path, for the MIS weights.
    pub fn origin(&self) -> Origin {
        match self.kind {
            VertexKind::PointLight => Origin::DeltaPosition,
            VertexKind::Environment => Origin::Infinite,
            _ => Origin::Surface,
        }
    }

    /// |cos| between the shading normal and unit direction `w`; 1 at a point light, which has
    /// no surface (its intensity already is per solid angle).
    pub fn abs_cos(&self, w: Vec3) -> f32 {
        if self.kind == VertexKind::PointLight {
            1.0
        } else {
            self.ns.dot(w).abs()
        }
    }

    /// Convert a solid-angle density at this vertex towards `next` into the measure of
    /// `next` (pbrt-v4 `Vertex::ConvertDensity`): area, p_A = p_sigma |cos theta_next| / r^2
    /// (Veach eq. 8.10; no cosine at a point light); unchanged (solid angle) when `next` is
    /// the environment.
    pub fn convert_density(&self, pdf_sa: f32, next: &Vertex) -> f32 {
        if next.kind == VertexKind::Environment {
            return pdf_sa;
        }
        let w = next.p - self.p;
        let d2 = w.length_squared();
        if d2 == 0.0 {
            return 0.0;
        }
        if next.kind == VertexKind::PointLight {
            return pdf_sa / d2;
        }
        // The lens counts as a surface with normal along the view axis.
        pdf_sa / d2 * next.ng.dot(w / d2.sqrt()).abs()
    }

    /// BSDF value at this vertex for light going between `prev` and `next`, in transport
    /// `mode`; for a surface f(wo = prev, wi = next), zero elsewhere.
    pub fn f(&self, prev: &Vertex, next: &Vertex, mode: TransportMode) -> Rgb {
        match &self.bsdf {
            Some(b) => b.f(direction(self, prev), direction(self, next), mode),
            None => Rgb::ZERO,
        }
    }

    /// Density at `next` of continuing a walk that arrived here from `prev` (pbrt-v3
    /// `Vertex::Pdf`), in `next`'s measure (see [`Vertex::convert_density`]). For an endpoint
    /// `prev` is ignored.
    pub fn pdf(&self, scene: &Scene, prev: Option<&Vertex>, next: &Vertex) -> f32 {
        let wi = direction(self, next);
        let pdf_sa = match self.kind {
            VertexKind::Camera => scene.camera.pdf_we(wi).1,
            VertexKind::AreaLight | VertexKind::PointLight | VertexKind::Environment => {
                return self.pdf_light(scene, next);
            }
            VertexKind::Surface => {
                let Some(prev) = prev else { return 0.0 };
                self.bsdf.map_or(0.0, |b| b.pdf(direction(self, prev), wi))
            }
        };
        self.convert_density(pdf_sa, next)
    }

    /// Area density at `next` of emitting towards it from this emitter (pbrt-v4
    /// `Vertex::PdfLight`): an area light's cosine-weighted direction (both hemispheres, each
    /// with probability 1/2, when two-sided) or a point light's uniform one, converted to
    /// area at `next`; for the environment, the disk density 1 / (pi r^2) projected onto
    /// `next`: cos_next / (pi r^2), without 1 / r^2.
    pub fn pdf_light(&self, scene: &Scene, next: &Vertex) -> f32 {
        match &scene.lights.lights[self.light as usize] {
            Light::Area(l) => {
                let w = (next.p - self.p).normalize_or_zero();
                self.convert_density(l.pdf_dir(w), next)
            }
            Light::Point(_) => self.convert_density(UNIFORM_SPHERE_PDF, next),
            Light::Constant(l) => l.pdf_pos() * next.ng.dot(self.ng).abs(),
        }
    }

    /// Density of choosing this emitter point by light sampling (pbrt-v4
    /// `PdfLightOrigin`): area for an area light (choice by power, uniform on the triangle),
    /// the selection probability for a point light, solid angle for the environment.
    pub fn pdf_light_origin(&self, scene: &Scene) -> f32 {
        if !self.is_emitter() {
            return 0.0;
        }
        match &scene.lights.lights[self.light as usize] {
            Light::Area(_) => scene.lights.pdf_area(self.light),
            Light::Point(_) => scene.lights.pmf(self.light),
            Light::Constant(_) => scene.lights.pdf_environment(),
        }
    }

    /// Emission from this vertex towards `to`: radiance for an area light and the
    /// environment, intensity for a point light.
    pub fn le(&self, scene: &Scene, to: &Vertex) -> Rgb {
        if !self.is_emitter() {
            return Rgb::ZERO;
        }
        match &scene.lights.lights[self.light as usize] {
            Light::Area(l) => l.le(direction(self, to)),
            Light::Point(l) => l.intensity,
            Light::Constant(l) => l.radiance,
        }
    }
}

/// Unit direction from vertex `a` towards vertex `b`; an environment vertex stands for its
/// direction.
pub fn direction(a: &Vertex, b: &Vertex) -> Vec3 {
    if b.kind == VertexKind::Environment {
        b.ng
    } else if a.kind == VertexKind::Environment {
        -a.ng
    } else {
        (b.p - a.p).normalize_or_zero()
    }
}

/// Geometry term G(a <-> b) = |cos_a| |cos_b| / r^2 (Veach eq. 8.3) with shading-normal
/// cosines (as pbrt-v3's BDPT; the adjoint correction of importance-mode BSDFs makes that
/// consistent), without visibility; no cosine at a point light. With an environment endpoint
/// the edge is measured in solid angle there: G = |cos| at the other end alone.
pub fn geometry(a: &Vertex, b: &Vertex) -> f32 {
    if a.kind == VertexKind::Environment {
        return b.ns.dot(a.ng).abs();
    }
    if b.kind == VertexKind::Environment {
        return a.ns.dot(b.ng).abs();
    }
    let d = b.p - a.p;
    let d2 = d.length_squared();
    if d2 == 0.0 {
        return 0.0;
    }
    let w = d / d2.sqrt();
    a.abs_cos(w) * b.abs_cos(w) / d2
}

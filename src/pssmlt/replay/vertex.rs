//! Path vertices over a [`Real`]: [`crate::path::Vertex`]'s densities, BSDF values and
//! geometry term, term by term, for the replay (area measure; the walks' `pdf_fwd` /
//! `pdf_rev`; no environment vertices, which the replay does not follow).

use crate::autodiff::{Real, V3};
use crate::bsdf::TransportMode;
use crate::bsdf::generic::{FrameR, SurfaceBsdfR, rgb};
use crate::light::Light;
use crate::path::{Vertex, VertexKind};
use crate::sampling::UNIFORM_SPHERE_PDF;
use crate::scene::Scene;

/// One vertex of the replayed path: positions and normals over `T`, the discrete facts
/// (kind, light, delta, BSDF parameters) from the renderer's vertex.
#[derive(Clone, Copy, Debug)]
pub struct RVertex<T> {
    pub kind: VertexKind,
    pub p: V3<T>,
    pub ng: V3<T>,
    pub ns: V3<T>,
    pub bsdf: Option<SurfaceBsdfR<T>>,
    pub light: u32,
    pub beta: V3<T>,
    pub pdf_fwd: T,
    pub pdf_rev: T,
    pub delta: bool,
}

fn zero<T: Real>() -> T {
    T::c(0.0)
}

impl<T: Real> RVertex<T> {
    /// A vertex of `kind` at `p` with normal `n` (both normals), no BSDF.
    pub fn endpoint(kind: VertexKind, light: u32, p: V3<T>, n: V3<T>, beta: V3<T>, pdf: T) -> Self {
        Self {
            kind,
            p,
            ng: n,
            ns: n,
            bsdf: None,
            light,
            beta,
            pdf_fwd: pdf,
            pdf_rev: zero(),
            delta: false,
        }
    }

    /// The surface vertex the renderer's `v` stands for, at `p` with shading normal `ns`
    /// (its frame built as [`Scene::bsdf`] builds it).
    pub fn surface(scene: &Scene, v: &Vertex, p: V3<T>, ns: V3<T>, beta: V3<T>) -> Option<Self> {
        let b = v.bsdf?;
        let frame = if b.bsdf.is_anisotropic() {
            scene
                .uv_dpdu(v.tri)
                .and_then(|d| FrameR::from_tangent(ns, d))
                .unwrap_or_else(|| FrameR::from_z(ns))
        } else {
            FrameR::from_z(ns)
        };
        Some(Self {
            kind: VertexKind::Surface,
            p,
            ng: V3::from_vec3(v.ng),
            ns,
            bsdf: Some(SurfaceBsdfR::new(&b, frame)),
            light: v.light,
            beta,
            pdf_fwd: zero(),
            pdf_rev: zero(),
            delta: v.delta,
        })
    }

    pub fn is_emitter(&self) -> bool {
        self.light != u32::MAX
    }

    fn abs_cos(&self, w: V3<T>) -> T {
        if self.kind == VertexKind::PointLight {
            T::c(1.0)
        } else {
            self.ns.dot(w).abs()
        }
    }

    /// [`Vertex::convert_density`].
    pub fn convert_density(&self, pdf_sa: T, next: &Self) -> T {
        let w = next.p - self.p;
        let d2 = w.length_squared();
        if d2 == zero() {
            return zero();
        }
        if next.kind == VertexKind::PointLight {
            return pdf_sa / d2;
        }
        pdf_sa / d2 * next.ng.dot(w * d2.sqrt().recip()).abs()
    }

    /// [`Vertex::f`].
    pub fn f(&self, prev: &Self, next: &Self, mode: TransportMode) -> V3<T> {
        match &self.bsdf {
            Some(b) => b.f(direction(self, prev), direction(self, next), mode),
            None => V3::splat(zero()),
        }
    }

    /// [`Vertex::pdf`].
    pub fn pdf(&self, scene: &Scene, prev: Option<&Self>, next: &Self) -> T {
        let wi = direction(self, next);
        let pdf_sa = match self.kind {
            VertexKind::Camera => scene.camera.pdf_we_dir_r(wi),
            VertexKind::AreaLight | VertexKind::PointLight | VertexKind::Environment => {
                return self.pdf_light(scene, next);
            }
            VertexKind::Surface => {
                let Some(prev) = prev else { return zero() };
                self.bsdf
                    .map_or(zero(), |b| b.pdf(direction(self, prev), wi))
            }
        };
        self.convert_density(pdf_sa, next)
    }

    /// [`Vertex::pdf_light`] (area and point lights).
    pub fn pdf_light(&self, scene: &Scene, next: &Self) -> T {
        match &scene.lights.lights[self.light as usize] {
            Light::Area(l) => {
                let w = direction(self, next);
                let c = V3::from_vec3(l.n).dot(w);
                let inv_pi = T::c(std::f64::consts::FRAC_1_PI);
                let p = if l.two_sided {
                    T::c(0.5) * c.abs() * inv_pi
                } else if c > zero() {
                    c * inv_pi
                } else {
                    zero()
                };
                self.convert_density(p, next)
            }
            Light::Point(_) => self.convert_density(T::c(UNIFORM_SPHERE_PDF as f64), next),
            Light::Constant(_) => zero(),
        }
    }

    /// [`Vertex::pdf_light_origin`]: a constant of the light.
    pub fn pdf_light_origin(&self, scene: &Scene) -> T {
        if !self.is_emitter() {
            return zero();
        }
        T::c(match &scene.lights.lights[self.light as usize] {
            Light::Area(_) => scene.lights.pdf_area(self.light),
            Light::Point(_) => scene.lights.pmf(self.light),
            Light::Constant(_) => scene.lights.pdf_environment(),
        } as f64)
    }

    /// [`Vertex::le`] (area and point lights).
    pub fn le(&self, scene: &Scene, to: &Self) -> V3<T> {
        if !self.is_emitter() {
            return V3::splat(zero());
        }
        match &scene.lights.lights[self.light as usize] {
            Light::Area(l) => {
                let c = V3::from_vec3(l.n).dot(direction(self, to));
                if c > zero() || (l.two_sided && c < zero()) {
                    rgb(l.le)
                } else {
                    V3::splat(zero())
                }
            }
            Light::Point(l) => rgb(l.intensity),
            Light::Constant(l) => rgb(l.radiance),
        }
    }

    /// [`Vertex::connectible`].
    pub fn connectible(&self) -> bool {
        match self.kind {
            VertexKind::Surface => !self.bsdf.is_some_and(|b| b.bsdf.is_delta()),
            VertexKind::Camera | VertexKind::AreaLight => true,
            VertexKind::PointLight | VertexKind::Environment => false,
        }
    }
}

/// [`crate::path::direction`] (no environment vertices).
pub fn direction<T: Real>(a: &RVertex<T>, b: &RVertex<T>) -> V3<T> {
    (b.p - a.p).try_normalize().unwrap_or(V3::splat(T::c(0.0)))
}

/// [`crate::path::geometry`]: shading-normal cosines over r^2.
pub fn geometry<T: Real>(a: &RVertex<T>, b: &RVertex<T>) -> T {
    let d = b.p - a.p;
    let d2 = d.length_squared();
    if d2 == zero() {
        return zero();
    }
    let w = d * d2.sqrt().recip();
    a.abs_cos(w) * b.abs_cos(w) / d2
}

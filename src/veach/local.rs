//! What every Veach mutation needs around it: the per-chain context (scene, raster window,
//! length limits, random numbers, counters, scratch) and local path sampling, one vertex at a
//! time from either end of a subpath (Veach thesis 11.4.2: "the new vertices are generated
//! by local path sampling from both ends"), with the densities [`super::state::VeachPath`]
//! counts.

use crate::bsdf::TransportMode;
use crate::color::Rgb;
use crate::geometry::Ray;
use crate::metropolis::RasterWindow;
use crate::path::Counters;
use crate::path::mis::PathPdfs;
use crate::path::{Vertex, VertexKind, direction};
use crate::sampler::{Sampler, Stream, to_unit_f32};
use crate::scene::Scene;
use rand::Rng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// A chain's random numbers (one stream: a path-space chain has no primary sample vector).
pub struct ChainRng(pub Xoshiro256PlusPlus);

impl ChainRng {
    pub fn uniform(&mut self) -> f32 {
        to_unit_f32(self.0.next_u64())
    }
    pub fn uniform_f64(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
}

impl Sampler for ChainRng {
    fn start_stream(&mut self, _: Stream) {}
    fn next_1d(&mut self) -> f32 {
        self.uniform()
    }
}

/// Per-chain context of a mutation.
pub struct MutationContext<'a> {
    pub scene: &'a Scene,
    pub window: RasterWindow,
    /// Path lengths the chain may visit, in edges (bounces + 1).
    pub min_edges: usize,
    pub max_edges: usize,
    pub rng: &'a mut ChainRng,
    pub counters: &'a mut Counters,
    pub pdfs: &'a mut PathPdfs,
    /// Eye-side vertices of a subpath under construction (reused).
    pub eye: &'a mut Vec<Vertex>,
    /// The chain's raster points for lens subpath mutations.
    pub lens: &'a mut super::lens_subpath::LensCursor,
    /// The primary-sample step's buffers (`--mode fused`).
    pub pss: &'a mut super::pss::PssScratch,
    /// The manifold perturbation's buffers and counts.
    pub manifold: &'a mut super::manifold::ManifoldScratch,
    /// What the last proposal changed, for `--check`.
    pub replaced: Replaced,
    /// Set by a bidirectional mutation that deleted the whole path (both endpoints): then y
    /// was drawn independently of x given its length, and lum f(y) / (pa1(ka) T(y | ka)) is
    /// an unbiased estimate of b (0 when the attempt was lost); see [`super::bidir`].
    pub b_sample: Option<f64>,
}

/// The range a proposal replaced: x_0..=x_l and x_m.. are kept (y_0..=y_l and y_{m_y}..);
/// `kd`, `ka` are the bidirectional mutation's deleted and added edge counts.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Replaced {
    pub l: isize,
    pub m: usize,
    pub m_y: usize,
    pub kd: usize,
    pub ka: usize,
}

impl MutationContext<'_> {
    pub fn margin(&self) -> f32 {
        self.window.margin
    }

    /// The closest surface along `ray` as a new vertex; `env`: an escaping ray ends on the
    /// environment light, if there is one.
    pub fn trace(&mut self, ray: &Ray, env: bool) -> Option<Vertex> {
        self.counters.rays += 1;
        match self.scene.intersect(ray) {
            Some(hit) => Some(Vertex::surface(self.scene, &hit, Rgb::ONE, 0.0)),
            None if env => self
                .scene
                .lights
                .environment()
                .map(|(i, _)| Vertex::environment(i, ray.o, ray.d, Rgb::ONE, 0.0)),
            None => None,
        }
    }

    /// Extend a light subpath: with `path` empty, a new emitter point (chosen by power, as
    /// [`crate::light::LightSet::sample`]); from an emitter, an emission direction; from a
    /// surface, a BSDF sample in importance transport. `None` when the sample is lost.
    pub fn extend_light(&mut self, path: &[Vertex]) -> Option<Vertex> {
        let scene = self.scene;
        let Some(last) = path.last() else {
            let lp = scene.lights.sample(self.rng.uniform(), self.rng.next_2d());
            return Some(Vertex::from_light_point(scene, &lp));
        };
        let ray = if last.is_light() {
            // Only the ray is used, not its throughput, so the density is a placeholder.
            let lp = last.as_light_point(1.0)?;
            scene.lights.sample_le(&lp, self.rng.next_2d())?.0
        } else {
            let prev = &path[path.len() - 2];
            self.scatter(last, prev, TransportMode::Importance)?
        };
        self.trace(&ray, false)
    }

    /// Extend an eye subpath whose vertices, from the lens on, are `path` (eye order, so
    /// `path[len-1]` is the newest): with `path` empty a new lens point; from the lens a new
    /// raster position, uniform over the window (pbrt's density, up to the window's
    /// constant); from a surface a BSDF sample in radiance transport. An escaping ray may end
    /// on the environment (the caller allows that only as the path's emitter end).
    pub fn extend_eye(&mut self, path: &[Vertex]) -> Option<Vertex> {
        let scene = self.scene;
        let cam = &scene.camera;
        let Some(last) = path.last() else {
            let p = cam.sample_lens(self.rng.next_2d());
            return Some(Vertex::camera(p, cam.frame.n));
        };
        let ray = if last.kind == VertexKind::Camera {
            let raster = self.window.raster(self.rng.next_2d());
            cam.ray_from_lens(last.p, raster)
        } else {
            let prev = &path[path.len() - 2];
            self.scatter(last, prev, TransportMode::Radiance)?
        };
        self.trace(&ray, true)
    }

    /// A BSDF-sampled ray leaving surface vertex `v` that was reached from `prev`.
    fn scatter(&mut self, v: &Vertex, prev: &Vertex, mode: TransportMode) -> Option<Ray> {
        let bsdf = v.bsdf?;
        let wo = direction(v, prev);
        let bs = bsdf.sample(wo, self.rng.uniform(), self.rng.next_2d(), mode)?;
        Some(v.spawn_point().spawn(bs.wi))
    }
}

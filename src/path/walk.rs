//! Random walks that build camera and light subpaths (Veach thesis 10.2; pbrt-v3
//! `RandomWalk`). Each new vertex gets its forward density (area measure; solid angle for
//! an environment vertex); its predecessor gets the reverse one. With `rr = Some(start)`, a
//! walk continues from its vertex of index i with probability [`rr_survival`] (a function of
//! the vertex, i and start alone, which [`super::PathPdfs`] applies on top of `pdf_fwd` /
//! `pdf_rev`); with `None`, it
//! runs to its maximum length unless a BSDF sample is lost (fixed-length Metropolis walks).

use super::mis::rr_survival;
use super::vertex::{Vertex, VertexKind};
use crate::bsdf::TransportMode;
use crate::color::Rgb;
use crate::geometry::Ray;
use crate::path::Counters;
use crate::sampler::{Sampler, Stream};
use crate::scene::Scene;
use glam::Vec2;

/// Extend `path` (whose last vertex emitted `ray`) by up to `max_vertices` scattering
/// vertices; in radiance mode an escaping ray adds the environment vertex and ends the walk.
#[allow(clippy::too_many_arguments)]
fn random_walk<S: Sampler>(
    scene: &Scene,
    mut ray: Ray,
    mut beta: Rgb,
    s: &mut S,
    max_vertices: usize,
    mode: TransportMode,
    rr: Option<usize>,
    path: &mut Vec<Vertex>,
    c: &mut Counters,
) {
    let mut added = 0;
    while added < max_vertices {
        c.rays += 1;
        let mut v = match scene.intersect(&ray) {
            Some(hit) => Vertex::surface(scene, &hit, beta, 0.0),
            // A camera ray that escapes ends on the environment, if there is one.
            None => match scene.lights.environment() {
                Some((i, _)) if mode == TransportMode::Radiance => {
                    Vertex::environment(i, ray.o, ray.d, beta, 0.0)
                }
                _ => break,
            },
        };
        // Densities from the vertex positions with the same functions the Metropolis
        // mutations evaluate, not from the sampled direction: both agree to rounding, and
        // this way a path's densities never depend on how it was built.
        let n = path.len();
        let prev = path[n - 1];
        let prev_prev = (n >= 2).then(|| path[n - 2]);
        v.pdf_fwd = prev.pdf(scene, prev_prev.as_ref(), &v);
        if let Some(pp) = prev_prev {
            path[n - 2].pdf_rev = prev.pdf(scene, Some(&v), &pp);
        }
        path.push(v);
        added += 1;
        if added == max_vertices || v.kind == VertexKind::Environment {
            break;
        }
        let bsdf = v.bsdf.expect("surface vertex has a BSDF");
        let wo = -ray.d;
        let Some(bs) = bsdf.sample(wo, s.next_1d(), s.next_2d(), mode) else {
            break;
        };
        beta *= bs.weight(bs.wi.dot(v.ns));
        if beta.is_black() || !beta.is_finite() {
            break;
        }
        if let Some(start) = rr {
            let q = rr_survival(v.rr_albedo(), path.len() - 1, start);
            if q < 1.0 {
                if s.next_1d() >= q {
                    break;
                }
                beta /= q;
            }
        }
        if bs.delta {
            let last = path.len() - 1;
            path[last].delta = true;
        }
        ray = v.spawn_point().spawn(bs.wi);
    }
}

/// Camera subpath through raster point `raster`: z_0 on the lens, then up to
/// `max_depth + 1` vertices: surface vertices, and last an environment vertex if the ray
/// escapes in a scene with an environment light (pbrt-v4's escaped-ray vertex). Reads the
/// camera stream. `rr`: Russian roulette (see the module comment).
#[allow(clippy::too_many_arguments)]
pub fn camera_subpath<S: Sampler>(
    scene: &Scene,
    raster: Vec2,
    s: &mut S,
    max_depth: u32,
    rr: Option<usize>,
    path: &mut Vec<Vertex>,
    c: &mut Counters,
) {
    path.clear();
    s.start_stream(Stream::Camera);
    let cam = &scene.camera;
    let ray = cam.generate_ray(raster, s.next_2d());
    path.push(Vertex::camera(ray.o, cam.frame.n));
    random_walk(
        scene,
        ray,
        Rgb::ONE,
        s,
        max_depth as usize + 1,
        TransportMode::Radiance,
        rr,
        path,
        c,
    );
}

/// Light subpath: y_0 chosen by power ([`crate::light::LightSet::sample`]: a point on an
/// area light, a point light, or an environment direction), its first ray
/// ([`crate::light::LightSet::sample_le`]), then up to `max_depth` surface vertices. Reads
/// the light stream. `rr`: Russian roulette (see the module comment).
pub fn light_subpath<S: Sampler>(
    scene: &Scene,
    s: &mut S,
    max_depth: u32,
    rr: Option<usize>,
    path: &mut Vec<Vertex>,
    c: &mut Counters,
) {
    path.clear();
    s.start_stream(Stream::Light);
    let lp = scene.lights.sample(s.next_1d(), s.next_2d());
    let Some((ray, beta)) = scene.lights.sample_le(&lp, s.next_2d()) else {
        return;
    };
    path.push(Vertex::from_light_point(scene, &lp));
    random_walk(
        scene,
        ray,
        beta,
        s,
        max_depth as usize,
        TransportMode::Importance,
        rr,
        path,
        c,
    );
}

//! Connecting a light subpath prefix y_0..y_{s-1} to a camera subpath prefix z_0..z_{t-1}:
//! the unweighted contribution of strategy (s, t) and its MIS weight (Veach thesis 10.2;
//! pbrt-v3 `ConnectBDPT`). Strategies s = 1 (light sampling) and t = 1 (light tracing)
//! replace the endpoint by a freshly sampled one. Point lights and environment vertices are
//! not connectible ([`Vertex::connectible`]): paths from them are found by light sampling
//! (s = 1, t >= 2) and by light subpaths (s >= 2), and a camera subpath that escaped onto
//! the environment counts through s = 0 alone (pbrt-v4's rule for infinite lights).

use super::mis::PathPdfs;
use super::vertex::{Vertex, VertexKind, geometry};
use crate::bsdf::TransportMode;
use crate::color::Rgb;
use crate::path::Counters;
use crate::sampler::Sampler;
use crate::scene::Scene;
use glam::Vec2;

/// The outcome of one strategy.
#[derive(Clone, Copy, Debug)]
pub struct Connection {
    /// Unweighted contribution C*_{s,t} (Veach eq. 10.8), radiance units.
    pub l: Rgb,
    /// Raster position for t = 1 (a splat); `None` for camera-side strategies.
    pub raster: Option<Vec2>,
    /// MIS weight w_{s,t} (1 when weights are off).
    pub weight: f32,
    /// The endpoint the strategy sampled afresh (s = 1: the light vertex; t = 1: the lens
    /// vertex), which replaces the subpath's own in the full path.
    pub sampled: Option<Vertex>,
}

/// The directional factor of an emitter endpoint towards `to` (1 or 0); its radiance (or
/// intensity) is already in `beta`.
fn emitter_factor(scene: &Scene, v: &Vertex, to: &Vertex) -> f32 {
    if v.le(scene, to).is_black() { 0.0 } else { 1.0 }
}

/// Shadow-ray test between two vertices, counted; towards an environment vertex the ray is
/// unbounded along its direction.
pub fn unoccluded(scene: &Scene, a: &Vertex, b: &Vertex, c: &mut Counters) -> bool {
    c.shadow_rays += 1;
    match (a.kind, b.kind) {
        (_, VertexKind::Environment) => !scene.occluded(&a.spawn_point().spawn(b.ng)),
        (VertexKind::Environment, _) => !scene.occluded(&b.spawn_point().spawn(-a.ng)),
        _ => scene.visible(&a.spawn_point(), &b.spawn_point()),
    }
}

/// Scattering value at `v` (subpath `path`, index `i`) towards `to`, in `mode`.
fn scatter(
    scene: &Scene,
    path: &[Vertex],
    i: usize,
    v: &Vertex,
    to: &Vertex,
    mode: TransportMode,
) -> Rgb {
    match v.kind {
        VertexKind::AreaLight | VertexKind::PointLight | VertexKind::Environment => {
            Rgb::splat(emitter_factor(scene, v, to))
        }
        VertexKind::Camera => Rgb::ONE,
        VertexKind::Surface => v.f(&path[i - 1], to, mode),
    }
}

/// Evaluate strategy (s, t). `margin` is the film filter radius (light tracing may land
/// just outside the image). With `mis` false the weight is 1 (for `--strategy`).
#[allow(clippy::too_many_arguments)]
pub fn connect<S: Sampler>(
    scene: &Scene,
    light: &[Vertex],
    cam: &[Vertex],
    s: usize,
    t: usize,
    smp: &mut S,
    margin: f32,
    mis: bool,
    pdfs: &mut PathPdfs,
    c: &mut Counters,
) -> Option<Connection> {
    if t == 0 || s + t < 2 {
        return None;
    }
    let mut sampled: Option<Vertex> = None;
    let mut raster = None;
    let l = if s == 0 {
        let pt = &cam[t - 1];
        if !pt.is_emitter() {
            return None;
        }
        pt.beta * pt.le(scene, &cam[t - 2])
    } else if t == 1 {
        let qs = &light[s - 1];
        if !qs.connectible() {
            return None;
        }
        let cc = scene.camera.sample_wi(qs.p, smp.next_2d(), margin)?;
        if cc.we <= 0.0 {
            return None;
        }
        let mut z = Vertex::camera(cc.p_lens, scene.camera.frame.n);
        z.beta = Rgb::splat(cc.we / cc.pdf);
        let f = scatter(scene, light, s - 1, qs, &z, TransportMode::Importance);
        if f.is_black() {
            return None;
        }
        let l = qs.beta * f * z.beta * qs.ns.dot(cc.wi).abs();
        if l.is_black() || !unoccluded(scene, qs, &z, c) {
            return None;
        }
        raster = Some(cc.raster);
        sampled = Some(z);
        l
    } else if s == 1 {
        let pt = &cam[t - 1];
        if !pt.connectible() {
            return None;
        }
        let lp = scene.lights.sample(smp.next_1d(), smp.next_2d());
        let y = Vertex::from_light_point(scene, &lp);
        let l = pt.beta
            * pt.f(&cam[t - 2], &y, TransportMode::Radiance)
            * y.beta
            * (emitter_factor(scene, &y, pt) * geometry(pt, &y));
        if l.is_black() || !unoccluded(scene, pt, &y, c) {
            return None;
        }
        sampled = Some(y);
        l
    } else {
        let (qs, pt) = (&light[s - 1], &cam[t - 1]);
        if !qs.connectible() || !pt.connectible() {
            return None;
        }
        let l = qs.beta
            * qs.f(&light[s - 2], pt, TransportMode::Importance)
            * pt.f(&cam[t - 2], qs, TransportMode::Radiance)
            * pt.beta
            * geometry(qs, pt);
        if l.is_black() || !unoccluded(scene, qs, pt, c) {
            return None;
        }
        l
    };
    if l.is_black() {
        return None;
    }
    let weight = if mis {
        fill_pdfs(scene, light, cam, s, t, sampled.as_ref(), pdfs).weight(s)
    } else {
        1.0
    };
    Some(Connection {
        l,
        raster,
        weight,
        sampled,
    })
}

/// Copy the path's densities into flat arrays and fill the entries the connection decides
/// (pbrt-v3 `MISWeight`'s fix-ups, without touching the vertices). The densities are the
/// BSDF / light ones; Russian roulette survival is applied by [`PathPdfs`] itself (`rr`,
/// left as the caller set it).
pub fn fill_pdfs<'a>(
    scene: &Scene,
    light: &[Vertex],
    cam: &[Vertex],
    s: usize,
    t: usize,
    sampled: Option<&Vertex>,
    pdfs: &'a mut PathPdfs,
) -> &'a PathPdfs {
    let n = s + t;
    pdfs.reserve(n);
    pdfs.n = n;
    // A sampled endpoint (s = 1: a light point; t = 1: a lens point) replaces the walk's.
    let light_v = |i: usize| -> &Vertex {
        match sampled {
            Some(v) if i == 0 && v.is_light() => v,
            _ => &light[i],
        }
    };
    let cam_v = |j: usize| -> &Vertex {
        match sampled {
            Some(v) if j == 0 && v.kind == VertexKind::Camera => v,
            _ => &cam[j],
        }
    };
    for i in 0..s {
        let v = light_v(i);
        pdfs.p_light[i] = v.pdf_fwd;
        pdfs.p_eye[i] = v.pdf_rev;
        pdfs.delta[i] = v.delta;
        pdfs.albedo[i] = v.rr_albedo();
    }
    for j in 0..t {
        let v = cam_v(j);
        let k = n - 1 - j;
        pdfs.p_eye[k] = v.pdf_fwd;
        pdfs.p_light[k] = v.pdf_rev;
        pdfs.delta[k] = v.delta;
        pdfs.albedo[k] = v.rr_albedo();
    }
    let pt = cam_v(t - 1);
    pdfs.origin = if s >= 1 { light_v(0) } else { pt }.origin();
    let pt_minus = (t >= 2).then(|| cam_v(t - 2));
    let qs = (s >= 1).then(|| light_v(s - 1));
    let qs_minus = (s >= 2).then(|| light_v(s - 2));
    // x_s = pt, generated from the light side.
    pdfs.p_light[s] = match (qs, qs_minus) {
        (Some(q), qm) => q.pdf(scene, qm, pt),
        (None, _) => pt.pdf_light_origin(scene),
    };
    if let Some(pm) = pt_minus {
        pdfs.p_light[s + 1] = match qs {
            Some(q) => pt.pdf(scene, Some(q), pm),
            None => pt.pdf_light(scene, pm),
        };
    }
    if let Some(q) = qs {
        pdfs.p_eye[s - 1] = pt.pdf(scene, pt_minus, q);
        if let Some(qm) = qs_minus {
            pdfs.p_eye[s - 2] = q.pdf(scene, Some(pt), qm);
        }
        pdfs.delta[s - 1] = false;
    }
    pdfs.delta[s] = false;
    pdfs
}

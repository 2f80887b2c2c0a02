//! A path as the image of primary samples under one BDPT technique, and back: mmlt's map
//! T_s (Hachisuka et al. 2014: paths of depth k = n - 2 from fixed-length walks, the
//! strategy s a coordinate of the connection stream) and its inverse T_s^{-1} built from
//! the inverse of every sampling routine the walks use (`crate::sampling`, the camera, the
//! lights, the BSDFs; Bitterli et al. 2017, Otsu et al. 2017 section 4). This is what lets
//! one chain hold a path-space state and take a Kelemen step from it.
//!
//! The layout is exactly what [`evaluate`] reads for `Target::Mmlt { depth }`:
//!
//! | stream | numbers |
//! |---|---|
//! | camera | raster (2); with t >= 2: lens (2), then (uc, u, u) at z_1 .. z_{t-2} |
//! | connection | strategy (1); t = 1: lens (2); s = 1, t >= 2: light choice (1), point (2) |
//! | light (s >= 1) | light choice (1), point (2), direction (2), then (uc, u, u) at y_1 .. y_{s-2} |
//!
//! Numbers a technique reads but ignores (the raster for t = 1; the whole light stream for
//! s = 1, t >= 2, whose y_0 the connection resamples; the direction for s = 1; a pinhole's
//! lens; a point light's position; u at a delta vertex) and the discrete choices (light,
//! lobe, strategy: an interval each) are drawn uniformly, so the preimage of x is sampled
//! with density 1 / (product of the intervals' widths) in those coordinates; the chain's
//! acceptance ratio accounts for it through mmlt's target (see `pss.rs`).

use super::local::ChainRng;
use super::state::{VeachPath, join_subpaths};
use crate::bdpt::BdptScratch;
use crate::metropolis::RasterWindow;
use crate::path::contribution::path_pdfs;
use crate::path::mis::PathPdfs;
use crate::path::{Counters, Vertex, direction};
use crate::pssmlt::eval::{Contributions, Target, evaluate, strategy_preimage};
use crate::sampler::{Explicit, Stream};
use crate::scene::Scene;
use glam::Vec2;

fn uniform2(rng: &mut ChainRng) -> Vec2 {
    let x = rng.uniform();
    Vec2::new(x, rng.uniform())
}

fn push2(u: &mut Explicit, stream: Stream, v: Vec2) {
    u.push(stream, v.x);
    u.push(stream, v.y);
}

/// The light choice and point numbers of emitter `v` ([`crate::light::LightSet::sample`]'s
/// inverse); false when `v` is no light endpoint.
fn push_light(
    scene: &Scene,
    u: &mut Explicit,
    stream: Stream,
    v: &Vertex,
    rng: &mut ChainRng,
) -> bool {
    let Some(lp) = v.as_light_point(0.0) else {
        return false;
    };
    let (choice, point) = scene.lights.sample_inverse(lp.light, &lp.at);
    if !(choice.width() > 0.0) {
        return false;
    }
    u.push(stream, choice.at(rng.uniform()));
    push2(u, stream, point.unwrap_or_else(|| uniform2(rng)));
    true
}

/// The numbers (uc, u) with which vertex `v`'s BSDF samples the direction towards `next`,
/// arriving from `prev`; false when it never does.
fn push_bsdf(
    u: &mut Explicit,
    stream: Stream,
    prev: &Vertex,
    v: &Vertex,
    next: &Vertex,
    rng: &mut ChainRng,
) -> bool {
    let Some(bsdf) = v.bsdf else {
        return false;
    };
    let Some(p) = bsdf.sample_inverse(direction(v, prev), direction(v, next)) else {
        return false;
    };
    if !(p.uc.width() > 0.0) {
        return false;
    }
    u.push(stream, p.uc.at(rng.uniform()));
    push2(u, stream, p.u.unwrap_or_else(|| uniform2(rng)));
    true
}

/// The power-heuristic weight w_s(x) of each strategy s of path `x` (fixed-length walks, as
/// mmlt's), into `out`: the densities from the vertices ([`path_pdfs`]) with the path's own
/// delta flags, so that no strategy connects at a specular vertex (`connect` cannot, and
/// mmlt's own weights, from the walks' flags, exclude it). `pdfs` keeps the densities.
pub fn strategy_weights(scene: &Scene, x: &VeachPath, pdfs: &mut PathPdfs, out: &mut Vec<f32>) {
    pdfs.rr = None;
    path_pdfs(scene, &x.x, pdfs);
    for (d, &xd) in pdfs.delta.iter_mut().zip(&x.delta) {
        *d = xd;
    }
    pdfs.weights(out);
}

/// u = T_s^{-1}(x): the primary sample with which mmlt's technique s (s light vertices,
/// t = n - s >= 1 camera vertices) generates path `x` (light to camera), written into `u`
/// (cleared first), ignored and discrete numbers drawn from `rng` (see the module
/// comment). False when technique s cannot generate x (a sampler that never returns one
/// of its directions; the caller knows whether the connection itself is possible, from
/// the path's MIS weights).
pub fn invert(
    scene: &Scene,
    window: &RasterWindow,
    x: &VeachPath,
    s: usize,
    u: &mut Explicit,
    rng: &mut ChainRng,
) -> bool {
    let v = &x.x;
    let n = v.len();
    if n < 2 || s >= n {
        return false;
    }
    let t = n - s;
    u.clear();
    let lens = |rng: &mut ChainRng| {
        scene
            .camera
            .lens_sample_of(v[n - 1].p)
            .unwrap_or_else(|| uniform2(rng))
    };
    // Camera stream: z_j = x_{n-1-j}.
    if t >= 2 {
        push2(u, Stream::Camera, window.unit(x.raster));
        let l = lens(rng);
        push2(u, Stream::Camera, l);
        for j in 1..=t - 2 {
            let i = n - 1 - j;
            if !push_bsdf(u, Stream::Camera, &v[i + 1], &v[i], &v[i - 1], rng) {
                return false;
            }
        }
    } else {
        push2(u, Stream::Camera, uniform2(rng));
    }
    // Connection stream.
    u.push(
        Stream::Connection,
        strategy_preimage(s, n).at(rng.uniform()),
    );
    if t == 1 {
        let l = lens(rng);
        push2(u, Stream::Connection, l);
    } else if s == 1 && !push_light(scene, u, Stream::Connection, &v[0], rng) {
        return false;
    }
    // Light stream: y_i = x_i.
    if s == 1 && t >= 2 {
        for _ in 0..5 {
            u.push(Stream::Light, rng.uniform());
        }
    } else if s >= 1 {
        if !push_light(scene, u, Stream::Light, &v[0], rng) {
            return false;
        }
        if s == 1 {
            push2(u, Stream::Light, uniform2(rng));
        } else {
            let Some(d) = v[0]
                .as_light_point(0.0)
                .and_then(|lp| scene.lights.sample_le_inverse(&lp, v[1].p))
            else {
                return false;
            };
            push2(u, Stream::Light, d);
            for i in 1..=s - 2 {
                if !push_bsdf(u, Stream::Light, &v[i - 1], &v[i], &v[i + 1], rng) {
                    return false;
                }
            }
        }
    }
    true
}

/// x = T(u): mmlt's evaluation of `u` at `depth` bounces ([`evaluate`] with
/// `Target::Mmlt`: its target value n_k w_s C*_s in `out.f`, the strategy in
/// `out.strategy`) and the full path it made, light to camera, in `path`. `None` when it
/// made none (a lost walk, a blocked connection, a zero contribution).
#[allow(clippy::too_many_arguments)]
pub fn generate(
    scene: &Scene,
    window: &RasterWindow,
    depth: u32,
    u: &mut Explicit,
    scratch: &mut BdptScratch,
    c: &mut Counters,
    out: &mut Contributions,
    path: &mut Vec<Vertex>,
) -> Option<usize> {
    u.rewind();
    evaluate(scene, Target::Mmlt { depth }, window, u, scratch, c, out);
    if !(out.f > 0.0) {
        return None;
    }
    let s = out.strategy as usize;
    let t = depth as usize + 2 - s;
    join_subpaths(&scratch.light, &scratch.cam, s, t, out.sampled, path)?;
    Some(s)
}

//! Evaluating a primary-sample state: the unchanged BDPT code reads its numbers from the
//! chain's sampler (pbrt-v4's view: the MLT sampler is just another source of random
//! numbers) and returns every contribution as a splat, with the scalar target f.

use crate::bdpt::{self, BdptScratch, Strategies};
use crate::color::Rgb;
use crate::film::Splat;
use crate::metropolis::RasterWindow;
use crate::path::Counters;
use crate::path::connect;
use crate::path::walk::{camera_subpath, light_subpath};
use crate::sampler::{Sampler, Stream};
use crate::scene::Scene;
use glam::Vec2;

/// What one state contributes: splats (raster, value) and the target function f(x) =
/// luminance of their sum.
#[derive(Default, Clone)]
pub struct Contributions {
    pub records: Vec<Splat>,
    pub f: f32,
    /// The state's camera raster coordinate (for the visit-density debug image).
    pub raster: Vec2,
    /// mmlt: the strategy s the state chose (0 for pssmlt).
    pub strategy: u16,
    /// mmlt: the endpoint its connection sampled afresh (s = 1: the light vertex; t = 1:
    /// the lens vertex), which the full path needs besides the subpaths
    /// (the path-space chain joins them with `join_subpaths`).
    pub sampled: Option<crate::path::Vertex>,
}

impl Contributions {
    /// f = luminance of the records' sum; a state whose f is not finite (finite records
    /// whose sum overflows) is discarded like any non-finite sample, and counted in
    /// `c.nonfinite`.
    fn finish(&mut self, c: &mut Counters) {
        let mut sum = Rgb::ZERO;
        for r in &self.records {
            sum += r.value;
        }
        let f = sum.luminance();
        if !f.is_finite() {
            c.nonfinite += 1;
        }
        // Below the smallest normal f32, 1 / f (the splat weight) would overflow.
        self.f = if f.is_finite() && f >= f32::MIN_POSITIVE {
            f
        } else {
            0.0
        };
        if self.f == 0.0 {
            self.records.clear();
        }
    }
}

/// Which estimator a chain's state feeds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// Kelemen et al. 2002: the full BDPT estimate with MIS (all strategies).
    Pssmlt { max_depth: u32 },
    /// Hachisuka et al. 2014: path depth fixed per chain, the strategy chosen by one
    /// coordinate; the value is n_k w_st C*_st with n_k = depth + 2 strategies.
    Mmlt { depth: u32 },
}

impl Target {
    /// The path depth the target stands for (pssmlt's: its maximum).
    pub fn depth(self) -> u32 {
        match self {
            Target::Pssmlt { max_depth } => max_depth,
            Target::Mmlt { depth } => depth,
        }
    }
}

/// n_k = depth + 2: the strategies (s, t), t >= 1, of an mmlt target of `depth` bounces.
pub fn strategies_at(depth: u32) -> usize {
    depth as usize + 2
}

/// mmlt's choice of strategy s among `n_k` from the connection stream's first number u
/// (s = floor(u n_k), as [`evaluate`] reads it).
pub fn strategy_of(u: f32, n_k: usize) -> usize {
    ((u * n_k as f32) as usize).min(n_k - 1)
}

/// The inverse of [`strategy_of`]: the numbers that choose strategy `s`, exactly as f32
/// evaluates the forward map (each edge k / n_k moved to the first float that picks k), so
/// the intervals of the n_k strategies tile [0, 1) with widths 1 / n_k to rounding.
pub fn strategy_preimage(s: usize, n_k: usize) -> crate::sampling::Interval {
    let edge = |k: usize| -> f32 {
        if k == 0 {
            return 0.0;
        }
        if k >= n_k {
            return 1.0;
        }
        let (down, up) = (
            |u: f32| f32::from_bits(u.to_bits() - 1),
            |u: f32| f32::from_bits(u.to_bits() + 1),
        );
        let mut u = k as f32 / n_k as f32;
        while u > 0.0 && strategy_of(down(u), n_k) >= k {
            u = down(u);
        }
        while strategy_of(u, n_k) < k {
            u = up(u);
        }
        u
    };
    crate::sampling::Interval::new(edge(s), edge(s + 1))
}

/// Evaluate the state of `smp` into `out`.
#[allow(clippy::too_many_arguments)]
pub fn evaluate<S: Sampler>(
    scene: &Scene,
    target: Target,
    window: &RasterWindow,
    smp: &mut S,
    scratch: &mut BdptScratch,
    c: &mut Counters,
    out: &mut Contributions,
) {
    out.records.clear();
    out.sampled = None;
    smp.start_stream(Stream::Camera);
    let raster = window.raster(smp.next_2d());
    out.raster = raster;
    match target {
        Target::Pssmlt { max_depth } => {
            let l = bdpt::sample(
                scene,
                raster,
                smp,
                max_depth,
                Strategies::All,
                window.margin,
                scratch,
                c,
                &mut out.records,
                false,
            );
            // Light tracing (t = 1) splats do not depend on the raster sample; the camera-side
            // strategies do, and the window's extra area is theirs alone.
            if !l.is_black() {
                out.records.push(Splat {
                    layer: 0,
                    raster: Some(raster),
                    pixel: 0,
                    value: l * window.area_ratio,
                });
            }
        }
        Target::Mmlt { depth } => {
            multiplexed(scene, depth, raster, window, smp, scratch, c, out);
        }
    }
    out.finish(c);
}

/// Hachisuka 2014's state at `depth`: one strategy (s, t) of the n_k = depth + 2, chosen by
/// the connection stream's first number, its value n_k w_st C*_st splatted.
#[allow(clippy::too_many_arguments)]
fn multiplexed<S: Sampler>(
    scene: &Scene,
    depth: u32,
    raster: Vec2,
    window: &RasterWindow,
    smp: &mut S,
    scratch: &mut BdptScratch,
    c: &mut Counters,
    out: &mut Contributions,
) {
    let n_k = strategies_at(depth);
    smp.start_stream(Stream::Connection);
    let s = strategy_of(smp.next_1d(), n_k);
    out.strategy = s as u16;
    let t = n_k - s;
    scratch.cam.clear();
    scratch.light.clear();
    if t >= 2 {
        camera_subpath(
            scene,
            raster,
            smp,
            (t - 2) as u32,
            None,
            &mut scratch.cam,
            c,
        );
        if scratch.cam.len() != t {
            return;
        }
    }
    if s >= 1 {
        light_subpath(scene, smp, (s - 1) as u32, None, &mut scratch.light, c);
        if scratch.light.len() != s {
            return;
        }
    }
    smp.start_stream(Stream::Connection);
    // Fixed-length walks: no Russian roulette in the densities.
    scratch.pdfs.rr = None;
    if let Some(conn) = connect(
        scene,
        &scratch.light,
        &scratch.cam,
        s,
        t,
        smp,
        window.margin,
        true,
        &mut scratch.pdfs,
        c,
    ) {
        let v = conn.l * (conn.weight * n_k as f32);
        out.sampled = conn.sampled;
        if v.is_valid() {
            let (r, v) = match conn.raster {
                Some(r) => (r, v),
                None => (raster, v * window.area_ratio),
            };
            out.records.push(Splat {
                layer: 0,
                raster: Some(r),
                pixel: 0,
                value: v,
            });
        } else {
            c.nonfinite += 1;
        }
    }
}

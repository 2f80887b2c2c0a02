//! Bidirectional path tracing (Veach thesis chapter 10; pbrt-v3 section 16.3): one camera
//! and one light subpath per pixel sample, every strategy (s, t) with t >= 1 combined by the
//! power heuristic. t = 1 strategies (light tracing) are splatted through the camera's
//! importance; t = 0 (a light path hitting the lens) is impossible for a pinhole and left
//! out for a thin lens too, from the estimates and from the MIS denominators.

use crate::color::Rgb;
use crate::driver::snapshot::SnapshotPlan;
use crate::driver::{Progress, Rendered, Run, passes};
use crate::film::Splat;
use crate::filter::Filter;
use crate::path::Counters;
use crate::path::mis::{PathPdfs, RR_START, vertices_for_depth};
use crate::path::walk::{camera_subpath, light_subpath};
use crate::path::{Vertex, connect};
use crate::sampler::{Sampler, Stream};
use crate::scene::Scene;
use glam::Vec2;
use serde::Serialize;

/// The deepest paths `bdpt` (and `pssmlt`, which runs it) accepts, in bounces: the
/// per-thread scratch holds two subpaths and the flat density arrays of max depth + 2
/// vertices, sized once.
pub const MAX_DEPTH_BDPT: u32 = 1000;

/// bdpt's own knobs.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
pub struct BdptSettings {
    /// Render this (s, t) strategy alone, without MIS weights (debugging).
    pub strategy: Option<(u32, u32)>,
    /// First walk index at which Russian roulette may end a subpath (survival: the vertex's
    /// albedo bound; Mitsuba's rrDepth); `None`: walks run to the maximum depth, as pbrt's
    /// BDPT walks do (less noise per sample, several times the cost per sample where paths
    /// are long: `docs/modes.md`).
    pub rr_depth: Option<u32>,
    /// Also keep the MIS-weighted image of every (s, t) (layers, see [`layer_of`]).
    #[serde(skip)]
    pub strategy_images: bool,
}

impl Default for BdptSettings {
    fn default() -> Self {
        Self {
            strategy: None,
            rr_depth: Some(RR_START as u32),
            strategy_images: false,
        }
    }
}

/// Render with `--mode bdpt`: one camera and one light subpath per pixel sample
/// ([`sample`]), light-tracing strategies splatted.
pub fn render(
    scene: &Scene,
    run: &Run,
    settings: &BdptSettings,
    progress: Progress,
    plan: &mut SnapshotPlan,
) -> Rendered {
    let max_depth = run.max_depth;
    let strategies = match settings.strategy {
        Some((s, t)) => Strategies::Only(s as usize, t as usize),
        None => Strategies::All,
    };
    let margin = Filter::new(run.filter).radius;
    let layers = settings.strategy_images;
    let n_layers = if layers {
        layer_count(max_depth as usize)
    } else {
        0
    };
    passes::render(
        scene,
        run,
        n_layers,
        progress,
        plan,
        || BdptScratch::new(max_depth).with_rr(settings.rr_depth.map(|d| d as usize)),
        |scene, raster, s, scratch, c, splats| {
            sample(
                scene, raster, s, max_depth, strategies, margin, scratch, c, splats, layers,
            )
        },
    )
}

/// Per-thread buffers reused across samples (no allocation per sample).
pub struct BdptScratch {
    pub cam: Vec<Vertex>,
    pub light: Vec<Vertex>,
    pub pdfs: PathPdfs,
    /// Russian roulette of [`sample`]'s walks from this walk index (`None`: off).
    pub rr: Option<usize>,
}

impl BdptScratch {
    /// Buffers for paths of up to `max_depth` bounces (`max_depth + 2` vertices).
    pub fn new(max_depth: u32) -> Self {
        let n = vertices_for_depth(max_depth);
        Self {
            cam: Vec::with_capacity(n),
            light: Vec::with_capacity(n),
            pdfs: PathPdfs::with_capacity(n),
            rr: Some(RR_START),
        }
    }

    /// The same buffers with [`sample`]'s Russian roulette starting at `rr` (`None`: off).
    pub fn with_rr(mut self, rr: Option<usize>) -> Self {
        self.rr = rr;
        self
    }
}

/// Which strategies to evaluate and how to weight them.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Strategies {
    /// All strategies, MIS-weighted.
    All,
    /// Only (s, t), unweighted (`--strategy S,T`).
    Only(usize, usize),
}

/// Film layer of strategy (s, t) for `--strategy-images`: strategies are numbered by path
/// depth d = s + t - 2 and then by s, from layer 1.
pub fn layer_of(s: usize, t: usize) -> u32 {
    let d = s + t - 2;
    // Depth d has strategies s = 0 ..= d + 1 (t = d + 2 - s >= 1): d + 2 of them.
    let before: usize = (0..d).map(|k| k + 2).sum();
    (1 + before + s) as u32
}

/// Number of layers for all strategies up to `max_depth` bounces.
pub fn layer_count(max_depth: usize) -> usize {
    layer_of(0, max_depth + 3) as usize - 1
}

/// The strategy (s, t) of a layer (inverse of [`layer_of`]).
pub fn strategy_of(layer: u32) -> (usize, usize) {
    let mut i = layer as usize - 1;
    let mut d = 0;
    while i >= d + 2 {
        i -= d + 2;
        d += 1;
    }
    (i, d + 2 - i)
}

/// One BDPT sample through raster point `raster`: returns the camera-side estimate and pushes
/// light-tracing contributions onto `splats` (layer 0); with `layers`, every weighted (s, t)
/// contribution is also recorded in its own layer (for `--strategy-images`).
#[allow(clippy::too_many_arguments)]
pub fn sample<S: Sampler>(
    scene: &Scene,
    raster: Vec2,
    smp: &mut S,
    max_depth: u32,
    strategies: Strategies,
    margin: f32,
    scratch: &mut BdptScratch,
    c: &mut Counters,
    splats: &mut Vec<Splat>,
    layers: bool,
) -> Rgb {
    let max_depth = match strategies {
        Strategies::Only(s, t) => max_depth.min((s + t).saturating_sub(2) as u32),
        Strategies::All => max_depth,
    };
    // Russian roulette keeps deep walks affordable (O(n^2) connections); a single-strategy
    // render (`--strategy`) runs walks of exactly its length instead.
    let rr = match strategies {
        Strategies::All => scratch.rr,
        Strategies::Only(..) => None,
    };
    scratch.pdfs.rr = rr;
    camera_subpath(scene, raster, smp, max_depth, rr, &mut scratch.cam, c);
    light_subpath(scene, smp, max_depth, rr, &mut scratch.light, c);
    smp.start_stream(Stream::Connection);
    let mut l = Rgb::ZERO;
    let (nc, nl) = (scratch.cam.len(), scratch.light.len());
    for t in 1..=nc {
        for s in 0..=nl {
            let depth = (s + t) as i64 - 2;
            if depth < 0 || depth > max_depth as i64 || (s == 0 && t == 1) {
                continue;
            }
            let mis = match strategies {
                Strategies::All => true,
                Strategies::Only(ss, tt) => {
                    if (s, t) != (ss, tt) {
                        continue;
                    }
                    false
                }
            };
            let Some(conn) = connect(
                scene,
                &scratch.light,
                &scratch.cam,
                s,
                t,
                smp,
                margin,
                mis,
                &mut scratch.pdfs,
                c,
            ) else {
                continue;
            };
            let v = conn.l * conn.weight;
            if !v.is_valid() {
                c.nonfinite += 1;
                continue;
            }
            if layers {
                let layer = layer_of(s, t);
                splats.push(Splat {
                    layer,
                    raster: conn.raster,
                    pixel: 0,
                    value: v,
                });
            }
            match conn.raster {
                Some(r) => splats.push(Splat {
                    layer: 0,
                    raster: Some(r),
                    pixel: 0,
                    value: v,
                }),
                None => l += v,
            }
        }
    }
    l
}

//! The bootstrap of the path-space chains (Veach thesis 11.3.1): independent BDPT samples
//! estimate b = integral of f (f = luminance of the path contribution) and give the start
//! paths: a sample chosen in proportion to its total luminance, then one of its (s, t)
//! paths in proportion to its MIS-weighted contribution w_{s,t} C*_{s,t}, which together
//! distribute the start path in proportion to f as the bootstrap grows.

use super::state::{VeachPath, join_subpaths, normalized};
use crate::bdpt::BdptScratch;
use crate::color::Rgb;
use crate::distribution::Distribution1D;
use crate::metropolis::RasterWindow;
use crate::metropolis::sample_all_with;
use crate::path::Counters;
use crate::path::mis::PathPdfs;
use crate::path::mis::RR_START;
use crate::path::walk::{camera_subpath, light_subpath};
use crate::path::{Vertex, connect};
use crate::sampler::{Independent, Sampler, Stream, hash_u64, to_unit_f32};
use crate::scene::Scene;

/// What the bootstrap samples: paths of `min_depth..=max_depth` bounces.
#[derive(Clone, Copy, Debug)]
pub struct BootstrapSpec {
    pub seed: u64,
    pub window: RasterWindow,
    pub min_depth: u32,
    pub max_depth: u32,
}

/// The random-number task of the bootstrap's samples; the samples interleaved through the
/// run ([`super::normaliser`]) use [`INTERLEAVED_TASK`], so the two sets are independent.
const BOOTSTRAP_TASK: u64 = 0x5EED_B007;
pub const INTERLEAVED_TASK: u64 = 0xB1_1D6E;

/// One of a BDPT sample's light-carrying paths drawn in proportion to its weighted
/// luminance (weighted reservoir sampling, one hashed uniform per path, so the sample's own
/// random numbers are untouched): what the bridge's numerator evaluates its weight on
/// ([`super::normaliser`]).
#[derive(Default)]
pub struct Pick {
    total: f64,
    /// The path drawn (its vertices light to camera) when `found`; its caches are filled
    /// only by [`PickScratch::weight`].
    pub path: VeachPath,
    pub found: bool,
}

/// Run BDPT sample `index` of random-number task `task` (Russian roulette on, as in
/// `bdpt`) and push its strategies' weighted luminances (camera-side ones over the raster
/// window) to `out` (cleared first); with `pick`, draw one of them ([`Pick`]); with
/// `build = Some(j)` write the full path of candidate j (light to camera) into `path` and
/// return its contribution.
#[allow(clippy::too_many_arguments)]
pub fn bdpt_sample(
    scene: &Scene,
    spec: &BootstrapSpec,
    (task, index): (u64, u64),
    scratch: &mut BdptScratch,
    c: &mut Counters,
    out: &mut Vec<f32>,
    mut pick: Option<&mut Pick>,
    build: Option<usize>,
    path: &mut Vec<Vertex>,
) -> Option<Rgb> {
    out.clear();
    if let Some(p) = pick.as_deref_mut() {
        (p.total, p.found) = (0.0, false);
    }
    let mut smp = Independent::new(spec.seed, task, index);
    smp.start_stream(Stream::Camera);
    let raster = spec.window.raster(smp.next_2d());
    scratch.pdfs.rr = Some(RR_START);
    camera_subpath(
        scene,
        raster,
        &mut smp,
        spec.max_depth,
        Some(RR_START),
        &mut scratch.cam,
        c,
    );
    light_subpath(
        scene,
        &mut smp,
        spec.max_depth,
        Some(RR_START),
        &mut scratch.light,
        c,
    );
    smp.start_stream(Stream::Connection);
    let (nc, nl) = (scratch.cam.len(), scratch.light.len());
    let mut built = None;
    for t in 1..=nc {
        for s in 0..=nl {
            let depth = (s + t) as i64 - 2;
            if depth < spec.min_depth as i64 || depth > spec.max_depth as i64 || (s == 0 && t == 1)
            {
                continue;
            }
            let margin = spec.window.margin;
            let Some(conn) = connect(
                scene,
                &scratch.light,
                &scratch.cam,
                s,
                t,
                &mut smp,
                margin,
                true,
                &mut scratch.pdfs,
                c,
            ) else {
                continue;
            };
            // Camera-side strategies sampled the raster over the window, not the image.
            let ratio = if conn.raster.is_none() {
                spec.window.area_ratio
            } else {
                1.0
            };
            let v = conn.l * conn.weight * ratio;
            let lum = v.luminance();
            if !v.is_valid() || !(lum > 0.0) {
                continue;
            }
            if let Some(p) = pick.as_deref_mut() {
                p.total += lum as f64;
                let u = to_unit_f32(hash_u64(&[spec.seed, task, index, out.len() as u64]));
                if (u as f64) * p.total < lum as f64 {
                    let (l, cam) = (&scratch.light, &scratch.cam);
                    p.found = join_subpaths(l, cam, s, t, conn.sampled, &mut p.path.x).is_some();
                }
            }
            if build == Some(out.len()) {
                join_subpaths(&scratch.light, &scratch.cam, s, t, conn.sampled, path)?;
                built = Some(v);
            }
            out.push(lum);
        }
    }
    built
}

/// The bootstrap: per sample its total luminance, b and its standard error, and per
/// sample the weight C of the path it drew ([`Pick`], [`super::normaliser::pick_weight`];
/// 0 when it carried no light or drew none), for the bridge estimate of b.
pub struct PathBootstrap {
    pub spec: BootstrapSpec,
    pub f: Vec<f32>,
    pub b: f64,
    pub b_se: f64,
    pub c_pick: Vec<f32>,
    distribution: Option<Distribution1D>,
}

impl PathBootstrap {
    /// `n` samples; with `pick`, each draws a path and records its C (the bridge's needs).
    pub fn run(scene: &Scene, spec: BootstrapSpec, n: usize, pick: bool, c: &mut Counters) -> Self {
        let (f, b, b_se, c_pick) = sample_all_with(
            n,
            c,
            || (PickScratch::new(spec.max_depth), Vec::new(), Vec::new()),
            |i, (ps, cands, path), c| {
                let task = (BOOTSTRAP_TASK, i as u64);
                let (sc, p) = (&mut ps.scratch, pick.then_some(&mut ps.pick));
                bdpt_sample(scene, &spec, task, sc, c, cands, p, None, path);
                // A sum that overflows is discarded and counted, as in pssmlt.
                let f = cands.iter().sum::<f32>();
                if !f.is_finite() {
                    c.nonfinite += 1;
                    return (0.0, 0.0);
                }
                (
                    f,
                    if pick {
                        ps.weight(scene, &spec) as f32
                    } else {
                        0.0
                    },
                )
            },
        );
        let distribution = Distribution1D::new(&f);
        Self {
            spec,
            f,
            b,
            b_se,
            c_pick,
            distribution,
        }
    }

    /// A start path: a sample chosen by `u1` in proportion to its luminance, one of its
    /// paths by `u2` in proportion to its own; the path and its contribution's colour.
    pub fn start_path(
        &self,
        scene: &Scene,
        u1: f32,
        u2: f32,
        scratch: &mut BdptScratch,
        c: &mut Counters,
        path: &mut Vec<Vertex>,
    ) -> Option<Rgb> {
        let (i, _, _) = self.distribution.as_ref()?.sample(u1);
        let mut cands = Vec::new();
        let task = (BOOTSTRAP_TASK, i as u64);
        bdpt_sample(
            scene, &self.spec, task, scratch, c, &mut cands, None, None, path,
        );
        let total: f64 = cands.iter().map(|&l| l as f64).sum();
        let mut acc = 0.0f64;
        let mut j = cands.len().checked_sub(1)?;
        for (k, lum) in cands.iter().enumerate() {
            acc += *lum as f64;
            if u2 as f64 * total < acc {
                j = k;
                break;
            }
        }
        bdpt_sample(
            scene,
            &self.spec,
            task,
            scratch,
            c,
            &mut cands,
            None,
            Some(j),
            path,
        )
    }

    /// A chain's start state from the start path that `u` chooses ([`PathBootstrap::start_path`]):
    /// the path in `out` with its cached factors ([`VeachPath::update`], raster margin
    /// `margin`) and the colour of its f from the path's own factors in f64 (the BDPT
    /// estimate's f32 can overflow where f's factors do not). False when the path is lost
    /// (no start path, a degenerate vertex, a black or non-finite f); `out` is then garbage.
    #[allow(clippy::too_many_arguments)]
    pub fn start_state(
        &self,
        scene: &Scene,
        u: [f32; 2],
        margin: f32,
        scratch: &mut BdptScratch,
        c: &mut Counters,
        pdfs: &mut PathPdfs,
        out: &mut VeachPath,
    ) -> bool {
        if self
            .start_path(scene, u[0], u[1], scratch, c, &mut out.x)
            .is_none()
            || !out.update(scene, margin, pdfs)
        {
            return false;
        }
        let n = out.len();
        match normalized(out.kept_chroma([0..n, n..n])) {
            Some(color) => {
                out.color = color;
                true
            }
            None => false,
        }
    }
}

/// A sampler's scratch for BDPT samples with a drawn path and its bridge weight.
pub struct PickScratch {
    pub scratch: BdptScratch,
    pub pick: Pick,
    pdfs: PathPdfs,
}

impl PickScratch {
    pub fn new(max_depth: u32) -> Self {
        Self {
            scratch: BdptScratch::new(max_depth),
            pick: Pick::default(),
            pdfs: PathPdfs::default(),
        }
    }

    /// C of the path the last sample drew ([`super::normaliser::pick_weight`]): 0 when the
    /// sample carried no light, infinite when its path cannot be a chain state.
    pub fn weight(&mut self, scene: &Scene, spec: &BootstrapSpec) -> f64 {
        if self.pick.total == 0.0 {
            return 0.0;
        }
        if !self.pick.found {
            // The path drawn could not be joined: not a chain state, weight 0.
            return f64::INFINITY;
        }
        let margin = spec.window.margin;
        super::normaliser::pick_weight(scene, margin, &mut self.pick.path, &mut self.pdfs)
    }
}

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
use crate::metropolis::sample_all;
use crate::path::Counters;
use crate::path::mis::PathPdfs;
use crate::path::mis::RR_START;
use crate::path::walk::{camera_subpath, light_subpath};
use crate::path::{Vertex, connect};
use crate::sampler::{Independent, Sampler, Stream};
use crate::scene::Scene;

/// What the bootstrap samples: paths of `min_depth..=max_depth` bounces.
#[derive(Clone, Copy, Debug)]
pub struct BootstrapSpec {
    pub seed: u64,
    pub window: RasterWindow,
    pub min_depth: u32,
    pub max_depth: u32,
}

/// Run BDPT sample `index` (Russian roulette on, as in `bdpt`), push its strategies'
/// weighted luminances (camera-side ones over the raster window) to `out`, and with `build = Some(j)` write the full path of candidate j
/// (light to camera) into `path` and return its contribution.
#[allow(clippy::too_many_arguments)]
fn bdpt_sample(
    scene: &Scene,
    spec: &BootstrapSpec,
    index: u64,
    scratch: &mut BdptScratch,
    c: &mut Counters,
    out: &mut Vec<f32>,
    build: Option<usize>,
    path: &mut Vec<Vertex>,
) -> Option<Rgb> {
    out.clear();
    let mut smp = Independent::new(spec.seed, 0x5EED_B007, index);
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
            let mut v = conn.l * conn.weight;
            if conn.raster.is_none() {
                // Camera-side strategies sampled the raster over the window, not the image.
                v *= spec.window.area_ratio;
            }
            let lum = v.luminance();
            if !v.is_valid() || !(lum > 0.0) {
                continue;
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

/// The bootstrap: per sample its total luminance, b and its standard error.
pub struct PathBootstrap {
    spec: BootstrapSpec,
    pub f: Vec<f32>,
    pub b: f64,
    pub b_se: f64,
    distribution: Option<Distribution1D>,
}

impl PathBootstrap {
    pub fn run(scene: &Scene, spec: BootstrapSpec, n: usize, c: &mut Counters) -> Self {
        let (f, b, b_se) = sample_all(
            n,
            c,
            || (BdptScratch::new(spec.max_depth), Vec::new(), Vec::new()),
            |i, (scratch, cands, path), c| {
                bdpt_sample(scene, &spec, i as u64, scratch, c, cands, None, path);
                // A sum that overflows is discarded and counted, as in pssmlt.
                let f = cands.iter().sum::<f32>();
                if f.is_finite() {
                    f
                } else {
                    c.nonfinite += 1;
                    0.0
                }
            },
        );
        let distribution = Distribution1D::new(&f);
        Self {
            spec,
            f,
            b,
            b_se,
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
        bdpt_sample(
            scene, &self.spec, i as u64, scratch, c, &mut cands, None, path,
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
            i as u64,
            scratch,
            c,
            &mut cands,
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

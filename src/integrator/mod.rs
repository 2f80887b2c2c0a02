//! Render drivers: the pass/tile loop shared by the sampling integrators.
//!
//! Work is split into passes of one sample per pixel; a pass runs its tiles in parallel and
//! their results are merged in tile order, so the image depends on the seed and the sample
//! count only, never on the thread count. `--time` and Ctrl-C stop between passes (a pass
//! interrupted by Ctrl-C is discarded), so every pixel has the same number of samples.

pub mod bdpt;
pub mod pt;
pub mod snapshot;

use crate::color::Rgb;
use crate::film::{Film, Tile, tiles};
use crate::filter::Filter;
use crate::sampler::{Independent, Sampler, Stream};
use crate::scene::Scene;
use crate::settings::{Mode, RenderSettings};
use bdpt::{BdptScratch, Strategies};
use glam::Vec2;
use rayon::prelude::*;
use serde::Serialize;
use snapshot::{Snapshot, SnapshotPlan, State};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

/// Set by the Ctrl-C handler; renders stop at the next opportunity and keep what they have.
pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);

pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}

const TILE_SIZE: u32 = 16;

/// Event counters kept per tile and summed in tile order.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct Counters {
    /// Closest-hit rays.
    pub rays: u64,
    /// Occlusion (shadow) rays.
    pub shadow_rays: u64,
    /// Camera samples taken.
    pub samples: u64,
    /// Samples discarded because their estimate was NaN, infinite or negative.
    pub nonfinite: u64,
}

impl Counters {
    pub fn add(&mut self, o: &Counters) {
        self.rays += o.rays;
        self.shadow_rays += o.shadow_rays;
        self.samples += o.samples;
        self.nonfinite += o.nonfinite;
    }
}

/// What a finished (or interrupted) render returns.
pub struct RenderOutput {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Rgb>,
    /// Extra images (bdpt `--strategy-images`: one per (s, t), see [`bdpt::layer_of`]).
    pub layers: Vec<Vec<Rgb>>,
    /// MLT modes: the chain statistics.
    pub mlt: Option<crate::mlt::MltStats>,
    /// MLT `--debug-images`.
    pub mlt_debug: Option<crate::mlt::DebugImages>,
    pub counters: Counters,
    /// Samples per pixel actually taken.
    pub spp_done: u32,
    /// Seconds from the start of rendering (scene already loaded).
    pub render_seconds: f64,
    pub interrupted: bool,
    /// `--snapshots`: the image at each budget (empty without).
    pub snapshots: Vec<Snapshot>,
}

/// Render `scene` with `settings` on the current rayon pool; `progress(done, total)` is called
/// after each pass (or MLT round). Fails only when an MLT bootstrap finds no light.
pub fn render(
    scene: &Scene,
    settings: &RenderSettings,
    progress: &(dyn Fn(u32, u32) + Sync),
) -> Result<RenderOutput, String> {
    render_with_snapshots(scene, settings, progress, &[])
}

/// [`render`], also keeping the image as it stood at the first pass (pt, bdpt) or round (MLT
/// modes) boundary after each of `budgets` (seconds from the start of rendering) in
/// [`RenderOutput::snapshots`]; a budget the render did not reach gets the final image.
pub fn render_with_snapshots(
    scene: &Scene,
    settings: &RenderSettings,
    progress: &(dyn Fn(u32, u32) + Sync),
    budgets: &[f64],
) -> Result<RenderOutput, String> {
    let mut plan = SnapshotPlan::new(budgets);
    let mut out = render_mode(scene, settings, progress, &mut plan)?;
    let mutations = out.mlt.as_ref().map(|m| m.mutations);
    plan.finish(out.render_seconds, || State {
        pixels: out.pixels.clone(),
        samples: mutations.unwrap_or(out.counters.samples),
        rays: out.counters.rays,
        shadow_rays: out.counters.shadow_rays,
        acceptance: out.mlt.as_ref().map(|m| m.acceptance()),
    });
    out.snapshots = plan.into_snapshots();
    Ok(out)
}

fn render_mode(
    scene: &Scene,
    settings: &RenderSettings,
    progress: &(dyn Fn(u32, u32) + Sync),
    plan: &mut SnapshotPlan,
) -> Result<RenderOutput, String> {
    let max_depth = settings.max_depth;
    Ok(match settings.mode {
        Mode::Pt => render_passes(
            scene,
            settings,
            progress,
            plan,
            || (),
            |scene, raster, s, _, c, _| {
                let ray = scene.camera.generate_ray(raster, s.next_2d());
                pt::radiance(scene, ray, s, max_depth, c)
            },
        ),
        Mode::Veach => {
            return crate::veach::driver::render(scene, settings, progress, plan).map(
                |(mut out, stats)| {
                    out.mlt = Some(stats);
                    out
                },
            );
        }
        Mode::Pssmlt | Mode::Mmlt => {
            return crate::mlt::render(scene, settings, progress, plan).map(
                |(mut out, stats, debug)| {
                    out.mlt = Some(stats);
                    out.mlt_debug = debug;
                    out
                },
            );
        }
        Mode::Bdpt => {
            let strategies = match settings.strategy {
                Some((s, t)) => Strategies::Only(s as usize, t as usize),
                None => Strategies::All,
            };
            let margin = Filter::new(settings.filter).radius;
            let layers = settings.strategy_images;
            render_passes(
                scene,
                settings,
                progress,
                plan,
                || BdptScratch::new(max_depth),
                |scene, raster, s, scratch, c, splats| {
                    bdpt::sample(
                        scene, raster, s, max_depth, strategies, margin, scratch, c, splats, layers,
                    )
                },
            )
        }
    })
}

/// Extra film layers a render keeps.
fn layer_count(settings: &RenderSettings) -> usize {
    if settings.mode == Mode::Bdpt && settings.strategy_images {
        bdpt::layer_count(settings.max_depth as usize)
    } else {
        0
    }
}

/// A contribution to an image other than the sample's own pixel: a splat at a raster
/// position (`raster` set; filtered onto every pixel it covers), or a camera-side value for
/// the sample's pixel (`raster` none) in an extra `layer` (0 is the main image; bdpt's
/// `--strategy-images` use one layer per (s, t), see [`bdpt::layer_of`]).
#[derive(Clone, Copy, Debug)]
pub struct Record {
    pub layer: u32,
    pub raster: Option<Vec2>,
    pub pixel: u32,
    pub value: Rgb,
}

/// Shorthand for the records of one sample.
pub type Splat = Record;

/// What one tile of one pass produced.
struct TileResult {
    pixels: Vec<Rgb>,
    splats: Vec<Splat>,
    counters: Counters,
}

fn render_tile<T, F>(
    scene: &Scene,
    filter: &Filter,
    tile: &Tile,
    pass: u32,
    seed: u64,
    scratch: &mut T,
    f: &F,
) -> Option<TileResult>
where
    F: Fn(&Scene, Vec2, &mut Independent, &mut T, &mut Counters, &mut Vec<Splat>) -> Rgb + Sync,
{
    if interrupted() {
        return None;
    }
    let mut c = Counters::default();
    let mut pixels = Vec::with_capacity(tile.pixel_count());
    let mut splats = Vec::new();
    let w = scene.camera.width as u64;
    for y in tile.y0..tile.y1 {
        for x in tile.x0..tile.x1 {
            let mut s = Independent::new(seed, y as u64 * w + x as u64, pass as u64);
            s.start_stream(Stream::Camera);
            let (offset, weight) = filter.sample(s.next_2d());
            let raster = Vec2::new(x as f32 + 0.5, y as f32 + 0.5) + offset;
            let first = splats.len();
            let l = f(scene, raster, &mut s, scratch, &mut c, &mut splats) * weight;
            // Camera-side layer records belong to this pixel and carry its filter weight.
            for r in &mut splats[first..] {
                if r.raster.is_none() {
                    r.pixel = y * scene.camera.width + x;
                    r.value *= weight;
                }
            }
            c.samples += 1;
            if l.is_valid() {
                pixels.push(l);
            } else {
                c.nonfinite += 1;
                pixels.push(Rgb::ZERO);
            }
        }
    }
    Some(TileResult {
        pixels,
        splats,
        counters: c,
    })
}

fn render_passes<T, M, F>(
    scene: &Scene,
    settings: &RenderSettings,
    progress: &(dyn Fn(u32, u32) + Sync),
    plan: &mut SnapshotPlan,
    make_scratch: M,
    f: F,
) -> RenderOutput
where
    M: Fn() -> T + Sync,
    F: Fn(&Scene, Vec2, &mut Independent, &mut T, &mut Counters, &mut Vec<Splat>) -> Rgb + Sync,
{
    let start = Instant::now();
    let (w, h) = (scene.camera.width, scene.camera.height);
    let filter = Filter::new(settings.filter);
    let mut film = Film::new(w, h, filter.clone());
    let mut layers: Vec<Film> = (0..layer_count(settings))
        .map(|_| Film::new(w, h, filter.clone()))
        .collect();
    let tile_list = tiles(w, h, TILE_SIZE);
    let mut counters = Counters::default();
    let mut done = 0u32;
    let mut was_interrupted = false;
    while done < settings.spp {
        if let Some(budget) = settings.time {
            let elapsed = start.elapsed().as_secs_f64();
            let per_pass = if done > 0 { elapsed / done as f64 } else { 0.0 };
            if done > 0 && elapsed + per_pass > budget {
                break;
            }
        }
        let results: Vec<Option<TileResult>> = tile_list
            .par_iter()
            .map_init(&make_scratch, |scratch, t| {
                render_tile(scene, &filter, t, done, settings.seed, scratch, &f)
            })
            .collect();
        if interrupted() || results.iter().any(|r| r.is_none()) {
            was_interrupted = true;
            break;
        }
        // Merge in tile order: the sums do not depend on which thread rendered what.
        for (t, r) in tile_list.iter().zip(results) {
            let r = r.expect("checked above");
            film.add_tile(t, &r.pixels);
            for rec in r.splats {
                let target = if rec.layer == 0 {
                    &mut film
                } else {
                    &mut layers[rec.layer as usize - 1]
                };
                match rec.raster {
                    Some(p) => target.splat(p, rec.value),
                    None => target.add_pixel(rec.pixel, rec.value),
                }
            }
            counters.add(&r.counters);
        }
        done += 1;
        progress(done, settings.spp);
        plan.at_boundary(start.elapsed().as_secs_f64(), || State {
            pixels: film.image(1.0 / done as f32),
            samples: counters.samples,
            rays: counters.rays,
            shadow_rays: counters.shadow_rays,
            acceptance: None,
        });
    }
    let scale = if done > 0 { 1.0 / done as f32 } else { 0.0 };
    RenderOutput {
        width: w,
        height: h,
        pixels: film.image(scale),
        layers: layers.iter().map(|f| f.image(scale)).collect(),
        mlt: None,
        mlt_debug: None,
        counters,
        spp_done: done,
        render_seconds: start.elapsed().as_secs_f64(),
        interrupted: was_interrupted,
        snapshots: Vec::new(),
    }
}

//! The pass/tile loop shared by the sampling integrators (pt, bdpt, veach's direct pass).
//!
//! Work is split into passes of one sample per pixel; batches of passes run their tiles in
//! parallel and the results are merged pass by pass in tile order, so the image depends on
//! the seed and the sample count only, never on the thread count. `--time` and Ctrl-C stop between passes (a pass
//! interrupted by Ctrl-C is discarded), so every pixel has the same number of samples.
//!
//! The passes fall into [`UNITS`] blocks ([`block_start`]), each summed in a film of its own
//! from zero and added to the total when it ends: the order of every f64 addition is then
//! fixed by the blocks, so a shard that renders some of them (`--shard`) and keeps their
//! films apart merges into exactly this image (`mlt merge`).

use super::snapshot::{SnapshotPlan, State};
use super::units::{UNITS, block_start, unit_range};
use super::{Progress, Rendered, Run, interrupted};
use crate::color::Rgb;
use crate::film::{Film, Splat, Tile, tiles};
use crate::filter::Filter;
use crate::path::Counters;
use crate::sampler::{Independent, Sampler, Stream};
use crate::scene::Scene;
use glam::Vec2;
use rayon::prelude::*;
use std::time::Instant;

const TILE_SIZE: u32 = 16;
/// Passes rendered in one parallel region at most (fixed work); see [`passes_in_batch`].
const MAX_BATCH: u32 = 8;

/// How many passes the next parallel region renders, `done` passes and `elapsed` seconds
/// in with `left` to go and the next snapshot due at `snapshot` seconds: with fixed work
/// and no snapshot pending, up to [`MAX_BATCH`]; otherwise one pass first, then as many as
/// fit before the budget at the speed so far (0 when none fits before `--time`: the render
/// stops), and never past the next snapshot's budget but by the one pass that crosses it.
/// The snapshot is taken after the region, with the clock read then, so its image holds
/// every pass its time paid for (a region run on past the budget would leave the snapshot
/// either fewer passes than its time or a late time). The image never depends on the
/// batches (passes merge in order), only when `--time` stops does.
fn passes_in_batch(run: &Run, done: u32, left: u32, elapsed: f64, snapshot: Option<f64>) -> u32 {
    let most = left.min(MAX_BATCH);
    if run.time.is_none() && snapshot.is_none() {
        return most;
    }
    if done == 0 {
        return most.min(1);
    }
    let per_pass = (elapsed / done as f64).max(1e-12);
    let fit = |until: f64| {
        ((until - elapsed) / per_pass)
            .floor()
            .clamp(0.0, MAX_BATCH as f64) as u32
    };
    let mut n = most;
    if let Some(budget) = run.time {
        n = n.min(fit(budget));
    }
    if let Some(at) = snapshot {
        n = n.min(fit(at).max(1));
    }
    n
}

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

/// Render `run.spp` passes (or until `run.time`) of one sample per pixel:
/// `f(scene, raster, sampler, scratch, counters, splats)` returns the camera sample's
/// estimate for the pixel (the filter weight is applied here) and may push splats, which
/// land in the main image or in one of `layers` extra images. `make_scratch` builds the
/// per-thread buffers once per rayon job.
pub fn render<T, M, F>(
    scene: &Scene,
    run: &Run,
    layers: usize,
    progress: Progress,
    plan: &mut SnapshotPlan,
    make_scratch: M,
    f: F,
) -> Rendered
where
    M: Fn() -> T + Sync,
    F: Fn(&Scene, Vec2, &mut Independent, &mut T, &mut Counters, &mut Vec<Splat>) -> Rgb + Sync,
{
    let start = Instant::now();
    render_clocked(scene, run, layers, progress, plan, make_scratch, f, || {
        start.elapsed().as_secs_f64()
    })
}

/// [`render`] read by the clock `clock` (seconds since the start) instead of the wall
/// clock: what `--time` and the snapshots go by, so that a test can drive them.
#[allow(clippy::too_many_arguments)]
pub fn render_clocked<T, M, F, C>(
    scene: &Scene,
    run: &Run,
    layers: usize,
    progress: Progress,
    plan: &mut SnapshotPlan,
    make_scratch: M,
    f: F,
    clock: C,
) -> Rendered
where
    M: Fn() -> T + Sync,
    F: Fn(&Scene, Vec2, &mut Independent, &mut T, &mut Counters, &mut Vec<Splat>) -> Rgb + Sync,
    C: Fn() -> f64,
{
    let (w, h) = (scene.camera.width, scene.camera.height);
    let filter = Filter::new(run.filter);
    let mut total = Film::new(w, h, filter.clone());
    let mut block = Blocks {
        film: Film::new(w, h, filter.clone()),
        units: unit_range(run.shard, UNITS),
        next: 0,
        sharded: run.shard.is_some(),
        kept: Vec::new(),
    };
    block.next = block.units.start;
    let mut layer_films: Vec<Film> = (0..layers)
        .map(|_| Film::new(w, h, filter.clone()))
        .collect();
    let tile_list = tiles(w, h, TILE_SIZE);
    let mut counters = Counters::default();
    let first = block_start(block.units.start, run.spp);
    let last = block_start(block.units.end, run.spp);
    let mut done = first;
    let mut was_interrupted = false;
    block.end_passed(&mut total, done, run.spp);
    while done < last {
        let elapsed = clock();
        let batch = passes_in_batch(run, done - first, last - done, elapsed, plan.next_budget());
        if batch == 0 {
            break;
        }
        // One parallel region over (pass, tile) for the whole batch: one barrier per batch
        // instead of per pass, and the tail of one pass overlaps the next.
        let jobs: Vec<(u32, usize)> = (done..done + batch)
            .flat_map(|pass| (0..tile_list.len()).map(move |t| (pass, t)))
            .collect();
        let results: Vec<Option<TileResult>> = jobs
            .par_iter()
            .map_init(&make_scratch, |scratch, &(pass, t)| {
                render_tile(scene, &filter, &tile_list[t], pass, run.seed, scratch, &f)
            })
            .collect();
        // Merge pass by pass, each in tile order: the sums do not depend on which thread
        // rendered what, nor on the batch size. A pass with a tile cut short by Ctrl-C is
        // discarded with every later one.
        let mut results = results.into_iter();
        for _ in 0..batch {
            let pass: Vec<Option<TileResult>> = results.by_ref().take(tile_list.len()).collect();
            if interrupted() || pass.iter().any(|r| r.is_none()) {
                was_interrupted = true;
                break;
            }
            for (t, r) in tile_list.iter().zip(pass) {
                let r = r.expect("checked above");
                block.film.add_tile(t, &r.pixels);
                for rec in r.splats {
                    let target = if rec.layer == 0 {
                        &mut block.film
                    } else {
                        &mut layer_films[rec.layer as usize - 1]
                    };
                    match rec.raster {
                        Some(p) => target.splat(p, rec.value),
                        None => target.add_pixel(rec.pixel, rec.value),
                    }
                }
                counters.add(&r.counters);
            }
            done += 1;
            block.end_passed(&mut total, done, run.spp);
            progress(done - first, last - first);
        }
        if was_interrupted {
            break;
        }
        // After the whole region, whose every pass the clock has now paid for.
        plan.at_boundary(clock(), || State {
            // The final image's scale (an f32), so that a snapshot at the last pass is it.
            pixels: Film::image_of_sum(&total, &block.film, (1.0 / done as f32) as f64),
            samples: counters.samples,
            rays: counters.rays,
            shadow_rays: counters.shadow_rays,
            acceptance: None,
        });
    }
    // A block cut short by `--time` or Ctrl-C (never in a shard: its work is fixed).
    if !block.sharded && block.next < block.units.end {
        total.add_film(&block.film);
    }
    let done = done - first;
    let scale = if done > 0 { 1.0 / done as f32 } else { 0.0 };
    let pixels = if block.sharded {
        Vec::new()
    } else {
        total.image(scale)
    };
    Rendered {
        pixels,
        layers: layer_films.iter().map(|f| f.image(scale)).collect(),
        counters,
        spp_done: done,
        render_seconds: clock(),
        interrupted: was_interrupted,
        sums: if block.sharded {
            Vec::new()
        } else {
            vec![total]
        },
        units: block.kept,
    }
}

/// The pass blocks of a render: the film of the block being rendered, the range of blocks
/// this render makes, the next block to end, and (in a shard) the films of the ended ones.
struct Blocks {
    film: Film,
    units: std::ops::Range<usize>,
    next: usize,
    sharded: bool,
    kept: Vec<Film>,
}

impl Blocks {
    /// End every block whose passes are all done (`done` of `spp`), empty ones included:
    /// added to `total` in order, or kept apart in a shard.
    fn end_passed(&mut self, total: &mut Film, done: u32, spp: u32) {
        while self.next < self.units.end && block_start(self.next + 1, spp) <= done {
            if self.sharded {
                let fresh = Film::new(self.film.width, self.film.height, self.film.filter.clone());
                self.kept.push(std::mem::replace(&mut self.film, fresh));
            } else {
                total.add_film(&self.film);
                self.film.clear();
            }
            self.next += 1;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::filter::FilterKind;

    fn run(spp: u32, time: Option<f64>) -> Run {
        Run {
            spp,
            time,
            seed: 7,
            max_depth: 4,
            filter: FilterKind::Box,
            shard: None,
        }
    }

    /// One pass a second: batches end before the next snapshot's budget, but for the one
    /// pass that crosses it, and before `--time`.
    #[test]
    fn batches_stop_at_the_next_budget() {
        let timed = run(1000, Some(60.0));
        assert_eq!(passes_in_batch(&timed, 0, 1000, 0.0, Some(5.5)), 1);
        assert_eq!(passes_in_batch(&timed, 3, 997, 3.0, Some(5.5)), 2);
        assert_eq!(passes_in_batch(&timed, 5, 995, 5.0, Some(5.5)), 1);
        assert_eq!(passes_in_batch(&timed, 1, 999, 1.0, Some(50.0)), MAX_BATCH);
        assert_eq!(passes_in_batch(&timed, 58, 942, 58.0, Some(60.0)), 2);
        assert_eq!(passes_in_batch(&timed, 58, 942, 58.5, Some(60.0)), 1);
        assert_eq!(passes_in_batch(&timed, 59, 941, 59.5, None), 0);
        assert_eq!(passes_in_batch(&timed, 3, 2, 3.0, None), 2);
        let fixed = run(1000, None);
        assert_eq!(passes_in_batch(&fixed, 0, 1000, 0.0, None), MAX_BATCH);
        assert_eq!(passes_in_batch(&fixed, 0, 1000, 0.0, Some(2.0)), 1);
        assert_eq!(passes_in_batch(&fixed, 4, 996, 4.0, Some(2.0)), 1);
    }
}

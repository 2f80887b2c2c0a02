//! What both Metropolis spaces share, whatever their chain's state (a primary sample vector
//! in `pssmlt`, an explicit path in `veach`, both above this module): the bootstrap's samples of b,
//! chains dealt into a fixed number of groups, rounds of mutations, the film's scale, the
//! snapshots and the statistics.
//!
//! Estimator (Veach thesis eq. 11.6; Kelemen 2002): with states X_i distributed in
//! proportion to f, pixel j is I_j = (b / M) sum_i h_j(x_i) c(X_i) / f(X_i), b = integral
//! of f estimated by the bootstrap. Each iteration splats the proposal's contributions
//! weighted a / f(Y) and the current state's weighted (1 - a) / f(X) (expected values,
//! Veach 11.3.2). In the film's convention (`film.rs`) the image is the splat sum divided by
//! mutations per pixel M / (W H).
//!
//! Determinism: chains are dealt into at most [`GROUPS`] groups, each with its own film, run
//! in parallel and merged in group order; every chain makes the same number of mutations,
//! in rounds, so `--time` stops after a whole round.

mod stats;
mod sums;
mod window;

pub use stats::{
    DebugImages, GradientStats, MltStats, RegionSums, TOP_SHARE_WARNING, TargetStats,
    effective_sample_size, region_of, top_share, warn_top_share,
};
pub use sums::{SampleSums, sample_all, sample_all_with};
pub use window::RasterWindow;

use crate::color::Rgb;
use crate::driver::snapshot::State;
use crate::driver::{Progress, Rendered, Run, interrupted};
use crate::film::Film;
use crate::path::Counters;
use serde::Serialize;
use std::time::Instant;

/// Number of chain groups (films merged in order): fixed, so results do not depend on the
/// thread count.
pub const GROUPS: usize = crate::driver::units::UNITS;
/// Image regions (per side) for the batch-means effective sample size.
pub const REGIONS: usize = 8;

/// The knobs both Metropolis spaces share.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MetropolisSettings {
    /// Bootstrap samples (all targets together).
    pub bootstrap: usize,
    /// Markov chains.
    pub chains: usize,
    /// Also return each chain group's image (scaled to a full estimate) as a layer: the
    /// independent batches that batch-means error estimates need.
    #[serde(skip)]
    pub keep_groups: bool,
    /// Also return the image of each target (path depth) and the chains' visit density.
    #[serde(skip)]
    pub debug_images: bool,
}

impl Default for MetropolisSettings {
    fn default() -> Self {
        Self {
            bootstrap: 100_000,
            chains: 1024,
            keep_groups: false,
            debug_images: false,
        }
    }
}

/// What a group of chains reports at a round boundary.
pub trait ChainGroup {
    fn counters(&self) -> &Counters;
    /// Mutations accepted so far.
    fn accepted(&self) -> u64;
    fn chains(&self) -> usize;
}

/// Run `step(state, iterations)` (every chain makes that many mutations) in rounds until each
/// chain has made `per_chain`: 32 rounds with fixed work (deterministic); with `--time`,
/// rounds sized from the measured speed to take about 1/50 of the budget each, stopping
/// before one would end past it; Ctrl-C stops between rounds. After each round
/// `after_round(state, mutations per chain so far)` runs (snapshots; it only reads). Returns
/// (mutations per chain, interrupted).
pub fn run_rounds<S>(
    per_chain: u64,
    run: &Run,
    start: Instant,
    progress: Progress,
    state: &mut S,
    mut step: impl FnMut(&mut S, u64),
    mut after_round: impl FnMut(&S, u64),
) -> (u64, bool) {
    let mut done = 0u64;
    let mut round = if run.time.is_some() {
        1
    } else {
        per_chain.div_ceil(32).max(1)
    };
    while done < per_chain {
        if interrupted() {
            return (done, true);
        }
        let its = round.min(per_chain - done);
        let t0 = Instant::now();
        step(state, its);
        let round_seconds = t0.elapsed().as_secs_f64();
        done += its;
        progress(
            (done as f64 / per_chain as f64 * run.spp as f64) as u32,
            run.spp,
        );
        after_round(state, done);
        if let Some(budget) = run.time {
            let per_it = round_seconds / its as f64;
            let left = budget - start.elapsed().as_secs_f64();
            let target = (budget / 50.0).min(left).max(0.0);
            let next = (target / per_it.max(1e-12)) as u64;
            if next == 0 {
                break;
            }
            round = next.min(4 * round.max(1));
        }
    }
    (done, false)
}

/// Mutations each of `chains` chains makes for `run.spp` mutations per pixel of a `w` x `h`
/// image (at least one; none without chains).
pub fn mutations_per_chain(run: &Run, (w, h): (u32, u32), chains: usize) -> u64 {
    if chains == 0 {
        return 0;
    }
    let total = run.spp as u64 * w as u64 * h as u64;
    (total / chains as u64).max(1)
}

/// The scale of a Metropolis film whose chains each made `done` mutations: splats carried
/// b / chains per unit f, and W H / (mutations per chain) finishes the division by
/// mutations per pixel (0 before any).
pub fn mutation_scale(w: u32, h: u32, done: u64) -> f32 {
    if done > 0 {
        (w as f64 * h as f64 / done as f64) as f32
    } else {
        0.0
    }
}

/// With `keep`, each group's film as a full estimate (`scale` times the number of groups):
/// the groups hold equal shares of exchangeable chains, so these are the independent
/// batches of batch means. Empty without.
pub fn group_layers<'a>(
    keep: bool,
    films: impl ExactSizeIterator<Item = &'a Film>,
    scale: f32,
) -> Vec<Vec<Rgb>> {
    if !keep {
        return Vec::new();
    }
    let n = films.len() as f32;
    films.map(|f| f.image(scale * n)).collect()
}

/// The snapshot after `done` mutations per chain: `pixels` (the groups' films merged and
/// normalised as at the end), the counters of the bootstrap (`base`) and of every group,
/// and the acceptance so far.
pub fn round_state<G: ChainGroup>(
    pixels: Vec<Rgb>,
    base: &Counters,
    groups: &[G],
    done: u64,
) -> State {
    let mut c = *base;
    let (mut accepted, mut chains) = (0u64, 0u64);
    for g in groups {
        c.add(g.counters());
        accepted += g.accepted();
        chains += g.chains() as u64;
    }
    State {
        pixels,
        samples: done * chains,
        rays: c.rays,
        shadow_rays: c.shadow_rays,
        acceptance: Some(accepted as f64 / (done * chains).max(1) as f64),
    }
}

/// A Metropolis shard's output (`--shard`): no image, its unit films and counters.
pub fn shard_rendered(
    films: Vec<Film>,
    counters: Counters,
    wh: (u32, u32),
    start: Instant,
    interrupted: bool,
) -> Rendered {
    let mut r = rendered(Vec::new(), Vec::new(), counters, 0, wh, start, interrupted);
    r.units = films;
    r
}

/// A Metropolis driver's output: `mutations` in all over a `w` x `h` image.
pub fn rendered(
    pixels: Vec<Rgb>,
    layers: Vec<Vec<Rgb>>,
    counters: Counters,
    mutations: u64,
    (w, h): (u32, u32),
    start: Instant,
    interrupted: bool,
) -> Rendered {
    Rendered {
        pixels,
        layers,
        counters,
        spp_done: (mutations / (w as u64 * h as u64)) as u32,
        render_seconds: start.elapsed().as_secs_f64(),
        interrupted,
        units: Vec::new(),
        sums: Vec::new(),
    }
}

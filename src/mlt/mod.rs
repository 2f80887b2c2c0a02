//! The Metropolis driver shared by the primary-sample-space modes (and later the Veach
//! path-space chain): bootstrap, many chains in a fixed number of groups, acceptance,
//! expected-value splatting, normalisation, statistics.
//!
//! Estimator (Veach thesis eq. 11.6; Kelemen 2002): with states X_i distributed in
//! proportion to f, pixel j is I_j = (b / M) sum_i h_j(x_i) c(X_i) / f(X_i), b = integral
//! of f estimated by the bootstrap. Each iteration splats the proposal's contributions
//! weighted a / f(Y) and the current state's weighted (1 - a) / f(X) (expected values,
//! Veach 11.3.2). In the film's convention (`film.rs`) the image is the splat sum divided by
//! mutations per pixel M / (W H). MMLT (Hachisuka 2014) runs one such estimator per path
//! depth k, with its own b_k, and adds them.
//!
//! Determinism: chains are dealt round-robin into at most [`GROUPS`] groups, each with its
//! own film, run in parallel and merged in group order; every chain makes the same number of
//! mutations, in rounds, so `--time` stops after a whole round.

pub mod bootstrap;
mod chain;
pub mod eval;
mod stats;

pub use stats::{DebugImages, MltStats, TargetStats};

use crate::color::Rgb;
use crate::film::Film;
use crate::filter::Filter;
use crate::integrator::bdpt::BdptScratch;
use crate::integrator::snapshot::{SnapshotPlan, State};
use crate::integrator::{Counters, RenderOutput, interrupted};
use crate::sampler::{PrimarySample, SmallStep, hash_u64, to_unit_f32};
use crate::scene::Scene;
use crate::settings::{Mode, RenderSettings};
use bootstrap::{Bootstrap, SampleSums, sample_seed};
use chain::{Chain, Group};
use eval::{Contributions, RasterWindow, Target, evaluate};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use serde::Serialize;
use stats::effective_sample_size;
use std::time::Instant;

/// Number of chain groups (films merged in order): fixed, so results do not depend on the
/// thread count.
pub const GROUPS: usize = 16;
/// Image regions (per side) for the batch-means effective sample size.
pub(crate) const REGIONS: usize = 8;

/// MLT-specific knobs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MltSettings {
    pub large_step: f32,
    pub small_step: SmallStepKind,
    pub bootstrap: usize,
    pub chains: usize,
    /// Kelemen's MIS-like weighting of large steps (Kelemen 2002 eq. 12) instead of plain
    /// expected values.
    pub kelemen_weights: bool,
    /// Also return each chain group's image (scaled to a full estimate) as a layer: the
    /// independent batches that batch-means error estimates need.
    #[serde(skip)]
    pub keep_groups: bool,
    /// Also return the image of each target (path depth) and the chains' visit density.
    #[serde(skip)]
    pub debug_images: bool,
    /// veach: the fixed mutation mixture (`--mutations`).
    pub mutations: crate::veach::params::MutationMix,
    /// veach: how each iteration picks its mutation (`--mutation-select`).
    pub mutation_select: crate::veach::select::MutationSelect,
    /// veach: the lens subpath mutation's raster points (`--lens-subpath-points`).
    pub lens_points: crate::veach::lens_subpath::LensPoints,
    /// veach: who renders direct illumination (`--direct`).
    pub direct: DirectKind,
    /// veach `--direct separate`: samples per pixel of the direct-lighting pass.
    pub direct_spp: u32,
    /// veach: verify every proposal (`--check`; always on in debug builds).
    pub check: bool,
    /// veach, benches only: keep the mutations that can never apply to the scene in the
    /// mixture instead of switching them off, to measure what switching them off saves.
    #[serde(skip)]
    pub keep_inapplicable: bool,
}

/// Who renders paths of fewer than two bounces in `veach` mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum DirectKind {
    /// The Metropolis chain renders every path.
    #[default]
    Mlt,
    /// Light and BSDF sampling with MIS (`pt` at depth <= 1) render emitters seen directly and
    /// direct illumination; the chain renders paths of two or more bounces (Veach 11.5).
    Separate,
}

impl Default for MltSettings {
    fn default() -> Self {
        Self {
            large_step: 0.3,
            small_step: SmallStepKind::Kelemen,
            bootstrap: 100_000,
            chains: 1024,
            kelemen_weights: false,
            keep_groups: false,
            debug_images: false,
            mutations: crate::veach::params::MutationMix::default(),
            mutation_select: Default::default(),
            lens_points: Default::default(),
            direct: DirectKind::Mlt,
            direct_spp: 16,
            check: cfg!(debug_assertions),
            keep_inapplicable: false,
        }
    }
}

/// The small-step kernel named on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SmallStepKind {
    Kelemen,
    Gaussian,
}

impl SmallStepKind {
    pub fn kernel(self) -> SmallStep {
        match self {
            SmallStepKind::Kelemen => SmallStep::KELEMEN,
            SmallStepKind::Gaussian => SmallStep::GAUSSIAN,
        }
    }
}

/// Run `step(state, iterations)` (every chain makes that many mutations) in rounds until each
/// chain has made `per_chain`: 32 rounds with fixed work (deterministic); with `--time`,
/// rounds sized from the measured speed to take about 1/50 of the budget each, stopping
/// before one would end past it; Ctrl-C stops between rounds. After each round
/// `after_round(state, mutations per chain so far)` runs (snapshots; it only reads). Returns
/// (mutations per chain, interrupted). Shared by the primary-sample and path-space drivers.
pub(crate) fn run_rounds<S>(
    per_chain: u64,
    settings: &RenderSettings,
    start: Instant,
    progress: &(dyn Fn(u32, u32) + Sync),
    state: &mut S,
    mut step: impl FnMut(&mut S, u64),
    mut after_round: impl FnMut(&S, u64),
) -> (u64, bool) {
    let mut done = 0u64;
    let mut round = if settings.time.is_some() {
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
            (done as f64 / per_chain as f64 * settings.spp as f64) as u32,
            settings.spp,
        );
        after_round(state, done);
        if let Some(budget) = settings.time {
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

/// The scale of a Metropolis film whose chains each made `done` mutations: splats carried
/// b / chains per unit f, and W H / (mutations per chain) finishes the division by
/// mutations per pixel (0 before any).
pub(crate) fn mutation_scale(w: u32, h: u32, done: u64) -> f32 {
    if done > 0 {
        (w as f64 * h as f64 / done as f64) as f32
    } else {
        0.0
    }
}

/// With `keep`, each group's film as a full estimate (`scale` times the number of groups):
/// the groups hold equal shares of exchangeable chains, so these are the independent
/// batches of batch means. Empty without.
pub(crate) fn group_layers<'a>(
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

/// Render with `pssmlt` or `mmlt`.
pub fn render(
    scene: &Scene,
    settings: &RenderSettings,
    progress: &(dyn Fn(u32, u32) + Sync),
    plan: &mut SnapshotPlan,
) -> Result<(RenderOutput, MltStats, Option<DebugImages>), String> {
    let start = Instant::now();
    let ms = settings.mlt;
    let (w, h) = (scene.camera.width, scene.camera.height);
    let filter = Filter::new(settings.filter);
    let window = RasterWindow::new(scene, filter.radius);
    let max_depth = settings.max_depth;
    let mut counters = Counters::default();
    let mut stats = MltStats {
        chains: ms.chains,
        bootstrap_samples: 0,
        ..Default::default()
    };

    // Targets: the whole BDPT estimate, or one per depth.
    let targets: Vec<Target> = match settings.mode {
        Mode::Pssmlt => vec![Target::Pssmlt { max_depth }],
        Mode::Mmlt => (0..=max_depth)
            .map(|depth| Target::Mmlt { depth })
            .collect(),
        _ => return Err("mlt::render needs --mode pssmlt or mmlt".into()),
    };
    let per_target = (ms.bootstrap / targets.len()).max(1);
    let boots: Vec<Bootstrap> = targets
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            Bootstrap::run(
                scene,
                t,
                i as u64,
                per_target,
                settings.seed,
                &window,
                max_depth,
                &mut counters,
            )
        })
        .collect();
    stats.bootstrap_samples = boots.iter().map(|b| b.f.len()).sum();
    stats.depths_without_light = boots
        .iter()
        .filter(|b| b.b == 0.0)
        .map(|b| match b.target {
            Target::Pssmlt { max_depth } => max_depth,
            Target::Mmlt { depth } => depth,
        })
        .collect();
    stats.bootstrap_seconds = start.elapsed().as_secs_f64();
    let b: f64 = boots.iter().map(|x| x.b).sum();
    stats.b = b;
    stats.b_se = boots.iter().map(|x| x.b_se * x.b_se).sum::<f64>().sqrt();
    if !(b > 0.0) {
        return Err(format!(
            "no light-carrying path found in {} bootstrap samples: the image would be black (try more --bootstrap)",
            per_target * targets.len()
        ));
    }

    // Chains per target in proportion to b_k, at least one where b_k > 0.
    let live: Vec<usize> = (0..boots.len()).filter(|&i| boots[i].b > 0.0).collect();
    let n_chains = ms.chains.max(live.len());
    let mut alloc: Vec<usize> = boots
        .iter()
        .map(|x| {
            if x.b > 0.0 {
                ((x.b / b) * n_chains as f64).floor() as usize
            } else {
                0
            }
        })
        .collect();
    for &i in &live {
        alloc[i] = alloc[i].max(1);
    }
    // Hand out the rounding remainder to the largest targets, deterministically.
    let mut order = live.clone();
    order.sort_by(|&a, &c| boots[c].b.partial_cmp(&boots[a].b).unwrap().then(a.cmp(&c)));
    let mut k = 0;
    while alloc.iter().sum::<usize>() < n_chains {
        alloc[order[k % order.len()]] += 1;
        k += 1;
    }
    if ms.keep_groups {
        // Every group gets the same share of every target, so each group's image is an
        // unbiased estimate of the whole (the batches of batch means).
        for a in alloc.iter_mut() {
            *a = a.div_ceil(GROUPS) * GROUPS;
        }
    }
    let total_chains: usize = alloc.iter().sum();
    stats.chains = total_chains;

    let total_mutations = settings.spp as u64 * w as u64 * h as u64;
    let per_chain = (total_mutations / total_chains as u64).max(1);
    let layout = group_layout(&alloc, ms.keep_groups);
    let mut groups: Vec<Group> = layout
        .iter()
        .map(|&(target, _)| Group {
            target,
            chains: Vec::new(),
            film: Film::new(w, h, filter.clone()),
            counters: Counters::default(),
            large_f: Default::default(),
            small: (0, 0),
            large: (0, 0),
            region_sum: vec![0.0; REGIONS * REGIONS],
            region_sq: vec![0.0; REGIONS * REGIONS],
            scratch_region: Vec::new(),
            visits: ms.debug_images.then(|| vec![0.0; (w * h) as usize]),
        })
        .collect();
    let mut chain_id = 0usize;
    let mut scratch = BdptScratch::new(max_depth);
    let mut first_group = 0;
    for (ti, &n) in alloc.iter().enumerate() {
        let boot = &boots[ti];
        let gn = layout.iter().filter(|g| g.0 == ti).count();
        for j in 0..n {
            let mut rng = Xoshiro256PlusPlus::seed_from_u64(hash_u64(&[
                settings.seed,
                0xC4A1,
                chain_id as u64,
            ]));
            let idx = boot
                .choose(to_unit_f32(rng.next_u64()))
                .expect("target with b > 0 has a start state");
            let mut sampler = PrimarySample::new(
                sample_seed(settings.seed, boot.target_id, idx as u64),
                ms.large_step,
                ms.small_step.kernel(),
            );
            let mut current = Contributions::default();
            evaluate(
                scene,
                boot.target,
                &window,
                &mut sampler,
                &mut scratch,
                &mut counters,
                &mut current,
            );
            sampler.reseed(hash_u64(&[settings.seed, 0x5EED, chain_id as u64]));
            let expect = boot.f[idx];
            if (current.f - expect).abs() > 1e-4 * expect.abs().max(1e-20) {
                stats.replay_mismatches += 1;
            }
            // Deal each target's chains evenly over its groups.
            groups[first_group + j % gn.max(1)].chains.push(Chain {
                b: boot.b as f32,
                inv_chains: 1.0 / n as f32,
                sampler,
                rng,
                current,
                proposal: Contributions::default(),
            });
            chain_id += 1;
        }
        first_group += gn;
    }
    if !stats.depths_without_light.is_empty() && b > 0.0 {
        eprintln!(
            "warning: no bootstrap sample carried light at depths {:?}; they are left out (more --bootstrap would find them)",
            stats.depths_without_light
        );
    }
    if stats.replay_mismatches > 0 {
        eprintln!(
            "warning: {} chains did not reproduce their bootstrap value (inconsistent sampler)",
            stats.replay_mismatches
        );
    }

    let (done, was_interrupted) = run_rounds(
        per_chain,
        settings,
        start,
        progress,
        &mut groups,
        |groups, its| {
            groups
                .par_iter_mut()
                .for_each(|g| g.run(scene, &targets, &window, its, &ms, max_depth))
        },
        |groups, done| {
            plan.at_boundary(start.elapsed().as_secs_f64(), || {
                let units = Refined::new(&boots, groups, &ms, done * total_chains as u64).units;
                snapshot_state(groups, &units, &counters, &filter, (w, h), done)
            })
        },
    );

    // Merge in group order, each group's film times its target's b_k (refined).
    let refined = Refined::new(&boots, &groups, &ms, done * total_chains as u64);
    let scale = mutation_scale(w, h, done) as f64;
    let film = merged(&groups, &refined.units, &filter, (w, h), None);
    let mut rs = vec![0.0f64; REGIONS * REGIONS];
    let mut rq = vec![0.0f64; REGIONS * REGIONS];
    let mut region_groups: Vec<(Vec<f64>, u64)> = Vec::new();
    // The batch-means ESS over the groups of the target with the most chains (exchangeable
    // batches; for pssmlt, every group).
    let ess_target = (0..alloc.len()).max_by_key(|&i| (alloc[i], usize::MAX - i));
    for g in &groups {
        counters.add(&g.counters);
        stats.small_steps += g.small.0;
        stats.small_accepted += g.small.1;
        stats.large_steps += g.large.0;
        stats.large_accepted += g.large.1;
        if Some(g.target) == ess_target {
            for k in 0..rs.len() {
                rs[k] += g.region_sum[k];
                rq[k] += g.region_sq[k];
            }
            region_groups.push((g.region_sum.clone(), g.chains.len() as u64 * done));
        }
    }
    let ess_mutations = ess_target.map_or(0, |t| alloc[t] as u64 * done);
    stats.mutations = done * total_chains as u64;
    stats.mutations_per_chain = done;
    stats.acceptance_small = stats.small_accepted as f64 / stats.small_steps.max(1) as f64;
    stats.acceptance_large = stats.large_accepted as f64 / stats.large_steps.max(1) as f64;
    stats.effective_sample_size = effective_sample_size(&rs, &rq, &region_groups, ess_mutations);
    stats.b_bootstrap = stats.b;
    stats.b_se_bootstrap = stats.b_se;
    stats.b = refined.b.iter().sum();
    stats.b_se = refined.b_se.iter().map(|s| s * s).sum::<f64>().sqrt();
    stats.b_samples = refined.samples.iter().sum();
    stats.targets = boots
        .iter()
        .zip(&alloc)
        .enumerate()
        .map(|(i, (bt, &n))| TargetStats {
            depth: match bt.target {
                Target::Pssmlt { max_depth } => max_depth,
                Target::Mmlt { depth } => depth,
            },
            b: refined.b[i],
            b_se: refined.b_se[i],
            b_bootstrap: bt.b,
            b_se_bootstrap: bt.b_se,
            b_samples: refined.samples[i],
            chains: n,
            mutations: n as u64 * done,
        })
        .collect();
    let pixels: Vec<Rgb> = film.image_f64(scale);
    let layers = if ms.keep_groups {
        // Batch j: the j-th group of every target (each has GROUPS), a full estimate.
        (0..GROUPS)
            .map(|j| {
                merged(&groups, &refined.units, &filter, (w, h), Some(j))
                    .image_f64(scale * GROUPS as f64)
            })
            .collect()
    } else {
        Vec::new()
    };
    // Debug images: per-target films merged in group order; visits per pixel relative to
    // the mean (1 = the chains' time spread uniformly).
    let debug = ms.debug_images.then(|| {
        let per_target = (0..targets.len())
            .map(|t| {
                let units: Vec<f64> = refined
                    .units
                    .iter()
                    .enumerate()
                    .map(|(i, &u)| if i == t { u } else { 0.0 })
                    .collect();
                merged(&groups, &units, &filter, (w, h), None).image_f64(scale)
            })
            .collect();
        let mut visits = vec![0.0f32; (w * h) as usize];
        for g in &groups {
            if let Some(v) = &g.visits {
                for (a, b) in visits.iter_mut().zip(v) {
                    *a += b;
                }
            }
        }
        let mean_visits = (stats.mutations as f64 / (w as f64 * h as f64)).max(1e-30) as f32;
        DebugImages {
            per_target,
            visits: visits.iter().map(|v| Rgb::splat(v / mean_visits)).collect(),
            group_visits: Vec::new(),
        }
    });
    let spp_done = (stats.mutations / (w as u64 * h as u64)) as u32;
    Ok((
        RenderOutput {
            width: w,
            height: h,
            pixels,
            layers,
            mlt: None,
            mlt_debug: None,
            counters,
            spp_done,
            render_seconds: start.elapsed().as_secs_f64(),
            interrupted: was_interrupted,
            snapshots: Vec::new(),
        },
        stats,
        debug,
    ))
}

/// The image and figures after `done` mutations per chain (a `--snapshots` budget passed):
/// the groups' films merged in order and normalised as at the end (with b_k as refined so
/// far).
fn snapshot_state(
    groups: &[Group],
    units: &[f64],
    counters: &Counters,
    filter: &Filter,
    (w, h): (u32, u32),
    done: u64,
) -> State {
    let film = merged(groups, units, filter, (w, h), None);
    let mut c = *counters;
    let (mut steps, mut accepted, mut chains) = (0u64, 0u64, 0u64);
    for g in groups {
        c.add(&g.counters);
        steps += g.small.0 + g.large.0;
        accepted += g.small.1 + g.large.1;
        chains += g.chains.len() as u64;
    }
    State {
        pixels: film.image_f64(mutation_scale(w, h, done) as f64),
        samples: done * chains,
        rays: c.rays,
        shadow_rays: c.shadow_rays,
        acceptance: Some(accepted as f64 / steps.max(1) as f64),
    }
}

/// The groups' films added in group order, each times `units[its target]`; with `batch`,
/// only the groups that are that batch's (the j-th group of each target).
fn merged(
    groups: &[Group],
    units: &[f64],
    filter: &Filter,
    (w, h): (u32, u32),
    batch: Option<usize>,
) -> Film {
    let mut film = Film::new(w, h, filter.clone());
    let mut index = vec![0usize; units.len()];
    for g in groups {
        let j = index[g.target];
        index[g.target] += 1;
        if batch.is_none_or(|b| b == j) && units[g.target] != 0.0 {
            film.add_film_scaled(&g.film, units[g.target]);
        }
    }
    film
}

/// The chain groups as (target, chains): each target's chains in groups of their own, about
/// [`GROUPS`] in all, in proportion to its chains (at least one, at most one per chain);
/// with `keep_groups` exactly [`GROUPS`] per target (its chains are a multiple of it), so
/// that the j-th groups of all targets together are the j-th of [`GROUPS`] exchangeable
/// batches.
fn group_layout(alloc: &[usize], keep_groups: bool) -> Vec<(usize, usize)> {
    let total: usize = alloc.iter().sum();
    let mut out = Vec::new();
    for (t, &n) in alloc.iter().enumerate() {
        if n == 0 {
            continue;
        }
        let g = if keep_groups {
            GROUPS.min(n)
        } else {
            ((GROUPS * n) as f64 / total as f64)
                .round()
                .clamp(1.0, n as f64) as usize
        };
        for j in 0..g {
            out.push((t, n / g + usize::from(j < n % g)));
        }
    }
    out
}

/// b_k refined by the large steps (Kelemen 2002 sec. 4; Tungsten's MMLT refines its
/// normalisation the same way): a large step's f is an independent sample of target k
/// (fresh uniform primary sample), independent of the bootstrap and of the chain's state,
/// so the mean m_l over the large steps of target k's chains is unbiased for b_k, as is the
/// bootstrap's mean m_b. They are combined with a weight fixed before either is seen,
/// b_k = w m_b + (1 - w) m_l with w = N_b / (N_b + L), N_b the target's bootstrap samples and
/// L = p_large x mutations / targets (the large steps the target would get with an equal
/// share of the chains), which keeps b_k unbiased; for pssmlt it is the plain pooled mean.
/// Pooling by the actual counts would not be: a depth's chains, and so its large steps, are
/// allocated in proportion to its bootstrap estimate, and weights that follow those counts
/// lean towards a low bootstrap (measured: caustic blocks of the glass test scene 10-25%
/// dark under mmlt). A target whose chains made no large step keeps m_b.
struct Refined {
    b: Vec<f64>,
    b_se: Vec<f64>,
    samples: Vec<u64>,
    /// What each target's group films are multiplied by: b_k (expected-value splats are in
    /// units of b_k), or 1 with Kelemen's weights (those splats carry the bootstrap's b_k
    /// already, and their large-step part needs none).
    units: Vec<f64>,
}

impl Refined {
    fn new(boots: &[Bootstrap], groups: &[Group], ms: &MltSettings, mutations: u64) -> Self {
        let kelemen = ms.kelemen_weights;
        let mut large = vec![SampleSums::default(); boots.len()];
        for g in groups {
            large[g.target].merge(&g.large_f);
        }
        let share = ms.large_step as f64 * mutations as f64 / boots.len().max(1) as f64;
        let mut r = Refined {
            b: Vec::new(),
            b_se: Vec::new(),
            samples: Vec::new(),
            units: Vec::new(),
        };
        for (bt, l) in boots.iter().zip(large) {
            let (nb, n) = (bt.f.len() as f64, l.n);
            let (b, se) = if kelemen || n == 0 {
                (bt.b, bt.b_se)
            } else {
                let (m, se_l) = l.mean_se();
                let w = nb / (nb + share);
                (
                    w * bt.b + (1.0 - w) * m,
                    ((w * bt.b_se).powi(2) + ((1.0 - w) * se_l).powi(2)).sqrt(),
                )
            };
            r.b.push(b);
            r.b_se.push(se);
            r.samples
                .push(bt.f.len() as u64 + if kelemen { 0 } else { n });
            r.units.push(if kelemen { 1.0 } else { b });
        }
        r
    }
}

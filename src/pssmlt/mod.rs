//! Primary-sample-space MLT (Kelemen et al. 2002) and its multiplexed variant (Hachisuka
//! et al. 2014): Markov chains over the random numbers that [`crate::bdpt`] reads, run by
//! the shared Metropolis machinery of [`crate::metropolis`].
//!
//! pssmlt's one target is the whole BDPT estimate with MIS; mmlt has one target per path
//! depth k (its own bootstrap, b_k and chains, in proportion to b_k), whose chains choose the
//! strategy with one coordinate, and adds the per-depth images.
//!
//! - [`eval`]: a state's contributions and target f; [`bootstrap`]: b_k and start states;
//! - `chain`: the acceptance and expected-value splatting; `refined`: b_k refined by the
//!   large steps.

pub mod bootstrap;
mod chain;
pub mod eval;
pub mod finish;
pub mod gradient;
pub mod refined;
pub mod replay;

use crate::bdpt::BdptScratch;
use crate::color::Rgb;
use crate::driver::snapshot::{SnapshotPlan, State};
use crate::driver::units::unit_range;
use crate::driver::{Progress, Rendered, Run};
use crate::film::Film;
use crate::filter::Filter;
use crate::metropolis::{
    DebugImages, GROUPS, MetropolisSettings, MltStats, REGIONS, RasterWindow, SampleSums,
    mutation_scale, mutations_per_chain, rendered, round_state, run_rounds, shard_rendered,
};
use crate::path::Counters;
use crate::sampler::{PrimarySample, SmallStep, hash_u64, to_unit_f32};
use crate::scene::Scene;
use bootstrap::{Bootstrap, PlaceStrategy};
use chain::{Chain, Group};
use eval::{Contributions, Target, evaluate};
use finish::{BootFigures, Common, GroupTally, RefineSettings};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use refined::Refined;
use serde::Serialize;
use std::time::Instant;

/// Which primary-sample-space estimator.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variant {
    /// Kelemen 2002: one target, the whole BDPT estimate (`--mode pssmlt`).
    Kelemen,
    /// Hachisuka 2014: one target per depth 0..=max_depth (`--mode mmlt`).
    Multiplexed,
}

/// pssmlt's and mmlt's own knobs.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct PssmltSettings {
    /// Probability of a large step (a fresh uniform primary sample).
    pub large_step: f32,
    pub small_step: SmallStepKind,
    /// Kelemen's MIS-like weighting of large steps (Kelemen 2002 eq. 12) instead of plain
    /// expected values.
    pub kelemen_weights: bool,
    /// mmlt: how the bootstrap samples b_k and the start states.
    pub mmlt_bootstrap: MmltBootstrap,
    /// What one bootstrap sample counts as, in large steps, when b_k is refined, times
    /// n_k for mmlt's all-strategies bootstrap (constants fixed before anything is seen, so
    /// b_k stays unbiased; see `Refined`).
    pub bootstrap_weight: f64,
    /// The small-step kernel's size, relative to its default.
    pub small_step_scale: f32,
    /// mmlt: how the chains are shared among the depths.
    pub mmlt_alloc: MmltAlloc,
}

/// mmlt: how the chains are shared among the depths (`--mmlt-alloc`), from the bootstrap's
/// b_k alone, so fixed before any chain's sample is splatted (each depth's image is
/// normalised by its own chains' mutations, so the split changes noise, never the mean).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum MmltAlloc {
    /// In proportion to b_k (Hachisuka et al.; before issue 28).
    B,
    /// In proportion to b_k / sqrt(c_k), c_k = k + 2 the vertices of a depth-k path (its
    /// walks' rays and the connection: a mutation's cost): the split that minimises
    /// sum_k b_k^2 v / n_k at a fixed cost sum_k n_k c_k (Lagrange: n_k ~ b_k sqrt(v / c_k))
    /// when the relative variance v per mutation is the same at every depth. Measured
    /// worse than `b` (door-ajar 1.17x, 95% 1.00-1.36x; veach-ajar 1.24x, a tie): the
    /// chains' variance per mutation grows with depth faster than their cost.
    Cost,
}

impl MmltAlloc {
    /// The weight of a depth with normaliser `b` at `depth` bounces.
    pub fn weight(self, b: f64, depth: u32) -> f64 {
        match self {
            MmltAlloc::B => b,
            MmltAlloc::Cost => b / (depth as f64 + 2.0).sqrt(),
        }
    }
}

/// mmlt's default bootstrap size: whole BDPT samples ([`MmltBootstrap::Bdpt`]); 8,000 cost
/// about what 100,000 single-strategy samples did (issue 15's measurements,
/// `benches/README.md`).
pub const MMLT_BOOTSTRAP: usize = 8_000;
/// mmlt's default number of chains: 256 longer chains from the richer start pool beat 1024
/// short ones (1.56x lower relMSE x mutations on door-ajar at 64 mutations per pixel).
pub const MMLT_CHAINS: usize = 256;

/// mmlt's bootstrap.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum MmltBootstrap {
    /// Each depth its own share of the samples, each one strategy chosen at random (the
    /// chain's own target).
    Single,
    /// Every sample a whole BDPT sample (one camera and one light subpath of the maximum
    /// depth, every strategy of every depth evaluated): b_k with MIS, and every strategy
    /// that carried light a start candidate (Tungsten's seeding).
    Bdpt,
}

impl Default for PssmltSettings {
    fn default() -> Self {
        Self {
            large_step: 0.3,
            small_step: SmallStepKind::Kelemen,
            kelemen_weights: false,
            mmlt_bootstrap: MmltBootstrap::Bdpt,
            bootstrap_weight: 1.0,
            small_step_scale: 1.0,
            mmlt_alloc: MmltAlloc::B,
        }
    }
}

/// The small-step kernel named on the command line.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum SmallStepKind {
    /// Kelemen et al. 2002's exponential kernel, s1 = 1/1024, s2 = 1/64.
    Kelemen,
    /// A Gaussian of sigma 0.01 (pbrt-v3's).
    Gaussian,
    /// mmlt: Li et al. 2015's anisotropic Gaussian from the gradient and Hessian of log F
    /// (`papers/h2mc.md`).
    H2mc,
    /// mmlt: the Metropolis-adjusted Langevin step from the gradient of log F.
    Langevin,
}

/// H2MC's prior sigma and MALA's step tau at `--small-step-scale 1`, in primary-sample
/// units (dpt's sigma; a tau of the same size as the Gaussian kernel's sigma).
pub const GRADIENT_SIGMA: f64 = 0.01;

impl SmallStepKind {
    /// The kernel with its sizes (Kelemen's s1 and s2, the Gaussian's sigma) times `scale`;
    /// the gradient steps' primary-sample vectors only replay their start, with the
    /// Gaussian.
    pub fn kernel(self, scale: f32) -> SmallStep {
        match self {
            SmallStepKind::Kelemen => SmallStep::KELEMEN,
            SmallStepKind::Gaussian | SmallStepKind::H2mc | SmallStepKind::Langevin => {
                SmallStep::GAUSSIAN
            }
        }
        .scaled(scale)
    }

    pub fn is_gradient(self) -> bool {
        matches!(self, SmallStepKind::H2mc | SmallStepKind::Langevin)
    }

    pub fn name(self) -> &'static str {
        match self {
            SmallStepKind::Kelemen => "kelemen",
            SmallStepKind::Gaussian => "gaussian",
            SmallStepKind::H2mc => "h2mc",
            SmallStepKind::Langevin => "langevin",
        }
    }
}

impl PssmltSettings {
    /// The gradient-informed step the settings ask for, with its size: H2MC's prior sigma
    /// = 0.01 x scale and L = pi / 2 (dpt's defaults; on a Gaussian target L = pi / 2
    /// proposes the target itself), MALA's tau = 0.01 x scale.
    pub fn gradient_step(&self) -> Option<gradient::GradientStep> {
        let size = GRADIENT_SIGMA * self.small_step_scale as f64;
        match self.small_step {
            SmallStepKind::H2mc => Some(gradient::GradientStep::H2mc(gradient::H2mcParams {
                sigma: size,
                l: std::f64::consts::FRAC_PI_2,
            })),
            SmallStepKind::Langevin => Some(gradient::GradientStep::Langevin { tau: size }),
            _ => None,
        }
    }
}

/// What a pssmlt or mmlt render hands back.
pub struct Output {
    pub rendered: Rendered,
    pub stats: MltStats,
    pub debug: Option<DebugImages>,
    /// `--shard`: the figures every shard shares, this shard's groups' tallies (their
    /// films are `rendered.units`) and the render's number of groups.
    pub shard: Option<(Common, Vec<GroupTally>, usize)>,
}

/// The fixed inputs of one render.
struct Setup<'a> {
    scene: &'a Scene,
    run: &'a Run,
    ms: &'a MetropolisSettings,
    ps: &'a PssmltSettings,
    filter: Filter,
    window: RasterWindow,
    wh: (u32, u32),
}

/// Render with `pssmlt` (`Variant::Kelemen`) or `mmlt` (`Variant::Multiplexed`). Fails only
/// when the bootstrap finds no light.
pub fn render(
    scene: &Scene,
    run: &Run,
    ms: &MetropolisSettings,
    ps: &PssmltSettings,
    variant: Variant,
    progress: Progress,
    plan: &mut SnapshotPlan,
) -> Result<Output, String> {
    let start = Instant::now();
    let filter = Filter::new(run.filter);
    let setup = Setup {
        scene,
        run,
        ms,
        ps,
        window: RasterWindow::new(scene, filter.radius),
        filter,
        wh: (scene.camera.width, scene.camera.height),
    };
    let mut counters = Counters::default();
    let targets = targets(variant, run.max_depth);
    let boots = bootstrap_targets(&setup, &targets, &mut counters);
    let mut stats = bootstrap_stats(&boots);
    stats.bootstrap_seconds = start.elapsed().as_secs_f64();
    if !(stats.b > 0.0) {
        return Err(format!(
            "no light-carrying path found in {} bootstrap samples: the image would be black (try more --bootstrap)",
            stats.bootstrap_samples
        ));
    }
    let alloc = allocate_chains(&boots, ms.chains, ms.keep_groups, setup.ps.mmlt_alloc);
    let total_chains: usize = alloc.iter().sum();
    stats.chains = total_chains;
    let (mut groups, distinct_starts) =
        start_chains(&setup, &boots, &alloc, &mut counters, &mut stats);
    let b: f64 = boots.iter().map(|bt| bt.b).sum();
    stats.bootstrap_top_share = boots
        .iter()
        .map(|bt| crate::metropolis::top_share(&bt.f) * bt.b / b.max(f64::MIN_POSITIVE))
        .fold(0.0, f64::max);
    warn_about(&stats);

    let per_chain = mutations_per_chain(run, setup.wh, total_chains);
    let boot_figures: Vec<BootFigures> = boots.iter().map(BootFigures::of).collect();
    let refine = RefineSettings {
        large_step: ps.large_step as f64,
        kelemen_weights: ps.kelemen_weights,
        bootstrap_weight: ps.bootstrap_weight,
    };
    // A shard runs its own groups; the others keep their start states and no film.
    let mine = unit_range(run.shard, groups.len());
    let (done, was_interrupted) = run_rounds(
        per_chain,
        run,
        start,
        progress,
        &mut groups,
        |groups, its| {
            groups[mine.clone()]
                .par_iter_mut()
                .for_each(|g| g.run(scene, &targets, &setup.window, its, ps, run.max_depth))
        },
        |groups, done| {
            plan.at_boundary(start.elapsed().as_secs_f64(), || {
                snapshot_state(
                    &setup,
                    &boot_figures,
                    &refine,
                    groups,
                    &counters,
                    done,
                    total_chains,
                )
            })
        },
    );

    let bootstrap_seconds = std::mem::take(&mut stats.bootstrap_seconds);
    let common = Common {
        boots: boot_figures,
        distinct: distinct_starts,
        stats,
        counters,
        done,
        refine,
        alloc,
    };
    let tallies: Vec<GroupTally> = groups.iter().map(GroupTally::of).collect();
    if run.shard.is_some() {
        let total_units = groups.len();
        let films = groups.drain(mine.clone()).map(|g| g.film).collect();
        let rendered = shard_rendered(films, counters, setup.wh, start, was_interrupted);
        let mut stats = common.stats.clone();
        stats.bootstrap_seconds = bootstrap_seconds;
        return Ok(Output {
            rendered,
            stats,
            debug: None,
            shard: Some((common, tallies[mine].to_vec(), total_units)),
        });
    }
    let (refined, mut stats, counters) = finish::finish(&common, &tallies);
    stats.bootstrap_seconds = bootstrap_seconds;
    let (sum, layers, debug) = images(&setup, &groups, &refined, targets.len(), done);
    let scale = mutation_scale(setup.wh.0, setup.wh.1, done) as f64;
    let mut rendered = rendered(
        sum.image_f64(scale),
        layers,
        counters,
        stats.mutations,
        setup.wh,
        start,
        was_interrupted,
    );
    rendered.sums = vec![sum];
    Ok(Output {
        rendered,
        stats,
        debug,
        shard: None,
    })
}

/// The image's film sums (every group's film times its target's b_k, in group order), the batches of
/// `keep_groups` and the `--debug-images`, after `done` mutations per chain.
fn images(
    setup: &Setup,
    groups: &[Group],
    refined: &Refined,
    n_targets: usize,
    done: u64,
) -> (Film, Vec<Vec<Rgb>>, Option<DebugImages>) {
    let scale = mutation_scale(setup.wh.0, setup.wh.1, done) as f64;
    let sum = merged(groups, &refined.units, setup, None);
    let layers = if setup.ms.keep_groups {
        // Batch j: the j-th group of every target (each has GROUPS), a full estimate.
        (0..GROUPS)
            .map(|j| {
                merged(groups, &refined.units, setup, Some(j)).image_f64(scale * GROUPS as f64)
            })
            .collect()
    } else {
        Vec::new()
    };
    let chains: usize = groups.iter().map(|g| g.chains.len()).sum();
    let debug = setup.ms.debug_images.then(|| {
        debug_images(
            setup,
            groups,
            refined,
            n_targets,
            scale,
            done * chains as u64,
        )
    });
    (sum, layers, debug)
}

/// What the bootstrap and the chains' start found wrong.
fn warn_about(stats: &MltStats) {
    crate::metropolis::warn_top_share(stats.bootstrap_top_share, stats.chains);
    if !stats.depths_without_light.is_empty() {
        log::warn!(
            "no bootstrap sample carried light at depths {:?}; they are left out (more --bootstrap would find them)",
            stats.depths_without_light
        );
    }
    if stats.replay_mismatches > 0 {
        log::warn!(
            "{} chains did not reproduce their bootstrap value (inconsistent sampler)",
            stats.replay_mismatches
        );
    }
}

/// The targets: the whole BDPT estimate, or one per depth.
fn targets(variant: Variant, max_depth: u32) -> Vec<Target> {
    match variant {
        Variant::Kelemen => vec![Target::Pssmlt { max_depth }],
        Variant::Multiplexed => (0..=max_depth)
            .map(|depth| Target::Mmlt { depth })
            .collect(),
    }
}

/// One bootstrap per target, the samples shared out equally; or mmlt's all-strategies one.
fn bootstrap_targets(setup: &Setup, targets: &[Target], counters: &mut Counters) -> Vec<Bootstrap> {
    if setup.ps.mmlt_bootstrap == MmltBootstrap::Bdpt
        && matches!(targets.first(), Some(Target::Mmlt { .. }))
    {
        return Bootstrap::run_bdpt(
            setup.scene,
            setup.ms.bootstrap.max(1),
            setup.run.seed,
            &setup.window,
            setup.run.max_depth,
            counters,
        );
    }
    let per_target = (setup.ms.bootstrap / targets.len()).max(1);
    targets
        .iter()
        .enumerate()
        .map(|(i, &t)| {
            Bootstrap::run(
                setup.scene,
                t,
                i as u64,
                per_target,
                setup.run.seed,
                &setup.window,
                setup.run.max_depth,
                counters,
            )
        })
        .collect()
}

/// The bootstrap's figures: b = sum of b_k with its standard error, the dark depths.
fn bootstrap_stats(boots: &[Bootstrap]) -> MltStats {
    MltStats {
        bootstrap_samples: if boots.iter().any(|b| b.shared) {
            boots.first().map_or(0, |b| b.samples)
        } else {
            boots.iter().map(|b| b.samples).sum()
        },
        depths_without_light: boots
            .iter()
            .filter(|b| b.b == 0.0)
            .map(|b| b.target.depth())
            .collect(),
        b: boots.iter().map(|x| x.b).sum(),
        b_se: boots.iter().map(|x| x.b_se * x.b_se).sum::<f64>().sqrt(),
        ..Default::default()
    }
}

/// Chains per target in proportion to its weight under `rule` ([`MmltAlloc`]), at least one
/// where b_k > 0 ([`share_chains`]).
fn allocate_chains(
    boots: &[Bootstrap],
    chains: usize,
    keep_groups: bool,
    rule: MmltAlloc,
) -> Vec<usize> {
    let w: Vec<f64> = boots
        .iter()
        .map(|x| rule.weight(x.b, x.target.depth()))
        .collect();
    share_chains(&w, chains, keep_groups)
}

/// `chains` chains shared in proportion to the weights `w`, at least one per positive
/// weight, the rounding remainder handed to the heaviest deterministically; with
/// `keep_groups` a multiple of [`GROUPS`] each.
pub fn share_chains(w: &[f64], chains: usize, keep_groups: bool) -> Vec<usize> {
    let total: f64 = w.iter().sum();
    let live: Vec<usize> = (0..w.len()).filter(|&i| w[i] > 0.0).collect();
    let n_chains = chains.max(live.len());
    let mut alloc: Vec<usize> = w
        .iter()
        .map(|&wi| {
            if wi > 0.0 {
                ((wi / total) * n_chains as f64).floor() as usize
            } else {
                0
            }
        })
        .collect();
    for &i in &live {
        alloc[i] = alloc[i].max(1);
    }
    let mut order = live.clone();
    order.sort_by(|&a, &c| w[c].partial_cmp(&w[a]).unwrap().then(a.cmp(&c)));
    let mut k = 0;
    while alloc.iter().sum::<usize>() < n_chains {
        alloc[order[k % order.len()]] += 1;
        k += 1;
    }
    if keep_groups {
        // Every group gets the same share of every target, so each group's image is an
        // unbiased estimate of the whole (the batches of batch means).
        for a in alloc.iter_mut() {
            *a = a.div_ceil(GROUPS) * GROUPS;
        }
    }
    alloc
}

/// The groups with their chains, each started from a bootstrap sample chosen in proportion
/// to f and replayed (a replay that does not reproduce its f is counted in `stats`), and
/// per target the number of distinct start candidates its chains use.
fn start_chains(
    setup: &Setup,
    boots: &[Bootstrap],
    alloc: &[usize],
    counters: &mut Counters,
    stats: &mut MltStats,
) -> (Vec<Group>, Vec<usize>) {
    let (w, h) = setup.wh;
    let seed = setup.run.seed;
    let layout = group_layout(alloc, setup.ms.keep_groups);
    let mut groups: Vec<Group> = layout
        .iter()
        .map(|&(target, _)| Group {
            target,
            chains: Vec::new(),
            film: Film::new(w, h, setup.filter.clone()),
            counters: Counters::default(),
            large_f: SampleSums::default(),
            small: (0, 0),
            large: (0, 0),
            strategy_change: (0, 0),
            region_sum: vec![0.0; REGIONS * REGIONS],
            region_sq: vec![0.0; REGIONS * REGIONS],
            scratch_region: Vec::new(),
            visits: setup.ms.debug_images.then(|| vec![0.0; (w * h) as usize]),
            gradient: Default::default(),
        })
        .collect();
    let mut chain_id = 0usize;
    let mut scratch = BdptScratch::new(setup.run.max_depth);
    let mut first_group = 0;
    let mut starts: Vec<Vec<usize>> = vec![Vec::new(); alloc.len()];
    for (ti, &n) in alloc.iter().enumerate() {
        let boot = &boots[ti];
        let gn = layout.iter().filter(|g| g.0 == ti).count();
        for j in 0..n {
            let mut rng =
                Xoshiro256PlusPlus::seed_from_u64(hash_u64(&[seed, 0xC4A1, chain_id as u64]));
            let idx = boot
                .choose(to_unit_f32(rng.next_u64()))
                .expect("target with b > 0 has a start state");
            starts[ti].push(idx);
            let start = boot.start(seed, idx);
            let mut sampler = PrimarySample::new(
                start.seed,
                setup.ps.large_step,
                setup.ps.small_step.kernel(setup.ps.small_step_scale),
            );
            let mut current = Contributions::default();
            evaluate(
                setup.scene,
                boot.target,
                &setup.window,
                &mut PlaceStrategy::new(&mut sampler, start.strategy),
                &mut scratch,
                counters,
                &mut current,
            );
            let grad = setup.ps.gradient_step().map(|step| {
                let env = gradient::Env {
                    ctx: replay::Context {
                        scene: setup.scene,
                        window: &setup.window,
                        depth: boot.target.depth(),
                    },
                    target: boot.target,
                    step,
                    large_step: setup.ps.large_step,
                };
                let mut gs =
                    gradient::State::new(&sampler, hash_u64(&[seed, 0x6AD1, chain_id as u64]));
                let tally = &mut groups[first_group + j % gn.max(1)].gradient;
                gs.start(&env, &scratch, &current, tally);
                Box::new(gs)
            });
            sampler.reseed(hash_u64(&[seed, 0x5EED, chain_id as u64]));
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
                grad,
            });
            chain_id += 1;
        }
        first_group += gn;
    }
    let distinct = starts
        .iter_mut()
        .map(|v| {
            v.sort_unstable();
            v.dedup();
            v.len()
        })
        .collect();
    (groups, distinct)
}

/// The image and figures after `done` mutations per chain (a `--snapshots` budget passed):
/// the groups' films merged in order and normalised as at the end (with b_k as refined so
/// far).
fn snapshot_state(
    setup: &Setup,
    boots: &[BootFigures],
    refine: &RefineSettings,
    groups: &[Group],
    counters: &Counters,
    done: u64,
    total_chains: usize,
) -> State {
    let tallies: Vec<GroupTally> = groups.iter().map(GroupTally::of).collect();
    let units = Refined::new(boots, &tallies, refine, done * total_chains as u64).units;
    let film = merged(groups, &units, setup, None);
    let pixels = film.image_f64(mutation_scale(setup.wh.0, setup.wh.1, done) as f64);
    round_state(pixels, counters, groups, done)
}

/// `--debug-images`: per-target films merged in group order; visits per pixel relative to
/// the mean (1 = the chains' time spread uniformly).
fn debug_images(
    setup: &Setup,
    groups: &[Group],
    refined: &Refined,
    n_targets: usize,
    scale: f64,
    mutations: u64,
) -> DebugImages {
    let (w, h) = setup.wh;
    let per_target = (0..n_targets)
        .map(|t| {
            let units: Vec<f64> = refined
                .units
                .iter()
                .enumerate()
                .map(|(i, &u)| if i == t { u } else { 0.0 })
                .collect();
            merged(groups, &units, setup, None).image_f64(scale)
        })
        .collect();
    let mut visits = vec![0.0f32; (w * h) as usize];
    for g in groups {
        if let Some(v) = &g.visits {
            for (a, b) in visits.iter_mut().zip(v) {
                *a += b;
            }
        }
    }
    let mean_visits = (mutations as f64 / (w as f64 * h as f64)).max(1e-30) as f32;
    DebugImages {
        per_target,
        visits: visits.iter().map(|v| Rgb::splat(v / mean_visits)).collect(),
        group_visits: Vec::new(),
    }
}

/// The groups' films added in group order, each times `units[its target]`; with `batch`,
/// only the groups that are that batch's (the j-th group of each target).
fn merged(groups: &[Group], units: &[f64], setup: &Setup, batch: Option<usize>) -> Film {
    let (w, h) = setup.wh;
    let mut film = Film::new(w, h, setup.filter.clone());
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

/// The film sums of a merge: the groups' films, read in group order by `next_film`, added
/// as [`merged`] adds them.
pub fn merge_sum(
    groups: &[GroupTally],
    units: &[f64],
    (w, h): (u32, u32),
    next_film: &mut dyn FnMut(&mut Film) -> anyhow::Result<()>,
) -> anyhow::Result<Film> {
    let mut sum = Film::new(
        w,
        h,
        crate::filter::Filter::new(crate::filter::FilterKind::Box),
    );
    let mut film = sum.clone();
    for g in groups {
        next_film(&mut film)?;
        finish::add_group(&mut sum, g, &film, units);
    }
    Ok(sum)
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

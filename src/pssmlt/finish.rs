//! The end of a pssmlt or mmlt render, from figures alone: each chain group's [`GroupTally`]
//! and the [`Common`] figures of the bootstrap and the chains' allocation give b_k refined,
//! the statistics and the scale of every group's film. The unsharded render and
//! `mlt merge` (from the groups of several shards) both end here, so their statistics
//! and images agree bit for bit.

use super::bootstrap::Bootstrap;
use super::chain::Group;
use super::eval::{Target, strategies_at};
use super::refined::Refined;
use crate::film::Film;
use crate::metropolis::{MltStats, REGIONS, SampleSums, TargetStats, effective_sample_size};
use crate::path::Counters;
use serde::{Deserialize, Serialize};

/// A target's bootstrap, as the end of the render uses it.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct BootFigures {
    pub depth: u32,
    pub b: f64,
    pub b_se: f64,
    pub samples: usize,
    /// Start candidates that carried light.
    pub start_candidates: usize,
    /// How many large steps one bootstrap sample stands for, before `--bootstrap-weight`:
    /// n_k for mmlt's all-strategies bootstrap, 1 otherwise (see [`Refined`]).
    #[serde(default = "one")]
    pub strategies: usize,
}

fn one() -> usize {
    1
}

impl BootFigures {
    pub fn of(b: &Bootstrap) -> Self {
        Self {
            depth: b.target.depth(),
            b: b.b,
            b_se: b.b_se,
            samples: b.samples,
            start_candidates: b.f.iter().filter(|&&f| f > 0.0).count(),
            strategies: match b.target {
                Target::Mmlt { depth } if b.shared => strategies_at(depth),
                _ => 1,
            },
        }
    }
}

/// What refining b_k reads of the settings (`Refined`).
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct RefineSettings {
    pub large_step: f64,
    pub kelemen_weights: bool,
    pub bootstrap_weight: f64,
}

/// The figures every shard of a render computes alike: the bootstrap's, the chains'
/// allocation and start, the counters spent on them, and the mutations per chain.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Common {
    pub boots: Vec<BootFigures>,
    /// Chains per target, and the distinct start candidates they use.
    pub alloc: Vec<usize>,
    pub distinct: Vec<usize>,
    /// The statistics as the bootstrap and the start left them (bootstrap seconds apart).
    pub stats: MltStats,
    pub counters: Counters,
    pub done: u64,
    pub refine: RefineSettings,
}

/// A chain group's figures (all but its chains and its film).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct GroupTally {
    pub target: usize,
    pub chains: usize,
    pub counters: Counters,
    pub large_f: SampleSums,
    pub small: (u64, u64),
    pub large: (u64, u64),
    pub strategy_change: (u64, u64),
    pub region_sum: Vec<f64>,
    pub region_sq: Vec<f64>,
    #[serde(default)]
    pub gradient: super::gradient::GradientTally,
}

impl GroupTally {
    pub fn of(g: &Group) -> Self {
        Self {
            target: g.target,
            chains: g.chains.len(),
            counters: g.counters,
            large_f: g.large_f,
            small: g.small,
            large: g.large,
            strategy_change: g.strategy_change,
            region_sum: g.region_sum.clone(),
            region_sq: g.region_sq.clone(),
            gradient: g.gradient,
        }
    }
}

/// b_k refined, the statistics and the counters at the end, from the groups' tallies in
/// group order.
pub fn finish(common: &Common, groups: &[GroupTally]) -> (Refined, MltStats, Counters) {
    let mut stats = common.stats.clone();
    let mut counters = common.counters;
    let mutations = common.done * common.alloc.iter().sum::<usize>() as u64;
    let refined = Refined::new(&common.boots, groups, &common.refine, mutations);
    chain_stats(
        &mut stats,
        groups,
        &common.alloc,
        common.done,
        &mut counters,
    );
    refined_stats(&mut stats, common, groups, &refined);
    (refined, stats, counters)
}

/// Add group `g`'s film to the image's sums, times its target's unit (`Refined::units`);
/// in group order from a zero film, this is the image's one order of additions.
pub fn add_group(sum: &mut Film, g: &GroupTally, film: &Film, units: &[f64]) {
    if units[g.target] != 0.0 {
        sum.add_film_scaled(film, units[g.target]);
    }
}

/// The groups' step counts, acceptance and batch-means ESS into `stats`; their counters
/// into `counters`.
fn chain_stats(
    stats: &mut MltStats,
    groups: &[GroupTally],
    alloc: &[usize],
    done: u64,
    counters: &mut Counters,
) {
    let mut rs = vec![0.0f64; REGIONS * REGIONS];
    let mut rq = vec![0.0f64; REGIONS * REGIONS];
    let mut region_groups: Vec<(Vec<f64>, u64)> = Vec::new();
    // The batch-means ESS over the groups of the target with the most chains (exchangeable
    // batches; for pssmlt, every group).
    let ess_target = (0..alloc.len()).max_by_key(|&i| (alloc[i], usize::MAX - i));
    for g in groups {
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
            region_groups.push((g.region_sum.clone(), g.chains as u64 * done));
        }
    }
    let ess_mutations = ess_target.map_or(0, |t| alloc[t] as u64 * done);
    let total_chains: usize = alloc.iter().sum();
    stats.mutations = done * total_chains as u64;
    stats.mutations_per_chain = done;
    stats.acceptance_small = stats.small_accepted as f64 / stats.small_steps.max(1) as f64;
    stats.acceptance_large = stats.large_accepted as f64 / stats.large_steps.max(1) as f64;
    let steps = stats.small_steps + stats.large_steps;
    stats.acceptance = (stats.small_accepted + stats.large_accepted) as f64 / steps.max(1) as f64;
    stats.effective_sample_size = effective_sample_size(&rs, &rq, &region_groups, ess_mutations);
    let mut t = super::gradient::GradientTally::default();
    for g in groups {
        t.add(&g.gradient);
    }
    if t.chain_nanos > 0 {
        let ratio = |a: u64, n: u64| a as f64 / n.max(1) as f64;
        stats.gradient = Some(crate::metropolis::GradientStats {
            steps: t.steps.0,
            acceptance: ratio(t.steps.1, t.steps.0),
            no_derivative_steps: t.no_derivatives.0,
            no_derivative_acceptance: ratio(t.no_derivatives.1, t.no_derivatives.0),
            isotropic_share: ratio(t.isotropic, t.steps.0),
            left_cube: t.left_cube,
            layout_changed: t.layout_changed,
            derivative_evals: t.derivative_evals,
            derivative_time_share: ratio(t.derivative_nanos, t.chain_nanos),
            derivative_seconds_each: ratio(t.derivative_nanos, t.derivative_evals) * 1e-9,
        });
    }
}

/// b and b_k as refined by the large steps into `stats` (the bootstrap's kept beside them),
/// with the per-target figures.
fn refined_stats(stats: &mut MltStats, common: &Common, groups: &[GroupTally], refined: &Refined) {
    let (boots, alloc, done) = (&common.boots, &common.alloc, common.done);
    stats.b_bootstrap = stats.b;
    stats.b_se_bootstrap = stats.b_se;
    stats.b = refined.b.iter().sum();
    stats.b_se = refined.b_se.iter().map(|s| s * s).sum::<f64>().sqrt();
    stats.b_samples = refined.samples.iter().sum();
    let mut acc = vec![[0u64; 6]; boots.len()];
    for g in groups {
        let a = &mut acc[g.target];
        a[0] += g.small.0;
        a[1] += g.small.1;
        a[2] += g.large.0;
        a[3] += g.large.1;
        a[4] += g.strategy_change.0;
        a[5] += g.strategy_change.1;
    }
    let ratio = |a: u64, n: u64| a as f64 / n.max(1) as f64;
    stats.targets = boots
        .iter()
        .zip(alloc)
        .enumerate()
        .map(|(i, (bt, &n))| TargetStats {
            acceptance_small: ratio(acc[i][1], acc[i][0]),
            acceptance_large: ratio(acc[i][3], acc[i][2]),
            strategy_changes: acc[i][4],
            acceptance_strategy_change: ratio(acc[i][5], acc[i][4]),
            start_candidates: bt.start_candidates,
            distinct_starts: common.distinct[i],
            depth: bt.depth,
            b: refined.b[i],
            b_se: refined.b_se[i],
            b_bootstrap: bt.b,
            b_se_bootstrap: bt.b_se,
            b_samples: refined.samples[i],
            chains: n,
            mutations: n as u64 * done,
        })
        .collect();
}

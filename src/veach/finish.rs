//! The end of a veach (or fused) render, from figures alone: each chain group's
//! [`GroupTally`] and the [`Common`] figures of the bootstrap and the mixture give the
//! statistics; the image is the groups' films added in group order, plus the direct pass.
//! The unsharded render and `mlt merge` both end here, so they agree bit for bit.

use super::normaliser;
use super::params::Mutation;
use super::stats::{CheckStats, VeachStats};
use crate::metropolis::{MltStats, RegionSums, SampleSums, effective_sample_size};
use crate::path::Counters;
use serde::{Deserialize, Serialize};

/// The figures every shard of a render computes alike.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Common {
    /// The statistics as the bootstrap left them (bootstrap seconds apart).
    pub stats: MltStats,
    /// The mixture's probabilities (f32 bits: exact) and what it switched off.
    pub p_bits: [u32; Mutation::COUNT],
    pub switched_off: Vec<String>,
    pub n_chains: usize,
    pub done: u64,
    /// Counters of the bootstrap and the chains' start.
    pub counters: Counters,
    /// `--direct separate`: a direct pass of this many samples per pixel is added.
    pub direct_spp: Option<u32>,
    /// The normaliser's fixed part (estimator, r0, the bootstrap's terms).
    pub norm: normaliser::Base,
}

impl Common {
    /// The statistics of the mixture before any chain ran.
    pub fn base_stats(&self) -> VeachStats {
        let mut v = VeachStats::new(self.p_bits.map(f32::from_bits));
        v.switched_off = self
            .switched_off
            .iter()
            .filter_map(|n| Mutation::ALL.iter().find(|m| m.name() == n))
            .map(|m| m.name())
            .collect();
        v
    }
}

/// A chain group's figures (all but its chains and its film).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct GroupTally {
    pub chains: usize,
    pub counters: Counters,
    pub b_samples: SampleSums,
    /// The group's interleaved BDPT samples and chain states, for b.
    pub norm: normaliser::Tally,
    /// Per image region, the iterations' splatted luminance (the ESS's batches).
    pub regions: RegionSums,
    /// Per mutation (in [`Mutation::ALL`] order): proposed, not applicable, rejected
    /// early, accepted; and the sum of acceptance probabilities.
    pub counts: Vec<[u64; 4]>,
    pub a_sum: Vec<f64>,
    pub depth_counts: Vec<u64>,
    pub none_applicable: u64,
    pub check: Option<CheckStats>,
    /// fused: primary-sample steps that reused / redrew the auxiliaries.
    #[serde(default)]
    pub pss: [u64; 2],
    #[serde(default)]
    pub manifold: super::stats::ManifoldStats,
}

impl GroupTally {
    pub fn of(
        chains: usize,
        counters: Counters,
        b_samples: SampleSums,
        norm: normaliser::Tally,
        regions: RegionSums,
        s: &VeachStats,
    ) -> Self {
        Self {
            chains,
            counters,
            b_samples,
            norm,
            regions,
            counts: s
                .mutations
                .iter()
                .map(|m| [m.proposed, m.not_applicable, m.rejected_early, m.accepted])
                .collect(),
            a_sum: s.mutations.iter().map(|m| m.a_sum).collect(),
            depth_counts: s.depth_counts.clone(),
            none_applicable: s.none_applicable,
            check: s.check,
            pss: [s.pss_reused, s.pss_refreshed],
            manifold: s.manifold,
        }
    }

    /// The group's statistics, as [`VeachStats::add`] reads them.
    fn stats(&self, base: &VeachStats) -> VeachStats {
        let mut v = base.clone();
        for ((m, c), a) in v.mutations.iter_mut().zip(&self.counts).zip(&self.a_sum) {
            [m.proposed, m.not_applicable, m.rejected_early, m.accepted] = *c;
            m.a_sum = *a;
        }
        v.depth_counts = self.depth_counts.clone();
        v.none_applicable = self.none_applicable;
        [v.pss_reused, v.pss_refreshed] = self.pss;
        v.manifold = self.manifold;
        v.check = self.check.map(|mut c| {
            // Names are not stored: a mutation has one where it was checked.
            for (e, m) in c.by_mutation.iter_mut().zip(Mutation::ALL) {
                e.name = if e.checked > 0 { m.name() } else { "" };
            }
            c
        });
        v
    }
}

/// The statistics and counters at the end, from the groups' tallies in group order; the
/// direct pass's counters and samples per pixel (when there is one) are `direct`.
pub fn finish(
    common: &Common,
    groups: &[GroupTally],
    direct: Option<(Counters, u32)>,
) -> (MltStats, VeachStats, Counters) {
    let mut counters = common.counters;
    let base = common.base_stats();
    let mut vstats = base.clone();
    if let Some((c, spp)) = direct {
        counters.add(&c);
        vstats.direct_spp = Some(spp);
    }
    let mut regenerated = SampleSums::default();
    for g in groups {
        counters.add(&g.counters);
        vstats.add(&g.stats(&base));
        regenerated.merge(&g.b_samples);
    }
    vstats.finish();
    // The mean of the chains' whole-path regenerations (`MutationContext::b_sample`: each
    // an unbiased estimate of b given the current path, so their mean is one too), its
    // standard error and count. A diagnostic, not the normaliser: its weights 1 / pa1(ka)
    // make it noisier than the BDPT bootstrap (on the Cornell box at the defaults, pooling
    // the two raised b's standard error from 0.11% to 0.36%), and a difference beyond both
    // errors would say that the chain's path space and the bootstrap's differ.
    let (b, se) = regenerated.mean_se();
    (
        vstats.b_regenerated,
        vstats.b_se_regenerated,
        vstats.b_regenerated_samples,
    ) = (b, se, regenerated.n);
    let tallies: Vec<normaliser::Tally> = groups.iter().map(|g| g.norm).collect();
    let norm = normaliser::estimate(&common.norm, &tallies);
    let mut stats = common.stats.clone();
    (stats.b, stats.b_se) = (norm.b, norm.b_se);
    stats.b_samples = norm.bootstrap_samples + norm.interleaved_samples;
    vstats.normaliser = norm;
    stats.mutations = common.done * common.n_chains as u64;
    stats.mutations_per_chain = common.done;
    stats.acceptance = vstats.accepted() as f64 / stats.mutations.max(1) as f64;
    stats.effective_sample_size = ess(groups, common.done);
    (stats, vstats, counters)
}

/// The batch-means effective sample size of the image-region means, the chain groups as
/// batches ([`effective_sample_size`]); 0 with fewer than two groups that ran.
fn ess(groups: &[GroupTally], done: u64) -> f64 {
    let mut all = RegionSums::default();
    let mut batches = Vec::new();
    for g in groups.iter().filter(|g| g.chains > 0) {
        all.add(&g.regions);
        batches.push((g.regions.sum.clone(), g.chains as u64 * done));
    }
    let n = batches.iter().map(|b| b.1).sum();
    effective_sample_size(&all.sum, &all.sq, &batches, n)
}

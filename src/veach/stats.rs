//! What a `veach` run reports (the stats JSON's `mlt.veach`): per mutation, how many were
//! proposed, lost before evaluation and accepted; the chain's time per path depth; the
//! `--check` results.

use super::params::Mutation;
use serde::Serialize;

/// One mutation type's counts.
#[derive(Clone, Debug, Default, Serialize)]
pub struct MutationStats {
    pub name: &'static str,
    /// Its share of the fixed mixture after switching off what cannot apply.
    pub probability: f64,
    /// Times it was chosen.
    pub proposed: u64,
    /// The current path did not have its form (counted as a rejection).
    pub not_applicable: u64,
    /// Lost before the acceptance test: a sample absorbed, a ray escaped, the form changed,
    /// the connection blocked, zero contribution.
    pub rejected_early: u64,
    pub accepted: u64,
    /// Sum of the acceptance probabilities of evaluated proposals.
    #[serde(skip)]
    pub a_sum: f64,
    /// accepted / proposed.
    pub acceptance: f64,
    /// Mean acceptance probability of the proposals that reached the test.
    pub mean_a: f64,
}

/// `--check`: proposals whose acceptance ratio was recomputed from scratch.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct CheckStats {
    pub checked: u64,
    /// Proposals whose factored ratio disagreed with the direct one by more than 1e-3
    /// (relative), or that changed vertices outside the mutated range.
    pub mismatches: u64,
    pub max_relative_error: f64,
    /// Proposals whose reverse move has zero density (acceptance 0): there should be none.
    pub zero_reverse: u64,
    /// Of the checked proposals, those whose x or y has a delta (specular) vertex.
    pub checked_delta: u64,
    /// Proposals whose error exceeded 1e-3 but stayed within what f32 roundoff can do at
    /// their grazing delta vertices (a refraction near the critical angle), not counted as
    /// mismatches.
    pub ill_conditioned: u64,
    /// Proposals the direct evaluation could not judge (not finite, f(x) zero): there
    /// should be none.
    pub unchecked: u64,
    /// The same counts per mutation, in the order of [`Mutation::ALL`].
    pub by_mutation: [MutationCheck; Mutation::COUNT],
}

/// One mutation's part of [`CheckStats`].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct MutationCheck {
    /// Not read back from a shard file (a `&'static str`): `veach::finish` restores it.
    #[serde(skip_deserializing)]
    pub name: &'static str,
    pub checked: u64,
    pub checked_delta: u64,
    pub mismatches: u64,
    pub ill_conditioned: u64,
    pub max_relative_error: f64,
}

impl CheckStats {
    /// Count a checked proposal of mutation `m` with relative error `err` (infinite: the
    /// kept vertices changed); `delta`: its paths have a delta vertex; `cond`: the relative
    /// error f32 roundoff can explain at its delta vertices.
    pub fn record(&mut self, m: Mutation, delta: bool, err: f64, cond: f64) {
        let i = m.index();
        let ill = err > 1e-3 && err <= 1e-3 + cond;
        let bad = !(err <= 1e-3) && !ill;
        let e = &mut self.by_mutation[i];
        e.name = m.name();
        for (checked, checked_delta, mismatches, ill_conditioned, max) in [
            (
                &mut self.checked,
                &mut self.checked_delta,
                &mut self.mismatches,
                &mut self.ill_conditioned,
                &mut self.max_relative_error,
            ),
            (
                &mut e.checked,
                &mut e.checked_delta,
                &mut e.mismatches,
                &mut e.ill_conditioned,
                &mut e.max_relative_error,
            ),
        ] {
            *checked += 1;
            *checked_delta += delta as u64;
            *mismatches += bad as u64;
            *ill_conditioned += ill as u64;
            if err.is_finite() {
                *max = max.max(err);
            }
        }
    }

    pub fn add(&mut self, o: &CheckStats) {
        self.checked += o.checked;
        self.mismatches += o.mismatches;
        self.max_relative_error = self.max_relative_error.max(o.max_relative_error);
        self.zero_reverse += o.zero_reverse;
        self.checked_delta += o.checked_delta;
        self.unchecked += o.unchecked;
        self.ill_conditioned += o.ill_conditioned;
        for (a, b) in self.by_mutation.iter_mut().zip(&o.by_mutation) {
            if a.name.is_empty() {
                a.name = b.name;
            }
            a.checked += b.checked;
            a.checked_delta += b.checked_delta;
            a.mismatches += b.mismatches;
            a.ill_conditioned += b.ill_conditioned;
            a.max_relative_error = a.max_relative_error.max(b.max_relative_error);
        }
    }

    /// The counts of mutation `m`.
    pub fn of(&self, m: Mutation) -> MutationCheck {
        let i = m.index();
        MutationCheck {
            name: m.name(),
            ..self.by_mutation[i]
        }
    }
}

/// The manifold perturbation's figures: its walks (forward and back), the proposals whose
/// light-side retrace did not end at the eye chain's new vertex, and those whose walk back
/// did not return the current path's chain (not reversible: rejected).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct ManifoldStats {
    pub walks: crate::path::manifold::WalkTally,
    pub unmatched: u64,
    pub irreversible: u64,
    /// Proposals whose chain holds a glossy vertex treated as specular
    /// (`--manifold-glossy on`).
    #[serde(default)]
    pub glossy_chains: u64,
    /// Proposals whose light chain was empty: a glossy eye chain's new x_d connected to
    /// x_e.
    #[serde(default)]
    pub connections: u64,
    /// Proposals started from the light end (`--manifold-start light` or `both`).
    #[serde(default)]
    pub light_starts: u64,
}

impl ManifoldStats {
    /// Add a thread's counts.
    pub fn add(&mut self, m: &super::manifold::ManifoldScratch) {
        self.walks.add(&m.walks);
        self.unmatched += m.unmatched;
        self.irreversible += m.irreversible;
        self.glossy_chains += m.glossy_chains;
        self.connections += m.connections;
        self.light_starts += m.light_starts;
    }

    pub fn merge(&mut self, o: &ManifoldStats) {
        self.walks.add(&o.walks);
        self.unmatched += o.unmatched;
        self.irreversible += o.irreversible;
        self.glossy_chains += o.glossy_chains;
        self.connections += o.connections;
        self.light_starts += o.light_starts;
    }
}

/// The Veach-specific part of the statistics.
#[derive(Clone, Debug, Default, Serialize)]
pub struct VeachStats {
    pub mutations: Vec<MutationStats>,
    /// Mutations that can never apply to this scene, switched off at start.
    pub switched_off: Vec<&'static str>,
    /// Share of the chains' iterations spent at each path depth (index = bounces).
    pub time_share_by_depth: Vec<f64>,
    #[serde(skip)]
    pub depth_counts: Vec<u64>,
    pub check: Option<CheckStats>,
    /// `--direct separate`: samples per pixel of the direct pass.
    pub direct_spp: Option<u32>,
    /// `--mutation-select applicable`: iterations at which no mutation of the mixture
    /// applied to the current path (the chain stayed).
    pub none_applicable: u64,
    /// Of all iterations, the share whose proposal was accepted.
    pub acceptance: f64,
    /// fused: primary-sample steps that took the auxiliaries (u, F(u)) the last such step
    /// left, and steps that redrew them by inverting and tracing x (`--fused-refresh`).
    pub pss_reused: u64,
    pub pss_refreshed: u64,
    /// The manifold perturbation's walks and rejections ([`ManifoldStats`]).
    pub manifold: ManifoldStats,
    /// b as the bidirectional mutations that regenerated the whole path estimate it (each
    /// such attempt is an independent unbiased sample given the current path), its
    /// standard error and the attempts: a check of the bootstrap's b, not the normaliser.
    pub b_regenerated: f64,
    pub b_se_regenerated: f64,
    pub b_regenerated_samples: u64,
    /// The normaliser: the estimate the image is scaled by and its parts (issue 28).
    pub normaliser: super::normaliser::Estimate,
}

impl VeachStats {
    pub fn new(probabilities: [f32; Mutation::COUNT]) -> Self {
        Self {
            mutations: Mutation::ALL
                .iter()
                .zip(probabilities)
                .map(|(m, p)| MutationStats {
                    name: m.name(),
                    probability: p as f64,
                    ..Default::default()
                })
                .collect(),
            ..Default::default()
        }
    }

    /// Mutations accepted, all kinds together.
    pub fn accepted(&self) -> u64 {
        self.mutations.iter().map(|m| m.accepted).sum()
    }

    pub fn add(&mut self, o: &VeachStats) {
        for (a, b) in self.mutations.iter_mut().zip(&o.mutations) {
            a.proposed += b.proposed;
            a.not_applicable += b.not_applicable;
            a.rejected_early += b.rejected_early;
            a.accepted += b.accepted;
            a.a_sum += b.a_sum;
        }
        if self.depth_counts.len() < o.depth_counts.len() {
            self.depth_counts.resize(o.depth_counts.len(), 0);
        }
        for (a, b) in self.depth_counts.iter_mut().zip(&o.depth_counts) {
            *a += b;
        }
        self.none_applicable += o.none_applicable;
        self.pss_reused += o.pss_reused;
        self.manifold.merge(&o.manifold);
        self.pss_refreshed += o.pss_refreshed;
        if let Some(oc) = o.check {
            self.check.get_or_insert_with(CheckStats::default).add(&oc);
        }
    }

    /// Turn the counts into the reported ratios.
    pub fn finish(&mut self) {
        for m in &mut self.mutations {
            m.acceptance = m.accepted as f64 / m.proposed.max(1) as f64;
            let evaluated = m.proposed - m.not_applicable - m.rejected_early;
            m.mean_a = m.a_sum / evaluated.max(1) as f64;
        }
        let total: u64 = self.depth_counts.iter().sum();
        let accepted: u64 = self.mutations.iter().map(|m| m.accepted).sum();
        self.acceptance = accepted as f64 / total.max(1) as f64;
        self.time_share_by_depth = self
            .depth_counts
            .iter()
            .map(|&c| c as f64 / total.max(1) as f64)
            .collect();
    }
}

//! What an MLT run reports: per-target figures, the whole run's statistics, debug images,
//! and the batch-means effective sample size.

use crate::color::Rgb;
use serde::Serialize;

/// `--debug-images`: the image of each target (one per depth in mmlt) and the visit density.
#[derive(Clone, Debug)]
pub struct DebugImages {
    pub per_target: Vec<Vec<Rgb>>,
    pub visits: Vec<Rgb>,
    /// veach: each chain group's visits per pixel (counts; independent batches).
    pub group_visits: Vec<Vec<f32>>,
}

/// Per-depth figures of MMLT (or the single target of PSSMLT, depth = max depth).
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct TargetStats {
    pub depth: u32,
    /// b_k and its standard error refined by the large steps of the depth's chains (what the
    /// image is normalised by; see `Refined`), and from the bootstrap alone; the samples
    /// behind `b` (bootstrap and large steps).
    pub b: f64,
    pub b_se: f64,
    pub b_bootstrap: f64,
    pub b_se_bootstrap: f64,
    pub b_samples: u64,
    pub chains: usize,
    pub mutations: u64,
    /// pssmlt, mmlt: acceptance of the target's small and large steps; small steps that
    /// changed the strategy (mmlt) and their acceptance.
    pub acceptance_small: f64,
    pub acceptance_large: f64,
    pub strategy_changes: u64,
    pub acceptance_strategy_change: f64,
    /// Bootstrap start candidates that carried light, and the distinct ones the chains
    /// started from.
    pub start_candidates: usize,
    pub distinct_starts: usize,
}

/// What an MLT run reports (added to the stats file).
#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct MltStats {
    pub chains: usize,
    pub bootstrap_samples: usize,
    /// Depths (mmlt) where no bootstrap sample carried light: they get no chain, so their
    /// light (if any) is missing from the image. Reported as a warning too.
    pub depths_without_light: Vec<u32>,
    pub mutations: u64,
    pub mutations_per_chain: u64,
    /// b = sum of b_k with its standard error: pssmlt and mmlt refine it with every large
    /// step (an independent sample); veach's is the bootstrap's.
    pub b: f64,
    pub b_se: f64,
    /// b and its standard error from the bootstrap alone, and the samples behind `b`.
    pub b_bootstrap: f64,
    pub b_se_bootstrap: f64,
    pub b_samples: u64,
    pub targets: Vec<TargetStats>,
    pub small_steps: u64,
    pub small_accepted: u64,
    pub large_steps: u64,
    pub large_accepted: u64,
    /// Accepted over proposed mutations, all kinds together.
    pub acceptance: f64,
    /// pssmlt, mmlt: the acceptance of small and of large steps (veach: 0, it has none).
    pub acceptance_small: f64,
    pub acceptance_large: f64,
    /// Chains whose start state did not reproduce its bootstrap value (a sampler bug).
    pub replay_mismatches: u64,
    /// Median over image regions of N sigma^2_iid / sigma^2_batch-means (groups as batches).
    pub effective_sample_size: f64,
    pub bootstrap_seconds: f64,
    /// The largest share of b that chains start with on one bootstrap sample: over targets,
    /// (b_k / b) max_i f_i / sum_i f_i ([`top_share`]). Chains are drawn in proportion to
    /// f, so about this share of the chains start on that one path, and the image keeps
    /// that share of its energy there for as long as they stay (a rare path of large f,
    /// which no nearby proposal matches, can hold them for the whole run). Warned about
    /// above [`TOP_SHARE_WARNING`].
    #[serde(default)]
    pub bootstrap_top_share: f64,
    /// mmlt with `--small-step h2mc` or `langevin`: what the gradient-informed steps did.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub gradient: Option<GradientStats>,
}

/// The gradient-informed small steps' figures (issue 30, `papers/h2mc.md`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, serde::Deserialize)]
pub struct GradientStats {
    /// Small steps from states with derivatives, and their acceptance.
    pub steps: u64,
    pub acceptance: f64,
    /// Small steps from states without (the isotropic step of every coordinate: an
    /// environment light, too many variables, none continuous), and their acceptance.
    pub no_derivative_steps: u64,
    pub no_derivative_acceptance: f64,
    /// Share of the steps with derivatives whose Hessian was too flat to shape them (H2MC:
    /// the isotropic prior alone).
    pub isotropic_share: f64,
    /// Proposals rejected for leaving the unit cube, and for reaching a state whose
    /// variables differ (the reverse kernel cannot return).
    pub left_cube: u64,
    pub layout_changed: u64,
    /// Derivative evaluations, their share of the chains' time and their mean cost.
    pub derivative_evals: u64,
    pub derivative_time_share: f64,
    pub derivative_seconds_each: f64,
}

/// `bootstrap_top_share` above which a render warns: 1% of the image's energy on one path.
pub const TOP_SHARE_WARNING: f64 = 0.01;

/// max_i f_i / sum_i f_i of a bootstrap's start weights (0 when they sum to 0).
pub fn top_share(f: &[f32]) -> f64 {
    let sum: f64 = f.iter().map(|&v| v as f64).sum();
    let top = f.iter().fold(0.0f32, |a, &v| a.max(v)) as f64;
    if sum > 0.0 { top / sum } else { 0.0 }
}

/// The warning for a `bootstrap_top_share` of `share` with `chains` chains, if it is due.
pub fn warn_top_share(share: f64, chains: usize) {
    if share > TOP_SHARE_WARNING {
        log::warn!(
            "one bootstrap path holds {:.1}% of b: about {:.0} of the {chains} chains start on it, and the image keeps that energy there while they stay (more --bootstrap spreads it)",
            100.0 * share,
            share * chains as f64
        );
    }
}

/// The image region ([`super::REGIONS`] per side) of raster point `r` in a `w` x `h` image.
pub fn region_of(r: glam::Vec2, w: f32, h: f32) -> usize {
    let n = super::REGIONS as isize;
    let x = ((r.x / w * n as f32) as isize).clamp(0, n - 1) as usize;
    let y = ((r.y / h * n as f32) as isize).clamp(0, n - 1) as usize;
    y * super::REGIONS + x
}

/// Per image region: the sums and sums of squares of each iteration's splatted luminance,
/// what [`effective_sample_size`] reads (veach and fused; pssmlt keeps its own per group).
#[derive(Clone, Debug, PartialEq, Serialize, serde::Deserialize)]
pub struct RegionSums {
    pub sum: Vec<f64>,
    pub sq: Vec<f64>,
}

impl Default for RegionSums {
    fn default() -> Self {
        let n = super::REGIONS * super::REGIONS;
        Self {
            sum: vec![0.0; n],
            sq: vec![0.0; n],
        }
    }
}

impl RegionSums {
    /// One iteration's splats, (raster point, luminance) pairs, in a `wh` image: each
    /// region's share of the iteration is one sample of that region's per-iteration value.
    pub fn add_iteration(&mut self, parts: [(glam::Vec2, f64); 2], wh: (f32, f32)) {
        let k0 = region_of(parts[0].0, wh.0, wh.1);
        let k1 = region_of(parts[1].0, wh.0, wh.1);
        if k0 == k1 {
            let v = parts[0].1 + parts[1].1;
            self.sum[k0] += v;
            self.sq[k0] += v * v;
        } else {
            for (k, (_, v)) in [(k0, parts[0]), (k1, parts[1])] {
                self.sum[k] += v;
                self.sq[k] += v * v;
            }
        }
    }

    pub fn add(&mut self, o: &RegionSums) {
        for (a, b) in self.sum.iter_mut().zip(&o.sum) {
            *a += b;
        }
        for (a, b) in self.sq.iter_mut().zip(&o.sq) {
            *a += b;
        }
    }
}

/// ESS of the image-region means: for region j, N s_j^2 / Var_bm with s_j^2 the
/// per-mutation variance and Var_bm the batch-means variance of the mean (the groups as
/// batches; approximate where a group holds a different mix of mmlt depths); the median over
/// regions with light.
pub fn effective_sample_size(sum: &[f64], sq: &[f64], groups: &[(Vec<f64>, u64)], n: u64) -> f64 {
    let g = groups.len();
    if g < 2 || n == 0 {
        return 0.0;
    }
    let n = n as f64;
    let mut ess = Vec::new();
    for j in 0..sum.len() {
        let mean = sum[j] / n;
        let var_iid = (sq[j] / n - mean * mean).max(0.0);
        // Batch means with batches of n_g mutations: Var(mean) ~ sum n_g^2 (m_g - m)^2 / N^2
        // times g / (g - 1).
        let var_bm = groups
            .iter()
            .filter(|(_, ng)| *ng > 0)
            .map(|(v, ng)| {
                let ng = *ng as f64;
                ng * ng * (v[j] / ng - mean).powi(2)
            })
            .sum::<f64>()
            / (n * n)
            * g as f64
            / (g as f64 - 1.0);
        if var_bm > 0.0 && var_iid > 0.0 {
            ess.push(var_iid / var_bm);
        }
    }
    if ess.is_empty() {
        return 0.0;
    }
    ess.sort_by(|a, b| a.partial_cmp(b).unwrap());
    ess[ess.len() / 2]
}

#[cfg(test)]
mod tests {
    use super::top_share;

    #[test]
    fn top_share_is_the_largest_weight_over_the_sum() {
        assert_eq!(top_share(&[1.0, 3.0, 0.0]), 0.75);
        assert_eq!(top_share(&[0.0, 0.0]), 0.0);
        assert_eq!(top_share(&[]), 0.0);
    }
}

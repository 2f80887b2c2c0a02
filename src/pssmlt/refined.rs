//! b_k refined by the large steps.

use super::finish::{BootFigures, GroupTally, RefineSettings};
use crate::metropolis::SampleSums;

/// b_k refined by the large steps (Kelemen 2002 sec. 4; Tungsten's MMLT refines its
/// normalisation the same way): a large step's f is an independent sample of target k
/// (fresh uniform primary sample), independent of the bootstrap and of the chain's state,
/// so the mean m_l over the large steps of target k's chains is unbiased for b_k, as is the
/// bootstrap's mean m_b. They are combined with a weight fixed before either is seen,
/// b_k = w m_b + (1 - w) m_l with w = N_b / (N_b + L), N_b = C n x the target's bootstrap
/// samples and L = p_large x mutations / targets (the large steps the target would get with
/// an equal share of the chains), which keeps b_k unbiased; for pssmlt it is the plain
/// pooled mean. C is `--bootstrap-weight`; n is [`BootFigures::strategies`]: mmlt's
/// all-strategies bootstrap sample is the MIS sum sum_s w_s C*_s over the n_k strategies
/// of its depth, the expectation over the strategy coordinate of a large step's
/// n_k w_s C*_s, so where one strategy carries a path (a caustic, a light seen in a mirror)
/// it has 1 / n_k of the large step's second moment, and counts as n_k large steps
/// (measured on the glass and mirror box: large steps' per-sample relative variance 2.4 to
/// 14 times the bootstrap's over depths 1-10, `papers/hachisuka-mmlt.md`).
/// Pooling by the actual counts would not be: a depth's chains, and so its large steps, are
/// allocated in proportion to its bootstrap estimate, and weights that follow those counts
/// lean towards a low bootstrap (measured: caustic blocks of the glass test scene 10-25%
/// dark under mmlt). A target whose chains made no large step keeps m_b.
pub struct Refined {
    pub b: Vec<f64>,
    pub b_se: Vec<f64>,
    pub samples: Vec<u64>,
    /// What each target's group films are multiplied by: b_k (expected-value splats are in
    /// units of b_k), or 1 with Kelemen's weights (those splats carry the bootstrap's b_k
    /// already, and their large-step part needs none).
    pub units: Vec<f64>,
}

impl Refined {
    pub fn new(
        boots: &[BootFigures],
        groups: &[GroupTally],
        ps: &RefineSettings,
        mutations: u64,
    ) -> Self {
        let kelemen = ps.kelemen_weights;
        let mut large = vec![SampleSums::default(); boots.len()];
        for g in groups {
            large[g.target].merge(&g.large_f);
        }
        let share = ps.large_step * mutations as f64 / boots.len().max(1) as f64;
        let mut r = Refined {
            b: Vec::new(),
            b_se: Vec::new(),
            samples: Vec::new(),
            units: Vec::new(),
        };
        for (bt, l) in boots.iter().zip(large) {
            let nb = bt.samples as f64 * bt.strategies as f64 * ps.bootstrap_weight;
            let n = l.n;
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
                .push(bt.samples as u64 + if kelemen { 0 } else { n });
            r.units.push(if kelemen { 1.0 } else { b });
        }
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::path::Counters;

    fn boot(depth: u32, b: f64, strategies: usize) -> BootFigures {
        BootFigures {
            depth,
            b,
            b_se: 0.1,
            samples: 1000,
            start_candidates: 10,
            strategies,
        }
    }

    fn group(target: usize, f: f64, n: u64) -> GroupTally {
        let mut large_f = SampleSums::default();
        for i in 0..n {
            // Mean f, spread 1.
            large_f.add(f + if i % 2 == 0 { 1.0 } else { -1.0 });
        }
        GroupTally {
            target,
            chains: 1,
            counters: Counters::default(),
            large_f,
            small: (0, 0),
            large: (n, 0),
            strategy_change: (0, 0),
            region_sum: Vec::new(),
            region_sq: Vec::new(),
            gradient: Default::default(),
        }
    }

    /// The bootstrap's weight in b_k counts each sample as C n large steps, n its
    /// strategies (mmlt's all-strategies bootstrap: n_k; else 1), against the large steps an
    /// equal share of the chains would make, fixed before either mean is seen. Breaks: n
    /// dropped (depth 3's weight 2/7 instead of 2/3), the actual count of large steps used
    /// instead of the share (2/5).
    #[test]
    fn bootstrap_counts_as_its_strategies() {
        let boots = [boot(3, 1.0, 5), boot(0, 1.0, 1)];
        // 4,000 mutations at p = 0.5 over two targets: a share of 1,000 large steps each,
        // whatever the groups actually made (here 3,000 and 500).
        let groups = [group(0, 2.0, 3000), group(1, 2.0, 500)];
        let ps = RefineSettings {
            large_step: 0.5,
            kelemen_weights: false,
            bootstrap_weight: 0.4,
        };
        let r = Refined::new(&boots, &groups, &ps, 4000);
        // Depth 3: N_b = 0.4 x 5 x 1000 = 2000, w = 2000 / 3000.
        let w3 = 2.0 / 3.0;
        assert!(
            (r.b[0] - (w3 + (1.0 - w3) * 2.0)).abs() < 1e-12,
            "{}",
            r.b[0]
        );
        // One strategy: N_b = 400, w = 400 / 1400.
        let w0 = 400.0 / 1400.0;
        assert!(
            (r.b[1] - (w0 + (1.0 - w0) * 2.0)).abs() < 1e-12,
            "{}",
            r.b[1]
        );
        assert_eq!(r.samples, vec![4000, 1500]);
    }
}

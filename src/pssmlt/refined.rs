//! b_k refined by the large steps.

use super::finish::{BootFigures, GroupTally, RefineSettings};
use crate::metropolis::SampleSums;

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
            let (nb, n) = (bt.samples as f64 * ps.bootstrap_weight, l.n);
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

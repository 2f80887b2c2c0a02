//! The bootstrap (Veach thesis 11.3.1; Kelemen 2002 section 4): independent samples of the
//! target estimate the normaliser b = integral of f, and give the chains their start states,
//! resampled in proportion to f, which removes start-up bias in the limit (pbrt-v3's MLT).

use super::eval::{Contributions, Target, evaluate};
use crate::bdpt::BdptScratch;
use crate::distribution::Distribution1D;
use crate::metropolis::{RasterWindow, sample_all};
use crate::path::Counters;
use crate::sampler::{PrimarySample, SmallStep, hash_u64};
use crate::scene::Scene;

/// Seed of the primary-sample generator of bootstrap sample `index` for `target_id`: a chain
/// started from that sample re-creates exactly the same state.
pub fn sample_seed(seed: u64, target_id: u64, index: u64) -> u64 {
    hash_u64(&[seed, 0xB007, target_id, index])
}

/// Bootstrap results for one target (all of PSSMLT, or one depth of MMLT).
pub struct Bootstrap {
    pub target: Target,
    pub target_id: u64,
    /// f of every bootstrap sample.
    pub f: Vec<f32>,
    /// b = mean f, with its standard error.
    pub b: f64,
    pub b_se: f64,
    distribution: Option<Distribution1D>,
}

impl Bootstrap {
    #[allow(clippy::too_many_arguments)]
    pub fn run(
        scene: &Scene,
        target: Target,
        target_id: u64,
        n: usize,
        seed: u64,
        window: &RasterWindow,
        max_depth: u32,
        c: &mut Counters,
    ) -> Self {
        let (f, b, b_se) = sample_all(
            n,
            c,
            || (BdptScratch::new(max_depth), Contributions::default()),
            |i, (scratch, out), c| {
                let mut smp = PrimarySample::new(
                    sample_seed(seed, target_id, i as u64),
                    0.0,
                    SmallStep::KELEMEN,
                );
                evaluate(scene, target, window, &mut smp, scratch, c, out);
                out.f
            },
        );
        let distribution = Distribution1D::new(&f);
        Self {
            target,
            target_id,
            f,
            b,
            b_se,
            distribution,
        }
    }

    /// Choose a start sample in proportion to f; `None` when no sample carries light.
    pub fn choose(&self, u: f32) -> Option<usize> {
        self.distribution.as_ref().map(|d| d.sample(u).0)
    }
}

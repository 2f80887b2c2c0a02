//! The bootstrap (Veach thesis 11.3.1; Kelemen 2002 section 4): independent samples of the
//! target estimate the normaliser b = integral of f, and give the chains their start states,
//! resampled in proportion to f, which removes start-up bias in the limit (pbrt-v3's MLT).

use super::eval::{Contributions, RasterWindow, Target, evaluate};
use crate::distribution::Distribution1D;
use crate::integrator::Counters;
use crate::integrator::bdpt::BdptScratch;
use crate::sampler::{PrimarySample, SmallStep, hash_u64};
use crate::scene::Scene;
use rayon::prelude::*;

/// Seed of the primary-sample generator of bootstrap sample `index` for `target_id`: a chain
/// started from that sample re-creates exactly the same state.
pub fn sample_seed(seed: u64, target_id: u64, index: u64) -> u64 {
    hash_u64(&[seed, 0xB007, target_id, index])
}

/// The bootstrap's samples 0..n: `f(i, scratch, counters)` is sample i's value of the
/// target f, computed in parallel in fixed chunks (each with its own `scratch()` and
/// counters), so the result does not depend on the thread count. Returns every f, their
/// mean b (the estimate of the integral of f) and its standard error; the counters are
/// added to `c`.
pub fn sample_all<S>(
    n: usize,
    c: &mut Counters,
    scratch: impl Fn() -> S + Sync,
    f: impl Fn(usize, &mut S, &mut Counters) -> f32 + Sync,
) -> (Vec<f32>, f64, f64) {
    const CHUNK: usize = 256;
    let chunks: Vec<(Vec<f32>, Counters)> = (0..n.div_ceil(CHUNK))
        .into_par_iter()
        .map(|k| {
            let mut s = scratch();
            let mut cc = Counters::default();
            let v = (k * CHUNK..((k + 1) * CHUNK).min(n))
                .map(|i| f(i, &mut s, &mut cc))
                .collect();
            (v, cc)
        })
        .collect();
    let mut all = Vec::with_capacity(n);
    for (v, cc) in chunks {
        all.extend(v);
        c.add(&cc);
    }
    let nn = all.len().max(1) as f64;
    let b = all.iter().map(|&v| v as f64).sum::<f64>() / nn;
    let var = all.iter().map(|&v| (v as f64 - b).powi(2)).sum::<f64>() / (nn - 1.0).max(1.0);
    (all, b, (var / nn).sqrt())
}

/// Running sums of independent samples of b (large steps, whole-path regenerations): their
/// mean and its standard error without keeping the samples.
#[derive(Clone, Copy, Debug, Default)]
pub struct SampleSums {
    pub sum: f64,
    pub sq: f64,
    pub n: u64,
}

impl SampleSums {
    pub fn add(&mut self, v: f64) {
        self.sum += v;
        self.sq += v * v;
        self.n += 1;
    }

    pub fn merge(&mut self, o: &SampleSums) {
        self.sum += o.sum;
        self.sq += o.sq;
        self.n += o.n;
    }

    /// The mean and its standard error (0, 0 with no sample).
    pub fn mean_se(&self) -> (f64, f64) {
        if self.n == 0 {
            return (0.0, 0.0);
        }
        let n = self.n as f64;
        let m = self.sum / n;
        let var = ((self.sq - n * m * m) / (n - 1.0).max(1.0)).max(0.0);
        (m, (var / n).sqrt())
    }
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

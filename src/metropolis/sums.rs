//! Independent samples of the normaliser b: the bootstrap's (all kept, for resampling start
//! states) and running sums of later ones (large steps, whole-path regenerations).

use crate::path::Counters;
use rayon::prelude::*;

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
    let (all, b, se, _) = sample_all_with(n, c, scratch, |i, s, c| (f(i, s, c), 0.0));
    (all, b, se)
}

/// [`sample_all`] whose `f` returns a second value per sample, handed back in sample order
/// (the bootstrap of `veach`: each sample's bridge weight).
pub fn sample_all_with<S>(
    n: usize,
    c: &mut Counters,
    scratch: impl Fn() -> S + Sync,
    f: impl Fn(usize, &mut S, &mut Counters) -> (f32, f32) + Sync,
) -> (Vec<f32>, f64, f64, Vec<f32>) {
    const CHUNK: usize = 256;
    let chunks: Vec<(Vec<(f32, f32)>, Counters)> = (0..n.div_ceil(CHUNK))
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
    let mut second = Vec::with_capacity(n);
    for (v, cc) in chunks {
        for (a, b) in v {
            all.push(a);
            second.push(b);
        }
        c.add(&cc);
    }
    let nn = all.len().max(1) as f64;
    let b = all.iter().map(|&v| v as f64).sum::<f64>() / nn;
    let var = all.iter().map(|&v| (v as f64 - b).powi(2)).sum::<f64>() / (nn - 1.0).max(1.0);
    (all, b, (var / nn).sqrt(), second)
}

/// Running sums of independent samples of b (large steps, whole-path regenerations): their
/// mean and its standard error without keeping the samples.
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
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

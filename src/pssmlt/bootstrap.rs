//! The bootstrap (Veach thesis 11.3.1; Kelemen 2002 section 4): independent samples of the
//! target estimate the normaliser b = integral of f, and give the chains their start states,
//! resampled in proportion to f, which removes start-up bias in the limit (pbrt-v3's MLT).

use super::eval::{Contributions, Target, evaluate, strategies_at};
use crate::bdpt::BdptScratch;
use crate::distribution::Distribution1D;
use crate::metropolis::{RasterWindow, sample_all};
use crate::path::walk::{camera_subpath, light_subpath};
use crate::path::{Counters, connect};
use crate::sampler::{PrimarySample, Sampler, SmallStep, Stream, hash_u64};
use crate::scene::Scene;
use rayon::prelude::*;

/// `target_id` of the shared all-strategies bootstrap of mmlt (see [`Bootstrap::run_bdpt`]).
pub const BDPT_ID: u64 = 0xBD97;

/// Seed of the primary-sample generator of bootstrap sample `index` for `target_id`: a chain
/// started from that sample re-creates exactly the same state.
pub fn sample_seed(seed: u64, target_id: u64, index: u64) -> u64 {
    hash_u64(&[seed, 0xB007, target_id, index])
}

/// Bootstrap results for one target (all of PSSMLT, or one depth of MMLT).
pub struct Bootstrap {
    pub target: Target,
    pub target_id: u64,
    /// f of every start candidate: every bootstrap sample, or (all-strategies bootstrap)
    /// every strategy of this depth that carried light, as the chain's state would value it.
    pub f: Vec<f32>,
    /// The candidates' (sample index, strategy s) for the all-strategies bootstrap; empty
    /// when candidate i is sample i.
    pub starts: Vec<(u32, u16)>,
    /// Independent samples behind b.
    pub samples: usize,
    /// The samples are mmlt's all-strategies ones, shared by every depth.
    pub shared: bool,
    /// b = mean f, with its standard error.
    pub b: f64,
    pub b_se: f64,
    distribution: Option<Distribution1D>,
}

/// A chain's start: the seed of the primary sample to replay and, for the all-strategies
/// bootstrap, the strategy (s, n_k) its strategy coordinate is placed in.
pub struct Start {
    pub seed: u64,
    pub strategy: Option<(usize, usize)>,
}

/// Where in strategy s's cell of [0, 1) (of n_k) the strategy coordinate goes: (s + u) / n_k
/// for the sample's own uniform u, so the coordinate is uniform within the cell.
pub fn in_cell(u: f32, s: usize, n_k: usize) -> f32 {
    let v = (s as f32 + u) / n_k as f32;
    if ((v * n_k as f32) as usize).min(n_k - 1) == s && v < 1.0 {
        v
    } else {
        (s as f32 + 0.5) / n_k as f32
    }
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
            samples: f.len(),
            shared: false,
            f,
            starts: Vec::new(),
            b,
            b_se,
            distribution,
        }
    }

    /// mmlt's all-strategies bootstrap: each sample traces one camera and one light subpath
    /// of `max_depth` bounces (no Russian roulette) from the primary sample of its seed, and
    /// evaluates every strategy (s, t) of every depth k as [`super::eval`]'s target k would
    /// with strategy s (the connection numbers are the sample's own, the same for every
    /// strategy). b_k = mean over samples of sum_s f_s / n_k: BDPT's estimate of the depth's
    /// luminance with MIS, unbiased for the integral of f_k. Every strategy that carried light
    /// is a start candidate of weight f_s: candidates in proportion to f_s, with the strategy
    /// coordinate uniform in its cell, are distributed as f_k (Hachisuka 2014 sec. 5, as
    /// Tungsten seeds its chains). Returns one per depth 0..=max_depth.
    pub fn run_bdpt(
        scene: &Scene,
        n: usize,
        seed: u64,
        window: &RasterWindow,
        max_depth: u32,
        c: &mut Counters,
    ) -> Vec<Bootstrap> {
        const CHUNK: usize = 64;
        let depths = max_depth as usize + 1;
        // Per chunk: per depth, the candidates (sample, s, f) and the per-sample sums.
        type Chunk = (Vec<Vec<(u32, u16, f32)>>, Vec<(f64, f64)>, Counters);
        let chunks: Vec<Chunk> = (0..n.div_ceil(CHUNK))
            .into_par_iter()
            .map(|ci| {
                let mut scratch = BdptScratch::new(max_depth);
                let mut cc = Counters::default();
                let mut cands = vec![Vec::new(); depths];
                let mut sums = vec![(0.0f64, 0.0f64); depths];
                let mut per = vec![0.0f64; depths];
                // Restarted per sample (and per strategy for the connection numbers), their
                // buffers kept: the loop allocates nothing once they have grown.
                let mut smp = PrimarySample::new(0, 0.0, SmallStep::KELEMEN);
                let mut q = PrimarySample::new(0, 0.0, SmallStep::KELEMEN);
                for i in ci * CHUNK..((ci + 1) * CHUNK).min(n) {
                    smp.restart(sample_seed(seed, BDPT_ID, i as u64));
                    smp.start_stream(Stream::Camera);
                    let raster = window.raster(smp.next_2d());
                    camera_subpath(
                        scene,
                        raster,
                        &mut smp,
                        max_depth,
                        None,
                        &mut scratch.cam,
                        &mut cc,
                    );
                    light_subpath(
                        scene,
                        &mut smp,
                        max_depth,
                        None,
                        &mut scratch.light,
                        &mut cc,
                    );
                    scratch.pdfs.rr = None;
                    per.iter_mut().for_each(|p| *p = 0.0);
                    let (nc, nl) = (scratch.cam.len(), scratch.light.len());
                    for t in 1..=nc {
                        for s in 0..=nl {
                            if s + t < 2 || (s == 0 && t == 1) || s + t - 2 > max_depth as usize {
                                continue;
                            }
                            let k = s + t - 2;
                            let n_k = strategies_at(k as u32);
                            // The chain reads the strategy coordinate, then connect's numbers,
                            // from the connection stream: the same draws here.
                            q.restart(sample_seed(seed, BDPT_ID, i as u64));
                            q.start_stream(Stream::Connection);
                            let _ = q.next_1d();
                            let Some(conn) = connect(
                                scene,
                                &scratch.light,
                                &scratch.cam,
                                s,
                                t,
                                &mut q,
                                window.margin,
                                true,
                                &mut scratch.pdfs,
                                &mut cc,
                            ) else {
                                continue;
                            };
                            let mut v = conn.l * (conn.weight * n_k as f32);
                            if !v.is_valid() {
                                cc.nonfinite += 1;
                                continue;
                            }
                            if conn.raster.is_none() {
                                v *= window.area_ratio;
                            }
                            let f = v.luminance();
                            if f.is_finite() && f >= f32::MIN_POSITIVE {
                                cands[k].push((i as u32, s as u16, f));
                                per[k] += f as f64 / n_k as f64;
                            }
                        }
                    }
                    for k in 0..depths {
                        sums[k].0 += per[k];
                        sums[k].1 += per[k] * per[k];
                    }
                }
                (cands, sums, cc)
            })
            .collect();
        let mut cands: Vec<Vec<(u32, u16, f32)>> = vec![Vec::new(); depths];
        let mut sums = vec![(0.0f64, 0.0f64); depths];
        for (cs, ss, cc) in chunks {
            for k in 0..depths {
                cands[k].extend_from_slice(&cs[k]);
                sums[k].0 += ss[k].0;
                sums[k].1 += ss[k].1;
            }
            c.add(&cc);
        }
        let nn = n.max(1) as f64;
        (0..depths)
            .map(|k| {
                let b = sums[k].0 / nn;
                let var = ((sums[k].1 - nn * b * b) / (nn - 1.0).max(1.0)).max(0.0);
                let f: Vec<f32> = cands[k].iter().map(|x| x.2).collect();
                Bootstrap {
                    target: Target::Mmlt { depth: k as u32 },
                    target_id: k as u64,
                    distribution: Distribution1D::new(&f),
                    f,
                    starts: cands[k].iter().map(|x| (x.0, x.1)).collect(),
                    samples: n,
                    shared: true,
                    b,
                    b_se: (var / nn).sqrt(),
                }
            })
            .collect()
    }

    /// How to replay start candidate `idx` (see [`Start`]).
    pub fn start(&self, seed: u64, idx: usize) -> Start {
        match self.starts.get(idx) {
            Some(&(i, s)) => Start {
                seed: sample_seed(seed, BDPT_ID, i as u64),
                strategy: Some((s as usize, strategies_at(self.target.depth()))),
            },
            None => Start {
                seed: sample_seed(seed, self.target_id, idx as u64),
                strategy: None,
            },
        }
    }

    /// Choose a start sample in proportion to f; `None` when no sample carries light.
    pub fn choose(&self, u: f32) -> Option<usize> {
        self.distribution.as_ref().map(|d| d.sample(u).0)
    }
}

/// A sampler that places the first number of the connection stream (mmlt's strategy
/// coordinate) in strategy s's cell, writing it into the primary sample, and otherwise reads
/// the primary sample unchanged: the replay of an all-strategies bootstrap candidate.
pub struct PlaceStrategy<'a> {
    pub inner: &'a mut PrimarySample,
    pub strategy: Option<(usize, usize)>,
    stream: Stream,
}

impl<'a> PlaceStrategy<'a> {
    pub fn new(inner: &'a mut PrimarySample, strategy: Option<(usize, usize)>) -> Self {
        Self {
            inner,
            strategy,
            stream: Stream::Camera,
        }
    }
}

impl Sampler for PlaceStrategy<'_> {
    fn start_stream(&mut self, stream: Stream) {
        self.stream = stream;
        self.inner.start_stream(stream);
    }
    fn next_1d(&mut self) -> f32 {
        let u = self.inner.next_1d();
        if self.stream == Stream::Connection
            && let Some((s, n_k)) = self.strategy.take()
        {
            // The connection stream's first number is coordinate 2.
            let v = in_cell(u, s, n_k);
            self.inner.set_value(2, v);
            return v;
        }
        u
    }
}

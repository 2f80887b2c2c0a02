//! One Markov chain over primary sample space, and a group of chains with its own film: the
//! acceptance step and the expected-value splatting of Veach 11.3.2 / Kelemen 2002.

use super::PssmltSettings;
use super::eval::{Contributions, Target, evaluate};
use super::gradient::Env;
use super::replay::Context;
use crate::bdpt::BdptScratch;
use crate::film::Film;
use crate::metropolis::{ChainGroup, RasterWindow, SampleSums, region_of};
use crate::path::Counters;
use crate::sampler::{PrimarySample, to_unit_f32};
use crate::scene::Scene;
use rand::Rng;
use rand_xoshiro::Xoshiro256PlusPlus;

/// One Markov chain.
pub struct Chain {
    /// The bootstrap's b_k of the chain's target (Kelemen's weights need it) and
    /// 1 / (chains of that target).
    pub b: f32,
    pub inv_chains: f32,
    pub sampler: PrimarySample,
    pub rng: Xoshiro256PlusPlus,
    pub current: Contributions,
    pub proposal: Contributions,
    /// `--small-step h2mc` / `langevin`: the chain's explicit state and its derivatives
    /// (the primary-sample vector `sampler` then only replayed the start).
    pub grad: Option<Box<super::gradient::State>>,
}

/// Per-group accumulators. A group's chains share one target (an mmlt depth), so that its
/// film, kept in units of b_k (expected-value splats of 1 / f per chain), can be scaled by
/// that target's b_k as refined by the large steps when the render ends.
pub struct Group {
    pub target: usize,
    pub chains: Vec<Chain>,
    pub film: Film,
    /// Large steps' f: each is an independent sample of the target (a fresh uniform primary
    /// sample), so their mean estimates b_k as the bootstrap's does. Sum, sum of squares,
    /// count.
    pub large_f: SampleSums,
    pub counters: Counters,
    pub small: (u64, u64),
    pub large: (u64, u64),
    /// mmlt: small steps whose proposal has another strategy than the current state.
    pub strategy_change: (u64, u64),
    /// Per region: sum and sum of squares of per-mutation luminance contributions.
    pub region_sum: Vec<f64>,
    pub region_sq: Vec<f64>,
    /// This mutation's (region, luminance) sums: only the regions it splatted into (a few),
    /// so the bookkeeping costs nothing where nothing lands.
    pub scratch_region: Vec<(usize, f64)>,
    /// `--debug-images`: the chains' visit counts.
    pub visits: Option<Vec<f32>>,
    /// The gradient-informed steps' figures.
    pub gradient: super::gradient::GradientTally,
}

impl Group {
    /// Splat `c` with weight `w` (per unit of f) and add it to this mutation's region sums;
    /// a weight or value that is not finite (f so small that 1 / f overflows) is counted and
    /// dropped, never splatted.
    fn splat(&mut self, c: &Contributions, w: f64, wh: (f32, f32)) {
        if !w.is_finite() || w > f32::MAX as f64 {
            self.counters.nonfinite += 1;
            return;
        }
        for r in &c.records {
            let p = r.raster.expect("MLT contributions are splats");
            let v = r.value * w as f32;
            if !v.is_valid() {
                self.counters.nonfinite += 1;
                continue;
            }
            self.film.splat(p, v);
            let k = region_of(p, wh.0, wh.1);
            let y = v.luminance() as f64;
            match self.scratch_region.iter_mut().find(|e| e.0 == k) {
                Some(e) => e.1 += y,
                None => self.scratch_region.push((k, y)),
            }
        }
    }

    pub fn run(
        &mut self,
        scene: &Scene,
        targets: &[Target],
        window: &RasterWindow,
        iterations: u64,
        ms: &PssmltSettings,
        max_depth: u32,
    ) {
        let mut scratch = BdptScratch::new(max_depth);
        let wh = (scene.camera.width as f32, scene.camera.height as f32);
        let mut chains = std::mem::take(&mut self.chains);
        let target = targets[self.target];
        let env = ms.gradient_step().map(|step| Env {
            ctx: Context {
                scene,
                window,
                depth: target.depth(),
            },
            target,
            step,
            large_step: ms.large_step,
        });
        let t0 = std::time::Instant::now();
        for ch in chains.iter_mut() {
            for _ in 0..iterations {
                let (large, a, shaped) = match (ch.grad.as_mut(), &env) {
                    (Some(gs), Some(env)) => {
                        let shaped = gs.shaped();
                        let (large, a) = gs.propose(
                            env,
                            &mut scratch,
                            &mut self.counters,
                            &ch.current,
                            &mut ch.proposal,
                            &mut ch.rng,
                            &mut self.gradient,
                        );
                        (large, a, shaped)
                    }
                    _ => {
                        ch.sampler.start_iteration();
                        let large = ch.sampler.is_large_step();
                        evaluate(
                            scene,
                            target,
                            window,
                            &mut ch.sampler,
                            &mut scratch,
                            &mut self.counters,
                            &mut ch.proposal,
                        );
                        let (fx, fy) = (ch.current.f, ch.proposal.f);
                        (
                            large,
                            if fx > 0.0 { (fy / fx).min(1.0) } else { 1.0 },
                            false,
                        )
                    }
                };
                if large {
                    self.large_f.add(ch.proposal.f as f64);
                }
                let (wy, wx) = splat_weights(ch, a, large, ms);
                if wy > 0.0 {
                    self.splat(&ch.proposal, wy, wh);
                }
                if wx > 0.0 {
                    self.splat(&ch.current, wx, wh);
                }
                for &(k, v) in &self.scratch_region {
                    self.region_sum[k] += v;
                    self.region_sq[k] += v * v;
                }
                self.scratch_region.clear();
                let accept = to_unit_f32(ch.rng.next_u64()) < a;
                let stat = if large {
                    &mut self.large
                } else {
                    &mut self.small
                };
                stat.0 += 1;
                let change = !large && ch.proposal.strategy != ch.current.strategy;
                if change {
                    self.strategy_change.0 += 1;
                }
                if accept {
                    stat.1 += 1;
                    if change {
                        self.strategy_change.1 += 1;
                    }
                    match (ch.grad.as_mut(), &env) {
                        (Some(gs), Some(env)) => {
                            if !large {
                                gs.count_accepted(&mut self.gradient, shaped);
                            }
                            gs.accept(env, &scratch, &ch.proposal, large, &mut self.gradient);
                        }
                        _ => ch.sampler.accept(),
                    }
                    std::mem::swap(&mut ch.current, &mut ch.proposal);
                } else if ch.grad.is_none() {
                    ch.sampler.reject();
                }
                if let Some(visits) = &mut self.visits {
                    let r = ch.current.raster;
                    if r.x >= 0.0 && r.y >= 0.0 && r.x < wh.0 && r.y < wh.1 {
                        visits[r.y as usize * wh.0 as usize + r.x as usize] += 1.0;
                    }
                }
            }
        }
        if env.is_some() {
            self.gradient.chain_nanos += t0.elapsed().as_nanos() as u64;
        }
        self.chains = chains;
    }
}

/// The splat weights (proposal, current state) of one mutation with acceptance `a`:
/// expected values in units of b_k (the film is scaled by b_k at the end), a / f(y) and
/// (1 - a) / f(x) (Veach 11.3.2), or Kelemen 2002 eq. 12's large-step weighting with the
/// bootstrap's b_k; both per chain of the target.
fn splat_weights(ch: &Chain, a: f32, large: bool, ms: &PssmltSettings) -> (f64, f64) {
    let (fx, fy) = (ch.current.f, ch.proposal.f);
    let s = ch.inv_chains as f64;
    if ms.kelemen_weights {
        let p = ms.large_step as f64;
        let (a, b) = (a as f64, ch.b as f64);
        let guard = |num: f64, den: f64| if den > 0.0 { num / den } else { 0.0 };
        let wy = guard(a + if large { 1.0 } else { 0.0 }, fy as f64 / b + p);
        let wx = guard(1.0 - a, fx as f64 / b + p);
        (wy * s, wx * s)
    } else {
        let wy = if fy > 0.0 {
            a as f64 / fy as f64 * s
        } else {
            0.0
        };
        let wx = if fx > 0.0 {
            (1.0 - a as f64) / fx as f64 * s
        } else {
            0.0
        };
        (wy, wx)
    }
}

impl ChainGroup for Group {
    fn counters(&self) -> &Counters {
        &self.counters
    }
    fn accepted(&self) -> u64 {
        self.small.1 + self.large.1
    }
    fn chains(&self) -> usize {
        self.chains.len()
    }
}

//! The fused chain's primary-sample step (issue 17; Otsu, Kaplanyan, Hanika, Dachsbacher
//! and Hachisuka 2017, "Fusing state spaces for Markov chain Monte Carlo rendering"): a
//! Kelemen step of mmlt's primary sample, taken from the path-space chain's state through
//! the inverse mappings, as one more mutation of the Veach chain. `papers/fused.md` has
//! the derivation; in short:
//!
//! The chain's target is f(x) in path space. Extend its state by mmlt's auxiliary
//! variables: the strategy s of the technique that makes x, and the numbers `a` that the
//! technique reads only to choose (a light, a lobe, the strategy: an interval each) or
//! ignores, with the target pi(x, s, a) = f(x) w_s(x) / W_s(x), w_s the power-heuristic
//! weight of s at x and W_s(x) the volume of the numbers a may take. Its x-marginal is f,
//! because the weights sum to one. In primary sample space u = (T_s^{-1}(x), a) this target
//! has density n_k w_s f / p_s = F(u), mmlt's own target value (C*_s = f / p_s; the
//! strategy coordinate's cell has width 1 / n_k). So one step is:
//!
//! 1. Gibbs on the auxiliaries: s with probability w_s(x), `a` uniform in its preimage
//!    ([`invert`]), which leaves the distribution of x alone;
//! 2. Metropolis in u: u' a Kelemen small step of u, or a large step (both symmetric),
//!    x' = T(u') ([`generate`], whose strategy may differ from s as in mmlt's chains), with
//!    acceptance min(1, F(u') / F(u)).
//!
//! That ratio is what [`Mutator::propose`] returns; the driver splats and accepts as for any
//! other mutation. The step keeps the depth (mmlt's chains do), so the Veach mutations are
//! what change it.

use super::Outcome;
use super::local::MutationContext;
use super::mutator::Mutator;
use super::params::Mutation;
use super::state::{VeachPath, normalized};
use super::technique::{generate, invert, strategy_weights};
use crate::bdpt::BdptScratch;
use crate::path::Vertex;
use crate::pssmlt::eval::Contributions;
use crate::sampler::{Explicit, SmallStep};
use crate::scene::Scene;
use rand::Rng;

/// The step's own parameters: the probability of a large step and the small-step kernel
/// (`--large-step`, `--small-step`, `--small-step-scale`, as for pssmlt and mmlt).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PssStep {
    pub large_step: f32,
    #[serde(skip)]
    pub kernel: SmallStep,
}

impl Default for PssStep {
    fn default() -> Self {
        Self {
            large_step: 0.3,
            kernel: SmallStep::KELEMEN,
        }
    }
}

/// Per-thread buffers of the step (reused: no allocation once grown), with the strategies
/// it used last, for `--check`.
pub struct PssScratch {
    pub step: PssStep,
    pub u: Explicit,
    pub v: Explicit,
    pub bdpt: BdptScratch,
    pub out: Contributions,
    pub path: Vec<Vertex>,
    pub weights: Vec<f32>,
    /// The strategies of x (drawn) and of y (generated) in the last proposal.
    pub s_x: usize,
    pub s_y: usize,
}

impl PssScratch {
    pub fn new(step: PssStep, max_depth: u32) -> Self {
        Self {
            step,
            u: Explicit::new(),
            v: Explicit::new(),
            bdpt: BdptScratch::new(max_depth),
            out: Contributions::default(),
            path: Vec::new(),
            weights: Vec::new(),
            s_x: 0,
            s_y: 0,
        }
    }
}

/// The strategy whose cumulative weight first exceeds `u` (weights summing to one, to
/// rounding); `None` when every weight is zero.
fn pick(weights: &[f32], u: f32) -> Option<usize> {
    let total: f32 = weights.iter().sum();
    if !(total > 0.0) {
        return None;
    }
    let mut acc = 0.0;
    let mut last = None;
    for (s, &w) in weights.iter().enumerate() {
        if w > 0.0 {
            last = Some(s);
            acc += w / total;
            if u < acc {
                return Some(s);
            }
        }
    }
    last
}

/// The primary-sample step as a mutation of the path-space chain (see the module comment).
pub struct PrimarySampleStep;

impl Mutator for PrimarySampleStep {
    const KIND: Mutation = Mutation::PrimarySample;

    /// Any scene: every path some BDPT technique can make has a primary sample.
    fn applies(_: &Scene, _: u32) -> bool {
        true
    }

    fn suitable(x: &VeachPath) -> bool {
        x.len() >= 2
    }

    fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
        let n = x.len();
        if n < 2 {
            return Outcome::NotApplicable;
        }
        let depth = (n - 2) as u32;
        let scene = ctx.scene;
        let window = ctx.window;
        let pss = &mut *ctx.pss;
        // 1. The auxiliaries: the strategy by its weight at x, then the preimage.
        strategy_weights(scene, x, ctx.pdfs, &mut pss.weights);
        let Some(s) = pick(&pss.weights, ctx.rng.uniform()) else {
            return Outcome::NotApplicable;
        };
        if !invert(scene, &window, x, s, &mut pss.u, ctx.rng) {
            return Outcome::NotApplicable;
        }
        // F(u): x's value under mmlt, from T(u), which remakes x.
        let made = generate(
            scene,
            &window,
            depth,
            &mut pss.u,
            &mut pss.bdpt,
            ctx.counters,
            &mut pss.out,
            &mut pss.path,
        );
        if made != Some(s) {
            return Outcome::Rejected;
        }
        let f_x = pss.out.f as f64;
        // 2. The step in u, and y = T(u'). Coordinates y's strategy reads beyond x's are the
        // primary sample's uniform tail, drawn on demand (`Explicit`).
        pss.v.copy_from(&pss.u);
        pss.v.reseed(ctx.rng.0.next_u64());
        if ctx.rng.uniform() < pss.step.large_step {
            pss.v.large_step(&mut ctx.rng.0);
        } else {
            pss.v.small_step(pss.step.kernel, &mut ctx.rng.0);
        }
        let Some(s_y) = generate(
            scene,
            &window,
            depth,
            &mut pss.v,
            &mut pss.bdpt,
            ctx.counters,
            &mut pss.out,
            &mut y.x,
        ) else {
            return Outcome::Rejected;
        };
        let f_y = pss.out.f as f64;
        (pss.s_x, pss.s_y) = (s, s_y);
        let margin = window.margin;
        if !y.update(scene, margin, ctx.pdfs) {
            return Outcome::Rejected;
        }
        let ny = y.len();
        let Some(color) = normalized(y.kept_chroma([0..ny, ny..ny])) else {
            return Outcome::Rejected;
        };
        y.color = color;
        // Every vertex is new (for `--check`'s kept-vertex test).
        ctx.replaced = super::local::Replaced {
            l: -1,
            m: n,
            m_y: ny,
            kd: n - 1,
            ka: ny - 1,
        };
        Outcome::Proposed { ratio: f_y / f_x }
    }
}

#[cfg(test)]
mod tests {
    use super::pick;

    #[test]
    fn pick_follows_the_weights() {
        let w = [0.0, 0.25, 0.0, 0.75];
        assert_eq!(pick(&w, 0.0), Some(1));
        assert_eq!(pick(&w, 0.2499), Some(1));
        assert_eq!(pick(&w, 0.25), Some(3));
        assert_eq!(pick(&w, 0.9999), Some(3));
        assert_eq!(pick(&[0.0, 0.0], 0.5), None);
    }
}

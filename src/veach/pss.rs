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
//!
//! Step 1 is one kernel of the extended chain among others, not a part of step 2: any
//! kernel that leaves pi(s, a | x) alone may stand in its place, the identity included. So
//! while no other mutation has moved x since the last primary-sample step, the chain keeps
//! that step's u (x = T(u) exactly, the state it accepted or kept) and F(u), and skips both
//! the inversion and the trace of x that step 1 needs to learn F(u) (`--fused-refresh
//! stale`, the default; `always` redraws them every step). A Veach mutation that moves x
//! makes them stale; one that is rejected leaves (x, s, a) as it was, still distributed as
//! pi. `papers/fused.md` has the argument.

use super::Outcome;
use super::local::MutationContext;
use super::mutator::Mutator;
use super::params::{Mutation, MutatorOptions};
use super::state::{VeachPath, normalized};
use super::technique::{generate, invert, strategy_weights};
use crate::bdpt::BdptScratch;
use crate::path::Vertex;
use crate::pssmlt::eval::Contributions;
use crate::sampler::{Explicit, SmallStep};
use crate::scene::Scene;
use rand::Rng;

/// When the step redraws the auxiliaries (s, a) of the current path (`--fused-refresh`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Refresh {
    /// Only when another mutation has moved the chain since the last primary-sample step;
    /// otherwise that step's u and F(u) stand.
    Stale,
    /// Every step: invert x and trace T(u) again (the behaviour before issue 28's reuse).
    Always,
}

/// The step's own parameters: the probability of a large step and the small-step kernel
/// (`--large-step`, `--small-step`, `--small-step-scale`, as for pssmlt and mmlt), and when
/// the auxiliaries are redrawn (`--fused-refresh`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct PssStep {
    pub large_step: f32,
    #[serde(skip)]
    pub kernel: SmallStep,
    pub refresh: Refresh,
}

impl Default for PssStep {
    fn default() -> Self {
        Self {
            large_step: 0.3,
            kernel: SmallStep::KELEMEN,
            refresh: Refresh::Stale,
        }
    }
}

/// A chain's auxiliaries as its last primary-sample step left them: `u` with x = T(u),
/// and (s, F(u)) while they still describe the chain's current path (`None`: stale).
/// Kept per chain; the step works in [`PssScratch`], which [`PssScratch::hold`] swaps in.
#[derive(Clone, Debug, Default)]
pub struct Held {
    pub u: Explicit,
    pub value: Option<(usize, f64)>,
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
    /// F(u) of x in the last proposal.
    pub f_x: f64,
    /// (s, F(u)) of the chain's current path while `u` is its primary sample (see
    /// [`Held`]), and (s', F(u')) of the last proposal, which [`PssScratch::accepted`] makes
    /// the current one.
    pub held: Option<(usize, f64)>,
    proposed: Option<(usize, f64)>,
    /// Whether the last step took the held u and F(u) (for `--check`: [`held_remakes`]).
    pub reused_last: bool,
    /// Steps that reused the held u and F(u) / that had to invert and trace x.
    pub reused: u64,
    pub refreshed: u64,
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
            f_x: 0.0,
            held: None,
            proposed: None,
            reused_last: false,
            reused: 0,
            refreshed: 0,
        }
    }

    /// Swap chain `h`'s held auxiliaries in (before its iterations) or back (after).
    pub fn hold(&mut self, h: &mut Held) {
        std::mem::swap(&mut self.u, &mut h.u);
        std::mem::swap(&mut self.held, &mut h.value);
    }

    /// The chain moved to the proposal of mutation `m`: a primary-sample proposal's u' and
    /// F(u') become the held ones; any other mutation's move makes them stale.
    pub fn accepted(&mut self, m: Mutation) {
        if m == Mutation::PrimarySample {
            std::mem::swap(&mut self.u, &mut self.v);
            self.held = self.proposed.take();
        } else {
            self.held = None;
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

/// Step 1 of the module comment, the Gibbs step on the auxiliaries: the strategy s by its
/// weight at x, u = T_s^{-1}(x) into the scratch's `u`, and F(u) from T(u), which must remake
/// x with strategy s. Not applicable when no strategy can make x; rejected when T(u) does
/// not give back s.
fn auxiliaries(
    ctx: &mut MutationContext,
    x: &VeachPath,
    depth: u32,
) -> Result<(usize, f64), Outcome> {
    let (scene, window, pss) = (ctx.scene, ctx.window, &mut *ctx.pss);
    strategy_weights(scene, x, ctx.pdfs, &mut pss.weights);
    let s = pick(&pss.weights, ctx.rng.uniform()).ok_or(Outcome::NotApplicable)?;
    if !invert(scene, &window, x, s, &mut pss.u, ctx.rng) {
        return Err(Outcome::NotApplicable);
    }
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
        return Err(Outcome::Rejected);
    }
    Ok((s, pss.out.f as f64))
}

/// `--check` of a step that reused the held auxiliaries: T(u) must give the held strategy
/// and F(u) bit for bit, and remake x: exactly when x came from an accepted step, to the
/// inversion's roundoff (1e-4 of the path's extent) when u is a mapped-back preimage whose
/// step was rejected. A missed hand-over between steps, or a Veach move that left them
/// held, breaks it by far more.
pub fn held_remakes(ctx: &mut MutationContext, x: &VeachPath) -> bool {
    let (scene, window, pss) = (ctx.scene, ctx.window, &mut *ctx.pss);
    let depth = (x.len() - 2) as u32;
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
    let extent =
        x.x.iter()
            .map(|v| v.p.abs().max_element())
            .fold(0.0, f32::max);
    let near = |a: &Vertex, b: &Vertex| {
        a.kind == b.kind && (a.p - b.p).abs().max_element() <= 1e-4 * extent
    };
    made == Some(pss.s_x)
        && pss.out.f as f64 == pss.f_x
        && pss.path.len() == x.len()
        && pss.path.iter().zip(&x.x).all(|(a, b)| near(a, b))
}

/// The primary-sample step as a mutation of the path-space chain (see the module comment).
pub struct PrimarySampleStep;

impl Mutator for PrimarySampleStep {
    const KIND: Mutation = Mutation::PrimarySample;

    /// Any scene: every path some BDPT technique can make has a primary sample.
    fn applies(_: &Scene, _: u32, _: MutatorOptions) -> bool {
        true
    }

    fn suitable(x: &VeachPath, _: MutatorOptions) -> bool {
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
        pss.proposed = None;
        let held = match pss.step.refresh {
            Refresh::Stale => pss.held.take(),
            Refresh::Always => None,
        };
        pss.reused_last = held.is_some();
        let (s, f_x) = match held {
            Some(h) => {
                pss.reused += 1;
                h
            }
            None => {
                pss.refreshed += 1;
                match auxiliaries(ctx, x, depth) {
                    Ok(h) => h,
                    Err(outcome) => return outcome,
                }
            }
        };
        let pss = &mut *ctx.pss;
        // From here on u is x's primary sample whatever y turns out to be.
        pss.held = Some((s, f_x));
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
        pss.proposed = Some((s_y, f_y));
        pss.f_x = f_x;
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

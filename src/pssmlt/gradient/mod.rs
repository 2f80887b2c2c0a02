//! The gradient-informed small steps of mmlt's chains (issue 30, `papers/h2mc.md`):
//! `--small-step h2mc` (Li et al. 2015) and `--small-step langevin` (MALA; Luan et al.
//! 2020). A chain's state is its primary sample held explicitly ([`Explicit`]), with the
//! derivatives of log F there ([`super::replay::derivatives`]) cached while it stays.
//!
//! The kernel at state x depends on x alone, which is what keeps the chain exact:
//! - x has derivatives in its variables S_x (the replay follows its path): the offset of
//!   the coordinates S_x is drawn from the Gaussian Q_x of [`Gaussian::h2mc`] or
//!   [`Gaussian::langevin`], every other coordinate kept. The proposal y is judged by the
//!   renderer's own evaluation f(y); the reverse density needs Q_y, so y's derivatives are
//!   computed (and kept if y is accepted). If y's variables are not S_x, the reverse
//!   kernel moves other coordinates than the forward one did, so q(y -> x) = 0 with
//!   respect to the measure q(x -> y) lives on: a rejection (counted). An offset that
//!   leaves the unit cube is a rejection too (f = 0 there).
//! - x has none (an environment light, more variables than the replay's `MAX_VARIABLES`
//!   (H2MC) or `MAX_GRADIENT_VARIABLES` (Langevin), no
//!   continuous variable): a wrapped isotropic Gaussian of every coordinate, symmetric,
//!   accepted only into a state that has none either (the same argument).
//! - a large step (probability `--large-step`) redraws every coordinate, as before.
//!
//! a = min(1, f(y) q(y -> x) / (f(x) q(x -> y))), both densities at the offsets actually
//! stored (f32): on the f32 grid the cell widths of x and y cancel between target and
//! proposal, so the ratio of densities is the ratio of masses.

mod gaussian;

pub use gaussian::{Gaussian, H2mcParams, jacobi_eigen};

use super::eval::{Contributions, Target, evaluate};
use super::replay::{Context, Derivatives, Fixed, derivatives, has_derivatives};
use crate::bdpt::BdptScratch;
use crate::path::Counters;
use crate::sampler::{Explicit, PrimarySample, SmallStep, Stream, normal, to_unit_f32};
use rand::Rng;
use rand_xoshiro::Xoshiro256PlusPlus;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Which gradient-informed step, with its parameters.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum GradientStep {
    H2mc(H2mcParams),
    /// MALA with step tau: N(tau^2 / 2 g, tau^2 I).
    Langevin {
        tau: f64,
    },
}

/// The isotropic step of states without derivatives: pbrt-v3's Gaussian, sigma = 0.01.
const ISOTROPIC: SmallStep = SmallStep::GAUSSIAN;

/// What the gradient steps did, per group (summed into the statistics).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct GradientTally {
    /// Small steps from states with derivatives: proposed, accepted.
    pub steps: (u64, u64),
    /// Small steps from states without derivatives (the isotropic step of every
    /// coordinate): proposed, accepted.
    pub no_derivatives: (u64, u64),
    /// H2MC steps whose Hessian was too flat to shape them (the prior alone).
    pub isotropic: u64,
    /// Proposals that left the unit cube, and those whose variables differed from the
    /// state's (both rejected).
    pub left_cube: u64,
    pub layout_changed: u64,
    /// Derivative evaluations and their time, and the chains' whole time, in nanoseconds.
    pub derivative_evals: u64,
    pub derivative_nanos: u64,
    pub chain_nanos: u64,
}

impl GradientTally {
    pub fn add(&mut self, o: &GradientTally) {
        let add2 = |a: &mut (u64, u64), b: (u64, u64)| {
            a.0 += b.0;
            a.1 += b.1;
        };
        add2(&mut self.steps, o.steps);
        add2(&mut self.no_derivatives, o.no_derivatives);
        self.isotropic += o.isotropic;
        self.left_cube += o.left_cube;
        self.layout_changed += o.layout_changed;
        self.derivative_evals += o.derivative_evals;
        self.derivative_nanos += o.derivative_nanos;
        self.chain_nanos += o.chain_nanos;
    }
}

/// The state's derivatives and the proposal they shape.
#[derive(Clone, Debug, Default)]
struct Shaped {
    d: Derivatives,
    q: Gaussian,
}

/// A chain's explicit state, its derivatives and the proposal's buffers.
pub struct State {
    x: Explicit,
    y: Explicit,
    /// x's derivatives, valid when `x_shaped` (the buffers kept either way, for reuse).
    dx: Shaped,
    x_shaped: bool,
    dy: Shaped,
    y_shaped: bool,
    z: Vec<f64>,
    offset: Vec<f64>,
    scratch: Vec<f64>,
}

/// The renderer's buffers an evaluation uses.
struct Work<'a> {
    scratch: &'a mut BdptScratch,
    counters: &'a mut Counters,
}

impl Work<'_> {
    /// The renderer's own evaluation of `y` into `p` (its path into the scratch).
    fn eval(&mut self, env: &Env, y: &mut Explicit, p: &mut Contributions) {
        y.rewind();
        let (scene, window) = (env.ctx.scene, env.ctx.window);
        evaluate(scene, env.target, window, y, self.scratch, self.counters, p);
    }
}

/// The path the renderer made for a proposal: its subpaths in `scratch` and the
/// strategy and sampled endpoint of `c`.
fn fixed<'a>(env: &Env, scratch: &'a BdptScratch, c: &Contributions) -> Fixed<'a> {
    let depth = env.target.depth() as usize;
    let s = c.strategy as usize;
    Fixed {
        light: &scratch.light,
        cam: &scratch.cam,
        s,
        t: depth + 2 - s,
        sampled: c.sampled,
    }
}

/// What one proposal needs to see.
pub struct Env<'a> {
    pub ctx: Context<'a>,
    pub target: Target,
    pub step: GradientStep,
    pub large_step: f32,
}

impl State {
    /// The state whose numbers `start` read (the chain's start, replayed from the
    /// bootstrap), its path in `scratch`; `seed` for the numbers read past the ends.
    pub fn new(start: &PrimarySample, seed: u64) -> Self {
        let mut x = Explicit::new();
        for s in [Stream::Camera, Stream::Light, Stream::Connection] {
            let mut i = 0;
            while let Some(v) = start.value(3 * i + s as usize) {
                x.push(s, v);
                i += 1;
            }
        }
        x.reseed(seed);
        let mut y = Explicit::new();
        y.reseed(seed ^ 0x9E37_79B9_7F4A_7C15);
        Self {
            x,
            y,
            dx: Shaped::default(),
            x_shaped: false,
            dy: Shaped::default(),
            y_shaped: false,
            z: Vec::new(),
            offset: Vec::new(),
            scratch: Vec::new(),
        }
    }

    /// Derivatives at the proposal y (whose path is in `scratch`, value `c`) into `dy`,
    /// with `require`d variables; false where there are none.
    fn shape_y(
        &mut self,
        env: &Env,
        scratch: &BdptScratch,
        c: &Contributions,
        require: Option<&[super::replay::Slot]>,
        tally: &mut GradientTally,
    ) -> bool {
        let t0 = Instant::now();
        let hessian = matches!(env.step, GradientStep::H2mc(_));
        let fixed = fixed(env, scratch, c);
        let ok = c.f > 0.0
            && derivatives(&env.ctx, &self.y, &fixed, require, hessian, &mut self.dy.d).is_some()
            && !self.dy.d.slots.is_empty();
        if ok {
            let (g, h) = (&self.dy.d.g, &self.dy.d.h);
            match env.step {
                GradientStep::H2mc(p) => self.dy.q.h2mc(g, h, p, &mut self.scratch),
                GradientStep::Langevin { tau } => self.dy.q.langevin(g, tau),
            }
        }
        tally.derivative_evals += 1;
        tally.derivative_nanos += t0.elapsed().as_nanos() as u64;
        self.y_shaped = ok;
        ok
    }

    /// Whether [`State::shape_y`] would find derivatives at y, by the f64 replay alone:
    /// what an isotropic step needs to know, since it rejects a proposal that has them.
    fn y_has_derivatives(
        &mut self,
        env: &Env,
        scratch: &BdptScratch,
        c: &Contributions,
        tally: &mut GradientTally,
    ) -> bool {
        let t0 = Instant::now();
        let hessian = matches!(env.step, GradientStep::H2mc(_));
        let fixed = fixed(env, scratch, c);
        let has = c.f > 0.0 && has_derivatives(&env.ctx, &self.y, &fixed, hessian, &mut self.dy.d);
        tally.derivative_nanos += t0.elapsed().as_nanos() as u64;
        has
    }

    /// Make the start state's derivatives: `start` is its evaluation, its path in
    /// `scratch` (the chain's start was just evaluated).
    pub fn start(
        &mut self,
        env: &Env,
        scratch: &BdptScratch,
        start: &Contributions,
        tally: &mut GradientTally,
    ) {
        self.y.copy_from(&self.x);
        self.shape_y(env, scratch, start, None, tally);
        self.swap_in();
    }

    /// One proposal into `proposal` (current state's value `current`): whether it is a
    /// large step, and its acceptance probability.
    #[allow(clippy::too_many_arguments)]
    pub fn propose(
        &mut self,
        env: &Env,
        scratch: &mut BdptScratch,
        counters: &mut Counters,
        current: &Contributions,
        proposal: &mut Contributions,
        rng: &mut Xoshiro256PlusPlus,
        tally: &mut GradientTally,
    ) -> (bool, f32) {
        let large = to_unit_f32(rng.next_u64()) < env.large_step;
        self.y.copy_from(&self.x);
        self.y_shaped = false;
        let fx = current.f as f64;
        let mut w = Work { scratch, counters };
        let a = if large {
            self.y.large_step(rng);
            w.eval(env, &mut self.y, proposal);
            // Its derivatives are made only if it is kept ([`State::accept`]).
            if fx > 0.0 {
                (proposal.f as f64 / fx).min(1.0)
            } else {
                1.0
            }
        } else if !self.x_shaped {
            tally.no_derivatives.0 += 1;
            self.y.small_step(ISOTROPIC, rng);
            w.eval(env, &mut self.y, proposal);
            // The proposal is rejected where it has derivatives, and kept only as a state
            // without them: whether it has them is all that is needed.
            let shaped = self.y_has_derivatives(env, w.scratch, proposal, tally);
            if shaped || !(fx > 0.0) {
                0.0
            } else {
                (proposal.f as f64 / fx).min(1.0)
            }
        } else {
            self.propose_shaped(env, &mut w, fx, proposal, rng, tally)
        };
        (large, a as f32)
    }

    /// The small step from a state with derivatives: the offset of its variables from its
    /// Gaussian, judged with both proposal densities; the acceptance probability.
    fn propose_shaped(
        &mut self,
        env: &Env,
        w: &mut Work,
        fx: f64,
        proposal: &mut Contributions,
        rng: &mut Xoshiro256PlusPlus,
        tally: &mut GradientTally,
    ) -> f64 {
        let sx = &self.dx;
        tally.steps.0 += 1;
        if sx.q.isotropic {
            tally.isotropic += 1;
        }
        self.z.clear();
        for _ in 0..sx.d.slots.len() {
            let a = rng.next_u64();
            self.z.push(normal(a, rng.next_u64()));
        }
        sx.q.sample(&self.z, &mut self.offset);
        for (i, &(s, k)) in sx.d.slots.iter().enumerate() {
            let x0 = self.x.stream(s)[k];
            let v = x0 as f64 + self.offset[i];
            if !(0.0..1.0).contains(&v) || v as f32 >= 1.0 {
                tally.left_cube += 1;
                proposal.f = 0.0;
                proposal.records.clear();
                return 0.0;
            }
            self.y.set(s, k, v as f32);
            self.offset[i] = (v as f32) as f64 - x0 as f64;
        }
        w.eval(env, &mut self.y, proposal);
        if !(proposal.f > 0.0) {
            return 0.0;
        }
        let slots = std::mem::take(&mut self.dx.d.slots);
        let same = self.shape_y(env, w.scratch, proposal, Some(&slots), tally);
        let sx = &mut self.dx;
        sx.d.slots = slots;
        if !same {
            tally.layout_changed += 1;
            return 0.0;
        }
        let lq_xy = sx.q.log_pdf(&self.offset);
        self.offset.iter_mut().for_each(|d| *d = -*d);
        let lq_yx = self.dy.q.log_pdf(&self.offset);
        let r = proposal.f as f64 / fx * (lq_yx - lq_xy).exp();
        if fx > 0.0 && r.is_finite() {
            r.min(1.0)
        } else {
            0.0
        }
    }

    /// The proposal (`proposal`, its path still in `scratch`) becomes the state, with its
    /// derivatives (made here for a large step's).
    pub fn accept(
        &mut self,
        env: &Env,
        scratch: &BdptScratch,
        proposal: &Contributions,
        large: bool,
        tally: &mut GradientTally,
    ) {
        if large {
            self.shape_y(env, scratch, proposal, None, tally);
        }
        self.swap_in();
    }

    fn swap_in(&mut self) {
        std::mem::swap(&mut self.x, &mut self.y);
        if self.y_shaped {
            std::mem::swap(&mut self.dx, &mut self.dy);
        }
        self.x_shaped = self.y_shaped;
    }

    /// Count an accepted small step (after [`State::propose`] said it was one).
    pub fn count_accepted(&self, tally: &mut GradientTally, had_derivatives: bool) {
        if had_derivatives {
            tally.steps.1 += 1;
        } else {
            tally.no_derivatives.1 += 1;
        }
    }

    /// Whether the current state has derivatives.
    pub fn shaped(&self) -> bool {
        self.x_shaped
    }
}

//! The normaliser b = integral of f of the path-space chains (`veach`, `fused`), estimated
//! so that its error falls with the run (issue 28; `papers/normaliser.md`).
//!
//! Every chain makes BDPT samples (the bootstrap's sampler on a random-number task of its
//! own) through the run, their rays a fixed share of the chain's
//! ([`VeachSettings::b_share`](super::VeachSettings)). Each
//! sample's total F = sum_s w_s f(x_s) / p_s(x_s) (MIS-weighted, Russian roulette and the
//! raster window in the densities) is an unbiased estimate of b, independent of the chains.
//!
//! [`Normaliser::Bdpt`] (the default): b = the mean of F over the bootstrap's and the
//! interleaved samples, independent samples weighted equally; its standard error that of
//! independent samples. (Their count follows the chains' rays, so the bootstrap mean's
//! weight can vary with the bootstrap the chains start from: a second-order bias.)
//!
//! [`Normaliser::Bridge`]: bridge sampling (Meng and Wong 1996, eq. 2.1) between the BDPT
//! samples and the chains' states, which are distributed as f / b. For any function
//! h >= 0 of the path, the BDPT sample's sum_s w_s f(x_s) h(x_s) / p_s(x_s) estimates
//! integral(f h) (the weights sum to one over the strategies that make x), and the chain
//! estimates E_{f/b}[h] = integral(f h) / b, so
//!
//!   b = E_BDPT[ sum_s w_s f h / p_s ] / E_chain[ h(X) ],   h = 1 / (C + lambda r0),
//!
//! with C(x) = lum f(x) / sum_s p_s(x), the balance-heuristic contribution
//! ([`balance_contribution`]; Meng and Wong's optimal bridge, their eq. 4.1, for lambda the
//! ratio of the samples' effective sizes), r0 the bootstrap's b and lambda = [`LAMBDA`].
//! The identity holds for any h, so the only requirement is that both sides evaluate the
//! same h on a path: the numerator evaluates it on one path J per sample drawn in
//! proportion to its share of F ([`super::seed::Pick`]), F h(x_J) being an unbiased
//! estimate of the sum, through the chain's own [`VeachPath`] caches
//! ([`pick_weight`]); a path that is not a valid chain state gets h = 0 on both sides.
//! (Computing C from the BDPT sample's own densities instead disagreed with the path's at
//! delta vertices, pbrt's remapped densities against Veach's lobe probabilities, and biased
//! b by -2.4% on the glass Cornell box.) Its bias: a ratio of means (with r0 from the
//! bootstrap's samples) is biased at O(1 / n), and the chains start from the bootstrap's
//! resampled paths, not from f / b; both vanish as the run grows, and `tests/normaliser.rs`
//! bounds them at small work. Its standard error is the delta method's, the denominator's
//! from the spread of the chain groups' means, which misses the groups' shared start and
//! so is an underestimate where the chains mix slowly.
//!
//! [`Normaliser::Bootstrap`]: the bootstrap's mean alone (before issue 28; nothing
//! interleaved): its error never falls with the run.

use super::seed::PathBootstrap;
use super::state::{Regen, VeachPath};
use crate::color::luminance_f64;
use crate::metropolis::SampleSums;
use crate::path::mis::{PathPdfs, RR_START, rr_survival};
use crate::scene::Scene;
use glam::DVec3;
use serde::{Deserialize, Serialize};

/// lambda of h = 1 / (C + lambda r0): the path contribution, in units of b, above which the
/// chain rather than BDPT measures the light. No value in 0.01-10 made the bridge's error
/// on door-ajar clearly smaller than the plain mean's (`papers/normaliser.md`).
pub const LAMBDA: f64 = 1.0;

/// Which estimate of b normalises the image (`--normaliser`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum Normaliser {
    /// The plain BDPT mean of the bootstrap and the interleaved samples: independent
    /// samples weighted equally (their count follows the chains' rays: a second-order
    /// dependence on the bootstrap, `papers/normaliser.md`).
    #[default]
    Bdpt,
    /// Bridge sampling between BDPT samples (bootstrap and interleaved) and chain states:
    /// a bias that vanishes with the run, an error that is an underestimate where the
    /// chains mix slowly (see `papers/normaliser.md`).
    Bridge,
    /// The bootstrap's mean alone (before issue 28): its error never falls with the run.
    Bootstrap,
}

impl Normaliser {
    /// The `--normaliser` value.
    pub fn name(self) -> &'static str {
        match self {
            Normaliser::Bdpt => "bdpt",
            Normaliser::Bridge => "bridge",
            Normaliser::Bootstrap => "bootstrap",
        }
    }
}

/// What is fixed before the chains run: the estimator, r0 and lambda, the bootstrap's
/// numerator terms and plain values.
#[derive(Clone, Copy, Debug, Serialize, Deserialize, PartialEq)]
pub struct Base {
    pub kind: Normaliser,
    pub r0: f64,
    pub r0_se: f64,
    pub lambda: f64,
    pub numerator: SampleSums,
    pub plain: SampleSums,
}

impl Base {
    pub fn new(kind: Normaliser, boot: &PathBootstrap) -> Self {
        let mut base = Self {
            kind,
            r0: boot.b,
            r0_se: boot.b_se,
            lambda: LAMBDA,
            numerator: SampleSums::default(),
            plain: SampleSums::default(),
        };
        let bridge = kind == Normaliser::Bridge;
        for (&f, &c) in boot.f.iter().zip(&boot.c_pick) {
            if bridge {
                base.numerator.add(base.numerator_term(f as f64, c as f64));
            }
            base.plain.add(f as f64);
        }
        base
    }

    /// A BDPT sample's numerator term F / (C_J + lambda r0): its total weighted luminance F
    /// and the C of the path J it drew in proportion to its share of F.
    pub fn numerator_term(&self, f: f64, c: f64) -> f64 {
        if f > 0.0 {
            f / (c + self.lambda * self.r0)
        } else {
            0.0
        }
    }

    /// A chain state's denominator term 1 / (C + lambda r0).
    pub fn denominator_term(&self, c: f64) -> f64 {
        1.0 / (c + self.lambda * self.r0)
    }

    /// Does the run need the chain states' C and the samples' drawn paths (the bridge)?
    pub fn needs_states(&self) -> bool {
        self.kind == Normaliser::Bridge && self.r0 > 0.0
    }
}

/// A chain group's part: its interleaved BDPT samples' numerator terms and plain values,
/// and the sum of its chain states' denominator terms.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Tally {
    pub numerator: SampleSums,
    pub plain: SampleSums,
    pub denominator: f64,
    pub states: u64,
}

impl Tally {
    pub fn add(&mut self, o: &Tally) {
        self.numerator.merge(&o.numerator);
        self.plain.merge(&o.plain);
        self.denominator += o.denominator;
        self.states += o.states;
    }
}

/// b and what it is made of (the stats file's `normaliser`).
#[derive(Clone, Copy, Debug, Default, Serialize, PartialEq)]
pub struct Estimate {
    pub estimator: Normaliser,
    pub b: f64,
    pub b_se: f64,
    /// The plain BDPT mean of the bootstrap and interleaved samples, and its error.
    pub b_bdpt: f64,
    pub b_se_bdpt: f64,
    pub bootstrap_samples: u64,
    pub interleaved_samples: u64,
    pub chain_states: u64,
    /// The bridge's numerator and denominator, and their relative standard errors (the
    /// shares of b's relative variance are their squares); 0 for the other estimators.
    pub numerator: f64,
    pub numerator_rel_se: f64,
    pub denominator: f64,
    pub denominator_rel_se: f64,
}

/// b from the base and the groups' tallies (in group order). The bridge falls back to the
/// plain BDPT mean before any chain state is counted.
pub fn estimate(base: &Base, groups: &[Tally]) -> Estimate {
    let mut all = Tally::default();
    for g in groups {
        all.add(g);
    }
    let mut plain = base.plain;
    plain.merge(&all.plain);
    let (b_bdpt, b_se_bdpt) = plain.mean_se();
    let mut num = base.numerator;
    num.merge(&all.numerator);
    let (n, n_se) = num.mean_se();
    let d = all.denominator / all.states.max(1) as f64;
    let d_rel_se = between_groups_rel_se(groups, d);
    let mut e = Estimate {
        estimator: base.kind,
        b_bdpt,
        b_se_bdpt,
        bootstrap_samples: base.plain.n,
        interleaved_samples: all.plain.n,
        chain_states: all.states,
        numerator: n,
        numerator_rel_se: if n > 0.0 { n_se / n } else { 0.0 },
        denominator: d,
        denominator_rel_se: d_rel_se,
        ..Default::default()
    };
    (e.b, e.b_se) = match base.kind {
        Normaliser::Bootstrap => (base.r0, base.r0_se),
        Normaliser::Bridge if d > 0.0 && n > 0.0 => {
            let b = n / d;
            (b, b * e.numerator_rel_se.hypot(d_rel_se))
        }
        _ => (b_bdpt, b_se_bdpt),
    };
    e
}

/// The denominator's relative standard error from the spread of the groups' means (each
/// weighted by its states), 0 with fewer than two groups.
fn between_groups_rel_se(groups: &[Tally], d: f64) -> f64 {
    let used: Vec<&Tally> = groups.iter().filter(|g| g.states > 0).collect();
    let k = used.len() as f64;
    if k < 2.0 || !(d > 0.0) {
        return 0.0;
    }
    let total: f64 = used.iter().map(|g| g.states as f64).sum();
    let ss: f64 = used
        .iter()
        .map(|g| {
            let w = g.states as f64 / total;
            (w * (g.denominator / g.states as f64 - d)).powi(2)
        })
        .sum();
    (ss * k / (k - 1.0)).sqrt() / d
}

/// C(x) = lum f(x) / sum_s p_s(x): the balance-heuristic contribution of path `x` in the
/// true densities of the bootstrap's walks (Russian roulette from walk index `rr_start`;
/// the raster over the window, as `x`'s caches hold it), over the strategies s that can
/// make it. Per channel, 1 / sum_s (survival_s / C*_s) with C*_s = f / p_s
/// ([`VeachPath::run_contribution`]); infinite when no strategy can make x (q(x) = 0: the
/// bridge's identity holds over q's support, so such paths count in neither term and b
/// still includes their light, which the BDPT mean misses).
pub fn balance_contribution(x: &VeachPath, rr_start: usize) -> f64 {
    let n = x.len();
    let mut inv = DVec3::ZERO;
    for s in 0..n {
        let Some(cs) = x.run_contribution(0, n as isize - 1, s as isize - 1, Regen::Sampled, &[])
        else {
            continue;
        };
        inv += survival(x, s, rr_start) / cs;
    }
    if inv == DVec3::ZERO {
        // No strategy makes x: q(x) = 0, so x's denominator term 1 / (C + lambda r0) is 0.
        return f64::INFINITY;
    }
    let c = luminance_f64(DVec3::ONE / inv);
    // f = 0 (or a NaN): not a state the chain can be in.
    if c > 0.0 { c } else { f64::INFINITY }
}

/// C of a path a BDPT sample drew ([`super::seed::Pick`]), by the function the chain's
/// states use ([`balance_contribution`] of the path's [`VeachPath`] caches), so that the
/// numerator and the denominator weigh every path alike; infinite (weight 0) when the path
/// is not a valid chain state (`x.update` fails), as the chain never visits it.
pub fn pick_weight(scene: &Scene, margin: f32, x: &mut VeachPath, pdfs: &mut PathPdfs) -> f64 {
    if !x.update(scene, margin, pdfs) {
        return f64::INFINITY;
    }
    balance_contribution(x, RR_START)
}

/// The Russian roulette survival probabilities strategy s's walks pass to make `x`: the
/// light walk's at x_0..x_{s-2} (walk index i at x_i), the eye walk's at x_{n-1}..x_{s+1}
/// (walk index n - 1 - i), as [`crate::path::mis::PathPdfs`] counts them.
fn survival(x: &VeachPath, s: usize, rr_start: usize) -> f64 {
    let n = x.len();
    let mut q = 1.0f64;
    for k in 1..s {
        q *= rr_survival(x.x[k - 1].rr_albedo(), k - 1, rr_start) as f64;
    }
    for k in s..n.saturating_sub(1) {
        q *= rr_survival(x.x[k + 1].rr_albedo(), n - 2 - k, rr_start) as f64;
    }
    q
}

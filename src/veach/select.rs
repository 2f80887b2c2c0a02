//! Which mutation an iteration tries (`--mutation-select`).
//!
//! - `fixed`: the mixture's probabilities p_m whatever the path; a mutation that does not
//!   apply to the current path is a rejection (the chain stays), so the choice never enters
//!   the acceptance ratio.
//! - `applicable`: the choice among the mutations whose form the current path has, with
//!   probability p_m / W(x), W(x) = sum of p_m' over the mutations suitable for x (Mitsuba
//!   0.6's `suitability`). The choice is then part of T: the acceptance ratio gains
//!   P(m | y) / P(m | x) = W(x) / W(y), and a proposal whose reverse mutation could not be
//!   chosen at y has T(y -> x) = 0.

use super::params::{Mutation, MutationMix, MutatorOptions};
use super::state::VeachPath;

/// How each iteration picks its mutation.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum MutationSelect {
    /// The fixed mixture; an inapplicable choice is a rejection.
    #[default]
    Fixed,
    /// Among the mutations that apply to the current path, in proportion to the mixture.
    Applicable,
}

/// W(x): the mixture's weight on the mutations suitable for `x`.
pub fn suitable_weight(mix: &MutationMix, opts: MutatorOptions, x: &VeachPath) -> f64 {
    Mutation::ALL
        .iter()
        .zip(mix.p)
        .filter(|&(&m, p)| p > 0.0 && m.suitable(x, opts))
        .map(|(_, p)| p as f64)
        .sum()
}

impl MutationSelect {
    /// The mutation to try at `x` with `u` in [0, 1), and W(x) for [`Self::ratio`] (`applicable`
    /// only; 1 for `fixed`); `None` when `applicable` finds none that applies (the chain
    /// stays).
    pub fn choose(
        self,
        mix: &MutationMix,
        opts: MutatorOptions,
        x: &VeachPath,
        u: f32,
    ) -> Option<(Mutation, f64)> {
        match self {
            MutationSelect::Fixed => Some((mix.sample(u), 1.0)),
            MutationSelect::Applicable => {
                let w = suitable_weight(mix, opts, x);
                if !(w > 0.0) {
                    return None;
                }
                let target = u as f64 * w;
                let mut acc = 0.0;
                let mut last = Mutation::Bidirectional;
                for (&m, p) in Mutation::ALL.iter().zip(mix.p) {
                    if p > 0.0 && m.suitable(x, opts) {
                        last = m;
                        acc += p as f64;
                        if target < acc {
                            return Some((m, w));
                        }
                    }
                }
                Some((last, w))
            }
        }
    }

    /// P(m | y) / P(m | x) for a proposal y made by mutation `m` from x, whose W(x) `choose`
    /// returned: zero when m could not be chosen at y (the reverse move is impossible).
    pub fn ratio(
        self,
        mix: &MutationMix,
        opts: MutatorOptions,
        (m, w_x): (Mutation, f64),
        y: &VeachPath,
    ) -> f64 {
        if !m.suitable(y, opts) {
            return 0.0;
        }
        match self {
            MutationSelect::Fixed => 1.0,
            MutationSelect::Applicable => {
                let wy = suitable_weight(mix, opts, y);
                if wy > 0.0 { w_x / wy } else { 0.0 }
            }
        }
    }
}

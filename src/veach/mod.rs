//! Veach path-space Metropolis light transport (Veach and Guibas 1997; thesis chapter 11):
//! a chain whose state is an explicit path, mutated by bidirectional mutations,
//! perturbations and lens subpath mutations through the path-space core of [`crate::path`].
//!
//! - [`state`]: the state and the per-vertex factors every acceptance ratio is built from;
//! - [`bidir`], [`perturb`], [`lens_subpath`]: the mutations; [`local`]: local sampling;
//! - [`params`]: their parameter distributions and the fixed mixture; [`select`]: which
//!   mutation an iteration tries;
//! - [`mutator`]: the interface every mutation implements (suitability, proposal);
//! - [`seed`]: the BDPT bootstrap; [`driver`]: the chains; [`check`]: `--check`.

pub mod bidir;
pub mod check;
pub mod driver;
pub mod finish;
pub mod lens_subpath;
pub mod local;
pub mod manifold;
pub mod mutator;
pub mod normaliser;
pub mod params;
pub mod perturb;
pub mod pss;
pub mod seed;
pub mod select;
pub mod state;
pub mod stats;
pub mod technique;

pub use driver::{Output, render};

use lens_subpath::LensPoints;
use params::MutationMix;
use select::MutationSelect;
use serde::Serialize;

/// veach's own knobs (the bootstrap and chain counts are
/// [`crate::metropolis::MetropolisSettings`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct VeachSettings {
    /// The fixed mutation mixture (`--mutations`).
    pub mutations: MutationMix,
    /// How each iteration picks its mutation (`--mutation-select`).
    pub mutation_select: MutationSelect,
    /// The lens subpath mutation's raster points (`--lens-subpath-points`).
    pub lens_points: LensPoints,
    /// The manifold perturbation treats glossy vertices as specular by their roughness
    /// (`--manifold-glossy`).
    pub manifold_glossy: bool,
    /// Which ends the manifold perturbation starts from (`--manifold-start`).
    pub manifold_start: params::ManifoldStart,
    /// The primary-sample step's parameters (`--mode fused`).
    pub primary: pss::PssStep,
    /// `--mode fused`: the probability of a primary-sample step (`--fused-mix`); the
    /// mixture's other mutations share the rest.
    pub fused_mix: f32,
    /// Which estimate of b normalises the image (`--normaliser`).
    pub normaliser: normaliser::Normaliser,
    /// The BDPT samples interleaved through the run for b: their rays as a share of the
    /// chains' (`--b-share`; 0: none).
    pub b_share: f32,
    /// Who renders direct illumination (`--direct`).
    pub direct: DirectKind,
    /// `--direct separate`: samples per pixel of the direct-lighting pass.
    pub direct_spp: u32,
    /// Verify every proposal (`--check`; always on in debug builds).
    pub check: bool,
    /// Benches only: keep the mutations that can never apply to the scene in the mixture
    /// instead of switching them off, to measure what switching them off saves.
    #[serde(skip)]
    pub keep_inapplicable: bool,
}

impl Default for VeachSettings {
    fn default() -> Self {
        Self {
            mutations: MutationMix::default(),
            mutation_select: MutationSelect::default(),
            lens_points: LensPoints::default(),
            manifold_glossy: true,
            manifold_start: params::ManifoldStart::default(),
            primary: pss::PssStep::default(),
            fused_mix: 0.2,
            normaliser: normaliser::Normaliser::Bdpt,
            b_share: 0.05,
            direct: DirectKind::Mlt,
            direct_spp: 16,
            check: cfg!(debug_assertions),
            keep_inapplicable: false,
        }
    }
}

impl VeachSettings {
    /// The options that decide, beside the mixture, which paths a mutation applies to.
    pub fn options(&self) -> params::MutatorOptions {
        params::MutatorOptions {
            manifold_glossy: self.manifold_glossy,
            manifold_start: self.manifold_start,
        }
    }
}

/// Who renders paths of fewer than two bounces in `veach` mode.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum DirectKind {
    /// The Metropolis chain renders every path.
    #[default]
    Mlt,
    /// Light and BSDF sampling with MIS (`pt` at depth <= 1) render emitters seen directly and
    /// direct illumination; the chain renders paths of two or more bounces (Veach 11.5).
    Separate,
}

/// What a mutation made of the current path.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    /// The path does not have the form the mutation needs (a rejection: the chain stays).
    NotApplicable,
    /// A proposal was lost before it could be evaluated: a sample absorbed, a ray escaping,
    /// a change of form, a blocked connection, zero contribution.
    Rejected,
    /// A proposal with acceptance ratio f(y) T(y->x) / (f(x) T(x->y)) = `ratio`, not yet
    /// capped at one (the driver multiplies in the mutation choice's own ratio first).
    Proposed { ratio: f64 },
}

//! Veach path-space Metropolis light transport (Veach and Guibas 1997; thesis chapter 11):
//! a chain whose state is an explicit path, mutated by bidirectional mutations,
//! perturbations and lens subpath mutations through the path-space core of [`crate::path`].
//!
//! - [`path`]: the state and the per-vertex factors every acceptance ratio is built from;
//! - [`bidir`], [`perturb`], [`lens_subpath`]: the mutations; [`local`]: local sampling;
//! - [`params`]: their parameter distributions and the fixed mixture; [`select`]: which
//!   mutation an iteration tries;
//! - [`seed`]: the BDPT bootstrap; [`driver`]: the chains; [`check`]: `--check`.

pub mod bidir;
pub mod check;
pub mod driver;
pub mod lens_subpath;
pub mod local;
pub mod params;
pub mod path;
pub mod perturb;
pub mod seed;
pub mod select;
pub mod stats;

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

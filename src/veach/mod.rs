//! Veach path-space Metropolis light transport (Veach and Guibas 1997; thesis chapter 11):
//! a chain whose state is an explicit path, mutated by bidirectional mutations,
//! perturbations and lens subpath mutations through the path-space core of [`crate::path`].
//!
//! In progress (issue 5): so far the mutations' parameter distributions and the fixed
//! mutation mixture ([`params`]); the chain and the mutations themselves follow.

pub mod params;

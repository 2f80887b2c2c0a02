//! The mutation interface (Mitsuba 0.6's `Mutator`: `suitability`, `sampleMutation`, `Q`):
//! each of Veach's mutations is a type implementing [`Mutator`], and [`Mutation::with`] is
//! the one place that maps the mixture's closed set of names to those types, so the driver,
//! the selection and the scene test each make one generic call instead of a `match` of
//! their own. Dispatch stays static: every call is monomorphised per mutation.

use super::Outcome;
use super::local::MutationContext;
use super::params::{Mutation, MutatorOptions};
use super::state::VeachPath;
use super::{bidir, lens_subpath, manifold, perturb, pss};
use crate::scene::Scene;

/// One kind of path-space mutation.
pub trait Mutator {
    /// Its place in the mixture.
    const KIND: Mutation;
    /// Can it ever apply in `scene` with paths of at most `max_depth` bounces? (A mutation
    /// that cannot is switched off before the render and never tried.)
    fn applies(scene: &Scene, max_depth: u32, opts: MutatorOptions) -> bool;
    /// Does path `x` have the form it needs (Mitsuba's suitability)? The same test
    /// [`Self::propose`] makes first.
    fn suitable(x: &VeachPath, opts: MutatorOptions) -> bool;
    /// Propose y from x: [`Outcome::Proposed`] carries the uncapped ratio
    /// f(y) T(y -> x) / (f(x) T(x -> y)) (area-product measure on both sides, so the
    /// transition densities are each mutation's own; the driver multiplies in the choice of
    /// mutation and caps it at one).
    fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome;
}

/// A computation generic over the mutation, run by [`Mutation::with`].
pub trait WithMutator {
    type Output;
    fn call<M: Mutator>(self) -> Self::Output;
}

impl Mutation {
    /// `f.call::<M>()` with `M` this mutation's [`Mutator`].
    pub fn with<F: WithMutator>(self, f: F) -> F::Output {
        match self {
            Mutation::Bidirectional => f.call::<bidir::Bidirectional>(),
            Mutation::Lens => f.call::<perturb::LensPerturbation>(),
            Mutation::Caustic => f.call::<perturb::CausticPerturbation>(),
            Mutation::MultiChain => f.call::<perturb::MultiChainPerturbation>(),
            Mutation::LensSubpath => f.call::<lens_subpath::LensSubpath>(),
            Mutation::PrimarySample => f.call::<pss::PrimarySampleStep>(),
            Mutation::Manifold => f.call::<manifold::ManifoldPerturbation>(),
        }
    }

    /// [`Mutator::applies`] of this mutation.
    pub fn applies(self, scene: &Scene, max_depth: u32, opts: MutatorOptions) -> bool {
        struct Applies<'a>(&'a Scene, u32, MutatorOptions);
        impl WithMutator for Applies<'_> {
            type Output = bool;
            fn call<M: Mutator>(self) -> bool {
                M::applies(self.0, self.1, self.2)
            }
        }
        self.with(Applies(scene, max_depth, opts))
    }

    /// [`Mutator::suitable`] of this mutation.
    pub fn suitable(self, x: &VeachPath, opts: MutatorOptions) -> bool {
        struct Suitable<'a>(&'a VeachPath, MutatorOptions);
        impl WithMutator for Suitable<'_> {
            type Output = bool;
            fn call<M: Mutator>(self) -> bool {
                M::suitable(self.0, self.1)
            }
        }
        self.with(Suitable(x, opts))
    }

    /// [`Mutator::propose`] of this mutation.
    pub fn propose(self, ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
        struct Propose<'c, 'a, 'p>(
            &'c mut MutationContext<'a>,
            &'p VeachPath,
            &'p mut VeachPath,
        );
        impl WithMutator for Propose<'_, '_, '_> {
            type Output = Outcome;
            fn call<M: Mutator>(self) -> Outcome {
                M::propose(self.0, self.1, self.2)
            }
        }
        self.with(Propose(ctx, x, y))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The one match sends every mutation to its own type.
    #[test]
    fn with_maps_each_mutation_to_its_mutator() {
        struct Kind;
        impl WithMutator for Kind {
            type Output = Mutation;
            fn call<M: Mutator>(self) -> Mutation {
                M::KIND
            }
        }
        for (i, m) in Mutation::ALL.into_iter().enumerate() {
            assert_eq!(m.with(Kind), m);
            assert_eq!(m.index(), i, "ALL is in declaration order");
        }
    }
}

//! The manifold perturbation (Jakob and Marschner 2012, section 5; Mitsuba 0.6's
//! `mut_manifold.cpp`) from either end (`--manifold-start`; the light start is
//! [`light`]'s). From the eye: for a path E S* D S+ (D|L), move the raster point as the
//! lens perturbation does, retrace the eye chain to the new diffuse vertex b', and solve
//! the light-side specular chain between its fixed end x_e and b' by a manifold walk
//! ([`crate::path::manifold`]). Veach's perturbations cannot keep such a path: the edge
//! from b to its light side is specular, so no connection can be made there, and a
//! retrace from x_e would have to hit b' by chance.
//!
//! The acceptance (`papers/manifold.md`): in the area measure of the non-specular vertices,
//! the raster offset's density is the same both ways and the eye chain's Jacobian is in
//! its vertex densities (as for the lens perturbation), while the light chain is a function
//! of b', its factor the generalised geometric term G(x_e <-> b) and the lobes' throughput
//! in importance transport:
//!
//! ```text
//! Q = [eye run, as the lens perturbation's] f(b) G_gen(x_e <-> b) prod dv_imp f(x_e)
//! ```
//!
//! and a = Q(y) / Q(x). The walk runs in the plane through b and b' whose normal is the
//! mean of their geometric normals (Mitsuba's choice, the same for the reverse move), and
//! the move is reversible only if walking y's chain back to b returns x's: else rejected.
//!
//! With `--manifold-glossy on` (the paper's section 5.4) a rough conductor or dielectric
//! joins a chain with probability P_s(alpha) from its roughness ([`specular_probability`]),
//! else it ends it: from the lens down, b = x_d is the first vertex decided non-specular,
//! and below it x_e the next one. A glossy vertex treated as specular keeps its half
//! vector's offset o_i: on the light side the walk's constraint is c_i = o_i, on the eye
//! side the retrace bends about the microfacet normal that keeps it
//! ([`crate::path::manifold::ChainVertex::bend`]). So the proposal is symmetric in the
//! coordinates (raster point, offsets), and each such vertex adds to Q, for the vertex it
//! generates (x_{i+1} on the light side, x_{i-1} on the eye side), its f factor, the
//! cosine towards that vertex and the solid angle per unit offset
//! ([`crate::path::manifold::solid_angle_per_offset`]) in place of a delta's lobe:
//!
//! ```text
//! Q = [eye run | o] f(b) G_gen(x_e <-> b | o) prod_delta dv_imp prod_glossy f_i |cos_o| |d omega_o / d o_i| f(x_e)
//! ```
//!
//! and the ratio gains P(decisions | y) / P(decisions | x) (one unless b' lands on another
//! material or a roughness varies). After a glossy eye chain the light chain may be empty
//! (E G+ D (D|L)): b' is then connected to x_e, and G_gen is G.
//!
use super::Outcome;
use super::local::MutationContext;
use super::mutator::Mutator;
use super::params::Mutation;
use super::params::MutatorOptions;
use super::state::VeachPath;
use crate::path::Vertex;
use crate::path::manifold::{Chain, ChainVertex, EPSILON, Role, WalkTally};
use crate::scene::Scene;
use glam::DVec3;

mod eye;
mod form;
mod light;
pub use form::{manifold_form, specular_probability};
pub use light::light_form;

/// How far (relative to the coordinates) the light-side retrace may end from the eye
/// chain's b', and the walk back from x's chain: ten times the walk's own tolerance.
pub(super) const MATCH: f64 = 10.0 * EPSILON;

/// Per-thread buffers and counts of the manifold perturbation.
#[derive(Default)]
pub struct ManifoldScratch {
    /// Whether glossy vertices may join a chain (`--manifold-glossy`).
    pub opts: MutatorOptions,
    /// The last proposal's chains (for `--check`): x_e and x_d (from the light: 0 and x_d).
    pub form: (usize, usize),
    /// The last proposal's x_k when it started from the light (its chain x_k .. x_d), else
    /// `None`.
    pub light_end: Option<usize>,
    pub(super) chain: Chain,
    pub(super) back: Chain,
    pub(super) light: Vec<Vertex>,
    /// Proposals started from the light end.
    pub light_starts: u64,
    /// Proposals whose chain holds a glossy vertex treated as specular.
    pub glossy_chains: u64,
    /// The walks' figures (forward and back).
    pub walks: WalkTally,
    /// Proposals whose light-side retrace did not end at b' (its material, to the walk's
    /// tolerance), and whose walk back (or its retrace) did not return x's chain.
    pub unmatched: u64,
    pub irreversible: u64,
    /// Proposals whose light chain was empty (x_d connected to x_e, after a glossy eye
    /// chain).
    pub connections: u64,
}

impl ManifoldScratch {
    pub fn new(opts: MutatorOptions) -> Self {
        Self {
            opts,
            ..Default::default()
        }
    }
}

/// Fill `chain` with path `p`'s chain from x_pinned (pinned) to x_free (free, moving in its
/// geometric plane), the specular vertices between them in that order (the eye start's
/// light-side chain x_e .. x_d, the light start's eye-side chain x_k .. x_d); false when a
/// vertex is no chain vertex.
pub(super) fn load(
    scene: &Scene,
    chain: &mut Chain,
    p: &[Vertex],
    pinned: usize,
    free: usize,
) -> bool {
    let at = |i: usize| p[i].p.as_dvec3();
    let up = pinned < free;
    let (before, after) = (
        |i: usize| if up { i - 1 } else { i + 1 },
        |i: usize| if up { i + 1 } else { i - 1 },
    );
    chain.v.clear();
    chain.v.push(ChainVertex::endpoint(
        &p[pinned],
        Role::Pinned,
        at(after(pinned)) - at(pinned),
    ));
    for j in 1..pinned.abs_diff(free) {
        let i = if up { pinned + j } else { pinned - j };
        let (v, prev, next) = (&p[i], at(before(i)), at(after(i)));
        let Some(mut c) = ChainVertex::specular(scene, v.tri, v.p, v.p_err, prev, next) else {
            return false;
        };
        // A glossy vertex keeps its half vector's offset; a delta one solves c = 0.
        if !is_delta(v) {
            c.keep_offset(prev, next);
        }
        chain.v.push(c);
    }
    chain.v.push(ChainVertex::endpoint(
        &p[free],
        Role::Free,
        at(free) - at(before(free)),
    ));
    true
}

/// The walk's plane through b and b': normal the mean of their geometric normals made
/// orthogonal to b' - b (symmetric in the two, so the reverse move walks in it too).
pub(super) fn walk_plane(b: &Vertex, b_new: &Vertex) -> Option<DVec3> {
    let (mut n1, n2) = (b.ng.as_dvec3(), b_new.ng.as_dvec3());
    if n1.dot(n2) < 0.0 {
        n1 = -n1;
    }
    let rel = (b_new.p.as_dvec3() - b.p.as_dvec3()).try_normalize()?;
    let n = n1 + n2;
    (n - rel * rel.dot(n)).try_normalize()
}

/// Walk `chain`'s free end to `target` in the plane of normal `plane`.
pub(super) fn walk_in(
    ctx: &mut MutationContext,
    chain: &mut Chain,
    plane: DVec3,
    target: DVec3,
) -> bool {
    walk_to(ctx, chain, plane, target, EPSILON)
}

/// [`walk_in`] to within `eps` of the chain's largest coordinate.
pub(super) fn walk_to(
    ctx: &mut MutationContext,
    chain: &mut Chain,
    plane: DVec3,
    target: DVec3,
    eps: f64,
) -> bool {
    let end = chain.v.len() - 1;
    let v = &mut chain.v[end];
    (v.ng, v.n) = (plane, plane);
    (v.s, v.t) = plane.any_orthonormal_pair();
    chain.walk(ctx.scene, target, eps, ctx.counters).is_ok()
}

/// From the vertex's BSDF (a path's `delta` cache may not be filled yet).
pub(super) fn is_delta(v: &Vertex) -> bool {
    v.bsdf.is_some_and(|b| b.is_delta())
}

/// Which starts path `x` allows under `opts` (`--manifold-start`): (eye, light).
pub fn starts(x: &VeachPath, opts: MutatorOptions) -> (bool, bool) {
    let s = opts.manifold_start;
    (
        s.eye() && manifold_form(x, opts).is_some(),
        s.light() && light_form(x).is_some(),
    )
}

/// The manifold perturbation from one of the ends `x` allows, each equally likely: the
/// choice is part of T, so the ratio gains c(x) / c(y) (c the number of starts a path
/// allows), zero when y does not allow the start taken.
pub fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
    let opts = ctx.manifold.opts;
    let (eye, light) = starts(x, opts);
    let from_light = match (eye, light) {
        (false, false) => return Outcome::NotApplicable,
        (true, true) => ctx.rng.uniform() < 0.5,
        (_, light) => light,
    };
    let outcome = if from_light {
        light::propose(ctx, x, y)
    } else {
        eye::propose_eye(ctx, x, y)
    };
    let Outcome::Proposed { ratio } = outcome else {
        return outcome;
    };
    let (eye_y, light_y) = starts(y, opts);
    let count = |a: bool, b: bool| (a as u32 + b as u32) as f64;
    let ratio = if (from_light && light_y) || (!from_light && eye_y) {
        ratio * count(eye, light) / count(eye_y, light_y)
    } else {
        0.0
    };
    Outcome::Proposed { ratio }
}

/// The manifold perturbation as a [`Mutator`].
pub struct ManifoldPerturbation;

impl Mutator for ManifoldPerturbation {
    const KIND: Mutation = Mutation::Manifold;
    /// It needs a specular vertex on the light side of a diffuse one: delta BSDFs in the
    /// scene and two bounces.
    fn applies(scene: &Scene, max_depth: u32, opts: MutatorOptions) -> bool {
        (scene.features.specular || (opts.manifold_glossy && scene.features.glossy))
            && max_depth >= 2
    }
    fn suitable(x: &VeachPath, opts: MutatorOptions) -> bool {
        let (eye, light) = starts(x, opts);
        eye || light
    }
    fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
        propose(ctx, x, y)
    }
}

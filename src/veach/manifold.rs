//! The manifold perturbation (Jakob and Marschner 2012, section 5; Mitsuba 0.6's
//! `mut_manifold.cpp`), eye first: for a path E S* D S+ (D|L), move the raster point as the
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

use super::Outcome;
use super::local::{MutationContext, Replaced};
use super::mutator::Mutator;
use super::params::Mutation;
use super::perturb::{first_diffuse, perturbed_ray, retrace};
use super::state::{VeachPath, normalized};
use crate::bsdf::TransportMode;
use crate::color::luminance_f64;
use crate::path::manifold::{Chain, ChainVertex, EPSILON, Role, WalkTally};
use crate::path::{Vertex, VertexKind};
use crate::scene::Scene;
use glam::DVec3;

/// How far (relative to the coordinates) the light-side retrace may end from the eye
/// chain's b', and the walk back from x's chain: ten times the walk's own tolerance.
const MATCH: f64 = 10.0 * EPSILON;

/// Per-thread buffers and counts of the manifold perturbation.
#[derive(Default)]
pub struct ManifoldScratch {
    chain: Chain,
    back: Chain,
    light: Vec<Vertex>,
    /// The walks' figures (forward and back).
    pub walks: WalkTally,
    /// Proposals whose light-side retrace did not end at b' (its material, to the walk's
    /// tolerance), and whose walk back (or its retrace) did not return x's chain.
    pub unmatched: u64,
    pub irreversible: u64,
}

/// The form E S* D S+ (D|L): (e, d) with x_d the first non-delta vertex from the eye (a
/// surface), x_{e+1} .. x_{d-1} delta (one at least) and x_e neither delta nor an
/// environment direction.
pub fn manifold_form(x: &VeachPath) -> Option<(usize, usize)> {
    let d = first_diffuse(x)?;
    if d < 2 || !x.delta[d - 1] {
        return None;
    }
    let e = d - 1 - x.specular_run_down(d - 1);
    (!x.delta[e] && x.x[e].kind != VertexKind::Environment).then_some((e, d))
}

/// Fill `chain` with path `p`'s light-side chain x_e (pinned) .. x_d (free, moving in its
/// geometric plane); false when a vertex is no chain vertex.
fn load(scene: &Scene, chain: &mut Chain, p: &[Vertex], e: usize, d: usize) -> bool {
    let at = |i: usize| p[i].p.as_dvec3();
    chain.v.clear();
    chain.v.push(ChainVertex::endpoint(
        &p[e],
        Role::Pinned,
        at(e + 1) - at(e),
    ));
    for (i, v) in p.iter().enumerate().take(d).skip(e + 1) {
        match ChainVertex::specular(scene, v.tri, v.p, v.p_err, at(i - 1), at(i + 1)) {
            Some(c) => chain.v.push(c),
            None => return false,
        }
    }
    chain
        .v
        .push(ChainVertex::endpoint(&p[d], Role::Free, at(d) - at(d - 1)));
    true
}

/// The walk's plane through b and b': normal the mean of their geometric normals made
/// orthogonal to b' - b (symmetric in the two, so the reverse move walks in it too).
fn walk_plane(b: &Vertex, b_new: &Vertex) -> Option<DVec3> {
    let (mut n1, n2) = (b.ng.as_dvec3(), b_new.ng.as_dvec3());
    if n1.dot(n2) < 0.0 {
        n1 = -n1;
    }
    let rel = (b_new.p.as_dvec3() - b.p.as_dvec3()).try_normalize()?;
    let n = n1 + n2;
    (n - rel * rel.dot(n)).try_normalize()
}

/// Walk `chain`'s free end to `target` in the plane of normal `plane`.
fn walk_in(ctx: &mut MutationContext, chain: &mut Chain, plane: DVec3, target: DVec3) -> bool {
    let end = chain.v.len() - 1;
    let v = &mut chain.v[end];
    (v.ng, v.n) = (plane, plane);
    (v.s, v.t) = plane.any_orthonormal_pair();
    chain.walk(ctx.scene, target, EPSILON, ctx.counters).is_ok()
}

/// Q of path `p` (module comment); `None` when its chain is singular.
fn q(scene: &Scene, chain: &mut Chain, p: &VeachPath, e: usize, d: usize) -> Option<DVec3> {
    if !load(scene, chain, &p.x, e, d) {
        return None;
    }
    let g = chain.generalized_g()?;
    let mut r = DVec3::ONE;
    p.eye_factors(&mut r, d, p.len() - 2, false, &[]);
    r *= p.f[d] * p.f[e] * g;
    for i in e + 1..d {
        r *= p.dv_imp[i];
    }
    Some(r)
}

/// Retrace path `p`'s light chain from x_e towards `aim` (the walked x_{e+1}) through the
/// same lobes into `out`: true when it ends on the material of `end`, within `MATCH` of
/// the coordinates' scale `scale` from it.
fn retrace_ends_at(
    ctx: &mut MutationContext,
    p: &VeachPath,
    (e, d): (usize, usize),
    aim: DVec3,
    end: &Vertex,
    scale: f64,
    out: &mut Vec<Vertex>,
) -> bool {
    out.clear();
    let from = &p.x[e];
    let Some(w) = (aim - from.p.as_dvec3()).try_normalize() else {
        return false;
    };
    let ray = from.spawn_point().spawn(w.as_vec3());
    if !retrace(ctx, p, ray, e + 1..d, TransportMode::Importance, out) || out.len() != d - e {
        return false;
    }
    let material = |v: &Vertex| ctx.scene.attrs[v.tri as usize].material;
    let last = &out[d - e - 1];
    material(last) == material(end)
        && (last.p.as_dvec3() - end.p.as_dvec3()).length() <= MATCH * scale
}

/// The light side of a proposal whose eye chain `eye` (from the lens down to b') is
/// retraced: walk, retrace from x_e, check reversibility, and the acceptance ratio.
fn light_side(
    ctx: &mut MutationContext,
    m: &mut ManifoldScratch,
    x: &VeachPath,
    y: &mut VeachPath,
    (e, d): (usize, usize),
    eye: &[Vertex],
) -> Outcome {
    let (scene, n) = (ctx.scene, x.len());
    let b_new = *eye.last().expect("a retrace ends on a vertex");
    // The chain's own coordinates (not the lens's or a far light's) set what f32 resolves.
    let scale = x.x[e..=d]
        .iter()
        .chain([&b_new])
        .map(|v| v.p.abs().max_element())
        .fold(0.0, f32::max) as f64;
    let Some(plane) = walk_plane(&x.x[d], &b_new) else {
        return Outcome::Rejected;
    };
    if !load(scene, &mut m.chain, &x.x, e, d) {
        return Outcome::Rejected;
    }
    let walked = walk_in(ctx, &mut m.chain, plane, b_new.p.as_dvec3());
    m.walks.add(&std::mem::take(&mut m.chain.tally));
    if !walked {
        return Outcome::Rejected;
    }
    // The new light vertices, traced from x_e through the same lobes: they must end at b'.
    let aim = m.chain.v[1].p;
    if !retrace_ends_at(ctx, x, (e, d), aim, &b_new, scale, &mut m.light) {
        m.unmatched += 1;
        return Outcome::Rejected;
    }
    y.x.clear();
    y.x.extend_from_slice(&x.x[..=e]);
    y.x.extend_from_slice(&m.light[..d - e - 1]);
    y.x.extend(eye.iter().rev());
    y.x.push(x.x[n - 1]);
    // Reversibility: y's chain walked back to b must give x's, and the reverse move's own
    // retrace test must pass on x (a chain f32 cannot retrace could be left, never entered).
    if !load(scene, &mut m.back, &y.x, e, d) {
        return Outcome::Rejected;
    }
    let back = walk_in(ctx, &mut m.back, plane, x.x[d].p.as_dvec3());
    m.walks.add(&std::mem::take(&mut m.back.tally));
    let near = |i: usize| (m.back.v[i - e].p - x.x[i].p.as_dvec3()).length() <= MATCH * scale;
    let returns = back
        && (e + 1..d).all(near)
        && retrace_ends_at(ctx, y, (e, d), m.back.v[1].p, &x.x[d], scale, &mut m.light);
    if !returns {
        m.irreversible += 1;
        return Outcome::Rejected;
    }
    accept(ctx, m, x, y, (e, d))
}

/// The acceptance ratio Q(y) / Q(x), with y's caches and colour.
fn accept(
    ctx: &mut MutationContext,
    m: &mut ManifoldScratch,
    x: &VeachPath,
    y: &mut VeachPath,
    (e, d): (usize, usize),
) -> Outcome {
    let (scene, n) = (ctx.scene, x.len());
    if !y.update(scene, ctx.margin(), ctx.pdfs) || y.len() != n {
        return Outcome::Rejected;
    }
    let kept = x.kept_chroma([0..e, n..n]);
    let Some(qy) = q(scene, &mut m.chain, y, e, d) else {
        return Outcome::Rejected;
    };
    let Some(color) = normalized(kept * qy) else {
        return Outcome::Rejected;
    };
    y.color = color;
    let ratio = match q(scene, &mut m.chain, x, e, d) {
        Some(qx) if luminance_f64(kept * qx) > 0.0 => {
            luminance_f64(kept * qy) / luminance_f64(kept * qx)
        }
        _ => 0.0,
    };
    ctx.replaced = Replaced {
        l: e as isize,
        m: n - 1,
        m_y: n - 1,
        kd: 0,
        ka: 0,
    };
    Outcome::Proposed { ratio }
}

/// The manifold perturbation of E S* D S+ (D|L) (module comment).
pub fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
    let n = x.len();
    let Some(form) = manifold_form(x) else {
        return Outcome::NotApplicable;
    };
    let Some(ray) = perturbed_ray(ctx, x) else {
        return Outcome::Rejected;
    };
    let mut eye = std::mem::take(ctx.eye);
    eye.clear();
    let lobes = (form.1 + 1..n - 1).rev();
    let outcome = if retrace(ctx, x, ray, lobes, TransportMode::Radiance, &mut eye) {
        let mut m = std::mem::take(ctx.manifold);
        let out = light_side(ctx, &mut m, x, y, form, &eye);
        *ctx.manifold = m;
        out
    } else {
        Outcome::Rejected
    };
    *ctx.eye = eye;
    outcome
}

/// The manifold perturbation as a [`Mutator`].
pub struct ManifoldPerturbation;

impl Mutator for ManifoldPerturbation {
    const KIND: Mutation = Mutation::Manifold;
    /// It needs a specular vertex on the light side of a diffuse one: delta BSDFs in the
    /// scene and two bounces.
    fn applies(scene: &Scene, max_depth: u32) -> bool {
        scene.features.specular && max_depth >= 2
    }
    fn suitable(x: &VeachPath) -> bool {
        manifold_form(x).is_some()
    }
    fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
        propose(ctx, x, y)
    }
}

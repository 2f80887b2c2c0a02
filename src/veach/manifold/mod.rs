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
use super::local::{MutationContext, Replaced};
use super::mutator::Mutator;
use super::params::Mutation;
use super::params::MutatorOptions;
use super::perturb::{follow_lobe, perturbed_ray, retrace, retrace_with};
use super::state::{VeachPath, normalized};
use crate::bsdf::TransportMode;
use crate::color::luminance_f64;
use crate::path::Vertex;
use crate::path::connect::unoccluded;
use crate::path::manifold::{Chain, ChainVertex, EPSILON, Role, WalkTally, solid_angle_per_offset};
use crate::scene::Scene;
use glam::DVec3;

mod form;
use form::{decisions_probability, form_by};
pub use form::{manifold_form, specular_probability};

/// How far (relative to the coordinates) the light-side retrace may end from the eye
/// chain's b', and the walk back from x's chain: ten times the walk's own tolerance.
const MATCH: f64 = 10.0 * EPSILON;

/// Per-thread buffers and counts of the manifold perturbation.
#[derive(Default)]
pub struct ManifoldScratch {
    /// Whether glossy vertices may join a chain (`--manifold-glossy`).
    pub opts: MutatorOptions,
    /// The last proposal's chain: x_e and x_d (for `--check`).
    pub form: (usize, usize),
    chain: Chain,
    back: Chain,
    light: Vec<Vertex>,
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
        let Some(mut c) = ChainVertex::specular(scene, v.tri, v.p, v.p_err, at(i - 1), at(i + 1))
        else {
            return false;
        };
        // A glossy vertex keeps its half vector's offset; a delta one solves c = 0.
        if !is_delta(v) {
            c.keep_offset(at(i - 1), at(i + 1));
        }
        chain.v.push(c);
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
    // An empty light chain is a connection: its G_gen is G.
    let g = if e + 1 == d {
        p.g[e]
    } else {
        chain.generalized_g()?
    };
    let mut r = eye_run(scene, p, d)?;
    r *= p.f[d] * p.f[e] * g;
    let at = |i: usize| p.x[i].p.as_dvec3();
    for i in e + 1..d {
        if p.delta[i] {
            r *= p.dv_imp[i];
        } else {
            r *= glossy_factor(p, i, &chain.v[i - e], at(i - 1), at(i + 1));
        }
    }
    Some(r)
}

/// f_i |cos_o| |d omega_o / d o_i|: what a glossy vertex `i` treated as specular (as chain
/// vertex `c`) puts in Q for the vertex it generates at `next`, light arriving from `prev`.
fn glossy_factor(p: &VeachPath, i: usize, c: &ChainVertex, prev: DVec3, next: DVec3) -> DVec3 {
    let wo = (next - c.p).normalize();
    let cos = p.x[i].ng.as_dvec3().dot(wo).abs();
    p.f[i] * cos * solid_angle_per_offset(prev, c, next)
}

/// Path vertex `v` between the points `prev` and `next` as a glossy chain vertex keeping
/// its present offset; `None` where it is no chain vertex.
fn glossy_vertex(scene: &Scene, v: &Vertex, prev: DVec3, next: DVec3) -> Option<ChainVertex> {
    let mut c = ChainVertex::specular(scene, v.tri, v.p, v.p_err, prev, next)?;
    c.keep_offset(prev, next);
    Some(c)
}

/// The eye run's factors from the lens down to x_d, as the lens perturbation's, except that
/// a glossy vertex of the eye chain (kept at its offset) generates the next one by
/// [`glossy_factor`], light arriving from the eye's side; `None` where one is no chain
/// vertex.
fn eye_run(scene: &Scene, p: &VeachPath, d: usize) -> Option<DVec3> {
    let n = p.len();
    let at = |i: usize| p.x[i].p.as_dvec3();
    let mut r = DVec3::ONE;
    for j in (d..n - 1).rev() {
        let k = j + 1;
        if k < n - 1 && !p.delta[k] {
            let c = glossy_vertex(scene, &p.x[k], at(k + 1), at(j))?;
            r *= glossy_factor(p, k, &c, at(k + 1), at(j));
        } else {
            p.eye_factors(&mut r, j, j, false, &[]);
        }
    }
    Some(r)
}

/// Retrace path `p`'s light chain from x_e towards the walked chain `walked` (its x_{e+1})
/// into `out`: through the same lobes at delta vertices, towards the walked next vertex
/// at glossy ones (on the same material, with the same interaction); true when it ends on
/// the material of `end`, within `MATCH` of the coordinates' scale `scale` from it.
fn retrace_ends_at(
    ctx: &mut MutationContext,
    p: &VeachPath,
    (e, d): (usize, usize),
    walked: &Chain,
    (end, scale): (&Vertex, f64),
    out: &mut Vec<Vertex>,
) -> bool {
    out.clear();
    let from = &p.x[e];
    let Some(w) = (walked.v[1].p - from.p.as_dvec3()).try_normalize() else {
        return false;
    };
    let ray = from.spawn_point().spawn(w.as_vec3());
    let traced = if (e + 1..d).all(|i| is_delta(&p.x[i])) {
        retrace(ctx, p, ray, e + 1..d, TransportMode::Importance, out)
    } else {
        retrace_glossy(ctx, p, (e, d), (walked, MATCH * scale), ray, out)
    };
    if !traced || out.len() != d - e {
        return false;
    }
    let material = |v: &Vertex| ctx.scene.attrs[v.tri as usize].material;
    let last = &out[d - e - 1];
    material(last) == material(end)
        && (last.p.as_dvec3() - end.p.as_dvec3()).length() <= MATCH * scale
}

/// From the vertex's BSDF (a path's `delta` cache may not be filled yet).
fn is_delta(v: &Vertex) -> bool {
    v.bsdf.is_some_and(|b| b.is_delta())
}

/// [`retrace`] of a chain with glossy vertices: each vertex must lie within `tol` of the
/// walked one (else aiming at the next one would hide a stray); a delta vertex follows its
/// lobe, a glossy one leaves towards the walked chain's next vertex, on p's material and
/// with p's interaction there.
fn retrace_glossy(
    ctx: &mut MutationContext,
    p: &VeachPath,
    (e, d): (usize, usize),
    (walked, tol): (&Chain, f64),
    ray: crate::geometry::Ray,
    out: &mut Vec<Vertex>,
) -> bool {
    let scene = ctx.scene;
    let material = |v: &Vertex| scene.attrs[v.tri as usize].material;
    retrace_with(ctx, ray, e + 1..d, out, |i, v, wi| {
        let b = v.bsdf?;
        if (v.p.as_dvec3() - walked.v[i - e].p).length() > tol {
            return None;
        }
        if is_delta(&p.x[i]) {
            return follow_lobe(p, i, v, wi, TransportMode::Importance);
        }
        let w = (walked.v[i - e + 1].p - v.p.as_dvec3())
            .try_normalize()?
            .as_vec3();
        let reflects = wi.dot(v.ng) * w.dot(v.ng) > 0.0;
        let kept = !b.is_delta() && material(v) == material(&p.x[i]) && reflects == p.reflects(i);
        kept.then_some(w)
    })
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
    if e + 1 == d {
        // An empty light chain: b' connects to x_e.
        y.x.clear();
        y.x.extend_from_slice(&x.x[..=e]);
        y.x.extend(eye.iter().rev());
        y.x.push(x.x[n - 1]);
        if !unoccluded(scene, &y.x[e], &y.x[d], ctx.counters) {
            return Outcome::Rejected;
        }
        return accept(ctx, m, x, y, (e, d));
    }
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
    if !retrace_ends_at(ctx, x, (e, d), &m.chain, (&b_new, scale), &mut m.light) {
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
    // y's glossy vertices must measure their offsets on x's axes (the walk kept x's), or the
    // reverse move would walk another manifold.
    let mut pairs = m.chain.v.iter().zip(&m.back.v);
    if !pairs.all(|(a, b)| !a.glossy || a.rs == b.rs) {
        m.irreversible += 1;
        return Outcome::Rejected;
    }
    let back = walk_in(ctx, &mut m.back, plane, x.x[d].p.as_dvec3());
    m.walks.add(&std::mem::take(&mut m.back.tally));
    let near = |i: usize| (m.back.v[i - e].p - x.x[i].p.as_dvec3()).length() <= MATCH * scale;
    let returns = back
        && (e + 1..d).all(near)
        && retrace_ends_at(ctx, y, (e, d), &m.back, (&x.x[d], scale), &mut m.light);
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
            let glossy = m.opts.manifold_glossy;
            let decided =
                decisions_probability(y, (e, d), glossy) / decisions_probability(x, (e, d), glossy);
            decided * luminance_f64(kept * qy) / luminance_f64(kept * qx)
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

/// Retrace x's eye chain (x_{n-2} .. x_{d+1}) from `ray` down to a new x_d into `out`:
/// through the same lobes at delta vertices, and at a glossy one keeping x's offset (on
/// the same material, with the same interaction, measured on the same reference axes:
/// else the reverse move would keep other coordinates, counted in `axes`).
fn retrace_eye(
    ctx: &mut MutationContext,
    x: &VeachPath,
    d: usize,
    ray: crate::geometry::Ray,
    out: &mut Vec<Vertex>,
    axes: &mut u64,
) -> bool {
    let n = x.len();
    let lobes = (d + 1..n - 1).rev();
    if (d + 1..n - 1).all(|i| x.delta[i]) {
        return retrace(ctx, x, ray, lobes, TransportMode::Radiance, out);
    }
    let scene = ctx.scene;
    let material = |v: &Vertex| scene.attrs[v.tri as usize].material;
    let at = |i: usize| x.x[i].p.as_dvec3();
    retrace_with(ctx, ray, lobes, out, |i, v, wi| {
        if x.delta[i] {
            return follow_lobe(x, i, v, wi, TransportMode::Radiance);
        }
        let reflects = x.reflects(i);
        if v.bsdf?.is_delta() || material(v) != material(&x.x[i]) {
            return None;
        }
        let kept = glossy_vertex(scene, &x.x[i], at(i + 1), at(i - 1))?;
        let (p, wi) = (v.p.as_dvec3(), wi.as_dvec3());
        // prev and next on the sides x's interaction puts them (specular() reads the role).
        let side = if reflects { wi } else { -wi };
        let mut c = ChainVertex::specular(scene, v.tri, v.p, v.p_err, p + wi, p + side)?;
        c.hold_offset(kept.offset);
        if (c.rs, c.rt) != (kept.rs, kept.rt) {
            *axes += 1;
            return None;
        }
        let wo = c.bend(wi)?;
        let ng = v.ng.as_dvec3();
        ((wi.dot(ng) * wo.dot(ng) > 0.0) == reflects).then(|| wo.as_vec3())
    })
}

/// The manifold perturbation of E (S|G)* D (S|G)* (D|L) (module comment).
pub fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
    let n = x.len();
    let opts = ctx.manifold.opts;
    if manifold_form(x, opts).is_none() {
        return Outcome::NotApplicable;
    }
    // The chains' ends, decided vertex by vertex (random only at glossy vertices).
    let rng = &mut *ctx.rng;
    let Some(form) = form_by(x, opts.manifold_glossy, |_, _, p| rng.uniform_f64() < p) else {
        return Outcome::Rejected;
    };
    ctx.manifold.form = form;
    let (e, d) = form;
    if (e + 1..n - 1).any(|i| i != d && !x.delta[i]) {
        ctx.manifold.glossy_chains += 1;
    }
    if e + 1 == d {
        ctx.manifold.connections += 1;
    }
    let Some(ray) = perturbed_ray(ctx, x) else {
        return Outcome::Rejected;
    };
    let mut eye = std::mem::take(ctx.eye);
    eye.clear();
    let mut axes = 0;
    let outcome = if retrace_eye(ctx, x, d, ray, &mut eye, &mut axes) {
        let mut m = std::mem::take(ctx.manifold);
        let out = light_side(ctx, &mut m, x, y, form, &eye);
        *ctx.manifold = m;
        out
    } else {
        Outcome::Rejected
    };
    ctx.manifold.irreversible += axes;
    *ctx.eye = eye;
    outcome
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
        manifold_form(x, opts).is_some()
    }
    fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
        propose(ctx, x, y)
    }
}

//! The manifold perturbation from the eye end (the module comment of [`super`] has the
//! acceptance): the raster point moved as the lens perturbation moves it, the eye chain
//! retraced to b' (glossy vertices at their offsets), the light-side chain walked from its
//! fixed end x_e to b', retraced and walked back.

use super::form::{decisions_probability, form_by, manifold_form};
use super::{MATCH, ManifoldScratch, is_delta, load, walk_in, walk_plane};
use crate::bsdf::TransportMode;
use crate::color::luminance_f64;
use crate::path::Vertex;
use crate::path::connect::unoccluded;
use crate::path::manifold::{Chain, ChainVertex, solid_angle_per_offset};
use crate::scene::Scene;
use crate::veach::Outcome;
use crate::veach::local::{MutationContext, Replaced};
use crate::veach::perturb::{follow_lobe, perturbed_ray, retrace, retrace_with};
use crate::veach::state::{VeachPath, normalized};
use glam::DVec3;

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

/// The manifold perturbation of E (S|G)* D (S|G)* (D|L) from the eye (module comment).
pub(super) fn propose_eye(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
    let n = x.len();
    let opts = ctx.manifold.opts;
    ctx.manifold.light_end = None;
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

//! The manifold perturbation from the light end (Mitsuba 0.6's emitter-side start), for
//! L S* D S+ (D|E): turn the direction leaving the light x_0 as the caustic perturbation does,
//! retrace the light chain x_1 .. x_{d-1} through the same lobes to a new b' = x_d, and
//! solve the eye-side chain x_{d+1} .. x_{k-1} between b' and the fixed vertex x_k by a
//! manifold walk; x_k and everything above it to the lens are kept. x_k is the next
//! diffuse vertex, or the lens: then the walk turns the ray into the camera and the image
//! point moves (E S+ D S* L, a caustic seen in a mirror or through glass, which the eye
//! start reaches from the other end). With a diffuse x_k the image point stays, and the
//! move explores the light side of a pixel's path, which the eye start keeps fixed: the
//! torus of a torus in a glass cube lit through the glass and seen through the floor's
//! reflection, where the caustic perturbation would have to hit x_k by tracing.
//!
//! The acceptance (`papers/manifold.md`). In the area measure of the non-specular
//! vertices the target density at b is f with both chains' generalised geometric terms;
//! the turn's density is symmetric (the caustic perturbation's log-uniform angle, within
//! both paths' ranges), and |cos theta_0| d omega_0 = G_gen(x_0 <-> b) dA_b through the
//! light chain, so G_gen(x_0 <-> b) cancels against the proposal's Jacobian and
//!
//! ```text
//! Q = f(x_0) |cos theta_0| prod_{0<i<d} dv_imp(x_i) f(b) G_gen(b <-> x_k) prod_{d<i<k} dv_rad(x_i) f(x_k)
//! ```
//!
//! with a = Q(y) / Q(x). Chains hold delta vertices only (a glossy vertex ends them).

use super::{MATCH, ManifoldScratch, load, walk_plane, walk_to};
use crate::bsdf::TransportMode;
use crate::color::luminance_f64;
use crate::path::manifold::EPSILON;
use crate::path::{Vertex, VertexKind, direction};
use crate::scene::Scene;
use crate::veach::Outcome;
use crate::veach::local::{MutationContext, Replaced};
use crate::veach::params::{LogUniform, caustic_angles};
use crate::veach::perturb::{angle_in, dir64, retrace, turn};
use crate::veach::state::{VeachPath, normalized};

/// The light start's form L S* D S+ (D|E): `(d, k)` with x_0 a light (not an environment
/// direction), x_1 .. x_{d-1} delta (any number), x_d = b the first non-delta vertex (a
/// surface), x_{d+1} .. x_{k-1} delta (one at least) and x_k the next non-delta vertex: a
/// surface (the rest of the path to the lens kept) or the lens itself (the walk then
/// turns the ray into the camera, and the image point moves).
pub fn light_form(x: &VeachPath) -> Option<(usize, usize)> {
    let n = x.len();
    if n < 4 || x.x[0].kind == VertexKind::Environment {
        return None;
    }
    let d = 1 + (1..n - 1).take_while(|&i| x.delta[i]).count();
    if d + 2 >= n || x.x[d].kind != VertexKind::Surface {
        return None;
    }
    let k = d + 1 + (d + 1..n - 1).take_while(|&i| x.delta[i]).count();
    let end = k == n - 1 || x.x[k].kind == VertexKind::Surface;
    (k > d + 1 && end).then_some((d, k))
}

/// The turn's angle range on path `p`: the caustic perturbation's, with b's distance from
/// the lens along the path over the light chain's length, so that b moves about as far as
/// the eye start would move it.
fn light_range(scene: &Scene, p: &VeachPath, d: usize) -> LogUniform {
    let len = |i: usize| (p.x[i + 1].p.as_dvec3() - p.x[i].p.as_dvec3()).length();
    let d_light: f64 = (0..d).map(len).sum();
    let d_eye: f64 = (d..p.len() - 1).map(len).sum();
    let cam = &scene.camera;
    caustic_angles(
        cam.width,
        cam.height,
        cam.radians_per_pixel(),
        d_eye,
        d_light,
    )
}

/// Q of path `p` (module comment); `None` when its chain is singular.
fn q(
    scene: &Scene,
    m: &mut ManifoldScratch,
    p: &VeachPath,
    (d, k): (usize, usize),
) -> Option<glam::DVec3> {
    if !load(scene, &mut m.chain, &p.x, k, d) {
        return None;
    }
    let g = m.chain.generalized_g()?;
    // The turned direction reaches x_1 (its solid angle to area conversion cancels G's),
    // then each light-chain vertex its lobe.
    let mut r = p.f[0] * p.g[0] / p.conversion(0, 1);
    for i in 1..d {
        r *= p.dv_imp[i];
    }
    for i in d + 1..k {
        r *= p.dv_rad[i];
    }
    Some(r * p.f[d] * g * p.f[k])
}

/// Retrace path `p`'s eye chain from x_k towards the walked chain `walked` (its x_{k-1})
/// through the same lobes into `out` (x_{k-1} first); true when it ends on the material of
/// `end` within `MATCH` of the coordinates' scale `scale` from it.
fn retrace_ends_at(
    ctx: &mut MutationContext,
    p: &VeachPath,
    (d, k): (usize, usize),
    walked: &crate::path::manifold::Chain,
    (end, scale): (&Vertex, f64),
    out: &mut Vec<Vertex>,
) -> bool {
    out.clear();
    let from = &p.x[k];
    let Some(w) = (walked.v[1].p - from.p.as_dvec3()).try_normalize() else {
        return false;
    };
    let ray = from.spawn_point().spawn(w.as_vec3());
    if !retrace(ctx, p, ray, (d + 1..k).rev(), TransportMode::Radiance, out) || out.len() != k - d {
        return false;
    }
    let material = |v: &Vertex| ctx.scene.attrs[v.tri as usize].material;
    let last = &out[k - d - 1];
    material(last) == material(end)
        && (last.p.as_dvec3() - end.p.as_dvec3()).length() <= MATCH * scale
}

/// The eye side of a light-start proposal whose light chain `light` (x_1 .. b') is
/// retraced: walk, retrace from x_k, check reversibility, and the acceptance ratio.
fn eye_side(
    ctx: &mut MutationContext,
    m: &mut ManifoldScratch,
    x: &VeachPath,
    y: &mut VeachPath,
    (d, k): (usize, usize),
    light: &[Vertex],
) -> Outcome {
    let (scene, n) = (ctx.scene, x.len());
    let b_new = *light.last().expect("a retrace ends on a vertex");
    // The chain's own coordinates set what f32 resolves, not a far lens's (the pinned end
    // when k = n - 1): the walk, which measures its tolerance against every vertex it holds,
    // is asked for as much.
    let coordinate = |v: &Vertex| v.p.abs().max_element() as f64;
    let own = if k == n - 1 { k } else { k + 1 };
    let scale = x.x[d..own]
        .iter()
        .chain([&b_new])
        .map(coordinate)
        .fold(0.0, f64::max);
    let eps = EPSILON * scale / scale.max(coordinate(&x.x[k]));
    let Some(plane) = walk_plane(&x.x[d], &b_new) else {
        return Outcome::Rejected;
    };
    if !load(scene, &mut m.chain, &x.x, k, d) {
        return Outcome::Rejected;
    }
    let walked = walk_to(ctx, &mut m.chain, plane, b_new.p.as_dvec3(), eps);
    m.walks.add(&std::mem::take(&mut m.chain.tally));
    if !walked {
        return Outcome::Rejected;
    }
    if !retrace_ends_at(ctx, x, (d, k), &m.chain, (&b_new, scale), &mut m.light) {
        m.unmatched += 1;
        return Outcome::Rejected;
    }
    y.x.clear();
    y.x.push(x.x[0]);
    y.x.extend_from_slice(light);
    y.x.extend(m.light[..k - d - 1].iter().rev());
    y.x.extend_from_slice(&x.x[k..]);
    // Reversibility: y's chain walked back to b must give x's, and the reverse move's own
    // retrace from x_k must end at b.
    if !load(scene, &mut m.back, &y.x, k, d) {
        return Outcome::Rejected;
    }
    let back = walk_to(ctx, &mut m.back, plane, x.x[d].p.as_dvec3(), eps);
    m.walks.add(&std::mem::take(&mut m.back.tally));
    let near = |i: usize| (m.back.v[k - i].p - x.x[i].p.as_dvec3()).length() <= MATCH * scale;
    let returns = back
        && (d + 1..k).all(near)
        && retrace_ends_at(ctx, y, (d, k), &m.back, (&x.x[d], scale), &mut m.light);
    if !returns {
        m.irreversible += 1;
        return Outcome::Rejected;
    }
    accept(ctx, m, x, y, (d, k))
}

/// The acceptance ratio Q(y) / Q(x), with y's caches and colour.
fn accept(
    ctx: &mut MutationContext,
    m: &mut ManifoldScratch,
    x: &VeachPath,
    y: &mut VeachPath,
    (d, k): (usize, usize),
) -> Outcome {
    let (scene, n) = (ctx.scene, x.len());
    if !y.update(scene, ctx.margin(), ctx.pdfs) || y.len() != n {
        return Outcome::Rejected;
    }
    // The turn's angle, from positions, within x's range and y's (the reverse move's).
    let (old, new) = (dir64(&x.x[0], &x.x[1]), dir64(&y.x[0], &y.x[1]));
    if !angle_in(light_range(scene, x, d), old, new)
        || !angle_in(light_range(scene, y, d), old, new)
    {
        return Outcome::Rejected;
    }
    let kept = x.kept_chroma([k + 1..n, n..n]);
    let Some(qy) = q(scene, m, y, (d, k)) else {
        return Outcome::Rejected;
    };
    let Some(color) = normalized(kept * qy) else {
        return Outcome::Rejected;
    };
    y.color = color;
    let ratio = match q(scene, m, x, (d, k)) {
        Some(qx) if luminance_f64(kept * qx) > 0.0 => {
            luminance_f64(kept * qy) / luminance_f64(kept * qx)
        }
        _ => 0.0,
    };
    ctx.replaced = Replaced {
        l: 0,
        m: k,
        m_y: k,
        kd: 0,
        ka: 0,
    };
    Outcome::Proposed { ratio }
}

/// The manifold perturbation of L S* D S+ (D|E) from the light end (module comment).
pub(super) fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
    let Some((d, k)) = light_form(x) else {
        return Outcome::NotApplicable;
    };
    ctx.manifold.form = (0, d);
    ctx.manifold.light_end = Some(k);
    ctx.manifold.light_starts += 1;
    let range = light_range(ctx.scene, x, d);
    if !(range.lo > 0.0) || !range.hi.is_finite() {
        return Outcome::Rejected;
    }
    let w = turn(ctx, direction(&x.x[0], &x.x[1]), range);
    let ray = x.x[0].spawn_point().spawn(w);
    let mut light = std::mem::take(ctx.eye);
    light.clear();
    let outcome = if retrace(ctx, x, ray, 1..d, TransportMode::Importance, &mut light) {
        let mut m = std::mem::take(ctx.manifold);
        let out = eye_side(ctx, &mut m, x, y, (d, k), &light);
        *ctx.manifold = m;
        out
    } else {
        Outcome::Rejected
    };
    *ctx.eye = light;
    outcome
}

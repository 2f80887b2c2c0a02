//! Veach's perturbations (thesis 11.4.3): small moves of a subpath that keep its form.
//!
//! - Lens perturbation of E S* D (D|L): move the raster point by a log-uniform distance in
//!   a uniform direction, retrace the same specular lobes, reconnect to the kept (D|L).
//! - Caustic perturbation of E D S* (D|L): turn the direction leaving the light-side end by a
//!   log-uniform angle, retrace the specular chain towards the eye, reconnect to the lens.
//! - Multi-chain perturbation of E S+ D S+ D ... (D|L): a lens perturbation of the first
//!   chain, then each further D S+ direction turned in turn.
//!
//! The perturbation densities depend only on the distance (raster) or angle between old
//! and new, so they are the same both ways and cancel in T(y->x) / T(x->y); what remains
//! of T is the conversion to area measure of the vertices they reach, and specular chains
//! are deterministic given the lobes ([`Regen::Retraced`]). Paths are written from the
//! light, so "from the eye" means down from x_{n-1}.

use super::Outcome;
use super::local::{MutationContext, Replaced};
use super::mutator::Mutator;
use super::params::{LogUniform, MULTI_CHAIN_ANGLES, angle_between, caustic_angles, lens_radii};
use super::params::{Mutation, MutatorOptions};
use super::state::{Regen, VeachPath, normalized};
use crate::bsdf::TransportMode;
use crate::camera::Camera;
use crate::color::luminance_f64;
use crate::geometry::{Frame, Ray};
use crate::path::connect::unoccluded;
use crate::path::{Vertex, VertexKind, direction};
use crate::scene::Scene;
use glam::{DVec3, Vec2, Vec3};
use std::f32::consts::PI;

/// Follow `ray` through new specular vertices that take, one by one, the lobes x takes at
/// `lobes` (in walk order), then to one more hit, which must be a non-delta surface. The new
/// vertices are pushed onto `out`; `false` when the form changes or a ray escapes.
pub(super) fn retrace(
    ctx: &mut MutationContext,
    x: &VeachPath,
    ray: Ray,
    lobes: impl Iterator<Item = usize>,
    mode: TransportMode,
    out: &mut Vec<Vertex>,
) -> bool {
    retrace_with(ctx, ray, lobes, out, |i, v, wi| {
        follow_lobe(x, i, v, wi, mode)
    })
}

/// Where new vertex `v`, standing for x's delta vertex `i`, sends light arriving along
/// `wi`: through the lobe x takes there (reflection or transmission); `None` when `v` is
/// not a delta surface or the lobe does not exist there (total internal reflection).
pub(super) fn follow_lobe(
    x: &VeachPath,
    i: usize,
    v: &Vertex,
    wi: Vec3,
    mode: TransportMode,
) -> Option<Vec3> {
    let b = v.bsdf.filter(|b| b.is_delta())?;
    b.delta_lobe(wi, x.reflects(i), mode).map(|s| s.wi)
}

/// Follow `ray` through one new vertex per index `i` of `lobes`, each leaving along
/// `bend(i, vertex, wi)` (wi towards where the ray came from; `None`: the form changes),
/// then to one more hit, which must be a non-delta surface. The new vertices are pushed
/// onto `out`; `false` when the form changes or a ray escapes.
pub(super) fn retrace_with(
    ctx: &mut MutationContext,
    mut ray: Ray,
    lobes: impl Iterator<Item = usize>,
    out: &mut Vec<Vertex>,
    mut bend: impl FnMut(usize, &Vertex, Vec3) -> Option<Vec3>,
) -> bool {
    for i in lobes {
        let Some(v) = ctx.trace(&ray, false) else {
            return false;
        };
        let Some(wo) = bend(i, &v, -ray.d) else {
            return false;
        };
        out.push(v);
        ray = v.spawn_point().spawn(wo);
    }
    match ctx.trace(&ray, false) {
        Some(v) if v.bsdf.is_some_and(|b| !b.is_delta()) => {
            out.push(v);
            true
        }
        _ => false,
    }
}

/// `w` turned by an angle drawn from `range` (log-uniform) about itself, in a uniformly
/// random direction.
pub(super) fn turn(ctx: &mut MutationContext, w: Vec3, range: LogUniform) -> Vec3 {
    let theta = range.sample(ctx.rng.uniform());
    let phi = 2.0 * PI * ctx.rng.uniform();
    let (s, c) = theta.sin_cos();
    Frame::from_z(w)
        .to_world(Vec3::new(s * phi.cos(), s * phi.sin(), c))
        .normalize()
}

/// Unit direction from `a` to `b` in f64, from positions.
pub(super) fn dir64(a: &Vertex, b: &Vertex) -> DVec3 {
    (b.p.as_dvec3() - a.p.as_dvec3()).normalize()
}

/// Is the angle between the old and new directions, measured from the vertex positions
/// (not from the offset ray origin the turn was drawn at), inside `range`? The turn's
/// density is then the same function of that angle both ways, so T(y->x) / T(x->y) leaves
/// only the area conversions; outside it, T(y->x) = 0 and the proposal is rejected.
pub(super) fn angle_in(range: LogUniform, old: DVec3, new: DVec3) -> bool {
    let t = angle_between(old, new);
    t >= range.lo as f64 && t <= range.hi as f64
}

/// The acceptance of a perturbation that regenerated a..=b of x into y (the eye side when
/// `c = a - 1`, the light side when `c = b`), the kept factors being those of 0..a-1.
fn accept(
    ctx: &mut MutationContext,
    x: &VeachPath,
    y: &mut VeachPath,
    a: usize,
    c: isize,
    perturbed: &[usize],
) -> Outcome {
    let n = x.len();
    if !y.update(ctx.scene, ctx.margin(), ctx.pdfs) {
        return Outcome::Rejected;
    }
    let cu = c as usize;
    if !y.connectible(cu + 1) || !unoccluded(ctx.scene, &y.x[cu], &y.x[cu + 1], ctx.counters) {
        return Outcome::Rejected;
    }
    let b = n as isize - 2;
    let kept = x.kept_chroma([0..a.saturating_sub(1), n..n]);
    let qy = match y.run_contribution(a, b, c, Regen::Retraced, perturbed) {
        Some(q) => kept * q,
        None => return Outcome::Rejected,
    };
    let Some(color) = normalized(qy) else {
        return Outcome::Rejected;
    };
    let accept = match x.run_contribution(a, b, c, Regen::Retraced, perturbed) {
        Some(q) if luminance_f64(kept * q) > 0.0 => luminance_f64(qy) / luminance_f64(kept * q),
        _ => 0.0,
    };
    y.color = color;
    ctx.replaced = Replaced {
        l: a as isize - 1,
        m: n - 1,
        m_y: y.len() - 1,
        kd: 0,
        ka: 0,
    };
    Outcome::Proposed { ratio: accept }
}

/// The first non-delta vertex below x_{n-1}, if the eye subpath is E S* D with D a surface.
pub(super) fn first_diffuse(x: &VeachPath) -> Option<usize> {
    let n = x.len();
    let d = n - 2 - x.specular_run_down(n - 2);
    (d >= 1 && x.x[d].kind == VertexKind::Surface).then_some(d)
}

/// A new raster point for the lens perturbation, or `None` outside the window.
pub(super) fn perturbed_ray(ctx: &mut MutationContext, x: &VeachPath) -> Option<Ray> {
    let cam = &ctx.scene.camera;
    let r = lens_radii(cam.width, cam.height).sample(ctx.rng.uniform());
    let phi = 2.0 * PI * ctx.rng.uniform();
    let raster = x.raster + r * Vec2::new(phi.cos(), phi.sin());
    if !cam.in_window(raster, ctx.margin()) {
        return None;
    }
    Some(cam.ray_from_lens(x.x[x.len() - 1].p, raster))
}

/// The form a lens perturbation needs, E S* D (D|L): the index of the D vertex.
pub fn lens_form(x: &VeachPath) -> Option<usize> {
    first_diffuse(x).filter(|&d| !x.delta[d - 1])
}

/// Lens perturbation of E S* D (D|L).
pub fn lens(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
    let n = x.len();
    let Some(d) = lens_form(x) else {
        return Outcome::NotApplicable;
    };
    let Some(ray) = perturbed_ray(ctx, x) else {
        return Outcome::Rejected;
    };
    let mut eye = std::mem::take(ctx.eye);
    eye.clear();
    let ok = retrace(
        ctx,
        x,
        ray,
        (d + 1..n - 1).rev(),
        TransportMode::Radiance,
        &mut eye,
    );
    if ok {
        y.x.clear();
        y.x.extend_from_slice(&x.x[..d]);
        y.x.extend(eye.iter().rev());
        y.x.push(x.x[n - 1]);
    }
    *ctx.eye = eye;
    if !ok {
        return Outcome::Rejected;
    }
    accept(ctx, x, y, d, d as isize - 1, &[])
}

/// The form a caustic perturbation needs, E D S* (D|L): the index e of the (D|L) vertex
/// the turned direction leaves (the specular vertices are e+1..n-3, D is x_{n-2}).
pub fn caustic_form(x: &VeachPath) -> Option<usize> {
    let n = x.len();
    if n < 3 || x.delta[n - 2] || x.x[n - 2].kind != VertexKind::Surface {
        return None;
    }
    let s = if n >= 4 {
        x.specular_run_down(n - 3)
    } else {
        0
    };
    let e = n - 3 - s;
    (!x.delta[e] && x.x[e].kind != VertexKind::Environment).then_some(e)
}

/// The caustic perturbation's angle range on path `p` with its chain starting at x_e: the
/// eye-side distance |x_{n-2} x_{n-1}| over the light-side length from x_e to x_{n-2}.
pub fn caustic_range(cam: &Camera, p: &VeachPath, e: usize) -> LogUniform {
    let n = p.len();
    let len = |i: usize| (p.x[i + 1].p.as_dvec3() - p.x[i].p.as_dvec3()).length();
    let d_light: f64 = (e..n - 2).map(len).sum();
    caustic_angles(
        cam.width,
        cam.height,
        cam.radians_per_pixel(),
        len(n - 2),
        d_light,
    )
}

/// Caustic perturbation of E D S* (D|L).
pub fn caustic(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
    let n = x.len();
    let Some(e) = caustic_form(x) else {
        return Outcome::NotApplicable;
    };
    let range = caustic_range(&ctx.scene.camera, x, e);
    if !(range.lo > 0.0) || !range.hi.is_finite() {
        return Outcome::Rejected;
    }
    let w = turn(ctx, direction(&x.x[e], &x.x[e + 1]), range);
    let ray = x.x[e].spawn_point().spawn(w);
    let mut out = std::mem::take(ctx.eye);
    out.clear();
    let ok = retrace(
        ctx,
        x,
        ray,
        e + 1..n - 2,
        TransportMode::Importance,
        &mut out,
    );
    if ok {
        y.x.clear();
        y.x.extend_from_slice(&x.x[..=e]);
        y.x.extend_from_slice(&out);
        y.x.push(x.x[n - 1]);
    }
    *ctx.eye = out;
    if !ok {
        return Outcome::Rejected;
    }
    // The angle as both directions' densities see it, within x's range (forward) and y's
    // (the reverse move's range, from y's own lengths).
    let (old, new) = (dir64(&x.x[e], &x.x[e + 1]), dir64(&y.x[e], &y.x[e + 1]));
    if !angle_in(range, old, new) || !angle_in(caustic_range(&ctx.scene.camera, y, e), old, new) {
        return Outcome::Rejected;
    }
    accept(ctx, x, y, e + 1, n as isize - 2, &[e + 1])
}

/// Most specular chains a multi-chain perturbation follows.
const MAX_CHAINS: usize = 8;

/// The form a multi-chain perturbation needs, E S+ D S+ D ... (D|L) with at least two
/// specular chains: the chains' D vertices from the eye, d_1 > d_2 > ..., and their count.
pub fn multi_chain_form(x: &VeachPath) -> Option<([usize; MAX_CHAINS], usize)> {
    let n = x.len();
    let mut ends = [0usize; MAX_CHAINS];
    let mut count = 0;
    let mut top = n - 2;
    loop {
        let s = x.specular_run_down(top);
        if s == 0 || count == MAX_CHAINS || top < s + 1 {
            break;
        }
        let d = top - s;
        if x.x[d].kind != VertexKind::Surface {
            break;
        }
        ends[count] = d;
        count += 1;
        if !x.delta[d - 1] {
            break;
        }
        top = d - 1;
    }
    // At least two chains, the last D followed (towards the light) by a non-delta vertex.
    (count >= 2 && !x.delta[ends[count - 1] - 1]).then_some((ends, count))
}

/// Multi-chain perturbation of E S+ D S+ D ... (D|L).
pub fn multi_chain(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
    let n = x.len();
    let Some((ends, count)) = multi_chain_form(x) else {
        return Outcome::NotApplicable;
    };
    let Some(mut ray) = perturbed_ray(ctx, x) else {
        return Outcome::Rejected;
    };
    let mut eye = std::mem::take(ctx.eye);
    eye.clear();
    let mut ok = true;
    let mut hi = n - 1;
    for (j, &d) in ends[..count].iter().enumerate() {
        if j > 0 {
            // Turn the direction x leaves its D vertex with, from y's new D vertex.
            let from = *eye.last().expect("previous chain's D");
            let w = turn(ctx, direction(&x.x[hi], &x.x[hi - 1]), MULTI_CHAIN_ANGLES);
            ray = from.spawn_point().spawn(w);
        }
        if !retrace(
            ctx,
            x,
            ray,
            (d + 1..hi).rev(),
            TransportMode::Radiance,
            &mut eye,
        ) {
            ok = false;
            break;
        }
        hi = d;
    }
    let last = ends[count - 1];
    if ok {
        y.x.clear();
        y.x.extend_from_slice(&x.x[..last]);
        y.x.extend(eye.iter().rev());
        y.x.push(x.x[n - 1]);
    }
    *ctx.eye = eye;
    if !ok {
        return Outcome::Rejected;
    }
    // Each turn's angle between the directions leaving the old and the new D vertex, from
    // positions: the density is a function of it alone, the same both ways.
    for &d in &ends[..count - 1] {
        let (old, new) = (dir64(&x.x[d], &x.x[d - 1]), dir64(&y.x[d], &y.x[d - 1]));
        if !angle_in(MULTI_CHAIN_ANGLES, old, new) {
            return Outcome::Rejected;
        }
    }
    // The first vertex of every chain after the first is reached by a turned direction.
    let mut turned = [0usize; MAX_CHAINS];
    for j in 1..count {
        turned[j - 1] = ends[j - 1] - 1;
    }
    accept(ctx, x, y, last, last as isize - 1, &turned[..count - 1])
}

/// The lens perturbation as a [`Mutator`].
pub struct LensPerturbation;
/// The caustic perturbation as a [`Mutator`].
pub struct CausticPerturbation;
/// The multi-chain perturbation as a [`Mutator`].
pub struct MultiChainPerturbation;

impl Mutator for LensPerturbation {
    const KIND: Mutation = Mutation::Lens;
    /// It needs a D vertex between the lens and the (D|L) end: one bounce.
    fn applies(_: &Scene, max_depth: u32, _: MutatorOptions) -> bool {
        max_depth >= 1
    }
    fn suitable(x: &VeachPath, _: MutatorOptions) -> bool {
        lens_form(x).is_some()
    }
    fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
        lens(ctx, x, y)
    }
}

impl Mutator for CausticPerturbation {
    const KIND: Mutation = Mutation::Caustic;
    /// It needs a D vertex between the lens and the (D|L) end: one bounce.
    fn applies(_: &Scene, max_depth: u32, _: MutatorOptions) -> bool {
        max_depth >= 1
    }
    fn suitable(x: &VeachPath, _: MutatorOptions) -> bool {
        caustic_form(x).is_some()
    }
    fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
        caustic(ctx, x, y)
    }
}

impl Mutator for MultiChainPerturbation {
    const KIND: Mutation = Mutation::MultiChain;
    /// It needs two specular chains: delta BSDFs in the scene and four bounces.
    fn applies(scene: &Scene, max_depth: u32, _: MutatorOptions) -> bool {
        scene.features.specular && max_depth >= 4
    }
    fn suitable(x: &VeachPath, _: MutatorOptions) -> bool {
        multi_chain_form(x).is_some()
    }
    fn propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
        multi_chain(ctx, x, y)
    }
}

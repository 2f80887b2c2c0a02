//! The manifold perturbation's f / T for `--check`, from ray tracing instead of the
//! manifold walk's derivatives.
//!
//! The move keeps x_0 .. x_e, draws a raster point (a symmetric offset), retraces the eye
//! chain to x_d and solves the specular chain x_{e+1} .. x_{d-1} between x_e and x_d. In the
//! measure of the kept vertices' areas and the area at x_{n-2}:
//!
//! ```text
//! f / T = f[0..=e] * prod_{e<i<d} c_imp(x_i) * G_gen(x_e <-> x_d) * f[d..=n-1] / p_eye(x_{n-2})
//! ```
//!
//! with f[..] the module's direct factors ([`f_range`]: the eye chain's delta vertices walked
//! from the eye, in radiance transport), c_imp the light chain's lobe coefficients in
//! importance transport (the chain is a function of x_d, as walked from x_e), and
//!
//! ```text
//! G_gen(x_e <-> x_d) = |cos theta_e| d omega_e / dA(x_d)
//! ```
//!
//! the generalised geometric term from x_e's side (the light chain's Dirac deltas
//! integrated out, G(x_e, x_{e+1}) dA_{e+1} = |cos theta_e| d omega_e). Here d omega_e / dA
//! is measured, not derived: rays from x_e turned by +-h about two axes are retraced through
//! the same lobes (by the scene's ray queries, not by the walk) and met with the plane of
//! x_d's triangle, and the landing points' differences give dA / d omega (truncation error
//! O(h^2), f32 roundoff about 1e-7 / h relative). Where the turned rays cross to another
//! triangle of a curved specular surface the derivative has a kink; a finely tessellated
//! ball in millimetres (the caustic scene) leaves too little room between the two bounds
//! for 1e-3, so the test judges the perturbation on the torus-cube scene's flat glass.
//!
//! A glossy vertex the proposal treated as specular (`--manifold-glossy on`) keeps its half
//! vector's offset o_i, and contributes its f factor, the cosine towards x_{i+1} and
//! |d omega_o / d o_i| in place of a lobe coefficient:
//!
//! ```text
//! f / T = f[0..=e] * prod_delta c_imp * prod_glossy f_i |cos_o| |d omega_o / d o_i| * G_gen(x_e <-> x_d | o) * f[d..=n-1] / p_eye
//! ```
//!
//! Here the offsets (on the world axes other than the one the shading normal is closest
//! to), the bend that keeps them ([`GlossyFrame::bend`], this module's own arithmetic from
//! the definition, not the walk's) and |d omega_o / d o_i| (central differences of the bend)
//! are recomputed, and the turned rays of G_gen bend at glossy vertices by the same offsets.
//! A glossy vertex of the eye chain (x_{d+1} .. x_{n-2}) puts in the same coefficient for
//! the vertex below it, light arriving from the lens's side, in place of the G on that edge
//! (as a delta's lobe coefficient does); an empty light chain (x_d connected to x_e) has G
//! for G_gen; and f / T carries the probability of the proposal's decisions (P_s at every
//! glossy vertex of either chain, 1 - P_s at x_d and x_e). f / T reads each path's own
//! offsets, so it cannot see a proposal that bent about another half vector: the proposal
//! must also have kept every glossy vertex's offset on the same reference axes, x's and
//! y's measured apart ([`offsets_kept`], else a mismatch).

use super::direct::{eye_density, f_range};
use super::lobe::{dir64, is_delta, lobe};
use crate::bsdf::{Bsdf, TransportMode};
use crate::path::contribution::{geometry_ng, path_pdfs, vertex_factor};
use crate::path::{Vertex, VertexKind};
use crate::scene::Scene;
use crate::veach::local::MutationContext;
use crate::veach::manifold::manifold_form;
use crate::veach::params::caustic_angles;
use crate::veach::perturb::retrace;
use crate::veach::state::VeachPath;
use glam::{DMat2, DVec2, DVec3};

/// The offsets' difference step for |d omega_o / d o| (f64 arithmetic throughout, so
/// truncation O(h^2) dominates).
const OFFSET_STEP: f64 = 1e-5;

/// The finite differences' turn angles, radians, largest first: truncation error falls as
/// h^2 and roundoff grows as 1 / h, and a large turn may land on another triangle of a
/// tessellated surface, where a kink of the interpolated normals breaks the O(h^2) bound.
const STEPS: [f64; 5] = [4e-3, 2e-3, 1e-3, 5e-4, 2.5e-4];

/// (f(p) / T, the relative error of its G_gen) for the manifold perturbation that kept
/// p's x_0 ..= x_e (module comment). G_gen is taken at the step h whose value differs
/// least from the one at 2h (both on p's triangles), and that difference is its error
/// estimate; NaN when no two neighbouring steps keep the retraced rays on p's triangles.
pub(super) fn manifold_f_over_t(
    ctx: &mut MutationContext,
    p: &VeachPath,
    (e, d): (usize, usize),
) -> (DVec3, f64) {
    let x = &p.x;
    let n = x.len();
    let scene = ctx.scene;
    // Every glossy vertex of either chain keeps its offset (the light chain's as walked
    // from x_e, the eye chain's from the lens: the half vector is the same either way).
    let mut offsets = [DVec2::ZERO; crate::veach::params::MAX_LENGTH];
    for i in (e + 1..d).chain(d + 1..n - 1) {
        if !is_delta(&x[i]) {
            let o = glossy_frame(scene, &x[i])
                .and_then(|fr| fr.offset(dir64(&x[i], &x[i - 1]), dir64(&x[i], &x[i + 1])));
            let Some(o) = o else {
                return (DVec3::NAN, 0.0);
            };
            offsets[i] = o;
        }
    }
    let (g, fd_error) = if e + 1 == d {
        // An empty light chain: x_d is connected to x_e.
        (geometry_ng(&x[e], &x[d]) as f64, 0.0)
    } else {
        let g = STEPS.map(|h| g_generalized(ctx, p, (e, d), h, &offsets));
        let best = g
            .windows(2)
            .filter_map(|w| Some((w[1]?, (w[0]? - w[1]?).abs() / w[1]?)))
            .min_by(|a, b| a.1.total_cmp(&b.1));
        let Some(best) = best else {
            return (DVec3::NAN, 0.0);
        };
        best
    };
    path_pdfs(ctx.scene, x, ctx.pdfs);
    let mut f = f_range(ctx, x, 0, e, n as isize - 2) * g;
    for i in e + 1..d {
        if is_delta(&x[i]) {
            f *= lobe(x, i, true).coeff;
            continue;
        }
        let Some(c) = glossy_coefficient(ctx, p, i, i - 1, offsets[i]) else {
            return (DVec3::NAN, 0.0);
        };
        f *= c;
    }
    let Some(eye) = eye_chain_f(ctx, p, d, &offsets) else {
        return (DVec3::NAN, 0.0);
    };
    let decided = decisions(ctx, p, (e, d));
    (f * eye * decided / eye_density(ctx, n, n - 2), fd_error)
}

/// f's factors from x_d up to the lens in the measure of the area at x_{n-2} and the eye
/// chain's offsets: [`f_range`]'s in radiance transport, except that a glossy vertex of the
/// eye chain puts in [`glossy_coefficient`] in place of the G towards the vertex it
/// generated (as a delta vertex puts in its lobe coefficient).
fn eye_chain_f(ctx: &MutationContext, p: &VeachPath, d: usize, offsets: &[DVec2]) -> Option<DVec3> {
    let x = &p.x;
    let n = x.len();
    let mut f = DVec3::ONE;
    for i in d..n {
        f *= if is_delta(&x[i]) {
            lobe(x, i, false).coeff
        } else if i > d && i < n - 1 {
            glossy_coefficient(ctx, p, i, i + 1, offsets[i])?
        } else {
            vertex_factor(ctx.scene, x, i, ctx.margin()).to_dvec3()
        };
        // Every vertex of the eye chain generated the one below it.
        if i == n - 2 {
            f *= geometry_ng(&x[i], &x[i + 1]) as f64;
        }
    }
    Some(f)
}

/// f_i |cos_o| |d omega_o / d o_i| at glossy vertex `i` for light arriving from vertex
/// `from` (its other neighbour generated by the bend).
fn glossy_coefficient(
    ctx: &MutationContext,
    p: &VeachPath,
    i: usize,
    from: usize,
    o: DVec2,
) -> Option<DVec3> {
    let x = &p.x;
    let to = 2 * i - from;
    let wo = dir64(&x[i], &x[to]);
    let cos = x[i].ng.as_dvec3().dot(wo).abs();
    let jac = solid_angle_per_offset(ctx.scene, p, i, from, o)?;
    Some(vertex_factor(ctx.scene, x, i, ctx.margin()).to_dvec3() * cos * jac)
}

/// The probability of the proposal's decisions on p: each glossy vertex of the two chains
/// treated as specular with P_s, x_d and x_e not (`--manifold-glossy`; one without it).
fn decisions(ctx: &MutationContext, p: &VeachPath, (e, d): (usize, usize)) -> f64 {
    if !ctx.manifold.opts.manifold_glossy {
        return 1.0;
    }
    let x = &p.x;
    let ps = |i: usize| match x[i].bsdf {
        Some(b) if i > 0 => crate::veach::manifold::specular_probability(&b.bsdf),
        _ => 0.0,
    };
    let chains = (e + 1..d).chain(d + 1..x.len() - 1);
    chains.fold((1.0 - ps(e)) * (1.0 - ps(d)), |q, i| q * ps(i))
}

/// How far apart the offsets of x and y at vertex `i` may be (components of unit vectors)
/// when the proposal kept them: the walk and the retraces place a vertex to ten times the
/// walk's tolerance of the coordinates' scale, which turns the edges by that over their
/// length (and f32 positions by their roundoff), with room.
fn tolerance(p: &VeachPath, i: usize) -> f64 {
    let x = &p.x;
    let at = |j: usize| x[j].p.as_dvec3();
    let scale = [at(i - 1), at(i), at(i + 1)]
        .iter()
        .map(|v| v.abs().max_element())
        .fold(0.0, f64::max);
    let edge = (at(i) - at(i - 1))
        .length()
        .min((at(i + 1) - at(i)).length());
    4.0 * (10.0 * crate::path::manifold::EPSILON * scale / edge).max(1e-6)
}

/// Did the proposal from x to y (chains `(e, d)`) keep every glossy vertex's offset on the
/// same reference axes? Each path's offsets measured apart from its own vertices, so a
/// retrace or walk that bent about another half vector (which f / T alone cannot see: it
/// reads each path's own offsets) fails here.
pub(super) fn offsets_kept(
    ctx: &MutationContext,
    x: &VeachPath,
    y: &VeachPath,
    (e, d): (usize, usize),
) -> bool {
    let n = x.len();
    let measured = |p: &VeachPath, i: usize| {
        let fr = glossy_frame(ctx.scene, &p.x[i])?;
        let o = fr.offset(dir64(&p.x[i], &p.x[i - 1]), dir64(&p.x[i], &p.x[i + 1]))?;
        Some((fr.closest, o))
    };
    let mut glossy = (e + 1..d)
        .chain(d + 1..n - 1)
        .filter(|&i| !is_delta(&x.x[i]));
    glossy.all(|i| match (measured(x, i), measured(y, i)) {
        (Some((kx, ox)), Some((ky, oy))) => kx == ky && (ox - oy).length() <= tolerance(x, i),
        _ => false,
    })
}

/// |cos theta_a| d omega_a / dA(x_b) by differences of step `h` (module comment), with
/// `(a, b)` the pinned end and the end landed on: `(e, d)` for the eye start's light
/// chain (traced in importance transport), `(k, d)` for the light start's eye chain
/// (radiance). Central where both turned rays stay on p's triangles and one-sided of second
/// order where only one side does; `None` when neither.
fn g_generalized(
    ctx: &mut MutationContext,
    p: &VeachPath,
    (a, b): (usize, usize),
    h: f64,
    offsets: &[DVec2],
) -> Option<f64> {
    let x = &p.x;
    let up = a < b;
    let len = a.abs_diff(b);
    let inner = move |j: usize| if up { a + j } else { a - j };
    let w0 = dir64(&x[a], &x[inner(1)]);
    let (s, t) = w0.any_orthonormal_pair();
    let mut out: Vec<Vertex> = Vec::with_capacity(len);
    let glossy = (1..len).any(|j| !is_delta(&x[inner(j)]));
    let mode = if up {
        TransportMode::Importance
    } else {
        TransportMode::Radiance
    };
    // At the centre the map from (a, b) to directions w0 + a s + b t, normalised, is the
    // identity onto the unit sphere's tangent plane, so d omega = da db there.
    let mut land = |axis: DVec3, k: f64| {
        let w = (w0 + axis * (k * h)).normalize();
        let ray = x[a].spawn_point().spawn(w.as_vec3());
        out.clear();
        let traced = if glossy {
            up && trace_offsets(ctx, p, (a, b), ray, offsets, &mut out)
        } else {
            retrace(ctx, p, ray, (1..len).map(inner), mode, &mut out)
        };
        let kept =
            traced && out.len() == len && (1..len).all(|j| same_facet(&out[j - 1], &x[inner(j)]));
        kept.then(|| on_plane(&out[len - 2], &out[len - 1], &x[b]))?
    };
    let mut derivative = |axis: DVec3| -> Option<DVec3> {
        if let (Some(a), Some(b)) = (land(axis, 1.0), land(axis, -1.0)) {
            return Some((a - b) / (2.0 * h));
        }
        let c = land(axis, 0.0)?;
        for side in [1.0, -1.0] {
            if let (Some(a), Some(b)) = (land(axis, side), land(axis, 2.0 * side)) {
                return Some((4.0 * a - 3.0 * c - b) * side / (2.0 * h));
            }
        }
        None
    };
    let du = derivative(s)?;
    let dv = derivative(t)?;
    let area = du.cross(dv).length();
    (area > 0.0).then(|| cos_leaving(&x[a], w0) / area)
}

/// |cos| of direction `w` leaving vertex `v` at its geometric normal (a point light counts
/// one, as [`geometry_ng`] counts it).
fn cos_leaving(v: &Vertex, w: DVec3) -> f64 {
    if v.kind == VertexKind::PointLight {
        1.0
    } else {
        v.ng.as_dvec3().dot(w).abs()
    }
}

/// The start's choice in f / T (`--manifold-start both`: one of the c(p) starts a path
/// allows, each equally likely): T(x -> y) holds 1 / c(x) and T(y -> x) 1 / c(y), and a
/// start that y does not allow makes T(y -> x) zero. The factors of f(x) / T(y -> x) and
/// f(y) / T(x -> y). Whether a path allows the light start is [`light_chains`]'s answer,
/// not the proposal's; the eye start's is `manifold_form`'s (its decisions are the
/// proposal's own bookkeeping, which [`decisions`] recomputes).
pub(super) fn start_factors(ctx: &MutationContext, x: &VeachPath, y: &VeachPath) -> (f64, f64) {
    let opts = ctx.manifold.opts;
    let s = opts.manifold_start;
    let allows = |p: &VeachPath| {
        (
            s.eye() && manifold_form(p, opts).is_some(),
            s.light() && light_chains(p).is_some(),
        )
    };
    let count = |(eye, light): (bool, bool)| (eye as u32 + light as u32) as f64;
    let (at_x, at_y) = (allows(x), allows(y));
    let taken = if ctx.manifold.light_end.is_some() {
        at_y.1
    } else {
        at_y.0
    };
    (count(at_y), if taken { count(at_x) } else { 0.0 })
}

/// The light start's chains `(d, k)` of path `p`, worked out from the vertices' BSDFs and
/// kinds (not from the proposal's `light_form` or the path's `delta` cache): x_0 a light at
/// a point (not an environment direction), x_d the first vertex above it whose BSDF is not
/// delta (a surface), one delta vertex at least above it, and x_k the next non-delta vertex:
/// a surface, or the lens.
pub(super) fn light_chains(p: &VeachPath) -> Option<(usize, usize)> {
    let (x, n) = (&p.x, p.x.len());
    let at_point = matches!(
        x.first()?.kind,
        VertexKind::AreaLight | VertexKind::PointLight
    );
    if n < 4 || !at_point {
        return None;
    }
    let d = (1..n - 1).find(|&i| !is_delta(&x[i]))?;
    let k = (d + 1..n).find(|&i| i == n - 1 || !is_delta(&x[i]))?;
    let ends = k == n - 1 || x[k].kind == VertexKind::Surface;
    (x[d].kind == VertexKind::Surface && k >= d + 2 && ends).then_some((d, k))
}

/// The light start's turn in f / T: the angle between x's and y's directions leaving x_0,
/// from positions, has the same log-uniform density both ways where it lies in both paths'
/// ranges (their hi / lo is the lens perturbation's, whatever the path), and none in a
/// range it leaves: T(y -> x) = 0 makes f(x) / T(y -> x) infinite (the ranges here from the
/// path's lengths, as [`caustic_angles`] defines them). The factors of f(x) / T(y -> x) and
/// f(y) / T(x -> y).
pub(super) fn turn_factors(
    ctx: &MutationContext,
    x: &VeachPath,
    y: &VeachPath,
    d: usize,
) -> (f64, f64) {
    let theta = {
        let (u, v) = (dir64(&x.x[0], &x.x[1]), dir64(&y.x[0], &y.x[1]));
        u.cross(v).length().atan2(u.dot(v))
    };
    let inside = |p: &VeachPath| {
        let len = |i: usize| (p.x[i + 1].p.as_dvec3() - p.x[i].p.as_dvec3()).length();
        let cam = &ctx.scene.camera;
        let (d_light, d_eye) = ((0..d).map(len).sum(), (d..p.len() - 1).map(len).sum());
        let r = caustic_angles(
            cam.width,
            cam.height,
            cam.radians_per_pixel(),
            d_eye,
            d_light,
        );
        let (lo, hi) = (r.lo as f64, r.hi as f64);
        if lo <= theta && theta <= hi {
            1.0
        } else {
            f64::INFINITY
        }
    };
    (inside(y), inside(x))
}

/// (f(p) / T, the relative error of its G_gen) for the manifold perturbation from the light
/// end with chains `(d, k)`: the direction leaving x_0 turned (a symmetric density), the
/// light chain retraced to x_d, the eye chain x_{d+1} .. x_{k-1} solved between x_d and the
/// kept x_k. In the measure of the kept vertices' areas and the solid angle at x_0, the
/// light chain's deltas integrated out leave |cos theta_0| and their lobe coefficients, and
/// the eye chain's G_gen(x_k <-> x_d) = |cos theta_k| d omega_k / dA(x_d), measured by turned
/// rays from x_k:
///
/// ```text
/// f / T = f(x_0) |cos theta_0| prod_{0<i<d} c_imp(x_i) f(x_d) G_gen(x_k <-> x_d) prod_{d<i<k} c_rad(x_i) f[k..=n-1]
/// ```
pub(super) fn light_f_over_t(
    ctx: &mut MutationContext,
    p: &VeachPath,
    (d, k): (usize, usize),
) -> (DVec3, f64) {
    let x = &p.x;
    let n = x.len();
    let g = STEPS.map(|h| g_generalized(ctx, p, (k, d), h, &[]));
    let best = g
        .windows(2)
        .filter_map(|w| Some((w[1]?, (w[0]? - w[1]?).abs() / w[1]?)))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let Some((g, fd_error)) = best else {
        return (DVec3::NAN, 0.0);
    };
    let factor = |i: usize| vertex_factor(ctx.scene, x, i, ctx.margin()).to_dvec3();
    let mut f = factor(0) * cos_leaving(&x[0], dir64(&x[0], &x[1])) * factor(d) * g;
    for i in 1..d {
        f *= lobe(x, i, true).coeff;
    }
    for i in d + 1..k {
        f *= lobe(x, i, false).coeff;
    }
    path_pdfs(ctx.scene, x, ctx.pdfs);
    (f * f_range(ctx, x, k, n - 1, k as isize - 1), fd_error)
}

/// Are `u` and `v` on one smooth piece of a surface: one triangle, or two flat-shaded
/// triangles of one plane (a cube's face)?
fn same_facet(u: &Vertex, v: &Vertex) -> bool {
    let flat = |w: &Vertex| w.ns == w.ng;
    u.tri == v.tri || (flat(u) && flat(v) && u.ng == v.ng)
}

/// Where the segment from `from` through `hit` meets the plane of `end`'s triangle: dA is
/// the area on that plane, so the landing may leave `end`'s triangle (a torus's) unharmed.
fn on_plane(from: &Vertex, hit: &Vertex, end: &Vertex) -> Option<DVec3> {
    let (o, n) = (from.p.as_dvec3(), end.ng.as_dvec3());
    let w = hit.p.as_dvec3() - o;
    let t = (end.p.as_dvec3() - o).dot(n) / w.dot(n);
    t.is_finite().then(|| o + w * t)
}

/// [`retrace`] that bends at glossy vertices keeping `offsets` (indexed by path vertex).
fn trace_offsets(
    ctx: &mut MutationContext,
    p: &VeachPath,
    (e, d): (usize, usize),
    mut ray: crate::geometry::Ray,
    offsets: &[DVec2],
    out: &mut Vec<Vertex>,
) -> bool {
    for (i, &o) in offsets.iter().enumerate().take(d + 1).skip(e + 1) {
        let Some(v) = ctx.trace(&ray, false) else {
            return false;
        };
        out.push(v);
        if i == d {
            return !is_delta(&v);
        }
        let wi = -ray.d.as_dvec3();
        let wo = if is_delta(&v) {
            v.bsdf
                .and_then(|b| b.delta_lobe(ray.d * -1.0, p.reflects(i), TransportMode::Importance))
                .map(|s| s.wi.as_dvec3())
        } else {
            let closest = glossy_frame(ctx.scene, &p.x[i]).map(|fr| fr.closest);
            glossy_frame_on(ctx.scene, &v, closest).and_then(|fr| fr.bend(wi, o, p.reflects(i)))
        };
        let Some(wo) = wo else {
            return false;
        };
        ray = v.spawn_point().spawn(wo.as_vec3());
    }
    false
}

/// What the check needs of a glossy vertex, recomputed from the scene: its shading normal
/// (`scene::differential`), the frame the offsets are measured on (the world axes other
/// than the one n is closest to, projected onto the plane normal to n), its geometric
/// normal and the rough dielectric's index.
struct GlossyFrame {
    /// The world axis n is closest to (the other two are the reference axes).
    closest: usize,
    n: DVec3,
    s: DVec3,
    t: DVec3,
    ng: DVec3,
    eta: Option<f64>,
}

fn glossy_frame(scene: &Scene, v: &Vertex) -> Option<GlossyFrame> {
    glossy_frame_on(scene, v, None)
}

/// [`glossy_frame`] with the reference axes those of world axis `closest` when given (a
/// turned ray's vertex keeps the path's axes, as the walk keeps x's: where the closest
/// axis changes within a triangle, its own would mean another offset manifold).
fn glossy_frame_on(scene: &Scene, v: &Vertex, closest: Option<usize>) -> Option<GlossyFrame> {
    let dif = scene.differential(v.tri, v.p)?;
    let n = dif.n;
    // The world axes other than the one n is closest to, in cyclic order.
    let k = closest.unwrap_or_else(|| {
        (0..3)
            .max_by(|&i, &j| n[i].abs().total_cmp(&n[j].abs()).then(j.cmp(&i)))
            .expect("three axes")
    });
    let (rs, rt) = (DVec3::AXES[(k + 1) % 3], DVec3::AXES[(k + 2) % 3]);
    let eta = match v.bsdf?.bsdf {
        Bsdf::RoughDielectric { eta, .. } => Some(eta as f64),
        Bsdf::RoughConductor { .. } => None,
        _ => return None,
    };
    Some(GlossyFrame {
        closest: k,
        n,
        s: rs - n * rs.dot(n),
        t: rt - n * rt.dot(n),
        ng: dif.ng,
        eta,
    })
}

impl GlossyFrame {
    /// The index of `w_o`'s side over `w_i`'s (one for a reflection).
    fn ratio(&self, wi: DVec3, reflect: bool) -> f64 {
        match self.eta {
            Some(eta) if !reflect => {
                if wi.dot(self.ng) > 0.0 {
                    eta
                } else {
                    1.0 / eta
                }
            }
            _ => 1.0,
        }
    }

    /// The offset of the pair (w_i, w_o): their (generalised) half vector on n's side,
    /// projected on (S, T).
    fn offset(&self, wi: DVec3, wo: DVec3) -> Option<DVec2> {
        let reflect = wi.dot(self.ng) * wo.dot(self.ng) > 0.0;
        let mut h = (wi + wo * self.ratio(wi, reflect)).try_normalize()?;
        if h.dot(self.n) < 0.0 {
            h = -h;
        }
        Some(DVec2::new(h.dot(self.s), h.dot(self.t)))
    }

    /// The direction leaving along which the half vector with `wi` has offset `o`.
    fn bend(&self, wi: DVec3, o: DVec2, reflect: bool) -> Option<DVec3> {
        let gram = DMat2::from_cols(
            DVec2::new(self.s.dot(self.s), self.s.dot(self.t)),
            DVec2::new(self.s.dot(self.t), self.t.dot(self.t)),
        );
        if gram.determinant().abs() < 1e-12 {
            return None;
        }
        let ab = gram.inverse() * o;
        let tangential = self.s * ab.x + self.t * ab.y;
        let z2 = 1.0 - tangential.length_squared();
        if !(z2 > 0.0) {
            return None;
        }
        let mut h = tangential + self.n * z2.sqrt();
        if reflect {
            return Some(h * (2.0 * wi.dot(h)) - wi);
        }
        if wi.dot(h) < 0.0 {
            h = -h;
        }
        let eta = self.ratio(wi, false);
        let cos_i = wi.dot(h);
        let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
        (sin2_t < 1.0).then(|| -wi / eta + h * (cos_i / eta - (1.0 - sin2_t).sqrt()))
    }
}

/// |d omega_o / d o| at path vertex `i` with the direction towards vertex `from` fixed:
/// central differences of [`GlossyFrame::bend`], the area the two columns span on the
/// sphere.
fn solid_angle_per_offset(
    scene: &Scene,
    p: &VeachPath,
    i: usize,
    from: usize,
    o: DVec2,
) -> Option<f64> {
    let x = &p.x;
    let fr = glossy_frame(scene, &x[i])?;
    let wi = dir64(&x[i], &x[from]);
    let reflect = p.reflects(i);
    let h = OFFSET_STEP;
    let column = |e: DVec2| -> Option<DVec3> {
        let a = fr.bend(wi, o + e * h, reflect)?;
        let b = fr.bend(wi, o - e * h, reflect)?;
        Some((a - b) / (2.0 * h))
    };
    let (cs, ct) = (column(DVec2::X)?, column(DVec2::Y)?);
    Some(cs.cross(ct).length())
}

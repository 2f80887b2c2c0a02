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

use super::direct::{eye_density, f_range};
use super::lobe::{dir64, is_delta, lobe};
use crate::bsdf::TransportMode;
use crate::path::contribution::path_pdfs;
use crate::path::{Vertex, VertexKind};
use crate::veach::local::MutationContext;
use crate::veach::perturb::retrace;
use crate::veach::state::VeachPath;
use glam::DVec3;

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
    e: usize,
) -> (DVec3, f64) {
    let x = &p.x;
    let n = x.len();
    let Some(d) = (e + 1..n - 1).find(|&i| !is_delta(&x[i])) else {
        return (DVec3::NAN, 0.0);
    };
    let g = STEPS.map(|h| g_generalized(ctx, p, e, d, h));
    let best = g
        .windows(2)
        .filter_map(|w| Some((w[1]?, (w[0]? - w[1]?).abs() / w[1]?)))
        .min_by(|a, b| a.1.total_cmp(&b.1));
    let Some((g, fd_error)) = best else {
        return (DVec3::NAN, 0.0);
    };
    path_pdfs(ctx.scene, x, ctx.pdfs);
    let mut f = f_range(ctx, x, 0, e, n as isize - 2) * g;
    for i in e + 1..d {
        f *= lobe(x, i, true).coeff;
    }
    f *= f_range(ctx, x, d, n - 1, d as isize - 1);
    (f / eye_density(ctx, n, n - 2), fd_error)
}

/// |cos theta_e| d omega_e / dA(x_d) by differences of step `h` (module comment), central
/// where both turned rays stay on p's triangles and one-sided of second order where only
/// one side does; `None` when neither.
fn g_generalized(
    ctx: &mut MutationContext,
    p: &VeachPath,
    e: usize,
    d: usize,
    h: f64,
) -> Option<f64> {
    let x = &p.x;
    let w0 = dir64(&x[e], &x[e + 1]);
    let (s, t) = w0.any_orthonormal_pair();
    let mut out: Vec<Vertex> = Vec::with_capacity(d - e);
    // At the centre the map from (a, b) to directions w0 + a s + b t, normalised, is the
    // identity onto the unit sphere's tangent plane, so d omega = da db there.
    let mut land = |axis: DVec3, k: f64| {
        let w = (w0 + axis * (k * h)).normalize();
        let ray = x[e].spawn_point().spawn(w.as_vec3());
        out.clear();
        let traced = retrace(ctx, p, ray, e + 1..d, TransportMode::Importance, &mut out);
        let kept = traced
            && out.len() == d - e
            && out.iter().zip(&x[e + 1..d]).all(|(u, v)| same_facet(u, v));
        kept.then(|| on_plane(&out[d - e - 2], &out[d - e - 1], &x[d]))?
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
    let cos_e = if x[e].kind == VertexKind::PointLight {
        1.0
    } else {
        x[e].ng.as_dvec3().dot(w0).abs()
    };
    (area > 0.0).then(|| cos_e / area)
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

//! `--check` (always on in debug builds): Mitsuba's `verify()` for the path-space chain.
//! Every proposal is checked to keep the vertices outside its mutated range bit for bit,
//! and its acceptance probability is recomputed the direct way: f(x) and f(y) as whole
//! products in f64, T(x -> y) and T(y -> x) from densities recomputed from scratch, the
//! ratio f(y) T(y->x) / (f(x) T(x->y)) taken at the end. The factored evaluation the chain
//! uses ([`VeachPath::run_contribution`], [`VeachPath::q_sampled`]) must agree.
//!
//! **Delta vertices.** With a specular vertex, f and T are distributions, and f / T is
//! a function only once both are written in one measure. The vertex a delta vertex x_i
//! generates (x_{i+1} on a walk from the light, x_{i-1} on a walk from the eye) is no
//! coordinate of that measure: its Dirac delta, integrated against G of the edge towards it
//! (which turns its area into a solid angle at x_i), leaves the lobe's throughput
//! coefficient, in importance transport on the light walk and in radiance transport on the
//! eye walk (a refraction's 1 / eta^2 is the Jacobian between the two solid angles). In T
//! the same vertex is chosen with the lobe's probability (local sampling) or with
//! probability one (a perturbation retraces the same lobes). For a split with connection
//! edge (c, c+1), the delta vertices at i <= c were walked from the light and those at
//! i > c from the eye; the kept vertices follow the same rule (a kept light-side prefix is
//! always at i <= c, a kept suffix at i > c, so both paths see the same measure there). So
//! for each split, here:
//!
//! - f = the product over non-delta vertices of [`vertex_factor`](crate::path::contribution::vertex_factor), over delta vertices of
//!   the lobe coefficient in that split's transport mode ([`lobe`]: Fresnel of a smooth
//!   dielectric and the eta^2 scaling, the mirror's reflectance, from the BSDF's parameters,
//!   not through `delta_lobe` or the path's caches), and over every edge of [`geometry_ng`]
//!   except the edges towards a generated delta neighbour;
//! - T = the densities of the regenerated vertices from [`path_pdfs`], the lobe
//!   probabilities recomputed by [`lobe`] where the generating vertex is delta, the raster
//!   Jacobian and the turned vertices' solid angle to area conversions for perturbations;
//! - the bidirectional mutation's discrete part (pd1, pd2, pa1) from the formulas of
//!   `params.rs` and `bidir.rs` ([`bidir_discrete`]), pd2's weights included (they are
//!   1 / Q(x) of the deleted run, which is evaluated here from the same direct factors).
//!
//! Each split's T / f is a scalar function on the path space whatever measure it was
//! written in; T(x -> y) / f(y) is their sum with the splits' probabilities.
//!
//! The manifold perturbation has no split: its light chain (from the eye start; from the
//! light start its eye chain) is solved between two fixed vertices, and [`manifold`]
//! measures its generalised geometric term by finite differences of retraced rays (the
//! disagreement those differences' own error estimate explains is counted as
//! `ill_conditioned`), with the start's choice multiplied in.
//!
//! Not recomputed here: the non-delta vertex factors, G and the BSDF / emitter / lens
//! densities come from the path core ([`vertex_factor`](crate::path::contribution::vertex_factor), [`geometry_ng`], [`path_pdfs`]),
//! which the delta-free check always relied on; the symmetric perturbation densities (raster
//! offset, multi-chain turns) are taken to cancel, the caustic angle's range is
//! [`caustic_range`]'s. A disagreement above 1e-3 that f32 roundoff at grazing delta vertices
//! can explain (a refraction near the critical angle, [`conditioning`]) is counted as
//! `ill_conditioned`, not as a mismatch.
mod direct;
mod lobe;
mod manifold;

use direct::*;
use lobe::*;
use manifold::{
    light_chains, light_f_over_t, manifold_f_over_t, offsets_kept, start_factors, turn_factors,
};

use super::local::MutationContext;
use super::params::Mutation;
use super::perturb::caustic_range;
use super::state::VeachPath;
use super::stats::{CheckStats, VeachStats};
use crate::color::luminance_f64;
use crate::path::Vertex;
use crate::path::contribution::{geometry_ng, path_pdfs};
use glam::DVec3;

fn same(a: &Vertex, b: &Vertex) -> bool {
    a.p == b.p && a.kind == b.kind && a.ng == b.ng
}

/// Verify one proposal with acceptance `a` (see the module comment).
pub fn verify(
    ctx: &mut MutationContext,
    m: Mutation,
    x: &VeachPath,
    y: &VeachPath,
    a: f64,
    st: &mut VeachStats,
) {
    let r = ctx.replaced;
    let c = st.check.get_or_insert_with(CheckStats::default);
    if a == 0.0 {
        c.zero_reverse += 1;
        if std::env::var("MLT_CHECK_DEBUG").is_ok() {
            eprintln!(
                "zero reverse {m:?} n={} ny={} rec={r:?} delta x {:?} y {:?}",
                x.len(),
                y.len(),
                x.delta,
                y.delta
            );
        }
    }
    let kept_ok = (0..=r.l).all(|i| same(&x.x[i as usize], &y.x[i as usize]))
        && x.len() - r.m == y.len() - r.m_y
        && (r.m..x.len()).all(|i| same(&x.x[i], &y.x[i - r.m + r.m_y]));
    // A primary-sample step that kept the last one's u and F(u) must have them of x.
    let held_ok =
        !(m == Mutation::PrimarySample && ctx.pss.reused_last) || super::pss::held_remakes(ctx, x);
    // The manifold perturbation must also have kept its glossy vertices' offsets.
    // (A light start's chains hold delta vertices only.)
    let light_end = ctx.manifold.light_end;
    let offsets_ok = m != Mutation::Manifold
        || light_end.is_some()
        || offsets_kept(ctx, x, y, ctx.manifold.form);
    // A light start must have split both paths where the check splits them.
    let chains_ok = m != Mutation::Manifold
        || light_end.is_none_or(|k| {
            let want = Some((ctx.manifold.form.1, k));
            light_chains(x) == want && light_chains(y) == want
        });
    if !kept_ok || !held_ok || !offsets_ok || !chains_ok {
        c.record(m, false, f64::INFINITY, 0.0);
        return;
    }
    let (n, ny) = (x.len(), y.len());
    let (wx, wy, fd_error) = match m {
        Mutation::Manifold => {
            let (e, d) = ctx.manifold.form;
            let ((wx, ex), (wy, ey)) = match light_end {
                Some(k) => {
                    let ((wx, ex), (wy, ey)) = (
                        light_f_over_t(ctx, x, (d, k)),
                        light_f_over_t(ctx, y, (d, k)),
                    );
                    // A zero channel times an infinite factor must read infinite, not NaN.
                    let by = |w: DVec3, t: f64| {
                        if t.is_finite() {
                            w * t
                        } else {
                            DVec3::INFINITY
                        }
                    };
                    let (tx, ty) = turn_factors(ctx, x, y, d);
                    ((by(wx, tx), ex), (by(wy, ty), ey))
                }
                None => (
                    manifold_f_over_t(ctx, x, (e, d)),
                    manifold_f_over_t(ctx, y, (e, d)),
                ),
            };
            let (sx, sy) = start_factors(ctx, x, y);
            (wx * sx, wy * sy, ex + ey)
        }
        _ => {
            let (wx, wy) = f_over_t(ctx, m, x, y);
            (wx, wy, 0.0)
        }
    };
    let delta = x.x.iter().chain(&y.x).any(is_delta);
    let (lx, ly) = (luminance_f64(wx), luminance_f64(wy));
    // A reverse move of density zero (f(x) / T(y->x) infinite) has acceptance zero.
    let direct = if lx == f64::INFINITY && ly.is_finite() {
        0.0
    } else {
        (ly / lx).min(1.0)
    };
    // (`min` would turn a NaN ratio into 1.)
    if !direct.is_finite() || !(lx > 0.0) || ly.is_nan() {
        c.unchecked += 1;
        if std::env::var("MLT_CHECK_DEBUG").is_ok() {
            eprintln!("unchecked {m:?} a={a} wx={wx} wy={wy} n={n} ny={ny} rec={r:?}");
        }
        return;
    }
    let err = (direct - a).abs() / direct.max(1e-3);
    // What f32 arithmetic can explain at grazing delta vertices, and twice the finite
    // differences' own error estimate where G_gen was measured.
    let cond: f64 = 2.0 * fd_error
        + [x, y]
            .iter()
            .flat_map(|p| {
                (1..p.len() - 1)
                    .filter(|&i| is_delta(&p.x[i]))
                    .map(|i| conditioning(&p.x, i))
            })
            .sum::<f64>();
    c.record(m, delta, err, cond);
    if err > 1e-3 && std::env::var("MLT_CHECK_DEBUG").is_ok() && c.mismatches < 20 {
        eprintln!(
            "check {m:?} a={a} direct={direct} cond={cond:.2e} n={n} ny={ny} rec={r:?} delta x {:?} y {:?}",
            x.delta, y.delta
        );
        dump(x, "x");
        dump(y, "y");
    }
}

/// (f(x) / T(y -> x), f(y) / T(x -> y)) per channel, recomputed from the vertices alone for
/// mutation `m` (an oracle written apart from the mutations, so it does not share their
/// interface).
fn f_over_t(
    ctx: &mut MutationContext,
    m: Mutation,
    x: &VeachPath,
    y: &VeachPath,
) -> (DVec3, DVec3) {
    let r = ctx.replaced;
    let (n, ny) = (x.len(), y.len());
    match m {
        Mutation::Bidirectional => (
            bidir_f_over_t(ctx, &y.x, &x.x, r.l, r.ka, r.kd),
            bidir_f_over_t(ctx, &x.x, &y.x, r.l, r.kd, r.ka),
        ),
        // Both regenerate the eye side above x_l (split c = l); the raster offset's and the
        // turns' densities are symmetric.
        Mutation::Lens | Mutation::MultiChain => (
            eye_perturbation_f_over_t(ctx, &x.x, r.l),
            eye_perturbation_f_over_t(ctx, &y.x, r.l),
        ),
        // The light side above x_e (split c = n - 2): the turned direction's density at
        // x_e in solid angle, then its conversion to area at x_{e+1}; the angle's density
        // is the same function of the angle both ways but for the ranges' normalisation.
        Mutation::Caustic => {
            let e = r.l as usize;
            let theta = {
                let (u, v) = (dir64(&x.x[e], &x.x[e + 1]), dir64(&y.x[e], &y.x[e + 1]));
                u.cross(v).length().atan2(u.dot(v))
            };
            let cam = &ctx.scene.camera;
            let (rx, ry) = (caustic_range(cam, x, e), caustic_range(cam, y, e));
            let t_xy = log_uniform_norm(rx.lo, rx.hi, theta) * conversion(&y.x[e], &y.x[e + 1]);
            let t_yx = log_uniform_norm(ry.lo, ry.hi, theta) * conversion(&x.x[e], &x.x[e + 1]);
            let c = n as isize - 2;
            (
                f_range(ctx, &x.x, 0, n - 1, c) / t_yx,
                f_range(ctx, &y.x, 0, ny - 1, c) / t_xy,
            )
        }
        // The lens subpath above x_l regenerated from the eye by local sampling.
        Mutation::LensSubpath => {
            let e = (r.l + 1) as usize;
            let w = |ctx: &mut MutationContext, p: &[Vertex]| {
                let (np, c) = (p.len(), e as isize - 1);
                if !splittable(p, c) {
                    return DVec3::INFINITY;
                }
                path_pdfs(ctx.scene, p, ctx.pdfs);
                f_range(ctx, p, 0, np - 1, c) / t_sampled(ctx, p, e, np as isize - 1, c)
            };
            (w(ctx, &x.x), w(ctx, &y.x))
        }
        // The primary-sample step's ratio F(y) / F(x), F = n_k w_s C*_s of the strategy it
        // drew at x and the one it generated at y, from the path's densities and factors
        // (`contribution_over_pdf`, which needs a delta-free path: others are unchecked).
        Mutation::PrimarySample => {
            let (sx, sy) = (ctx.pss.s_x, ctx.pss.s_y);
            let f = |ctx: &mut MutationContext, p: &[Vertex], s: usize| {
                if p.iter().any(is_delta) {
                    return DVec3::NAN;
                }
                let margin = ctx.margin();
                ctx.pdfs.rr = None;
                path_pdfs(ctx.scene, p, ctx.pdfs);
                let np = p.len();
                let window = if np - s >= 2 {
                    ctx.window.area_ratio
                } else {
                    1.0
                } as f64;
                let c = crate::path::contribution::contribution_over_pdf(
                    ctx.scene, p, ctx.pdfs, s, margin,
                );
                let k = window * ctx.pdfs.weight(s) as f64 * np as f64;
                DVec3::new(c.r as f64, c.g as f64, c.b as f64) * k
            };
            (f(ctx, &x.x, sx), f(ctx, &y.x, sy))
        }
        // In `verify`: its generalised geometric term comes with an error estimate.
        Mutation::Manifold => unreachable!("the manifold perturbation is checked apart"),
    }
}

/// `MLT_CHECK_DEBUG`: path `p`'s vertices, with the direct lobe coefficient and probability
/// (red channel) of each delta vertex next to the path's cached ones.
fn dump(p: &VeachPath, name: &str) {
    let n = p.len();
    for i in 0..n {
        let extra = if is_delta(&p.x[i]) {
            let (li, le) = (lobe(&p.x, i, true), lobe(&p.x, i, false));
            format!(
                "imp {:.6} p {:.6} (cached {:.6} p {:.6}); rad {:.6} p {:.6} (cached {:.6} p {:.6}); cond {:.1e}",
                li.coeff.x,
                li.prob,
                p.dv_imp[i].x,
                p.dp_imp[i],
                le.coeff.x,
                le.prob,
                p.dv_rad[i].x,
                p.dp_rad[i],
                conditioning(&p.x, i)
            )
        } else {
            format!("f {:.6e}", p.f[i].x)
        };
        let g = if i + 1 < n {
            geometry_ng(&p.x[i], &p.x[i + 1])
        } else {
            0.0
        };
        eprintln!(
            "  {name}{i} {:?} p={:?} g={g:.4e} {extra}",
            p.x[i].kind, p.x[i].p
        );
    }
}

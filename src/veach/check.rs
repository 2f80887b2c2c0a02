//! `--check` (always on in debug builds): Mitsuba's `verify()` for the path-space chain.
//! Every proposal is checked to keep the vertices outside its mutated range bit for bit,
//! and, where both paths are free of delta vertices (so that f and T are plain densities),
//! its acceptance probability is recomputed the direct way: f(x) and f(y) as whole products
//! (in f64, from the core's [`vertex_factor`] and [`geometry_geo`]), T(x -> y) and T(y -> x) from densities recomputed from scratch
//! ([`path_pdfs`]), the ratio f(y) T(y->x) / (f(x) T(x->y)) taken at the end. The
//! factored evaluation the chain uses must agree.

use super::local::Ctx;
use super::params::Mutation;
use super::path::VeachPath;
use super::path::{d3, lum};
use super::stats::{CheckStats, VeachStats};
use crate::path::Vertex;
use crate::path::contribution::{geometry_geo, path_pdfs, vertex_factor};
use glam::DVec3;

fn same(a: &Vertex, b: &Vertex) -> bool {
    a.p == b.p && a.kind == b.kind && a.ng == b.ng
}

/// T's densities of the new vertices a..=b of `p` by split c, recomputed from scratch
/// (raster positions are drawn over the window: pbrt's density over its area ratio).
fn split_density(ctx: &mut Ctx, p: &VeachPath, a: usize, b: isize, c: isize) -> f64 {
    path_pdfs(ctx.scene, &p.x, ctx.pdfs);
    let mut d = 1.0f64;
    for j in a as isize..=b {
        let j = j as usize;
        d *= if j as isize <= c {
            ctx.pdfs.p_light[j] as f64
        } else {
            eye_density(ctx, p, j)
        };
    }
    d
}

/// The direct T(from -> to) of a bidirectional mutation that kept from_0..=from_l and
/// regenerated to's run l+1 ..= l+ka-1 (ka edges) in place of kd edges of `from`.
fn bidir_t(ctx: &mut Ctx, from: &VeachPath, to: &VeachPath, l: isize, kd: usize, ka: usize) -> f64 {
    let disc = super::bidir::discrete(ctx, from, kd, l, ka);
    let (a, b) = ((l + 1) as usize, l + ka as isize - 1);
    let mut sum = 0.0;
    for c in (a as isize - 1)..=b {
        if to.connectible((c + 1) as usize) {
            sum += split_density(ctx, to, a, b, c) / ka as f64;
        }
    }
    disc * sum
}

/// Verify one proposal with acceptance `a` (see the module comment).
pub fn verify(
    ctx: &mut Ctx,
    m: Mutation,
    x: &VeachPath,
    y: &VeachPath,
    a: f64,
    st: &mut VeachStats,
) {
    let r = ctx.record;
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
    if !kept_ok {
        c.checked += 1;
        c.mismatches += 1;
        return;
    }
    if x.delta.iter().chain(&y.delta).any(|&d| d) || m == Mutation::MultiChain {
        return;
    }
    let fx = lum(f_direct(ctx, &x.x));
    let fy = lum(f_direct(ctx, &y.x));
    let (n, ny) = (x.len(), y.len());
    // T(y -> x) / T(x -> y) for each mutation.
    let ratio = match m {
        Mutation::Bidirectional => {
            let t_xy = bidir_t(ctx, x, y, r.l, r.kd, r.ka);
            let t_yx = bidir_t(ctx, y, x, r.l, r.ka, r.kd);
            t_yx / t_xy
        }
        // The raster offset's density is symmetric; what differs is the raster-to-area
        // Jacobian at the first hit, p_eye[n-2] up to the constant 1 / (W H).
        Mutation::Lens => {
            path_pdfs(ctx.scene, &x.x, ctx.pdfs);
            let px = eye_density(ctx, x, n - 2);
            path_pdfs(ctx.scene, &y.x, ctx.pdfs);
            px / eye_density(ctx, y, ny - 2)
        }
        // The turned direction's density is symmetric; the conversion to area remains.
        Mutation::Caustic => {
            let e = r.l as usize;
            let conv = |p: &VeachPath| p.x[e].convert_density(1.0, &p.x[e + 1]) as f64;
            conv(x) / conv(y)
        }
        Mutation::LensSubpath => {
            let e = (r.l + 1) as usize;
            let t = |ctx: &mut Ctx, p: &VeachPath| {
                split_density(ctx, p, e, p.len() as isize - 1, e as isize - 1)
            };
            t(ctx, x) / t(ctx, y)
        }
        Mutation::MultiChain => return,
    };
    if !(fx > 0.0) || !fx.is_finite() || !fy.is_finite() || !ratio.is_finite() {
        return;
    }
    let direct = (fy * ratio / fx).min(1.0);
    let err = (direct - a).abs() / direct.max(1e-3);
    c.checked += 1;
    c.max_relative_error = c.max_relative_error.max(err);
    if err > 1e-3 {
        c.mismatches += 1;
        if std::env::var("MLT_CHECK_DEBUG").is_ok() && c.mismatches < 20 {
            eprintln!("check {m:?} a={a} direct={direct} n={n} ny={ny} rec={r:?}");
        }
    }
}

/// f(x) as one product in f64 from the vertices (f32 would underflow on long paths at the
/// canonical scale), with the core's factors ([`vertex_factor`], [`geometry_geo`]).
fn f_direct(ctx: &Ctx, x: &[Vertex]) -> DVec3 {
    let mut f = DVec3::ONE;
    for i in 0..x.len() {
        f *= d3(vertex_factor(ctx.scene, x, i, ctx.margin()));
        if i + 1 < x.len() {
            f *= geometry_geo(&x[i], &x[i + 1]) as f64;
        }
    }
    f
}

/// p_eye[j] of `p` from densities already in `ctx.pdfs`, over the window.
fn eye_density(ctx: &Ctx, p: &VeachPath, j: usize) -> f64 {
    let ratio = if j + 2 == p.len() {
        ctx.window.area_ratio as f64
    } else {
        1.0
    };
    ctx.pdfs.p_eye[j] as f64 / ratio
}

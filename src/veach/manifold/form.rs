//! Which vertices the manifold perturbation's light chain holds: every delta vertex down
//! from b, and with `--manifold-glossy on` each glossy one with probability P_s(alpha) from
//! its roughness, else it ends the chain (`papers/manifold.md`); the decisions' probability,
//! and the suitability (some decisions give the form).

use crate::bsdf::{Bsdf, Distribution};
use crate::path::VertexKind;
use crate::veach::params::MutatorOptions;
use crate::veach::perturb::first_diffuse;
use crate::veach::state::VeachPath;

/// The share of a glossy lobe's half vectors [`specular_probability`] counts as its
/// width: the angle from the normal within which this fraction of them lies.
const LOBE_QUANTILE: f64 = 0.9;
/// The typical angle by which a perturbation turns a chain's half vectors (radians): a
/// lobe much narrower than this is better walked as specular, a wider one connected to.
const THETA_MOVE: f64 = 0.05;

/// P_s(alpha): the probability that a vertex with BSDF `bsdf` is treated as specular by
/// the glossy manifold perturbation. One for a delta, zero for anything but a rough
/// conductor or dielectric; for those, Mitsuba's `nonspecularProb` form, 1 - (1 - cos
/// theta_q) / (1 - cos(theta_q + theta_move)), with theta_q the half-vector angle holding
/// [`LOBE_QUANTILE`] of the distribution (Beckmann: tan^2 = -alpha^2 ln(1 - q); GGX:
/// tan^2 = alpha^2 q / (1 - q)) and theta_move [`THETA_MOVE`]: the wider the lobe against
/// the move, the likelier the vertex is connected to instead. (Mitsuba measures the turn
/// during the run; a constant keeps P_s a fixed function of the material, as detailed
/// balance needs.)
pub fn specular_probability(bsdf: &Bsdf) -> f64 {
    let mf = match bsdf {
        _ if bsdf.is_delta() => return 1.0,
        Bsdf::RoughConductor { mf, .. } => mf,
        Bsdf::RoughDielectric { eta, mf } if *eta != 1.0 => mf,
        _ => return 0.0,
    };
    let alpha = 0.5 * (mf.alpha_x + mf.alpha_y) as f64;
    let q = LOBE_QUANTILE;
    let tan2 = match mf.distribution {
        Distribution::Beckmann => -alpha * alpha * (1.0 - q).ln(),
        Distribution::Ggx => alpha * alpha * q / (1.0 - q),
    };
    let theta = tan2.sqrt().atan();
    1.0 - (1.0 - theta.cos()) / (1.0 - (theta + THETA_MOVE).cos())
}

/// P_s of path vertex `i` ([`specular_probability`]; glossy ones only with `glossy`, and
/// never an endpoint).
fn vertex_specular(x: &VeachPath, i: usize, glossy: bool) -> f64 {
    match x.x[i].bsdf {
        _ if i == 0 => 0.0,
        _ if x.delta[i] => 1.0,
        Some(b) if glossy => specular_probability(&b.bsdf),
        _ => 0.0,
    }
}

/// The form E S* D S+ (D|L) with the chain's end decided by `go_on(chain length so far,
/// P_s)` at each glossy vertex down from x_{d-1} (a delta always goes on, a diffuse vertex
/// never): (e, d) with x_d the first non-delta vertex from the eye (a surface),
/// x_{e+1} .. x_{d-1} the chain (one vertex at least) and x_e neither in it nor an
/// environment direction.
pub(super) fn form_by(
    x: &VeachPath,
    glossy: bool,
    mut go_on: impl FnMut(usize, f64) -> bool,
) -> Option<(usize, usize)> {
    let d = first_diffuse(x)?;
    let mut i = d.checked_sub(1)?;
    loop {
        let p = vertex_specular(x, i, glossy);
        if !(p >= 1.0 || (p > 0.0 && go_on(d - 1 - i, p))) {
            return (i + 1 < d && x.x[i].kind != VertexKind::Environment).then_some((i, d));
        }
        i -= 1;
    }
}

/// Does `x` have the form for some choice of its glossy vertices (the perturbation's
/// suitability)? Without `glossy`, the form E S* D S+ (D|L) of delta chains.
pub fn manifold_form(x: &VeachPath, opts: MutatorOptions) -> Option<(usize, usize)> {
    // Ending the chain at the first glossy vertex that can end it: every vertex before it
    // is forced (a delta, or x_{d-1}, which cannot end an empty chain), so if this ending
    // gives no form, none does.
    form_by(x, opts.manifold_glossy, |len, _| len == 0)
}

/// The probability of the decisions that made the chain x_{e+1} .. x_{d-1} and ended it
/// at x_e.
pub(super) fn decisions_probability(x: &VeachPath, (e, d): (usize, usize), glossy: bool) -> f64 {
    let end = 1.0 - vertex_specular(x, e, glossy);
    (e + 1..d).fold(end, |p, i| p * vertex_specular(x, i, glossy))
}

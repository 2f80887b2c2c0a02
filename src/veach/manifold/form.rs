//! Which vertices the manifold perturbation's chains hold: every delta vertex, and with
//! `--manifold-glossy on` each glossy one with probability P_s(alpha) from its roughness,
//! else it ends its chain (`papers/manifold.md`): from the lens down to x_d (the eye
//! chain), and from x_d down to x_e (the light chain); the decisions' probability, and the
//! suitability (some decisions give the form).

use crate::bsdf::{Bsdf, Distribution};
use crate::path::VertexKind;
use crate::veach::params::MutatorOptions;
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

/// Which end of the path a decision is made on.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Side {
    /// Between the lens and x_d: `index` counts the glossy vertices decided so far.
    Eye,
    /// Between x_d and x_e: `index` is one when ending the chain here would give a form,
    /// zero when it would not (an empty light chain after an eye chain of deltas only).
    Light,
}

/// The form E (S|G)* D (S|G)* (D|L) with every glossy vertex's part decided by
/// `go_on(side, index, P_s)` (a delta always goes on, a diffuse vertex never): from the
/// lens down, x_d is the first vertex decided non-specular (a surface); below it, x_e the
/// first one decided non-specular again (not an environment direction). The eye chain
/// x_{d+1} .. x_{n-2} and the light chain x_{e+1} .. x_{d-1} may each be empty, but not
/// both, and an empty light chain needs a glossy vertex in the eye chain (else the path
/// is the lens perturbation's). `(e, d)`.
pub(super) fn form_by(
    x: &VeachPath,
    glossy: bool,
    mut go_on: impl FnMut(Side, usize, f64) -> bool,
) -> Option<(usize, usize)> {
    let n = x.len();
    let mut d = n.checked_sub(2)?;
    let mut eye_glossy = 0;
    loop {
        let p = vertex_specular(x, d, glossy);
        if p >= 1.0 {
            d -= 1;
        } else if p > 0.0 && go_on(Side::Eye, eye_glossy, p) {
            eye_glossy += 1;
            d -= 1;
        } else {
            break;
        }
    }
    if d == 0 || x.x[d].kind != VertexKind::Surface {
        return None;
    }
    let mut i = d - 1;
    loop {
        let p = vertex_specular(x, i, glossy);
        let can_end = i + 1 < d || eye_glossy > 0;
        if !(p >= 1.0 || (p > 0.0 && go_on(Side::Light, can_end as usize, p))) {
            return (can_end && x.x[i].kind != VertexKind::Environment).then_some((i, d));
        }
        i -= 1;
    }
}

/// Does `x` have the form for some choice of its glossy vertices (the perturbation's
/// suitability)? Without `glossy`, the form E S* D S+ (D|L) of delta chains.
pub fn manifold_form(x: &VeachPath, opts: MutatorOptions) -> Option<(usize, usize)> {
    // Each ending of the eye chain in turn (at its k-th glossy vertex from the lens, or at
    // the first diffuse one), each with the light chain ended at the first vertex that can
    // end it: every light vertex before that one is forced (a delta, or x_{d-1} where an
    // empty chain cannot end), so if that ending gives no form, none does.
    for k in 0..x.len() {
        let mut asked = false;
        let form = form_by(x, opts.manifold_glossy, |side, index, _| match side {
            Side::Eye => {
                asked |= index == k;
                index < k
            }
            Side::Light => index == 0,
        });
        if form.is_some() || !asked {
            return form;
        }
    }
    None
}

/// The probability of the decisions that made the eye chain x_{d+1} .. x_{n-2}, ended it
/// at x_d, made the light chain x_{e+1} .. x_{d-1} and ended it at x_e.
pub(super) fn decisions_probability(x: &VeachPath, (e, d): (usize, usize), glossy: bool) -> f64 {
    let p = |i: usize| vertex_specular(x, i, glossy);
    let ends = (1.0 - p(e)) * (1.0 - p(d));
    (e + 1..d)
        .chain(d + 1..x.len() - 1)
        .fold(ends, |q, i| q * p(i))
}

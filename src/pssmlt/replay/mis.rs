//! The power-heuristic weight w_s of the replayed path over a [`Real`]:
//! [`crate::path::connect::fill_pdfs`] and [`crate::path::PathPdfs::weight`] term by term,
//! for fixed-length walks (no Russian roulette, as mmlt's).

use super::vertex::RVertex;
use crate::autodiff::Real;
use crate::path::{Origin, VertexKind};
use crate::scene::Scene;

fn origin<T: Real>(v: &RVertex<T>) -> Origin {
    match v.kind {
        VertexKind::PointLight => Origin::DeltaPosition,
        VertexKind::Environment => Origin::Infinite,
        _ => Origin::Surface,
    }
}

/// w_s of the path `light[..s]` + `cam[..t]` (each with its sampled endpoint in place).
/// The pdf arrays are `buf`'s, refilled.
pub fn mis_weight<T: Real>(
    scene: &Scene,
    light: &[RVertex<T>],
    cam: &[RVertex<T>],
    s: usize,
    t: usize,
    buf: (&mut Vec<T>, &mut Vec<T>, &mut Vec<bool>),
) -> T {
    let n = s + t;
    let zero = T::c(0.0);
    let (p_light, p_eye, delta) = buf;
    for a in [&mut *p_light, &mut *p_eye] {
        a.clear();
        a.resize(n, zero);
    }
    delta.clear();
    delta.resize(n, false);
    for (i, v) in light.iter().enumerate().take(s) {
        p_light[i] = v.pdf_fwd;
        p_eye[i] = v.pdf_rev;
        delta[i] = v.delta;
    }
    for (j, v) in cam.iter().enumerate().take(t) {
        let k = n - 1 - j;
        p_eye[k] = v.pdf_fwd;
        p_light[k] = v.pdf_rev;
        delta[k] = v.delta;
    }
    let pt = &cam[t - 1];
    let org = origin(if s >= 1 { &light[0] } else { pt });
    let pt_minus = (t >= 2).then(|| &cam[t - 2]);
    let qs = (s >= 1).then(|| &light[s - 1]);
    let qs_minus = (s >= 2).then(|| &light[s - 2]);
    p_light[s] = match qs {
        Some(q) => q.pdf(scene, qs_minus, pt),
        None => pt.pdf_light_origin(scene),
    };
    if let Some(pm) = pt_minus {
        p_light[s + 1] = match qs {
            Some(q) => pt.pdf(scene, Some(q), pm),
            None => pt.pdf_light(scene, pm),
        };
    }
    if let Some(q) = qs {
        p_eye[s - 1] = pt.pdf(scene, pt_minus, q);
        if let Some(qm) = qs_minus {
            p_eye[s - 2] = q.pdf(scene, Some(pt), qm);
        }
        delta[s - 1] = false;
    }
    delta[s] = false;
    let possible = |k: usize| {
        if k == 0 {
            !delta[0] && org != Origin::DeltaPosition
        } else {
            let lens_to_origin = k == 1 && n == 2;
            !delta[k - 1] && !delta[k] && (!lens_to_origin || org == Origin::Surface)
        }
    };
    let remap = |p: T| if p != zero { p } else { T::c(1.0) };
    let mut sum = zero;
    let mut r = T::c(1.0);
    for k in s..n.saturating_sub(1) {
        r *= remap(p_light[k]) / remap(p_eye[k]);
        if possible(k + 1) {
            sum += r * r;
        }
    }
    let mut r = T::c(1.0);
    for k in (0..s).rev() {
        r *= remap(p_eye[k]) / remap(p_light[k]);
        if possible(k) {
            sum += r * r;
        }
    }
    let w = (T::c(1.0) + sum).recip();
    if w.value().is_finite() { w } else { zero }
}

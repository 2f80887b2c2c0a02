//! The delta vertices' factors for `--check`, recomputed from the BSDF's parameters: the
//! lobe a path follows at a smooth dielectric or conductor, its throughput coefficient in
//! either transport mode and its sampling probability, with the roundoff bound of a
//! grazing configuration.

use crate::bsdf::{Bsdf, ConductorFresnel};
use crate::path::{Vertex, VertexKind};
use glam::DVec3;

/// Is the vertex's scattering a Dirac delta (smooth conductor or dielectric)? From the
/// BSDF's kind, not from the path's cache.
pub(super) fn is_delta(v: &Vertex) -> bool {
    matches!(
        v.bsdf.map(|b| b.bsdf),
        Some(Bsdf::Dielectric { .. } | Bsdf::Conductor { .. })
    )
}

/// Unit direction from `a` to `b` in f64 (an environment vertex stands for its direction).
pub(super) fn dir64(a: &Vertex, b: &Vertex) -> DVec3 {
    if b.kind == VertexKind::Environment {
        b.ng.as_dvec3().normalize()
    } else if a.kind == VertexKind::Environment {
        -a.ng.as_dvec3().normalize()
    } else {
        (b.p.as_dvec3() - a.p.as_dvec3()).normalize()
    }
}

/// Unpolarised Fresnel reflectance of a dielectric interface, `eta` = index behind the
/// normal over the index in front, `cos_o` the incidence cosine (negative from behind):
/// the mean of the squared s and p amplitude ratios, 1 under total internal reflection.
pub(super) fn fresnel_dielectric(cos_o: f64, eta: f64) -> f64 {
    // n1: the incident side's index, n2: the other side's.
    let (n1, n2) = if cos_o >= 0.0 { (1.0, eta) } else { (eta, 1.0) };
    let ci = cos_o.abs().min(1.0);
    let st = n1 / n2 * (1.0 - ci * ci).max(0.0).sqrt();
    if st >= 1.0 {
        return 1.0;
    }
    let ct = (1.0 - st * st).sqrt();
    let rs = (n1 * ci - n2 * ct) / (n1 * ci + n2 * ct);
    let rp = (n2 * ci - n1 * ct) / (n2 * ci + n1 * ct);
    0.5 * (rs * rs + rp * rp)
}

/// Fresnel reflectance of a conductor of complex relative index eta + i k at incidence
/// cosine `c` (the exact dielectric-conductor expression, pbrt-v3 section 8.2.1).
pub(super) fn fresnel_conductor(c: f64, eta: f64, k: f64) -> f64 {
    let c = c.abs().min(1.0);
    let (c2, s2) = (c * c, 1.0 - c * c);
    let t0 = eta * eta - k * k - s2;
    let a2b2 = (t0 * t0 + 4.0 * eta * eta * k * k).sqrt();
    let a = (0.5 * (a2b2 + t0)).max(0.0).sqrt();
    let rs = (a2b2 + c2 - 2.0 * a * c) / (a2b2 + c2 + 2.0 * a * c);
    let (t3, t4) = (c2 * a2b2 + s2 * s2, 2.0 * a * c * s2);
    let rp = rs * (t3 - t4) / (t3 + t4);
    let f = 0.5 * (rs + rp);
    if f.is_finite() {
        f.clamp(0.0, 1.0)
    } else {
        1.0
    }
}

/// The delta lobe a path follows at vertex i, walked from the light or from the eye.
#[derive(Clone, Copy, Debug)]
pub(super) struct Lobe {
    /// Throughput coefficient (f |cos wi| of the lobe, the Dirac delta integrated out).
    pub(super) coeff: DVec3,
    /// Probability that local sampling picks this lobe.
    pub(super) prob: f64,
}

/// The lobe path `x` follows at delta vertex `i`, recomputed from the BSDF's parameters:
/// walked from the light (`from_light`: wo towards x_{i-1}, importance transport, with
/// Veach's adjoint shading-normal factor) or from the eye (wo towards x_{i+1}, radiance
/// transport, refraction scaled by 1 / eta'^2). Reflection or transmission is read from
/// the positions of both neighbours; the lobe is then a function of wo alone (its delta
/// integrated out), so wi is the ideal mirror or refracted direction of wo, computed here
/// in f64 (the stored position of the next vertex, offset and rounded, would tilt it, which
/// matters at grazing exits through the adjoint factor's |wi.ng|).
pub(super) fn lobe(x: &[Vertex], i: usize, from_light: bool) -> Lobe {
    let zero = Lobe {
        coeff: DVec3::ZERO,
        prob: 0.0,
    };
    let Some(b) = x[i].bsdf else { return zero };
    let (prev, next) = if from_light {
        (i - 1, i + 1)
    } else {
        (i + 1, i - 1)
    };
    let wo = dir64(&x[i], &x[prev]);
    let (ng, ns) = (b.ng.as_dvec3(), b.shading.n.as_dvec3().normalize());
    let reflect = wo.dot(ng) * dir64(&x[i], &x[next]).dot(ng) > 0.0;
    let so = wo.dot(ns);
    if so == 0.0 || (b.one_sided && wo.dot(ng) <= 0.0) {
        return zero;
    }
    // eta': the index on the side wi goes to over the one wo comes from.
    let etap = match b.bsdf {
        Bsdf::Dielectric { eta } if so > 0.0 => eta as f64,
        Bsdf::Dielectric { eta } => 1.0 / eta as f64,
        _ => 1.0,
    };
    let wi = if reflect {
        2.0 * so * ns - wo
    } else {
        let n = if so > 0.0 { ns } else { -ns };
        let sin2_t = (1.0 - so * so).max(0.0) / (etap * etap);
        if sin2_t >= 1.0 {
            return zero;
        }
        let cos_t = (1.0 - sin2_t).sqrt();
        (-wo / etap + n * (so.abs() / etap - cos_t)).normalize()
    };
    let (go, gi, si) = (wo.dot(ng), wi.dot(ng), wi.dot(ns));
    // Geometric and shading normals must agree on reflection versus transmission.
    if go * gi == 0.0 || so * si == 0.0 || (go * gi > 0.0) != reflect || (so * si > 0.0) != reflect
    {
        return zero;
    }
    let adjoint = if from_light {
        so.abs() * gi.abs() / (go.abs() * si.abs())
    } else {
        1.0
    };
    match b.bsdf {
        Bsdf::Conductor { r, fresnel } if reflect => {
            let f = match fresnel {
                ConductorFresnel::One => DVec3::ONE,
                ConductorFresnel::Complex { eta, k } => DVec3::new(
                    fresnel_conductor(so, eta.r as f64, k.r as f64),
                    fresnel_conductor(so, eta.g as f64, k.g as f64),
                    fresnel_conductor(so, eta.b as f64, k.b as f64),
                ),
            };
            Lobe {
                coeff: r.to_dvec3() * f * adjoint,
                prob: 1.0,
            }
        }
        Bsdf::Dielectric { eta } => {
            let f = fresnel_dielectric(so, eta as f64);
            if reflect {
                if !(f > 0.0) {
                    return zero;
                }
                Lobe {
                    coeff: DVec3::splat(f * adjoint),
                    prob: f,
                }
            } else {
                if !(f < 1.0) {
                    return zero;
                }
                let scale = if from_light {
                    adjoint
                } else {
                    1.0 / (etap * etap)
                };
                Lobe {
                    coeff: DVec3::splat((1.0 - f) * scale),
                    prob: 1.0 - f,
                }
            }
        }
        _ => zero,
    }
}

/// The f32 condition of delta vertex i's lobe: unit roundoff over the square of its
/// smallest cosine (a refraction near the critical angle: cos_t = sqrt(1 - sin^2_t) loses
/// digits by cancellation, in the factored code's f32 as in the stored positions).
pub(super) fn conditioning(x: &[Vertex], i: usize) -> f64 {
    let Some(b) = x[i].bsdf else { return 0.0 };
    let (ng, ns) = (b.ng.as_dvec3(), b.shading.n.as_dvec3());
    let (u, v) = (dir64(&x[i], &x[i - 1]), dir64(&x[i], &x[i + 1]));
    let m = [u.dot(ng), v.dot(ng), u.dot(ns), v.dot(ns)]
        .iter()
        .fold(1.0f64, |m, c| m.min(c.abs()));
    f32::EPSILON as f64 / (m * m)
}

//! The measurement contribution f(x) of a complete path and the area-product density of
//! generating it with strategy (s, t), both from the vertices alone: what the Veach
//! mutations evaluate, and what BDPT's estimates must agree with (C*_{s,t} = f / p_{s,t}).
//!
//! Path order is light to camera: x_0 on an emitter, x_{n-1} on the lens. An environment
//! x_0 is a direction, measured in solid angle (G(x_0, x_1) = |cos| at x_1); a point light
//! x_0 emits its intensity, with the delta in position left out of both f and p.
//! f(x) = Le(x_0 -> x_1) G(x_0, x_1) prod_{i=1}^{n-2} f_s(x_{i-1} -> x_i -> x_{i+1})
//! G(x_i, x_{i+1}) We(x_{n-2} -> x_{n-1}) (Veach eq. 8.7), with radiance-mode BSDFs. With
//! shading normals, G uses the geometric normals (the true area Jacobians, which the
//! densities' `convert_density` also uses) and f_s at x_i is the shading-normal BSDF of
//! Veach's thesis (section 5.3.3), f_s |w.ns| / |w.ng| with w towards the light side. That is
//! the integrand BDPT's estimates have: its connections use shading normals in G, and the
//! importance-mode adjoint turns that into the same product (tested).

use super::mis::PathPdfs;
use super::vertex::{Vertex, VertexKind, direction};
use crate::bsdf::TransportMode;
use crate::color::Rgb;
use crate::scene::Scene;

/// G(a, b) = |cos_a| |cos_b| / r^2 with the geometric normals n_g (hence the name;
/// [`super::geometry`] uses the shading normals); an environment end counts in solid angle,
/// a point light has no cosine.
pub fn geometry_ng(a: &Vertex, b: &Vertex) -> f32 {
    let cos = |v: &Vertex, w: glam::Vec3| {
        if v.kind == VertexKind::PointLight {
            1.0
        } else {
            v.ng.dot(w).abs()
        }
    };
    if a.kind == VertexKind::Environment {
        return cos(b, a.ng);
    }
    if b.kind == VertexKind::Environment {
        return cos(a, b.ng);
    }
    let d = b.p - a.p;
    let d2 = d.length_squared();
    if d2 == 0.0 {
        return 0.0;
    }
    let w = d / d2.sqrt();
    cos(a, w) * cos(b, w) / d2
}

/// |w.ns| / |w.ng| at surface vertex `v` for the direction `w` towards the light side
/// (1 where the shading normal is the geometric one, and at endpoints).
fn shading_factor(v: &Vertex, w: glam::Vec3) -> f32 {
    if v.bsdf.is_none() || v.ns == v.ng {
        return 1.0;
    }
    let g = w.dot(v.ng).abs();
    if g == 0.0 { 0.0 } else { w.dot(v.ns).abs() / g }
}

/// The factor of f(x) at vertex i of path `x` (light to camera), given both its neighbours:
/// Le(x_0 -> x_1) at the emitter (radiance, or a point light's intensity), We(x_{n-1} ->
/// x_{n-2}) at the lens (zero outside the raster window widened by `margin`), and in between
/// the radiance-mode BSDF with Veach's shading-normal factor, f_s |w.ns| / |w.ng| for w
/// towards the light side (zero at a delta vertex, whose f is a distribution).
pub fn vertex_factor(scene: &Scene, x: &[Vertex], i: usize, margin: f32) -> Rgb {
    let n = x.len();
    if i == 0 {
        return x[0].le(scene, &x[1]);
    }
    if i == n - 1 {
        let cam = &x[n - 1];
        let (we, _) = scene.camera.we(cam.p, direction(cam, &x[n - 2]), margin);
        return Rgb::splat(we);
    }
    // Radiance flows x_{i-1} -> x_i -> x_{i+1}: wo towards the camera side.
    x[i].f(&x[i + 1], &x[i - 1], TransportMode::Radiance)
        * shading_factor(&x[i], direction(&x[i], &x[i - 1]))
}

/// f(x) for a path without delta vertices (a delta vertex's f is a distribution), area
/// measure on every vertex; zero if any factor is. Visibility is not tested.
pub fn path_contribution(scene: &Scene, x: &[Vertex], margin: f32) -> Rgb {
    let n = x.len();
    if n < 2 {
        return Rgb::ZERO;
    }
    let mut f = Rgb::ONE;
    for i in 0..n {
        f *= vertex_factor(scene, x, i, margin);
        if i + 1 < n {
            f *= geometry_ng(&x[i], &x[i + 1]);
        }
    }
    f
}

/// Densities of every vertex of `x` under both walk directions, from scratch (what the walks
/// and connections should have produced; pbrt's densities with uniform raster sampling).
pub fn path_pdfs<'a>(scene: &Scene, x: &[Vertex], pdfs: &'a mut PathPdfs) -> &'a PathPdfs {
    let n = x.len();
    pdfs.reserve(n);
    pdfs.n = n;
    pdfs.origin = x[0].origin();
    for i in 0..n {
        pdfs.delta[i] = false;
        pdfs.albedo[i] = x[i].rr_albedo();
        pdfs.p_light[i] = match i {
            0 => x[0].pdf_light_origin(scene),
            1 => x[0].pdf_light(scene, &x[1]),
            _ => x[i - 1].pdf(scene, Some(&x[i - 2]), &x[i]),
        };
        pdfs.p_eye[i] = if i == n - 1 {
            1.0 / scene.camera.lens_area
        } else if i == n - 2 {
            x[n - 1].pdf(scene, None, &x[i])
        } else {
            x[i + 1].pdf(scene, Some(&x[i + 2]), &x[i])
        };
    }
    pdfs
}

/// p_{s,t}(x) = prod_{i<s} p_light[i] prod_{i>=s} p_eye[i] (Veach eq. 10.6), with Russian
/// roulette survival when `pdfs.rr` is set.
pub fn strategy_pdf(pdfs: &PathPdfs, s: usize) -> f32 {
    let mut p = 1.0f32;
    for i in 0..pdfs.n {
        p *= if i < s {
            pdfs.light_density(i)
        } else {
            pdfs.eye_density(i)
        };
    }
    p
}

/// The ratio f(x) / p_{s,t}(x) evaluated as a product of per-vertex factors, each of order
/// one (G over the area density of the vertex generated across that edge), so that long
/// paths neither overflow nor underflow in f32 the way f and p computed separately do
/// (at the canonical scale both are ~1e-7 per edge). Equals the unweighted BDPT estimate
/// C*_{s,t} of the same path (Veach eq. 10.8). Requires no delta vertices.
pub fn contribution_over_pdf(
    scene: &Scene,
    x: &[Vertex],
    pdfs: &PathPdfs,
    s: usize,
    margin: f32,
) -> Rgb {
    let n = x.len();
    if n < 2 || pdfs.n != n {
        return Rgb::ZERO;
    }
    let mut r = x[0].le(scene, &x[1]);
    if s >= 1 {
        r /= pdfs.light_density(0);
    }
    for i in 0..n - 1 {
        let g = geometry_ng(&x[i], &x[i + 1]);
        // The edge (i, i+1) produced x_{i+1} on the light walk, x_i on the eye walk, or is
        // the connection (no density).
        let p = if i + 1 < s {
            pdfs.light_density(i + 1)
        } else if i >= s {
            pdfs.eye_density(i)
        } else {
            1.0
        };
        r *= g / p;
        if i >= 1 {
            r *= x[i].f(&x[i + 1], &x[i - 1], TransportMode::Radiance)
                * shading_factor(&x[i], direction(&x[i], &x[i - 1]));
        }
    }
    let cam = &x[n - 1];
    let w = direction(cam, &x[n - 2]);
    let (we, _) = scene.camera.we(cam.p, w, margin);
    r * (we / pdfs.eye_density(n - 1))
}

//! Differential geometry at a vertex (issue 29, `src/scene/differential.rs`): dp/du, dp/dv,
//! dn/du and dn/dv of triangles with interpolated vertex normals, and the same in the
//! orthonormal tangent frame, against central differences of the map itself.
//!
//! The bound is derived from the step: a central difference D(h) has truncation error
//! c h^2 + O(h^4), so D(2h) - D(h) = 3 c h^2 estimates it; the roundoff of f64 positions
//! and normals adds about eps |f| / h. An analytic derivative must agree with D(h) within
//! twice the first plus the second. A wrong derivative (a transposed or unprojected one,
//! a missing 1 / |N|) is off by a fraction of the derivative itself, far beyond that.

mod common;

use common::load;
use glam::{DVec2, DVec3};
use mlt::scene::Scene;
use mlt::scene::differential::Differential;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

const H: f64 = 1e-4;

/// Whether `analytic` matches the central difference of `f` at `uv` along `dir` (see the
/// module comment), with the error and the bound.
fn agrees(analytic: DVec3, f: &dyn Fn(DVec2) -> DVec3, uv: DVec2, dir: DVec2) -> (bool, f64, f64) {
    let central = |h: f64| (f(uv + dir * h) - f(uv - dir * h)) / (2.0 * h);
    let (d1, d2) = (central(H), central(2.0 * H));
    let scale = f(uv).length().max(1.0);
    let bound = 2.0 * (d2 - d1).length() / 3.0 + 64.0 * f64::EPSILON * scale / H + 1e-12;
    let err = (analytic - d1).length();
    (err <= bound, err, bound)
}

/// Random points well inside the triangles that have vertex normals (the curved ones).
fn curved_points(scene: &Scene, n: usize, seed: u64) -> Vec<Differential> {
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(seed);
    let curved: Vec<u32> = (0..scene.attrs.len() as u32)
        .filter(|&t| scene.attrs[t as usize].normals.is_some())
        .collect();
    assert!(curved.len() > 100, "the scene has curved triangles");
    let mut out = Vec::new();
    while out.len() < n {
        let tri = curved[rng.random_range(0..curved.len())];
        let (a, b): (f64, f64) = (rng.random_range(0.05..0.9), rng.random_range(0.05..0.9));
        if a + b > 0.95 {
            continue;
        }
        if let Some(d) = scene.differential_at(tri, DVec2::new(a, b)) {
            out.push(d);
        }
    }
    out
}

/// dp/du, dp/dv, dn/du, dn/dv against central differences on the caustic scene's glass
/// sphere and the glossy scene's spheres and torus.
#[test]
fn derivatives_match_finite_differences() {
    for name in ["caustic.toml", "glossy.toml"] {
        let scene = load(name);
        let mut worst: f64 = 0.0;
        for d in curved_points(&scene, 400, 1) {
            let at = |uv: DVec2| scene.differential_at(d.tri, uv).expect("inside");
            let p = |uv: DVec2| at(uv).p;
            let n = |uv: DVec2| at(uv).n;
            for (what, analytic, f, dir) in [
                ("dp/du", d.dpdu, &p as &dyn Fn(DVec2) -> DVec3, DVec2::X),
                ("dp/dv", d.dpdv, &p, DVec2::Y),
                ("dn/du", d.dndu, &n, DVec2::X),
                ("dn/dv", d.dndv, &n, DVec2::Y),
            ] {
                let (ok, err, bound) = agrees(analytic, f, d.uv, dir);
                assert!(
                    ok,
                    "{name} tri {} uv {:?}: {what} {analytic:?} off by {err:.3e} (bound {bound:.3e})",
                    d.tri, d.uv
                );
                worst = worst.max(err / analytic.length().max(1e-9));
            }
            assert!((d.n.length() - 1.0).abs() < 1e-12);
            assert!(d.n.dot(d.ng) > 0.0, "n in ng's hemisphere");
            // A unit normal's derivative is tangent to it.
            assert!(d.dndu.dot(d.n).abs() <= 1e-12 * d.dndu.length().max(1.0));
        }
        eprintln!("{name}: worst relative error {worst:.2e}");
        // The sphere bends its normals: the check is not of zeros.
        let d = curved_points(&scene, 1, 2)[0];
        assert!(d.dndu.length() > 1e-3 * d.dpdu.length());
    }
}

/// The tangent frame: orthonormal, in the triangle's plane, and dn/ds, dn/dt the
/// derivatives of n along s and t (central differences along the barycentric direction
/// that moves p along each, found here by least squares, not by the code under test).
#[test]
fn tangent_frame_derivatives_match_finite_differences() {
    let scene = load("caustic.toml");
    for d in curved_points(&scene, 300, 3) {
        let t = d.tangent().expect("non-degenerate");
        assert!((t.s.length() - 1.0).abs() < 1e-12 && (t.t.length() - 1.0).abs() < 1e-12);
        assert!(t.s.dot(t.t).abs() < 1e-12);
        assert!(t.s.dot(d.ng).abs() < 1e-9 && t.t.dot(d.ng).abs() < 1e-9);
        let (g11, g12, g22) = (d.dpdu.dot(d.dpdu), d.dpdu.dot(d.dpdv), d.dpdv.dot(d.dpdv));
        let det = g11 * g22 - g12 * g12;
        let uv_of = |w: DVec3| {
            let (r1, r2) = (w.dot(d.dpdu), w.dot(d.dpdv));
            DVec2::new(g22 * r1 - g12 * r2, g11 * r2 - g12 * r1) / det
        };
        let n = |uv: DVec2| scene.differential_at(d.tri, uv).expect("inside").n;
        for (what, analytic, w) in [("dn/ds", t.dnds, t.s), ("dn/dt", t.dndt, t.t)] {
            let dir = uv_of(w);
            assert!((d.dpdu * dir.x + d.dpdv * dir.y - w).length() < 1e-9);
            let (ok, err, bound) = agrees(analytic, &n, d.uv, dir);
            assert!(
                ok,
                "tri {}: {what} off by {err:.3e} (bound {bound:.3e})",
                d.tri
            );
        }
    }
}

/// At a ray's hit, the differential geometry recovered from the hit point agrees with
/// what the renderer shades with: the same shading and geometric normals (to f32), the
/// position, and barycentrics that reproduce it.
#[test]
fn differential_at_a_hit_matches_the_surface_hit() {
    let scene = load("caustic.toml");
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(4);
    let mut curved = 0;
    for _ in 0..2000 {
        let r = glam::Vec2::new(
            rng.random::<f32>() * scene.camera.width as f32,
            rng.random::<f32>() * scene.camera.height as f32,
        );
        let ray = scene.camera.generate_ray(r, glam::Vec2::splat(0.5));
        let Some(hit) = scene.intersect(&ray) else {
            continue;
        };
        let d = scene
            .differential(hit.tri, hit.p)
            .expect("a hit's triangle");
        assert!((d.p - hit.p.as_dvec3()).length() <= 4.0 * hit.p_err.as_dvec3().length() + 1e-6);
        assert!(
            (d.ng - hit.ng.as_dvec3()).length() < 1e-5,
            "{:?} {:?}",
            d.ng,
            hit.ng
        );
        assert!(
            (d.n - hit.ns.as_dvec3()).length() < 1e-4,
            "{:?} {:?}",
            d.n,
            hit.ns
        );
        curved += scene.attrs[hit.tri as usize].normals.is_some() as usize;
    }
    assert!(curved > 50, "{curved} hits on the sphere");
}

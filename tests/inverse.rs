//! The inverse of every sampling routine the walks use (issue 17's first part): camera raster
//! and lens, light selection, the point on a light, the direction (or, for the environment,
//! the disk point) leaving a light, BSDF sampling (diffuse, visible microfacet normals of
//! GGX and Beckmann, the lobe choice of the dielectrics), mmlt's strategy.
//!
//! For each routine F from the unit square:
//! - round trips: F(F^-1(x)) = x and F^-1(F(u)) = u within f32 tolerance, on random inputs
//!   that include grazing angles and the square's edges (skipping the few points where the
//!   inverse is ill-conditioned by construction, such as the azimuth at a pole);
//! - the Jacobian: |dF/du1 x dF/du2| by central differences (area, or solid angle for unit
//!   directions: the derivatives of a unit vector are tangent to the sphere) against the
//!   routine's own measure per unit square (1 / pdf, times the lobe's share). A stencil that
//!   straddles a kink of the map (the concentric map's diagonals, a two-sided light's side
//!   split, a lobe switch) gives differences that disagree at h and h / 2; those points are
//!   skipped, counted, and must stay a small minority, so a wrong Jacobian (which is wrong at
//!   both steps alike) still fails;
//! - where the routine only chooses (a light, a lobe, a strategy), the preimage interval
//!   holds exactly the numbers that make that choice.

use glam::{Vec2, Vec3};
use mlt::bsdf::{Bsdf, ConductorFresnel, Distribution, Microfacet, TransportMode};
use mlt::camera::{Camera, CameraDesc};
use mlt::color::Rgb;
use mlt::geometry::SpawnPoint;
use mlt::light::{AreaLight, ConstantLight, Emission, Light, LightSet, PointLight};
use mlt::metropolis::RasterWindow;
use mlt::pssmlt::eval::{strategy_of, strategy_preimage};
use mlt::sampling::{
    Interval, concentric_disk, concentric_disk_inverse, cosine_hemisphere,
    cosine_hemisphere_inverse, uniform_sphere, uniform_sphere_inverse,
};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

fn rng(seed: u64) -> Xoshiro256PlusPlus {
    Xoshiro256PlusPlus::seed_from_u64(seed)
}

fn unit_f32(r: &mut Xoshiro256PlusPlus) -> f32 {
    (r.next_u32() >> 8) as f32 / (1u32 << 24) as f32
}

/// Points of the square: uniform, plus a fifth pushed to within 1e-3 of an edge (grazing
/// directions, the rims of discs, the poles).
fn points(seed: u64, n: usize) -> Vec<Vec2> {
    let mut r = rng(seed);
    (0..n)
        .map(|i| {
            let mut u = Vec2::new(unit_f32(&mut r), unit_f32(&mut r));
            if i % 5 == 4 {
                let e = 1e-3 * unit_f32(&mut r);
                match i % 4 {
                    0 => u.x = e,
                    1 => u.x = 1.0 - e,
                    2 => u.y = e,
                    _ => u.y = 1.0 - e,
                }
            }
            u.min(Vec2::splat(mlt::sampling::ONE_MINUS_EPSILON))
        })
        .collect()
}

/// A routine under test: the forward map, its inverse, and the measure of outcomes per
/// unit square that the routine's density implies at an outcome.
struct Warp<'a> {
    name: String,
    forward: Box<dyn Fn(Vec2) -> Option<Vec3> + 'a>,
    inverse: Box<dyn Fn(Vec3) -> Option<Vec2> + 'a>,
    jacobian: Box<dyn Fn(Vec3) -> f64 + 'a>,
    /// u.y is an azimuth: compare it on the circle, and not where u.x puts the outcome on
    /// the pole (where the azimuth means nothing).
    polar: Polar,
    /// Outcomes are unit directions (compare by angle) rather than points.
    direction: bool,
}

#[derive(Clone, Copy, PartialEq)]
enum Polar {
    No,
    /// Poles at u.x = 0 (a disc's centre, the normal of a visible-normal sample).
    AtZero,
    /// Poles at u.x = 0 and 1 (the sphere).
    AtBoth,
}

fn distance_u(a: Vec2, b: Vec2, polar: Polar) -> f32 {
    let dx = (a.x - b.x).abs();
    let dy = (a.y - b.y).abs();
    let dy = if polar == Polar::No {
        dy
    } else {
        dy.min(1.0 - dy)
    };
    dx.max(dy)
}

fn fd_area(f: &dyn Fn(Vec2) -> Option<Vec3>, u: Vec2, h: f32) -> Option<f64> {
    let d = |a: Vec2, b: Vec2| -> Option<glam::DVec3> {
        Some((f(a)?.as_dvec3() - f(b)?.as_dvec3()) / (2.0 * h as f64))
    };
    let dx = d(u + Vec2::new(h, 0.0), u - Vec2::new(h, 0.0))?;
    let dy = d(u + Vec2::new(0.0, h), u - Vec2::new(0.0, h))?;
    Some(dx.cross(dy).length())
}

/// How far `f` moves its outcome per unit of u at `v`: the largest one-sided difference
/// along either axis, either way, with a step of 1e-4 or half the room to the square's edge
/// (near an edge where the map has a square-root singularity, the steep side is the
/// outer one).
fn stretch(f: &dyn Fn(Vec2) -> Option<Vec3>, v: Vec2) -> f32 {
    let Some(x) = f(v) else { return 0.0 };
    let mut worst = 0.0f32;
    for axis in [Vec2::X, Vec2::Y] {
        let at = v.dot(axis);
        for (sign, room) in [(1.0f32, 1.0 - at), (-1.0, at)] {
            let d = (0.5 * room).min(1e-4);
            if d < 1e-7 {
                continue;
            }
            if let Some(y) = f(v + axis * (sign * d)) {
                worst = worst.max((y - x).length() / d);
            }
        }
    }
    worst
}

/// Round trips both ways and the Jacobian for `w` on `n` points; returns how many points
/// each check used (so that a routine that returns `None` everywhere cannot pass).
fn check(w: &Warp, seed: u64, n: usize) -> (usize, usize, usize) {
    let (mut forth, mut back, mut jac, mut kinked) = (0, 0, 0, 0);
    let mut worst = (0.0f64, Vec2::ZERO);
    for u in points(seed, n) {
        let Some(x) = (w.forward)(u) else { continue };
        // u -> x -> u
        if let Some(v) = (w.inverse)(x) {
            let pole = match w.polar {
                Polar::No => false,
                Polar::AtZero => u.x < 1e-3,
                Polar::AtBoth => u.x < 1e-3 || u.x > 1.0 - 1e-3,
            };
            if !pole {
                let d = distance_u(u, v, w.polar);
                assert!(d < 2e-4, "{}: u {u} -> {x} -> {v} (off by {d})", w.name);
                back += 1;
            }
            // x -> u -> x
            let y = (w.forward)(v).unwrap_or_else(|| panic!("{}: {v} maps nowhere", w.name));
            // For unit directions the chord is the angle (acos of a dot product near 1 is
            // too coarse in f32). Where the map stretches the square (the tail of a narrow
            // lobe, u.x near 1), u's own f32 spacing moves x by that stretch: allowed.
            let scale = if w.direction {
                1.0
            } else {
                x.length().max(1.0)
            };
            let e = (x - y).length() / scale;
            let slack = 4.0 * f32::EPSILON * stretch(&*w.forward, v) / scale;
            assert!(
                e < 2e-4 + slack,
                "{}: x {x} -> {v} -> {y} (off by {e})",
                w.name
            );
            forth += 1;
        } else {
            panic!("{}: no preimage for {x} = F({u})", w.name);
        }
        // The Jacobian, away from the square's edges (the stencil must fit). The step moves
        // the outcome by at least 1e-3 where it can (up to h = 0.02), so that f32 rounding
        // of a narrow lobe's directions (1e-7 of a step that moves them 1e-5) does not
        // swamp the differences.
        let h = (1e-3 / stretch(&*w.forward, u).max(1e-12)).clamp(2e-3, 2e-2);
        if u.min_element() < 3.0 * h || u.max_element() > 1.0 - 3.0 * h {
            continue;
        }
        // A stencil that leaves the map's domain (a direction lost below the horizon, the
        // other lobe) is not a kink: it is skipped without counting.
        let fds: Option<Vec<f64>> = [h, h / 2.0, h / 4.0]
            .iter()
            .map(|&s| fd_area(&*w.forward, u, s))
            .collect();
        let Some(fds) = fds else { continue };
        let (a, b, c) = (fds[0], fds[1], fds[2]);
        // Central differences of a smooth map converge as h^2: halving h divides the change
        // by 4. Where they have converged already, or converge at that rate, Richardson's
        // extrapolation of the finest two is the Jacobian; otherwise the stencil straddles a
        // kink (the concentric map's diagonals, a two-sided light's side split) or cannot
        // resolve the map (a square-root or logarithmic edge), and the point is skipped.
        let converged = (a / b - 1.0).abs() < 2e-3;
        let ratio = (a - b) / (b - c);
        let smooth = (3.0..5.5).contains(&ratio) && (a / b - 1.0).abs() < 5e-2;
        if !(converged || smooth) {
            kinked += 1;
            continue;
        }
        let fd = (4.0 * b - a) / 3.0;
        let want = (w.jacobian)(x);
        let rel = (fd / want - 1.0).abs();
        if rel > worst.0 {
            worst = (rel, u);
        }
        jac += 1;
    }
    assert!(
        worst.0 < 1e-2,
        "{}: Jacobian off by {:.2e} at u = {} (finite differences against the density)",
        w.name,
        worst.0,
        worst.1
    );
    assert!(
        kinked * 10 < jac,
        "{}: {kinked} stencils straddled a kink against {jac} used",
        w.name
    );
    assert!(
        forth > n / 10 && back > n / 10 && jac > n / 10,
        "{}: too few points checked ({forth}, {back}, {jac} of {n})",
        w.name
    );
    (forth, back, jac)
}

const N: usize = 4000;

#[test]
fn warps_of_the_square_invert() {
    let disk = Warp {
        name: "concentric disk".into(),
        forward: Box::new(|u| Some(concentric_disk(u).extend(0.0))),
        inverse: Box::new(|x| Some(concentric_disk_inverse(x.truncate()))),
        jacobian: Box::new(|_| std::f64::consts::PI),
        polar: Polar::No,
        direction: false,
    };
    let cosine = Warp {
        name: "cosine hemisphere".into(),
        forward: Box::new(|u| Some(cosine_hemisphere(u))),
        inverse: Box::new(|x| Some(cosine_hemisphere_inverse(x))),
        jacobian: Box::new(|x| std::f64::consts::PI / x.z as f64),
        polar: Polar::No,
        direction: true,
    };
    let sphere = Warp {
        name: "uniform sphere".into(),
        forward: Box::new(|u| Some(uniform_sphere(u))),
        inverse: Box::new(|x| Some(uniform_sphere_inverse(x))),
        jacobian: Box::new(|_| 4.0 * std::f64::consts::PI),
        polar: Polar::AtBoth,
        direction: true,
    };
    for (i, w) in [disk, cosine, sphere].iter().enumerate() {
        check(w, 10 + i as u64, N);
    }
}

fn triangle_light(two_sided: bool) -> AreaLight {
    let p = [
        Vec3::new(0.3, -1.2, 2.0),
        Vec3::new(2.5, 0.1, 1.4),
        Vec3::new(-0.4, 1.7, 0.9),
    ];
    let e = (p[1] - p[0]).cross(p[2] - p[0]);
    AreaLight {
        tri: 0,
        p,
        n: e.normalize(),
        area: 0.5 * e.length(),
        le: Rgb::splat(1.0),
        two_sided,
    }
}

#[test]
fn light_points_and_directions_invert() {
    let l = triangle_light(false);
    let point = Warp {
        name: "point on a triangle light".into(),
        forward: Box::new(|u| Some(l.sample_point(u).0)),
        inverse: Box::new(|x| Some(l.sample_point_inverse(x))),
        jacobian: Box::new(|_| l.area as f64),
        polar: Polar::No,
        direction: false,
    };
    check(&point, 20, N);
    for two_sided in [false, true] {
        let l = triangle_light(two_sided);
        let at = SpawnPoint {
            p: l.p[0],
            p_err: Vec3::ZERO,
            ng: l.n,
        };
        let dir = Warp {
            name: format!("area light direction (two-sided {two_sided})"),
            forward: Box::new(move |u| l.sample_le(at, 1.0, u).map(|(ray, _)| ray.d)),
            inverse: Box::new(move |x| l.sample_le_inverse(x)),
            jacobian: Box::new(move |x| 1.0 / l.pdf_dir(x) as f64),
            polar: Polar::No,
            direction: true,
        };
        check(&dir, 21 + two_sided as u64, N);
    }
    // Through the light set: the environment's direction and its disk point, a point
    // light's direction (u of its position is ignored: no preimage point).
    let env = ConstantLight {
        radiance: Rgb::splat(1.0),
        center: Vec3::new(0.5, -0.2, 1.0),
        radius: 3.0,
    };
    let point_light = PointLight {
        p: Vec3::new(1.0, 2.0, -1.0),
        intensity: Rgb::splat(2.0),
    };
    let set = LightSet::new(vec![
        Light::Area(triangle_light(false)),
        Light::Point(point_light),
        Light::Constant(env),
    ])
    .unwrap();
    let w = Vec3::new(0.3, -0.5, 0.8).normalize();
    let disk = Warp {
        name: "environment ray origin".into(),
        forward: Box::new(|u| {
            let (ray, _) = env.sample_le(w, 1.0, u);
            // Any point along the ray has the same preimage: take one inside the scene.
            Some(ray.o + ray.d * 2.5)
        }),
        inverse: Box::new(|x| Some(env.sample_le_inverse(w, x))),
        jacobian: Box::new(|_| std::f64::consts::PI * 9.0),
        polar: Polar::No,
        direction: false,
    };
    check(&disk, 23, N);
    let pick = |i: u32| {
        set.sample_inverse(i, &Emission::Point { p: Vec3::ZERO })
            .0
            .at(0.5)
    };
    for u in points(24, 500) {
        let lp = set.sample(pick(1), u);
        assert_eq!(lp.light, 1);
        let (interval, v) = set.sample_inverse(lp.light, &lp.at);
        assert!(v.is_none(), "a point light's position reads no sample");
        assert!((interval.width() - set.pmf(1)).abs() < 1e-6);
        let (ray, _) = set.sample_le(&lp, u).unwrap();
        let next = ray.o + ray.d * 1.7;
        let back = set.sample_le_inverse(&lp, next).unwrap();
        assert!(distance_u(u, back, Polar::AtBoth) < 2e-4 || u.x < 1e-3 || u.x > 1.0 - 1e-3);
        let lp = set.sample(pick(2), u);
        let (_, v) = set.sample_inverse(lp.light, &lp.at);
        let v = v.expect("an environment direction has a sample");
        let Emission::Direction { w } = lp.at else {
            panic!("the environment emits a direction")
        };
        assert!(w.dot(uniform_sphere(v)) > 1.0 - 1e-6);
    }
}

/// Light selection: every u falls in the preimage of the light it picks, the preimages have
/// the lights' probabilities as widths and tile [0, 1), and a number drawn in a preimage
/// picks its light. Powers span 1e-4 to 1 (a dim light's interval is narrow, not empty).
#[test]
fn light_selection_preimages_tile_the_unit_interval() {
    let lights: Vec<Light> = [1.0f32, 1e-4, 0.3, 0.02, 0.7]
        .iter()
        .map(|&p| {
            Light::Point(PointLight {
                p: Vec3::ZERO,
                intensity: Rgb::splat(p),
            })
        })
        .collect();
    let set = LightSet::new(lights).unwrap();
    let mut edge = 0.0f32;
    let mut r = rng(30);
    for i in 0..set.len() as u32 {
        let (iv, _) = set.sample_inverse(i, &Emission::Point { p: Vec3::ZERO });
        assert_eq!(
            iv.lo, edge,
            "light {i}'s interval starts where the last ended"
        );
        edge = iv.hi;
        assert!((iv.width() - set.pmf(i)).abs() < 1e-6, "{i}: {iv:?}");
        for k in 0..200 {
            let v = if k == 0 { 0.0 } else { unit_f32(&mut r) };
            assert_eq!(set.sample(iv.at(v), Vec2::ZERO).light, i, "{iv:?} at {v}");
        }
    }
    assert_eq!(edge, 1.0);
    for _ in 0..2000 {
        let u = unit_f32(&mut r);
        let lp = set.sample(u, Vec2::ZERO);
        assert!(set.sample_inverse(lp.light, &lp.at).0.contains(u));
    }
}

fn camera(lens_radius: f32) -> Camera {
    Camera::new(
        &CameraDesc {
            eye: Vec3::new(0.0, 1.0, 5.0),
            look_at: Vec3::new(0.2, 0.8, 0.0),
            up: Vec3::Y,
            fov_y: 50.0,
            width: 160,
            height: 90,
            lens_radius,
            focus_distance: 4.0,
        },
        1.0,
    )
}

/// The camera: raster point to direction through a fixed lens point (pinhole and thin
/// lens), whose Jacobian is A cos^3 theta (solid angle per unit square of image, A the
/// image's area on the plane at distance 1: what `pdf_we` states), and the lens point.
#[test]
fn camera_raster_and_lens_invert() {
    for lens_radius in [0.0, 0.2] {
        let cam = camera(lens_radius);
        let (w, h) = (cam.width as f32, cam.height as f32);
        let lens = cam.sample_lens(Vec2::new(0.3, 0.8));
        let c = cam.clone();
        let dir = Warp {
            name: format!("camera direction (lens radius {lens_radius})"),
            forward: Box::new(move |u| Some(c.ray_from_lens(lens, Vec2::new(u.x * w, u.y * h)).d)),
            inverse: Box::new(|x| {
                let r = cam.raster_of_ray(lens, x)?;
                Some(Vec2::new(r.x / w, r.y / h))
            }),
            jacobian: Box::new(|x| {
                let cos = x.dot(cam.frame.n) as f64;
                cam.plane_area as f64 * cos.powi(3)
            }),
            polar: Polar::No,
            direction: true,
        };
        check(&dir, 40, N);
        let c2 = cam.clone();
        let ray = cam.generate_ray(Vec2::new(12.5, 70.25), Vec2::new(0.3, 0.8));
        assert!(
            ray.o.distance(lens) < 1e-5,
            "generate_ray and sample_lens agree"
        );
        if lens_radius > 0.0 {
            let lens_map = Warp {
                name: "lens point".into(),
                forward: Box::new(move |u| Some(c2.sample_lens(u))),
                inverse: Box::new(|x| cam.lens_sample_of(x)),
                jacobian: Box::new(|_| cam.lens_area as f64),
                polar: Polar::No,
                direction: false,
            };
            check(&lens_map, 41, N);
        } else {
            assert_eq!(
                cam.lens_sample_of(lens),
                None,
                "a pinhole reads no lens sample"
            );
        }
    }
    let window = RasterWindow {
        margin: 1.5,
        width: 163.0,
        height: 93.0,
        area_ratio: 163.0 * 93.0 / (160.0 * 90.0),
    };
    for u in points(42, 1000) {
        let back = window.unit(window.raster(u));
        assert!(distance_u(u, back, Polar::No) < 1e-6, "{u} {back}");
    }
}

fn microfacets() -> Vec<Microfacet> {
    let mut v = Vec::new();
    for d in [Distribution::Ggx, Distribution::Beckmann] {
        v.push(Microfacet::isotropic(d, 0.3));
        v.push(Microfacet::isotropic(d, 0.05));
        v.push(Microfacet {
            distribution: d,
            alpha_x: 0.6,
            alpha_y: 0.15,
        });
    }
    v
}

/// Viewing directions: the normal (Beckmann's special case), oblique, grazing, below.
fn views() -> Vec<Vec3> {
    [
        (0.0f32, 0.0f32),
        (0.6, 0.4),
        (1.2, 2.0),
        (1.55, -0.7),
        (2.4, 1.0),
    ]
    .iter()
    .map(|&(theta, phi)| {
        Vec3::new(
            theta.sin() * phi.cos(),
            theta.sin() * phi.sin(),
            theta.cos(),
        )
    })
    .collect()
}

#[test]
fn visible_normals_invert() {
    for (i, mf) in microfacets().into_iter().enumerate() {
        for (j, w) in views().into_iter().enumerate() {
            let warp = Warp {
                name: format!("{mf:?} visible normals from {w}"),
                forward: Box::new(move |u| mf.sample_visible(w, u)),
                inverse: Box::new(move |m| mf.sample_visible_inverse(w, m)),
                jacobian: Box::new(move |m| 1.0 / mf.pdf_visible(w, m) as f64),
                polar: Polar::AtZero,
                direction: true,
            };
            check(&warp, 50 + 10 * i as u64 + j as u64, N);
        }
    }
}

fn bsdfs() -> Vec<Bsdf> {
    let mut v = vec![Bsdf::Diffuse { r: Rgb::splat(0.5) }];
    for mf in microfacets() {
        v.push(Bsdf::RoughConductor {
            r: Rgb::splat(0.9),
            fresnel: ConductorFresnel::One,
            mf,
        });
        v.push(Bsdf::RoughDielectric { eta: 1.5, mf });
    }
    v
}

/// BSDF sampling with its lobe choice: for each lobe, with uc held at a number that picks
/// it where it can (0.01 for reflection, 0.97 for refraction), the map u -> wi restricted to
/// that lobe round-trips and its Jacobian is uc's share over `pdf`; the inverse's interval
/// contains the uc that sampled the direction, and a number drawn in it samples the same
/// direction. Diffuse, rough conductors and rough dielectrics (reflection and refraction,
/// from outside and inside).
#[test]
fn bsdf_sampling_inverts() {
    let mode = TransportMode::Radiance;
    for (i, bsdf) in bsdfs().into_iter().enumerate() {
        for (j, wo) in views().into_iter().enumerate() {
            let lobes: &[bool] = if matches!(bsdf, Bsdf::RoughDielectric { .. }) {
                &[true, false]
            } else {
                &[true]
            };
            for (k, &reflect) in lobes.iter().enumerate() {
                let uc = if reflect { 0.01f32 } else { 0.97 };
                let warp = Warp {
                    name: format!("{bsdf:?} from {wo}, reflect {reflect}"),
                    forward: Box::new(move |u| {
                        let s = bsdf.sample_local(wo, uc, u, mode)?;
                        // Keep to one lobe: a stencil must not jump between them (where
                        // F(wo.h) passes uc, and at total internal reflection).
                        ((s.wi.z * wo.z > 0.0) == reflect).then_some(s.wi)
                    }),
                    inverse: Box::new(move |wi| {
                        let p = bsdf.sample_inverse_local(wo, wi)?;
                        assert!(p.uc.contains(uc), "{p:?} lost uc {uc}");
                        p.u
                    }),
                    jacobian: Box::new(move |wi| {
                        let p = bsdf.sample_inverse_local(wo, wi).unwrap();
                        p.uc.width() as f64 / bsdf.pdf_local(wo, wi) as f64
                    }),
                    polar: if matches!(bsdf, Bsdf::Diffuse { .. }) {
                        Polar::No
                    } else {
                        Polar::AtZero
                    },
                    direction: true,
                };
                check(&warp, 100 + 100 * i as u64 + 10 * j as u64 + k as u64, N);
            }
        }
    }
    // The lobe interval: drawn anywhere in it, the rough dielectric picks the same lobe.
    let mut r = rng(99);
    for bsdf in bsdfs() {
        for wo in views() {
            for u in points(98, 300) {
                let uc = unit_f32(&mut r);
                let Some(s) = bsdf.sample_local(wo, uc, u, mode) else {
                    continue;
                };
                let p = bsdf
                    .sample_inverse_local(wo, s.wi)
                    .expect("a sampled direction");
                assert!(p.uc.contains(uc), "{bsdf:?}: {p:?} lost {uc}");
                let v = p.uc.at(unit_f32(&mut r));
                let f = |u: Vec2| bsdf.sample_local(wo, v, u, mode).map(|s| s.wi);
                let u = p.u.unwrap();
                let again = f(u).expect("the preimage samples");
                // As in `check`: u's f32 spacing times the map's stretch is allowed.
                let slack = 4.0 * f32::EPSILON * stretch(&f, u);
                assert!(
                    (again - s.wi).length() < 2e-4 + slack,
                    "{bsdf:?}: {v} in {:?}",
                    p.uc
                );
            }
        }
    }
}

/// The smooth (delta) BSDFs read uc only: reflection [0, F), refraction [F, 1), u ignored.
#[test]
fn delta_lobes_invert_to_their_intervals() {
    let mode = TransportMode::Importance;
    let glass = Bsdf::Dielectric { eta: 1.5 };
    let mirror = Bsdf::Conductor {
        r: Rgb::splat(1.0),
        fresnel: ConductorFresnel::One,
    };
    let mut r = rng(60);
    for wo in views() {
        let f = mlt::bsdf::fresnel_dielectric(wo.z, 1.5);
        for reflect in [true, false] {
            let Some(lobe) = glass.delta_lobe_local(wo, reflect, mode) else {
                assert!(!reflect && f >= 1.0, "only refraction can be missing (TIR)");
                continue;
            };
            let p = glass.sample_inverse_local(wo, lobe.wi).unwrap();
            assert_eq!(p.u, None);
            let want = if reflect {
                Interval::new(0.0, f)
            } else {
                Interval::new(f, 1.0)
            };
            assert_eq!(p.uc, want);
            for _ in 0..100 {
                let s = glass
                    .sample_local(wo, p.uc.at(unit_f32(&mut r)), Vec2::ZERO, mode)
                    .unwrap();
                assert!(s.wi.dot(lobe.wi) > 1.0 - 1e-6);
            }
        }
        let m = mirror.sample_local(wo, 0.5, Vec2::ZERO, mode).unwrap();
        let p = mirror.sample_inverse_local(wo, m.wi).unwrap();
        assert_eq!((p.uc, p.u), (Interval::UNIT, None));
        assert!(
            mirror.sample_inverse_local(wo, -m.wi).is_none(),
            "no transmission"
        );
    }
}

/// mmlt's strategy coordinate: the preimages of the n_k strategies tile [0, 1) exactly as
/// f32 evaluates s = floor(u n_k): their edges, the float just below each upper edge and
/// random numbers inside all pick their strategy.
#[test]
fn strategy_preimages_are_exact() {
    let mut r = rng(70);
    for n_k in 2..=40 {
        let mut edge = 0.0f32;
        for s in 0..n_k {
            let iv = strategy_preimage(s, n_k);
            assert_eq!(iv.lo, edge, "n_k {n_k}, s {s}");
            edge = iv.hi;
            assert!((iv.width() - 1.0 / n_k as f32).abs() < 1e-6);
            assert_eq!(strategy_of(iv.lo, n_k), s);
            assert_eq!(strategy_of(f32::from_bits(iv.hi.to_bits() - 1), n_k), s);
            if s + 1 < n_k {
                assert_eq!(strategy_of(iv.hi, n_k), s + 1);
            }
            for _ in 0..50 {
                assert_eq!(strategy_of(iv.at(unit_f32(&mut r)), n_k), s);
            }
        }
        assert_eq!(edge, 1.0);
    }
}

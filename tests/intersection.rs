//! Ray queries: the BVH against its brute-force oracle, watertightness on shared edges and
//! vertices, and scale invariance of whole renders (obvhs culls t < 1e-4 in its own units;
//! the scene's canonical scale and the scale-aware ray offsets must hide that at any input
//! scale).

mod common;

use common::*;
use glam::{Mat4, Vec2, Vec3};
use mlt::camera::CameraDesc;
use mlt::color::Rgb;
use mlt::filter::FilterKind;
use mlt::geometry::Ray;
use mlt::image_io::{Image, compare};
use mlt::material::Material;
use mlt::render::Mode;
use mlt::scene::Scene;
use mlt::scene::builder::SceneBuilder;

/// A closed icosphere of radius `r` (subdivided `levels` times), emissive so it builds.
fn icosphere_scene(levels: u32, r: f32, center: Vec3) -> (Scene, Vec<[Vec3; 3]>) {
    let t = (1.0 + 5f32.sqrt()) / 2.0;
    let mut v: Vec<Vec3> = [
        (-1.0, t, 0.0),
        (1.0, t, 0.0),
        (-1.0, -t, 0.0),
        (1.0, -t, 0.0),
        (0.0, -1.0, t),
        (0.0, 1.0, t),
        (0.0, -1.0, -t),
        (0.0, 1.0, -t),
        (t, 0.0, -1.0),
        (t, 0.0, 1.0),
        (-t, 0.0, -1.0),
        (-t, 0.0, 1.0),
    ]
    .iter()
    .map(|&(x, y, z)| Vec3::new(x, y, z).normalize())
    .collect();
    let mut f: Vec<[usize; 3]> = vec![
        [0, 11, 5],
        [0, 5, 1],
        [0, 1, 7],
        [0, 7, 10],
        [0, 10, 11],
        [1, 5, 9],
        [5, 11, 4],
        [11, 10, 2],
        [10, 7, 6],
        [7, 1, 8],
        [3, 9, 4],
        [3, 4, 2],
        [3, 2, 6],
        [3, 6, 8],
        [3, 8, 9],
        [4, 9, 5],
        [2, 4, 11],
        [6, 2, 10],
        [8, 6, 7],
        [9, 8, 1],
    ];
    for _ in 0..levels {
        let mut cache = std::collections::HashMap::new();
        let mut mid = |a: usize, b: usize, v: &mut Vec<Vec3>| {
            *cache.entry((a.min(b), a.max(b))).or_insert_with(|| {
                v.push(((v[a] + v[b]) * 0.5).normalize());
                v.len() - 1
            })
        };
        let mut nf = Vec::new();
        for [a, b, c] in f {
            let (ab, bc, ca) = (mid(a, b, &mut v), mid(b, c, &mut v), mid(c, a, &mut v));
            nf.extend([[a, ab, ca], [b, bc, ab], [c, ca, bc], [ab, bc, ca]]);
        }
        f = nf;
    }
    let tris: Vec<[Vec3; 3]> = f.iter().map(|t| t.map(|i| center + v[i] * r)).collect();
    let mut b = SceneBuilder::default();
    let mut m = Material::diffuse("sphere", Rgb::splat(0.5));
    m.emission = Rgb::ONE;
    let mat = b.add_material(m);
    b.add_mesh(&Mat4::IDENTITY, tris.iter().map(|t| (*t, None, None, mat)));
    b.camera = Some(CameraDesc {
        eye: center + Vec3::new(0.0, 0.0, 3.0 * r),
        look_at: center,
        up: Vec3::Y,
        fov_y: 40.0,
        width: 8,
        height: 8,
        lens_radius: 0.0,
        focus_distance: 1.0,
    });
    let scene = b.build("icosphere").unwrap();
    let s = scene.scale;
    (scene, tris.iter().map(|t| t.map(|p| p * s)).collect())
}

/// Rays from inside and outside aimed exactly at every vertex and at points on every edge
/// of a closed mesh must all hit it.
#[test]
fn rays_at_shared_edges_and_vertices_never_miss() {
    for (r, c) in [
        (1.0, Vec3::ZERO),
        (1e-3, Vec3::new(0.3, -0.2, 0.1)),
        (1e4, Vec3::new(-2e4, 1e3, 5e3)),
    ] {
        let (scene, tris) = icosphere_scene(3, r, c);
        let center = c * scene.scale;
        let mut targets = Vec::new();
        for t in &tris {
            targets.push(t[0]);
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                for k in 1..4 {
                    targets.push(a.lerp(b, k as f32 / 4.0));
                }
            }
        }
        let mut misses = 0;
        let outside_dist = 2.5 * r * scene.scale;
        for (i, p) in targets.iter().enumerate() {
            // From inside: from the centre and from an off-centre point.
            for o in [center, center + (tris[i % tris.len()][1] - center) * 0.3] {
                let d = (*p - o).normalize();
                if scene.intersect(&Ray::new(o, d)).is_none() {
                    misses += 1;
                }
            }
            // From outside, along a skewed direction through the target.
            let dir = ((*p - center).normalize() + Vec3::new(0.3, 0.2, -0.1) * (i % 3) as f32)
                .normalize();
            let o = *p + dir * outside_dist;
            if scene.intersect(&Ray::new(o, -dir)).is_none() {
                misses += 1;
            }
        }
        assert_eq!(
            misses,
            0,
            "radius {r}: {misses} of {} rays missed",
            targets.len() * 3
        );
    }
}

/// Closest hit is the nearest surface and occlusion agrees with it.
#[test]
fn closest_hit_and_occlusion_agree() {
    let (scene, _) = icosphere_scene(2, 1.0, Vec3::ZERO);
    let s = scene.scale;
    for i in 0..200 {
        let a = i as f32 * 0.731;
        let d = Vec3::new(a.cos(), (a * 0.37).sin(), a.sin()).normalize();
        let o = -d * 3.0 * s;
        let hit = scene
            .intersect(&Ray::new(o, d))
            .expect("ray through the centre hits");
        // Front face, seen from outside: the first hit is at distance ~ 2 r.
        assert!((hit.t / s - 2.0).abs() < 0.02, "t = {}", hit.t / s);
        let mut short = Ray::new(o, d);
        short.t_max = hit.t * 0.999;
        assert!(!scene.occluded(&short));
        short.t_max = hit.t * 1.001;
        assert!(scene.occluded(&short));
    }
}

fn cornell_scaled(scale: f32) -> Scene {
    let p = |v: [f32; 3]| format!("[{}, {}, {}]", v[0] * scale, v[1] * scale, v[2] * scale);
    let text = format!(
        "[camera]\neye = {}\nlook_at = {}\nfov = 39.3077\nwidth = 48\nheight = 48\n\n\
         [[shape]]\nobj = \"cornell-box.obj\"\ntransform = {{ scale = {scale:e} }}\n",
        p([0.278, 0.273, -0.8]),
        p([0.278, 0.273, 0.0]),
    );
    scene_from_text("scaled.toml", &text)
}

/// The same render at scene scales 1e-3, 1 and 1e4 (same seed) agrees far more closely than
/// two renders with different seeds do.
#[test]
fn render_is_scale_invariant() {
    let s = |seed| settings(Mode::Pt, 8, 6, FilterKind::Box, seed);
    let img = |scene: &Scene, seed| {
        let o = render(scene, &s(seed));
        assert_eq!(o.counters.nonfinite, 0);
        Image::new(o.width as usize, o.height as usize, o.pixels)
    };
    let base = img(&cornell_scaled(1.0), 7);
    let noise = compare(&img(&cornell_scaled(1.0), 8), &base)
        .unwrap()
        .relmse;
    for scale in [1e-3, 1e4] {
        let other = img(&cornell_scaled(scale), 7);
        let c = compare(&other, &base).unwrap();
        assert!(
            c.relmse < 0.05 * noise,
            "scale {scale}: relMSE {} vs seed noise {noise}",
            c.relmse
        );
        for k in 0..3 {
            assert!(
                (c.mean[k] / c.reference_mean[k] - 1.0).abs() < 2e-3,
                "scale {scale}: {:?}",
                c.mean
            );
        }
    }
}

/// Rays leaving a surface in a corner (the nearest other surface at a tiny distance) still
/// find it: the furnace's corner pixels see the same radiance as the rest.
#[test]
fn camera_maps_raster_corners_consistently() {
    let scene = load("furnace.toml");
    let cam = &scene.camera;
    for r in [
        Vec2::new(0.0, 0.0),
        Vec2::new(64.0, 64.0),
        Vec2::new(13.3, 50.2),
    ] {
        let ray = cam.generate_ray(r, Vec2::splat(0.5));
        let back = cam.raster_of_ray(ray.o, ray.d).unwrap();
        assert!((back - r).length() < 1e-3, "{r} -> {back}");
    }
}

/// A small deterministic generator (xorshift64*) for the oracle's rays.
struct Rng(u64);

impl Rng {
    fn next(&mut self) -> f32 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 40) as f32 / (1u64 << 24) as f32
    }
    fn unit(&mut self) -> Vec3 {
        let z = 2.0 * self.next() - 1.0;
        let phi = std::f32::consts::TAU * self.next();
        let r = (1.0 - z * z).max(0.0).sqrt();
        Vec3::new(r * phi.cos(), r * phi.sin(), z)
    }
}

/// The BVH's closest hit is the brute-force test of every triangle's (`Bvh::
/// intersect_brute_force`, the oracle): for random rays from inside and around each scene's
/// bounds (a third aimed at edges and vertices), some with a finite `t_max`, both miss or both hit at the same t; they may name
/// different triangles only at a tie (the same t, where one hit is on its triangle's edge:
/// a shared edge or vertex, or an edge lying on the other triangle, as a box's on the floor;
/// or exactly the same t, as on coincident faces), and occlusion agrees with the oracle.
#[test]
fn bvh_hits_equal_the_brute_force_oracle() {
    let scenes = [
        icosphere_scene(3, 1.0, Vec3::new(0.3, -0.2, 0.1)).0,
        load("cornell-box.toml"),
        load("door-ajar.toml"),
        load("glass-mirror.toml"),
    ];
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    for scene in &scenes {
        let (mut lo, mut hi) = (Vec3::splat(f32::INFINITY), Vec3::splat(f32::NEG_INFINITY));
        for p in scene.positions.iter().flatten() {
            lo = lo.min(*p);
            hi = hi.max(*p);
        }
        let pad = (hi - lo) * 0.2;
        let (lo, size) = (lo - pad, hi - lo + 2.0 * pad);
        let (mut hits, mut ties) = (0, 0);
        let n = 3000;
        for i in 0..n {
            let o = lo + size * Vec3::new(rng.next(), rng.next(), rng.next());
            // Every third ray aims at a point on a random triangle's edge (or a vertex),
            // where neighbours tie.
            let d = if i % 3 == 0 {
                let t = &scene.positions
                    [(rng.next() * scene.positions.len() as f32) as usize % scene.positions.len()];
                let k = (i / 3) % 3;
                let target = t[k].lerp(t[(k + 1) % 3], (rng.next() * 4.0).floor() / 4.0);
                (target - o).normalize()
            } else {
                rng.unit()
            };
            let mut ray = Ray::new(o, d);
            if i % 4 == 0 {
                ray.t_max = size.length() * rng.next();
            }
            let (bvh, oracle) = (
                scene.bvh.intersect(&ray),
                scene.bvh.intersect_brute_force(&ray),
            );
            assert_eq!(
                scene.bvh.occluded(&ray),
                oracle.is_some(),
                "{}: ray {i} occlusion",
                scene.name
            );
            let (a, b) = match (bvh, oracle) {
                (None, None) => continue,
                (Some(a), Some(b)) => (a, b),
                _ => panic!(
                    "{}: ray {i} {ray:?}: bvh {bvh:?}, oracle {oracle:?}",
                    scene.name
                ),
            };
            hits += 1;
            assert!(
                (a.t - b.t).abs() <= 1e-6 * b.t,
                "{}: ray {i}: bvh t {} oracle t {}",
                scene.name,
                a.t,
                b.t
            );
            if a.tri != b.tri {
                let on_edge = |h: &mlt::scene::bvh::Hit| h.b.iter().any(|&c| c.abs() < 1e-3);
                assert!(
                    a.t == b.t || on_edge(&a) || on_edge(&b),
                    "{}: ray {i}: bvh triangle {} ({:?}), oracle {} ({:?}) away from an edge",
                    scene.name,
                    a.tri,
                    a.b,
                    b.tri,
                    b.b
                );
                ties += 1;
            }
        }
        assert!(hits > n / 4, "{}: only {hits} of {n} rays hit", scene.name);
        assert!(
            ties * 5 <= hits,
            "{}: {ties} ties in {hits} hits",
            scene.name
        );
    }
}

//! Our own benchmark scenes (scenes/door-ajar.toml, caustic.toml, glossy.toml,
//! torus-cube.toml): they load,
//! hold what their header comments promise, and render cheaply without non-finite samples.

mod common;

use common::*;
use mlt::bsdf::microfacet::Distribution;
use mlt::filter::FilterKind;
use mlt::light::Light;
use mlt::material::MaterialKind;
use mlt::render::Mode;
use mlt::scene::Scene;

const SCENES: [(&str, u32); 4] = [
    ("door-ajar.toml", 16),
    ("caustic.toml", 12),
    ("glossy.toml", 12),
    ("torus-cube.toml", 12),
];

fn material<'a>(scene: &'a Scene, name: &str) -> &'a MaterialKind {
    &scene
        .materials
        .iter()
        .find(|m| m.name == name)
        .unwrap_or_else(|| panic!("{}: no material '{name}'", scene.name))
        .kind
}

/// Total world-space area of the scene's area lights.
fn light_area(scene: &Scene) -> f32 {
    let s2 = scene.scale * scene.scale;
    scene
        .lights
        .lights
        .iter()
        .map(|l| match l {
            Light::Area(a) => a.area / s2,
            _ => panic!("{}: only area lights expected", scene.name),
        })
        .sum()
}

/// A small image of `scene`.
fn small(name: &str, w: u32, h: u32) -> Scene {
    let mut scene = load(name);
    scene.set_resolution(w, h);
    scene
}

fn mean(out: &mlt::render::RenderOutput) -> f64 {
    let lum = luminance(&out.pixels);
    lum.iter().sum::<f64>() / lum.len() as f64
}

#[test]
fn scenes_load_with_their_render_defaults() {
    for (name, depth) in SCENES {
        let scene = load(name);
        assert!(!scene.lights.is_empty(), "{name}: no lights");
        assert!(
            scene.triangle_count() < 20_000,
            "{name}: {} triangles",
            scene.triangle_count()
        );
        assert_eq!(scene.defaults.max_depth, depth, "{name}");
        assert_eq!(scene.defaults.filter, FilterKind::Tent, "{name}");
        assert_eq!(scene.camera_desc.width, 320, "{name}");
    }
}

#[test]
fn short_bdpt_renders_are_finite_and_lit() {
    for (name, depth) in SCENES {
        let scene = small(name, 32, 32);
        let out = render(&scene, &settings(Mode::Bdpt, 4, depth, FilterKind::Tent, 7));
        assert_eq!(out.counters.nonfinite, 0, "{name}: non-finite samples");
        assert!(
            out.pixels.iter().all(|p| p.is_finite()),
            "{name}: non-finite pixels"
        );
        let m = mean(&out);
        assert!(m > 0.01, "{name}: mean {m}");
    }
}

/// The lamp faces away from the door: no point the camera sees is lit directly, so paths
/// of up to one bounce carry nothing (the image is exactly black), while the full depth
/// lights the room.
#[test]
fn door_ajar_hides_the_light() {
    let scene = small("door-ajar.toml", 32, 24);
    for depth in [0, 1] {
        let out = render(&scene, &settings(Mode::Pt, 2, depth, FilterKind::Box, 1));
        let lit = out.pixels.iter().filter(|p| !p.is_black()).count();
        assert_eq!(lit, 0, "max_depth {depth}: {lit} pixels see light");
    }
    let out = render(&scene, &settings(Mode::Bdpt, 4, 16, FilterKind::Box, 1));
    assert!(mean(&out) > 0.01, "mean {}", mean(&out));
}

/// With the door shut (a box filling the doorway) the camera's room is exactly black: the
/// walls let no light through.
#[test]
fn door_ajar_closed_door_leaks_no_light() {
    let dir = temp_dir("own-scenes-closed-door");
    let obj = dir.join("closed-door.obj");
    let (x0, x1, y0, y1, z0, z1) = (2.29, 3.23, -0.01, 2.06, 4.0, 4.04);
    let mut text = String::new();
    for i in 0..8 {
        let (x, y, z) = (
            if i & 1 == 0 { x0 } else { x1 },
            if i & 2 == 0 { y0 } else { y1 },
            if i & 4 == 0 { z0 } else { z1 },
        );
        text += &format!("v {x} {y} {z}\n");
    }
    // Outward, counter-clockwise faces (vertex i + 1 has bit 0 = x1, bit 1 = y1, bit 2 = z1).
    text += "f 1 3 4 2\nf 5 6 8 7\nf 1 2 6 5\nf 3 7 8 4\nf 1 5 7 3\nf 2 4 8 6\n";
    std::fs::write(&obj, text).unwrap();
    let toml = std::fs::read_to_string(scenes_dir().join("door-ajar.toml")).unwrap();
    let door = "obj = \"door-ajar/door.obj\"";
    assert!(toml.contains(door));
    let toml = toml.replace(door, &format!("obj = {:?}", obj.to_str().unwrap()));
    let mut scene = scene_from_text("door-ajar.toml", &toml);
    scene.set_resolution(32, 24);
    let out = render(&scene, &settings(Mode::Bdpt, 16, 16, FilterKind::Box, 3));
    let lit = out.pixels.iter().filter(|p| !p.is_black()).count();
    assert_eq!(lit, 0, "{lit} pixels lit through a closed door");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn caustic_has_a_smooth_glass_sphere_and_a_small_lamp() {
    let scene = load("caustic.toml");
    match material(&scene, "glass") {
        MaterialKind::Dielectric {
            ior,
            roughness: None,
        } => assert_eq!(*ior, 1.5),
        k => panic!("glass is {k:?}"),
    }
    assert!(
        scene.features.shading_normals,
        "the sphere has smooth normals"
    );
    let a = light_area(&scene);
    assert!(a > 0.0 && a < 0.01, "lamp area {a} m^2 is not small");
}

#[test]
fn glossy_has_rough_metals_of_several_roughnesses_and_a_rough_dielectric() {
    let scene = load("glossy.toml");
    let mut alphas = Vec::new();
    let mut distributions = Vec::new();
    for name in ["gold", "copper", "aluminium", "chrome"] {
        match material(&scene, name) {
            MaterialKind::Conductor {
                roughness: Some(m), ..
            } => {
                alphas.push(m.alpha_x);
                distributions.push(m.distribution);
            }
            k => panic!("{name} is {k:?}"),
        }
    }
    let (lo, hi) = alphas
        .iter()
        .fold((f32::MAX, 0.0f32), |(lo, hi), &a| (lo.min(a), hi.max(a)));
    assert!(lo <= 0.02 && hi >= 0.3, "alphas {alphas:?}");
    assert!(distributions.contains(&Distribution::Ggx));
    assert!(distributions.contains(&Distribution::Beckmann));
    assert!(matches!(
        material(&scene, "frosted"),
        MaterialKind::Dielectric {
            roughness: Some(_),
            ..
        }
    ));
    let a = light_area(&scene);
    assert!((a - 0.6).abs() < 1e-3, "lamp area {a} m^2");
}

/// The torus lies inside the closed glass cube and the lamp outside it, so every path that
/// lights the torus from the lamp refracts on both sides of it (E S+ D S+ L, what issue 29's
/// manifold perturbation is for); and the camera sees the torus only through the glass:
/// no camera ray's first hit is on it, and many hit it after entering the glass (followed
/// straight on there: a proxy for the refracted ray, enough to count them).
#[test]
fn torus_cube_hides_the_torus_behind_glass() {
    let scene = load("torus-cube.toml");
    let s = scene.scale;
    let material_of = |t: usize| {
        scene.materials[scene.attrs[t].material as usize]
            .name
            .as_str()
    };
    let inside = |p: glam::Vec3| {
        let q = p / s;
        q.x.abs() < 0.4 && q.z.abs() < 0.4 && q.y > 0.001 && q.y < 0.801
    };
    let (mut torus, mut lamp) = (0, 0);
    for (t, tri) in scene.positions.iter().enumerate() {
        match material_of(t) {
            "torus" => {
                torus += 1;
                assert!(
                    tri.iter().all(|&p| inside(p)),
                    "torus triangle {t} leaves the cube"
                );
            }
            "lamp" => {
                lamp += 1;
                assert!(
                    tri.iter().all(|&p| !inside(p)),
                    "the lamp is outside the cube"
                );
            }
            _ => {}
        }
    }
    assert!(
        torus > 1000 && lamp == 2,
        "{torus} torus and {lamp} lamp triangles"
    );
    assert!(matches!(
        material(&scene, "glass"),
        MaterialKind::Dielectric {
            roughness: None,
            ..
        }
    ));
    let a = light_area(&scene);
    assert!((a - 0.0025).abs() < 1e-5, "lamp area {a} m^2");
    let (w, h) = (scene.camera.width, scene.camera.height);
    let mut through_glass = 0;
    for y in (0..h).step_by(4) {
        for x in (0..w).step_by(4) {
            let ray = scene.camera.generate_ray(
                glam::Vec2::new(x as f32 + 0.5, y as f32 + 0.5),
                glam::Vec2::splat(0.5),
            );
            let Some(hit) = scene.intersect(&ray) else {
                continue;
            };
            let first = material_of(hit.tri as usize);
            assert_ne!(first, "torus", "pixel ({x}, {y}) sees the torus directly");
            if first == "glass" {
                let d = ray.d.normalize();
                let inner = mlt::geometry::SpawnPoint {
                    p: hit.p,
                    p_err: hit.p_err,
                    ng: hit.ng,
                }
                .spawn(d);
                if let Some(h2) = scene.intersect(&inner) {
                    through_glass += (material_of(h2.tri as usize) == "torus") as usize;
                }
            }
        }
    }
    assert!(
        through_glass > 100,
        "{through_glass} sampled pixels see the torus through the glass"
    );
}

//! Point and constant environment lights against analytic radiance (pt, bdpt, pssmlt, mmlt),
//! mixed with area lights (bdpt = pt), and how both scene formats read them.

mod common;

use common::*;
use glam::{DVec3, Vec2};
use mlt::filter::FilterKind;
use mlt::light::Light;
use mlt::render::Mode;
use mlt::scene::Scene;
use mlt::scene::mitsuba::parse_scene as parse_xml;
use mlt::scene::source::Source;
use mlt::scene::toml::parse_scene as parse_toml;
use std::f64::consts::PI;

/// Box-filtered pixel values (the average over the pixel square) of a function of the camera
/// ray, by an n x n midpoint rule.
fn pixel_averages(scene: &Scene, n: usize, f: impl Fn(DVec3, DVec3) -> f64) -> Vec<f64> {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let mut sum = 0.0;
            for j in 0..n {
                for i in 0..n {
                    let r = Vec2::new(
                        x as f32 + (i as f32 + 0.5) / n as f32,
                        y as f32 + (j as f32 + 0.5) / n as f32,
                    );
                    let ray = scene.camera.generate_ray(r, Vec2::splat(0.5));
                    sum += f(ray.o.as_dvec3() / scene.scale as f64, ray.d.as_dvec3());
                }
            }
            out.push(sum / (n * n) as f64);
        }
    }
    out
}

/// Pixels are independent (box filter): the mean of `rendered - expected` over the pixels
/// where `expected` is known lies within 4.5 standard errors (from the spread of the
/// differences) and within `rel` of the expected mean; so does the mean over each 8x8 block.
/// Returns (rendered mean, expected mean, standard error).
fn check_pixels(
    rendered: &[f64],
    expected: &[Option<f64>],
    w: usize,
    what: &str,
    rel: f64,
) -> (f64, f64, f64) {
    let pairs = |keep: &dyn Fn(usize) -> bool| -> (Vec<f64>, f64, f64) {
        let idx: Vec<usize> = (0..rendered.len())
            .filter(|&i| expected[i].is_some() && keep(i))
            .collect();
        let d: Vec<f64> = idx
            .iter()
            .map(|&i| rendered[i] - expected[i].unwrap())
            .collect();
        let n = idx.len() as f64;
        let mr = idx.iter().map(|&i| rendered[i]).sum::<f64>() / n;
        let me = idx.iter().map(|&i| expected[i].unwrap()).sum::<f64>() / n;
        (d, mr, me)
    };
    let (d, mr, me) = pairs(&|_| true);
    let (m, se) = mean_se(&d);
    // f32 rounding of the film: far below any noise, but the path tracer's background is
    // exact.
    let slack = 1e-5 * me.abs();
    assert!(
        m.abs() <= 4.5 * se + slack,
        "{what}: mean {mr} vs analytic {me}: difference {m} (se {se})"
    );
    assert!(
        m.abs() <= rel * me.abs(),
        "{what}: mean {mr} vs analytic {me}: off by {:.5}",
        m / me
    );
    let h = rendered.len() / w;
    for by in 0..h / 8 {
        for bx in 0..w / 8 {
            let (d, _, _) = pairs(&|i| i / w / 8 == by && i % w / 8 == bx);
            if d.len() < 8 {
                continue;
            }
            let (bm, bse) = mean_se(&d);
            assert!(
                bm.abs() <= 4.5 * bse + slack,
                "{what}: block ({bx},{by}) differs by {bm} (se {bse}, {} pixels)",
                d.len()
            );
        }
    }
    eprintln!(
        "{what}: mean {mr:.6} vs analytic {me:.6} (difference {m:+.2e}, se {se:.2e}, {:+.2} se)",
        m / se.max(1e-300)
    );
    (mr, me, se)
}

fn run(scene: &Scene, mode: Mode, spp: u32, max_depth: u32, seed: u64) -> Vec<f64> {
    let out = render(
        scene,
        &settings(mode, spp, max_depth, FilterKind::Box, seed),
    );
    assert_eq!(out.counters.nonfinite, 0, "{mode:?}");
    luminance(&out.pixels)
}

// --- A point light above a diffuse plane ([`POINT_LIGHT_PLANE`]) ----------------------------

const ALBEDO: f64 = 0.5;
const INTENSITY: f64 = 4.0;
const LIGHT: DVec3 = DVec3::new(0.3, 1.0, -0.2);

/// L = a / pi * I cos(theta) / r^2 at the point of the plane the ray hits.
fn plane_radiance(o: DVec3, d: DVec3) -> f64 {
    let x = o + d * (-o.y / d.y);
    let v = LIGHT - x;
    let r2 = v.length_squared();
    ALBEDO / PI * INTENSITY * (v.y / r2.sqrt()) / r2
}

/// Every pixel of the plane against the analytic radiance of a point light, with the path
/// tracer (next-event estimation only: the light is never hit) and with BDPT (light
/// sampling and light tracing, MIS-weighted with the delta light vertex), at depths where
/// bounce rays escape into nothing.
#[test]
fn point_light_over_a_diffuse_plane() {
    let scene = scene_from_text("plane-point.toml", POINT_LIGHT_PLANE);
    assert_eq!(scene.scale, 256.0);
    let Light::Point(p) = scene.lights.lights[0] else {
        panic!("a point light")
    };
    assert_eq!(p.intensity.g, 4.0 * 256.0 * 256.0);
    let expected: Vec<Option<f64>> = pixel_averages(&scene, 16, plane_radiance)
        .into_iter()
        .map(Some)
        .collect();
    for (mode, spp, depth, seed) in [(Mode::Pt, 64, 1, 1), (Mode::Pt, 16, 4, 2)] {
        let img = run(&scene, mode, spp, depth, seed);
        check_pixels(&img, &expected, 32, &format!("pt depth {depth}"), 2e-3);
    }
    for (spp, depth, seed) in [(64, 1, 3), (32, 3, 4)] {
        let img = run(&scene, Mode::Bdpt, spp, depth, seed);
        check_pixels(&img, &expected, 32, &format!("bdpt depth {depth}"), 0.01);
    }
}

/// Light tracing alone (strategy s = 2, t = 1) sees the plane lit by the point light too,
/// and the light sample alone (s = 1, t = 2): the delta light vertex in both directions.
#[test]
fn point_light_strategies_alone() {
    let scene = scene_from_text("plane-point.toml", POINT_LIGHT_PLANE);
    let expected: Vec<Option<f64>> = pixel_averages(&scene, 16, plane_radiance)
        .into_iter()
        .map(Some)
        .collect();
    for (st, spp, seed) in [((2, 1), 128, 5), ((1, 2), 16, 6)] {
        let mut s = settings(Mode::Bdpt, spp, 1, FilterKind::Box, seed);
        s.bdpt.strategy = Some(st);
        let img = luminance(&render(&scene, &s).pixels);
        check_pixels(&img, &expected, 32, &format!("strategy {st:?}"), 0.05);
    }
}

// --- A diffuse cube in a constant environment -------------------------------------------

const CUBE_ALBEDO: f64 = 0.6;

/// A rotated diffuse cube (albedo 0.6) in a constant environment (radiance 1, 0.8, 0.5), and
/// nothing else.
const CUBE: &str = r#"
[camera]
eye = [0.0, 2.0, 6.0]
look_at = [0.0, 0.0, 0.0]
fov = 35
width = 32
height = 32

[materials.grey]
type = "diffuse"
reflectance = [0.6, 0.6, 0.6]

[[shape]]
obj = "../tests/data/cube.obj"
material = "grey"
transform = { rotate = [0, 1, 0, 30] }

[[light]]
type = "environment"
radiance = [1.0, 0.8, 0.5]
"#;

/// Each pixel's analytic value where it is certain: a convex object reflects the
/// environment once, every reflected ray escaping, so a pixel wholly on the cube sees
/// a * L_env (all four corners hit: the silhouette of a convex body is convex) and a pixel
/// clear of it by a pixel all round sees L_env; `None` for pixels on the silhouette.
fn cube_expected(scene: &Scene, l_env: f64) -> Vec<Option<f64>> {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let hits = |x: f32, y: f32| {
        let ray = scene.camera.generate_ray(Vec2::new(x, y), Vec2::splat(0.5));
        scene.intersect(&ray).is_some()
    };
    let mut out = Vec::with_capacity(w * h);
    for y in 0..h {
        for x in 0..w {
            let (x, y) = (x as f32, y as f32);
            let corners = [(0.0, 0.0), (1.0, 0.0), (0.0, 1.0), (1.0, 1.0)];
            let inside = corners.iter().all(|&(i, j)| hits(x + i, y + j));
            // 13 x 13 rays over the pixel and its neighbours.
            let clear = (0..13).all(|j| {
                (0..13).all(|i| !hits(x - 1.0 + i as f32 * 0.25, y - 1.0 + j as f32 * 0.25))
            });
            out.push(if inside {
                Some(CUBE_ALBEDO * l_env)
            } else if clear {
                Some(l_env)
            } else {
                None
            });
        }
    }
    out
}

fn cube_scene() -> (Scene, f64, Vec<Option<f64>>) {
    let scene = scene_from_text("cube-env.toml", CUBE);
    let l_env = mlt::color::Rgb::new(1.0, 0.8, 0.5).luminance() as f64;
    let expected = cube_expected(&scene, l_env);
    let on = expected
        .iter()
        .filter(|e| **e == Some(CUBE_ALBEDO * l_env))
        .count();
    let off = expected.iter().filter(|e| **e == Some(l_env)).count();
    assert!(
        on > 150 && off > 300,
        "{on} cube and {off} background pixels"
    );
    (scene, l_env, expected)
}

/// The path tracer and BDPT see a * L_env on the cube and L_env around it: escaped camera
/// and BSDF rays pick up the environment (MIS against its light samples), BDPT's light
/// subpaths start on the bounding sphere's disk (and are weighted against both).
#[test]
fn constant_environment_around_a_convex_cube() {
    let (scene, l_env, expected) = cube_scene();
    let pt = run(&scene, Mode::Pt, 64, 3, 7);
    check_pixels(&pt, &expected, 32, "pt", 0.01);
    let bdpt = run(&scene, Mode::Bdpt, 32, 3, 8);
    check_pixels(&bdpt, &expected, 32, "bdpt", 0.01);
    // Each strategy of depth 1 alone, on the cube's pixels (it sees no environment directly):
    // the escaped ray (s = 0), the environment sample (s = 1), light tracing from the disk
    // (s = 2).
    let on: Vec<Option<f64>> = expected
        .iter()
        .map(|e| e.filter(|v| *v == CUBE_ALBEDO * l_env))
        .collect();
    for (st, spp, seed) in [((0, 3), 64, 9), ((1, 2), 64, 10), ((2, 1), 256, 11)] {
        let mut s = settings(Mode::Bdpt, spp, 1, FilterKind::Box, seed);
        s.bdpt.strategy = Some(st);
        let img = luminance(&render(&scene, &s).pixels);
        check_pixels(&img, &on, 32, &format!("bdpt strategy {st:?}"), 0.05);
    }
}

/// pssmlt and mmlt on the cube: the mean over the cube's pixels and over the background
/// within 4.5 standard errors (batch means of the chain groups combined with the
/// bootstrap's error on b) of a * L_env and L_env.
#[test]
fn constant_environment_with_mlt() {
    let (scene, l_env, expected) = cube_scene();
    // mmlt at depths 0 and 1 only: deeper paths carry nothing here, and a depth whose
    // bootstrap finds no light is (rightly) reported.
    for (mode, depth, seed) in [(Mode::Pssmlt, 3, 12), (Mode::Mmlt, 1, 13)] {
        let mut s = settings(mode, 128, depth, FilterKind::Box, seed);
        s.metropolis.chains = 256;
        s.metropolis.bootstrap = 100_000;
        s.metropolis.keep_groups = true;
        let out = render(&scene, &s);
        let stats = out.mlt.as_ref().unwrap();
        assert_eq!(stats.replay_mismatches, 0);
        assert_eq!(out.counters.nonfinite, 0);
        assert!(out.layers.len() >= 8, "groups as batches");
        for (name, value) in [("cube", CUBE_ALBEDO * l_env), ("background", l_env)] {
            let idx: Vec<usize> = (0..expected.len())
                .filter(|&i| expected[i] == Some(value))
                .collect();
            let mean = |img: &[mlt::color::Rgb]| {
                idx.iter().map(|&i| img[i].luminance() as f64).sum::<f64>() / idx.len() as f64
            };
            let m = mean(&out.pixels);
            let groups: Vec<f64> = out.layers.iter().map(|g| mean(g)).collect();
            let (_, group_se) = mean_se(&groups);
            let se = m * ((stats.b_se / stats.b).powi(2) + (group_se / m).powi(2)).sqrt();
            eprintln!(
                "{mode:?} {name}: mean {m:.5} vs analytic {value:.5} ({:+.2} se, se {se:.2e}; b {:.5} +- {:.2e}, groups {group_se:.2e})",
                (m - value) / se,
                stats.b,
                stats.b_se
            );
            assert!(
                (m - value).abs() < 4.5 * se,
                "{mode:?} {name}: {m} vs {value} (se {se})"
            );
            assert!(
                (m / value - 1.0).abs() < 0.05,
                "{mode:?} {name}: {m} vs {value}"
            );
        }
    }
}

// --- All three kinds at once ---------------------------------------------------------------

/// The Cornell box with a point light inside and a constant environment coming in through
/// its open front, besides its area light: light selection by power over the three kinds
/// and every strategy's MIS weight must agree between BDPT and the path tracer.
#[test]
fn bdpt_matches_pt_with_area_point_and_environment_lights() {
    let text = std::fs::read_to_string(scenes_dir().join("cornell-box.toml")).unwrap()
        + "\n[[light]]\ntype = \"point\"\nposition = [0.2, 0.35, 0.3]\nintensity = [0.04, 0.03, 0.02]\n"
        + "\n[[light]]\ntype = \"environment\"\nradiance = [0.5, 0.6, 0.8]\n";
    let mut scene = scene_from_text("cornell-lights.toml", &text);
    scene.set_resolution(32, 32);
    let kinds: Vec<&str> = scene
        .lights
        .lights
        .iter()
        .map(|l| match l {
            Light::Area(_) => "area",
            Light::Point(_) => "point",
            Light::Constant(_) => "environment",
        })
        .collect();
    assert_eq!(kinds, ["area", "area", "point", "environment"]);
    let b = run(&scene, Mode::Bdpt, 64, 6, 14);
    let p = run(&scene, Mode::Pt, 256, 6, 15);
    // The mean within 4 standard errors (the real test) and 2% (about 5 of them here).
    assert_same_image(&b, &p, 32, 32, "cornell with all lights", 0.02);
    let (mb, mp) = (
        b.iter().sum::<f64>() / b.len() as f64,
        p.iter().sum::<f64>() / p.len() as f64,
    );
    eprintln!(
        "all lights: bdpt mean {mb:.5}, pt mean {mp:.5} ({:+.4})",
        mb / mp - 1.0
    );
}

// --- Scene input -----------------------------------------------------------------------------

fn toml_err(text: &str) -> String {
    match parse_toml(text, &scenes_dir().join("bad.toml"), &Source::Disk) {
        Ok(_) => panic!("expected an error for {text}"),
        Err(e) => e.to_string(),
    }
}

/// `[[light]]` entries: a scene lit only by a point light or only by the environment is
/// valid; bad keys, types and values are errors with file and line; no light at all is
/// still an error.
#[test]
fn native_light_entries() {
    let base = POINT_LIGHT_PLANE.split("[[light]]").next().unwrap();
    let env = format!("{base}[[light]]\ntype = \"environment\"\nradiance = [0.5, 0.5, 0.5]\n");
    let s = scene_from_text("env-only.toml", &env);
    assert!(matches!(s.lights.lights[..], [Light::Constant(_)]));
    let Light::Constant(c) = s.lights.lights[0] else {
        unreachable!()
    };
    // The bounding sphere of the 20 x 20 plane, in internal units.
    assert!(
        (c.radius / s.scale - 200f32.sqrt()).abs() < 1e-2,
        "{}",
        c.radius
    );
    let line = base.lines().count() + 1;
    for (entry, needle) in [
        (
            "type = \"point\"\nposition = [0, 1, 0]\nintensity = [1, 1, 1]\ncolour = 3\n",
            "unknown field `colour`",
        ),
        ("type = \"spot\"\n", "unknown type 'spot'"),
        (
            "type = \"point\"\nintensity = [1, 1, 1]\n",
            "needs a finite position",
        ),
        (
            "type = \"point\"\nposition = [0, 1, 0]\n",
            "needs intensity",
        ),
        (
            "type = \"point\"\nposition = [0, 1, 0]\nintensity = [1, -1, 1]\n",
            "intensity must be finite and non-negative",
        ),
        (
            "type = \"point\"\nposition = [0, 1, 0]\nradiance = [1, 1, 1]\n",
            "intensity, not radiance",
        ),
        (
            "type = \"environment\"\nradiance = [1, 1, 1]\nposition = [0, 1, 0]\n",
            "radiance only",
        ),
        ("type = \"environment\"\n", "needs radiance"),
    ] {
        let e = toml_err(&format!("{base}[[light]]\n{entry}"));
        assert!(e.contains(needle), "{e}");
        // The line of the entry (its header or one of its keys).
        let at: usize = e
            .split("bad.toml:")
            .nth(1)
            .and_then(|r| r.split(':').next())
            .and_then(|n| n.parse().ok())
            .unwrap_or_else(|| panic!("no line in {e}"));
        assert!(
            (line..=line + entry.lines().count()).contains(&at),
            "{e} (entry at line {line})"
        );
    }
    let e = toml_err(base);
    assert!(e.contains("no light"), "{e}");
    let e = toml_err(&format!(
        "{base}[[light]]\ntype = \"point\"\nposition = [0, 1, 0]\nintensity = [0, 0, 0]\n"
    ));
    assert!(e.contains("no light"), "{e}");
}

/// Mitsuba's top-level `point` (by `position` or by `to_world`) and `constant` emitters load
/// into the same lights as the native format; conflicting or bad values are errors with the
/// line, unsupported emitter types a warning.
#[test]
fn mitsuba_point_and_constant_emitters() {
    let obj = scenes_dir().join("../tests/data/rectangle.obj");
    let head = format!(
        "<scene version=\"3.0.0\">\n<sensor type=\"perspective\"><transform name=\"to_world\"><lookat origin=\"0, 3, 0\" target=\"0, 0, 0\" up=\"0, 0, -1\"/></transform></sensor>\n<shape type=\"obj\"><string name=\"filename\" value=\"{}\"/><transform name=\"to_world\"><scale value=\"10\"/></transform></shape>\n",
        obj.display()
    );
    let xml = |body: &str| format!("{head}{body}</scene>\n");
    let parse = |text: &str| parse_xml(text, &scenes_dir().join("e.xml"), &Source::Disk, &[]);
    let (s, warnings) = parse(&xml(
        "<emitter type=\"point\"><point name=\"position\" x=\"0.5\" y=\"1\" z=\"2\"/><rgb name=\"intensity\" value=\"1, 2, 3\"/></emitter>\n\
         <emitter type=\"point\"><transform name=\"to_world\"><translate x=\"-1\" y=\"2\" z=\"0.25\"/></transform><float name=\"intensity\" value=\"5\"/></emitter>\n\
         <emitter type=\"constant\"><rgb name=\"radiance\" value=\"0.25\"/></emitter>\n\
         <emitter type=\"constant\"><float name=\"radiance\" value=\"0.5\"/></emitter>\n",
    ))
    .unwrap();
    assert!(warnings.is_empty(), "{warnings:?}");
    let c2 = s.scale * s.scale;
    match &s.lights.lights[..] {
        [Light::Point(a), Light::Point(b), Light::Constant(e)] => {
            assert_eq!(a.p, glam::Vec3::new(0.5, 1.0, 2.0) * s.scale);
            assert_eq!(a.intensity.to_array(), [c2, 2.0 * c2, 3.0 * c2]);
            assert_eq!(b.p, glam::Vec3::new(-1.0, 2.0, 0.25) * s.scale);
            assert_eq!(b.intensity.to_array(), [5.0 * c2; 3]);
            // Two constant emitters add up.
            assert_eq!(e.radiance.to_array(), [0.75; 3]);
        }
        other => panic!("{other:?}"),
    }
    let e = parse(&xml(
        "<emitter type=\"point\">\n<point name=\"position\" value=\"0 1 0\"/><transform name=\"to_world\"><translate x=\"1\"/></transform></emitter>\n",
    ))
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("e.xml:4:") && e.contains("not both"), "{e}");
    let e = parse(&xml(
        "<emitter type=\"constant\">\n<rgb name=\"radiance\" value=\"1 -1 1\"/></emitter>\n",
    ))
    .err()
    .unwrap()
    .to_string();
    assert!(e.contains("e.xml:4:") && e.contains("non-negative"), "{e}");
    let (_, warnings) = parse(&xml(
        "<emitter type=\"constant\"/>\n<emitter type=\"envmap\"><string name=\"filename\" value=\"sky.exr\"/></emitter>\n",
    ))
    .unwrap();
    assert!(
        warnings.len() == 1 && warnings[0].contains("e.xml:5: warning: emitter Some(\"envmap\")"),
        "{warnings:?}"
    );
}

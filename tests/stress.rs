//! The numerical stress suite (issue 7): scenes built to break floating point and edge
//! cases of the estimators. Every render here checks that no NaN or infinity reaches the
//! film (every pixel finite and non-negative) and reads the count of discarded non-finite
//! samples; where the answer is known it is checked within 4.5 standard errors of the
//! estimator's own noise (pixel spread for pt and bdpt, the chain groups as batch means plus
//! the bootstrap's error in b for the MLT modes), and the check is shown to have power (the
//! standard error is small against the value).
//!
//! Known answers used: the closed furnace (every surface diffuse with albedo a and
//! radiance Le, seen on both sides) has radiance Le (1 - a^(D+1)) / (1 - a) at maximum
//! depth D whatever lies inside it, provided that it too emits Le and reflects a, or is
//! lossless (smooth glass, a perfect mirror); seen from inside glass of index n it is n^2
//! times that (radiance over n^2 is invariant). A diffuse plane of albedo a under a constant
//! environment L has radiance a L from either side. A small Lambertian emitter of area A
//! and radiance Le at height h over a diffuse plane gives it radiance
//! (a / pi) Le A h^2 / r^4 (r the distance to the emitter).
//!
//! The scene parsers (native TOML, OBJ, MTL, Mitsuba XML) are fuzzed with proptest:
//! mutations of real scene files (byte flips, truncations, deletions, splices of the file's
//! own pieces and insertions of tokens that mean something to the parser) must give `Ok` or
//! an error, never a panic.

mod common;

use common::*;
use glam::Vec2;
use mlt::error::InputResult;
use mlt::filter::{Filter, FilterKind};
use mlt::metropolis::RasterWindow;
use mlt::path::Counters;
use mlt::path::mis::RR_START;
use mlt::path::walk::{camera_subpath, light_subpath};
use mlt::path::{PathPdfs, connect};
use mlt::pssmlt::MmltBootstrap;
use mlt::pssmlt::bootstrap::Bootstrap;
use mlt::pssmlt::eval::Target;
use mlt::render::RenderOutput;
use mlt::render::{Mode, RenderSettings};
use mlt::sampler::{Independent, Sampler, Stream};
use mlt::scene::Scene;
use mlt::scene::source::Source;
use mlt::stats::RenderStats;
use std::path::Path;
use std::time::Instant;

const MODES: [Mode; 6] = [
    Mode::Pt,
    Mode::Bdpt,
    Mode::Pssmlt,
    Mode::Mmlt,
    Mode::Veach,
    Mode::Fused,
];

const FURNACE_OBJ: &str = include_str!("../scenes/furnace.obj");
const CUBE_OBJ: &str = include_str!("data/cube.obj");
const SPHERE_OBJ: &str = include_str!("data/flat-sphere.obj");

/// A scene from TOML text whose files (OBJ, MTL) are given in memory: the scene is
/// `stress.toml` and each file is found by its bare name.
fn try_scene(toml: &str, files: &[(&str, &str)]) -> InputResult<Scene> {
    let leaked: Vec<(&'static str, &'static [u8])> = files
        .iter()
        .map(|(n, c)| {
            let n: &'static str = Box::leak(n.to_string().into_boxed_str());
            let c: &'static [u8] = Box::leak(c.as_bytes().to_vec().into_boxed_slice());
            (n, c)
        })
        .collect();
    let src = Source::Embedded(Box::leak(leaked.into_boxed_slice()));
    mlt::scene::toml::parse_scene(toml, Path::new("stress.toml"), &src)
}

fn scene(toml: &str, files: &[(&str, &str)]) -> Scene {
    try_scene(toml, files).unwrap_or_else(|e| panic!("scene loads: {e}"))
}

/// Settings for `mode`; the MLT modes keep one image per chain group (the batches of
/// batch means) and run 64 chains from a 16384-sample bootstrap (shared by the depths in
/// mmlt: the error of b then stays near 1%).
fn stress_settings(mode: Mode, spp: u32, max_depth: u32, seed: u64) -> RenderSettings {
    let mut s = settings(mode, spp, max_depth, FilterKind::Box, seed);
    s.metropolis.chains = 64;
    s.metropolis.bootstrap = 16384;
    s.metropolis.keep_groups = true;
    s.validate().expect("valid settings");
    s
}

/// Render and check the film: every pixel (and every extra layer) finite and
/// non-negative. Prints the discarded non-finite samples.
fn run(scene: &Scene, s: &RenderSettings, what: &str) -> RenderOutput {
    let out = render(scene, s);
    assert_eq!(out.pixels.len(), (out.width * out.height) as usize);
    for (i, p) in out.pixels.iter().enumerate() {
        assert!(p.is_valid(), "{what}: pixel {i} is {p:?}");
    }
    for l in &out.layers {
        assert!(
            l.iter().all(|p| p.is_valid()),
            "{what}: a layer is not finite"
        );
    }
    if let Some(m) = &out.mlt {
        assert!(m.b.is_finite() && m.b_se.is_finite(), "{what}: b {m:?}");
        assert_eq!(m.replay_mismatches, 0, "{what}: replay mismatches");
    }
    println!(
        "{what}: {} samples, {} non-finite discarded, {:.2} s",
        out.counters.samples, out.counters.nonfinite, out.render_seconds
    );
    out
}

/// Mean luminance of the pixels `idx` and its standard error: from the pixels' spread (pt,
/// bdpt: independent pixels under the box filter), or for the MLT modes from the chain
/// groups' images as batch means, combined with the relative error of b (which scales the
/// whole image and is shared by the groups).
fn mean_and_se(out: &RenderOutput, idx: &[usize]) -> (f64, f64) {
    let lum = luminance(&out.pixels);
    let pick = |v: &[f64]| idx.iter().map(|&i| v[i]).collect::<Vec<f64>>();
    match &out.mlt {
        None => mean_se(&pick(&lum)),
        Some(m) => {
            assert!(out.layers.len() >= 8, "batch means need the chain groups");
            let mean = pick(&lum).iter().sum::<f64>() / idx.len() as f64;
            let groups: Vec<f64> = out
                .layers
                .iter()
                .map(|g| pick(&luminance(g)).iter().sum::<f64>() / idx.len() as f64)
                .collect();
            let (_, se_groups) = mean_se(&groups);
            let se_b = mean * m.b_se / m.b;
            (mean, (se_groups * se_groups + se_b * se_b).sqrt())
        }
    }
}

fn all_pixels(out: &RenderOutput) -> Vec<usize> {
    (0..out.pixels.len()).collect()
}

/// `mean` equals `expected` within 4.5 standard errors (plus f32 rounding of the sums), and
/// the test has power: the standard error is under `power` of the expected value.
fn assert_close(mean: f64, se: f64, expected: f64, power: f64, what: &str) {
    assert!(
        (mean - expected).abs() <= 4.5 * se + 1e-5 * expected.abs(),
        "{what}: {mean} vs {expected} (se {se})"
    );
    assert!(
        se <= power * expected.abs(),
        "{what}: se {se} too large to test {expected}"
    );
}

/// Radiance of the furnace at depth `d`: Le (1 - a^(d+1)) / (1 - a).
fn furnace_radiance(albedo: f64, le: f64, d: u32) -> f64 {
    if albedo == 1.0 {
        le * (d as f64 + 1.0)
    } else {
        le * (1.0 - albedo.powi(d as i32 + 1)) / (1.0 - albedo)
    }
}

/// The closed furnace of `scenes/furnace.toml` (a cube of half-size `scale`, the camera
/// inside it), every face diffuse with `albedo` and radiance `le` on both sides; `extra`
/// is TOML appended (materials and shapes placed inside; files in `files`).
fn furnace_toml(scale: f64, albedo: f64, le: f64, res: u32, extra: &str) -> String {
    format!(
        "[camera]\neye = [0.0, 0.0, {e:e}]\nlook_at = [{x:e}, {y:e}, {z:e}]\nfov = 70.0\n\
         width = {res}\nheight = {res}\n\n\
         [materials.furnace]\ntype = \"diffuse\"\nreflectance = [{albedo}, {albedo}, {albedo}]\n\
         emission = [{le:e}, {le:e}, {le:e}]\nemit_both_sides = true\n\n\
         [[shape]]\nobj = \"furnace.obj\"\nmaterial = \"furnace\"\n\
         transform = {{ scale = {scale:e} }}\n{extra}",
        e = 0.5 * scale,
        x = 0.3 * scale,
        y = -0.2 * scale,
        z = -scale,
    )
}

fn furnace(scale: f64, albedo: f64, le: f64, res: u32) -> Scene {
    scene(
        &furnace_toml(scale, albedo, le, res, ""),
        &[("furnace.obj", FURNACE_OBJ)],
    )
}

/// Render the furnace in `mode` and check the whole image against its radiance.
fn check_furnace(scene: &Scene, s: &RenderSettings, expected: f64, what: &str) {
    let what = format!("{what} {:?} depth {}", s.mode, s.max_depth);
    let out = run(scene, s, &what);
    assert_eq!(out.counters.nonfinite, 0, "{what}: non-finite samples");
    let (m, se) = mean_and_se(&out, &all_pixels(&out));
    assert_close(m, se, expected, 0.03, &what);
}

/// spp (or mutations per pixel) that give every mode a few percent of noise in the
/// furnace at 16 x 16.
fn furnace_spp(mode: Mode) -> u32 {
    match mode {
        Mode::Pt => 8,
        Mode::Bdpt => 4,
        Mode::Pssmlt => 16,
        Mode::Mmlt => 256,
        Mode::Veach | Mode::Fused => 16,
    }
}

/// Scene scale 1e-4 and 1e5: the furnace still converges to 1 (depth 1000; veach at its cap
/// of 64; mmlt, costly per depth, at depth 10).
#[test]
fn furnace_at_extreme_scales() {
    for scale in [1e-4, 1e5] {
        let sc = furnace(scale, 0.5, 0.5, 16);
        for (k, mode) in MODES.into_iter().enumerate() {
            let depth = match mode {
                Mode::Mmlt => 10,
                Mode::Veach | Mode::Fused => 64,
                _ => 1000,
            };
            let s = stress_settings(mode, furnace_spp(mode), depth, 100 + k as u64);
            let what = format!("scale {scale:e}");
            check_furnace(&sc, &s, furnace_radiance(0.5, 0.5, depth), &what);
        }
    }
}

/// Depth 1 in every mode; depth 1000 (pt, bdpt, pssmlt) and 64 (mmlt) in a furnace of
/// albedo 0.95 whose walks often pass 64 bounces (0.95^64 = 4%), so the density arrays
/// grow past the old fixed size; pt at depth 1000 in a lossless furnace (albedo 1: every
/// path reaches the cap; radiance 1001 Le).
#[test]
fn depth_one_and_depth_1000() {
    let sc = furnace(1.0, 0.5, 0.5, 16);
    for (k, mode) in MODES.into_iter().enumerate() {
        let s = stress_settings(mode, furnace_spp(mode), 1, 200 + k as u64);
        check_furnace(&sc, &s, 0.75, "furnace");
    }
    let deep = furnace(1.0, 0.95, 0.05, 16);
    for (k, mode) in MODES.into_iter().enumerate() {
        let depth = mode.depth_cap().unwrap_or(1000);
        let spp = match mode {
            Mode::Pt => 64,
            Mode::Bdpt => 16,
            Mode::Pssmlt => 32,
            Mode::Mmlt => 64,
            Mode::Veach | Mode::Fused => 32,
        };
        let s = stress_settings(mode, spp, depth, 210 + k as u64);
        check_furnace(
            &deep,
            &s,
            furnace_radiance(0.95, 0.05, depth),
            "albedo 0.95",
        );
    }
    let lossless = furnace(1.0, 1.0, 0.001, 8);
    let s = stress_settings(Mode::Pt, 4, 1000, 220);
    check_furnace(
        &lossless,
        &s,
        furnace_radiance(1.0, 0.001, 1000),
        "albedo 1",
    );
}

/// The limits: pt has none, bdpt and pssmlt take 1000, mmlt, veach and strategy images 64.
#[test]
fn depth_limits_per_mode() {
    let ok = |mode, d| settings(mode, 1, d, FilterKind::Box, 0).validate().is_ok();
    assert!(ok(Mode::Pt, 100_000));
    for mode in [Mode::Bdpt, Mode::Pssmlt] {
        assert!(ok(mode, 1000) && !ok(mode, 1001), "{mode:?}");
    }
    assert!(ok(Mode::Mmlt, 64) && !ok(Mode::Mmlt, 65));
    assert!(ok(Mode::Veach, 64) && !ok(Mode::Veach, 65));
    let mut s = settings(Mode::Bdpt, 1, 65, FilterKind::Box, 0);
    s.bdpt.strategy_images = true;
    assert!(s.validate().is_err());
    s.bdpt.strategy = Some((u32::MAX, 2));
    s.bdpt.strategy_images = false;
    assert!(s.validate().is_ok(), "a huge --strategy does not overflow");
}

/// A path of 1002 vertices (depth 1000) in the lossless furnace, where Russian roulette
/// never stops a walk: for connections of the full length, the power-heuristic weights of
/// all 1002 strategies still sum to one.
#[test]
fn mis_weights_sum_to_one_on_a_1002_vertex_path() {
    let sc = furnace(1.0, 1.0, 0.001, 8);
    let (mut cam, mut light) = (Vec::new(), Vec::new());
    let mut pdfs = PathPdfs {
        rr: Some(RR_START),
        ..Default::default()
    };
    let mut weights = Vec::new();
    let mut c = Counters::default();
    let mut checked = 0;
    for i in 0..4 {
        let mut smp = Independent::new(300, i, 0);
        camera_subpath(
            &sc,
            Vec2::new(4.0, 4.0),
            &mut smp,
            1000,
            Some(RR_START),
            &mut cam,
            &mut c,
        );
        light_subpath(&sc, &mut smp, 1000, Some(RR_START), &mut light, &mut c);
        assert_eq!(
            (cam.len(), light.len()),
            (1002, 1001),
            "walks reach the cap"
        );
        smp.start_stream(Stream::Connection);
        for s in [0usize, 1, 2, 500, 1000] {
            let t = 1002 - s;
            let Some(conn) = connect(
                &sc, &light, &cam, s, t, &mut smp, 0.5, true, &mut pdfs, &mut c,
            ) else {
                continue;
            };
            assert_eq!(pdfs.n, 1002);
            pdfs.weights(&mut weights);
            let sum: f64 = weights.iter().map(|&w| w as f64).sum();
            assert!((sum - 1.0).abs() < 1e-3, "({s},{t}): weights sum to {sum}");
            assert!(conn.weight.is_finite() && (0.0..=1.0).contains(&conn.weight));
            checked += 1;
        }
    }
    assert!(checked >= 10, "only {checked} connections checked");
}

/// A camera looking along a diffuse plane (albedo 0.5, half-size `r`) from height `h`
/// under a constant environment L = 1: the lower quarter of the image is floor (0.5, seen
/// at down to a degree of grazing incidence near the horizon) and the upper quarter sky
/// (1). From exactly in the plane the image is finite and between the two.
///
/// Not tested: h / r below ~1e-5 (1e-4 over +-1000): the watertight triangle test's
/// conservative bound on t (pbrt-v4's) drops hits closer than ~1e-5 of the triangle's
/// extent, so such a camera sees through the floor. A limit of f32 intersection, not of
/// the estimators.
#[test]
fn grazing_views_along_a_plane() {
    for (h, r, exact) in [(1e-4, 1.0, true), (1e-2, 1e3, true), (0.0, 1e3, false)] {
        let plane = format!(
            "v {m:e} 0 {m:e}\nv {m:e} 0 {r:e}\nv {r:e} 0 {r:e}\nv {r:e} 0 {m:e}\nf 1 2 3 4\n",
            m = -r
        );
        let toml = format!(
            "[camera]\neye = [0.0, {h:e}, 0.0]\nlook_at = [0.0, {h:e}, -1.0]\nfov = 40.0\n\
             width = 16\nheight = 16\n\n[materials.floor]\ntype = \"diffuse\"\n\
             reflectance = [0.5, 0.5, 0.5]\n\n[[shape]]\nobj = \"plane.obj\"\n\
             material = \"floor\"\n\n[[light]]\ntype = \"environment\"\n\
             radiance = [1.0, 1.0, 1.0]\n"
        );
        let sc = scene(&toml, &[("plane.obj", &plane)]);
        for (k, mode) in MODES.into_iter().enumerate() {
            let what = format!("grazing h = {h:e} r = {r:e} {mode:?}");
            let spp = match mode {
                Mode::Pt => 16,
                Mode::Veach | Mode::Fused => 256,
                _ => 64,
            };
            let mut s = stress_settings(mode, spp, 5, 400 + k as u64);
            if matches!(mode, Mode::Veach | Mode::Fused) {
                // Path-space chains cross between sky (E L) and floor (E D L) only by
                // bidirectional mutations: more chains, so the groups' batches agree.
                s.metropolis.chains = 256;
            }
            let out = run(&sc, &s, &what);
            assert_eq!(out.counters.nonfinite, 0, "{what}");
            let rows = |y0: usize, y1: usize| -> Vec<usize> { (y0 * 16..y1 * 16).collect() };
            let (m, se) = mean_and_se(&out, &all_pixels(&out));
            assert!(
                m >= 0.5 - 4.5 * se && m <= 1.0 + 4.5 * se,
                "{what}: mean {m} (se {se})"
            );
            if exact {
                let (mb, sb) = mean_and_se(&out, &rows(12, 16));
                // Power enough to tell floor (0.5) from a floor seen through (1).
                assert_close(mb, sb, 0.5, 0.1, &format!("{what} floor"));
                let (mt, st) = mean_and_se(&out, &rows(0, 4));
                assert_close(mt, st, 1.0, 0.1, &format!("{what} sky"));
            }
        }
    }
}

/// Degenerate triangles: zero area (a repeated vertex, three equal vertices, collinear
/// vertices), near-degenerate (a vertex 1e-9 off the line), slivers 1e-7 wide and 1.4 long,
/// and a triangle 1e-8 across.
const JUNK_OBJ: &str = "\
v 0.3 -0.2 -0.6\nv 0.5 0.1 -0.6\nv 0.3 -0.2 -0.6\n\
v 0.1 0.1 -0.5\nv 0.1 0.1 -0.5\nv 0.1 0.1 -0.5\n\
v -0.4 -0.4 -0.7\nv 0.0 0.0 -0.7\nv 0.4 0.4 -0.7\n\
v -0.4 0.4 -0.7\nv 0.0 0.0 -0.7\nv 0.4 -0.4 -0.700000001\n\
v -0.5 -0.3 -0.65\nv 0.9 0.3 -0.65\nv 0.9 0.3000001 -0.65\n\
v -0.5 0.5 -0.55\nv 0.9 -0.5 -0.55\nv -0.5 0.5000001 -0.55\n\
v 0.2 -0.1 -0.5\nv 0.20000001 -0.1 -0.5\nv 0.2 -0.09999999 -0.5\n\
f 1 2 3\nf 4 5 6\nf 7 8 9\nf 10 11 12\nf 13 14 15\nf 16 17 18\nf 19 20 21\n";

/// The junk triangles inside the furnace, emitting and reflecting as its walls: the
/// radiance is unchanged (1 at depth 1000; mmlt at depth 10).
#[test]
fn degenerate_triangles_in_the_furnace() {
    let extra = "[[shape]]\nobj = \"junk.obj\"\nmaterial = \"furnace\"\n";
    let sc = scene(
        &furnace_toml(1.0, 0.5, 0.5, 16, extra),
        &[("furnace.obj", FURNACE_OBJ), ("junk.obj", JUNK_OBJ)],
    );
    for (k, mode) in MODES.into_iter().enumerate() {
        let depth = match mode {
            Mode::Mmlt => 10,
            Mode::Veach | Mode::Fused => 64,
            _ => 1000,
        };
        let s = stress_settings(mode, furnace_spp(mode), depth, 500 + k as u64);
        check_furnace(&sc, &s, furnace_radiance(0.5, 0.5, depth), "junk");
    }
}

/// The junk triangles as the only lights over a floor: the scene loads (or is refused as
/// having no light) and renders finite in every mode.
#[test]
fn degenerate_triangles_as_the_only_lights() {
    let toml = "[camera]\neye = [0.0, 0.0, 1.0]\nlook_at = [0.2, -0.1, -0.6]\nfov = 60.0\n\
                width = 16\nheight = 16\n\n[materials.lamp]\ntype = \"diffuse\"\n\
                reflectance = [0.5, 0.5, 0.5]\nemission = [1e6, 1e6, 1e6]\n\
                emit_both_sides = true\n\n[materials.floor]\ntype = \"diffuse\"\n\n\
                [[shape]]\nobj = \"junk.obj\"\nmaterial = \"lamp\"\n\n[[shape]]\n\
                obj = \"floor.obj\"\nmaterial = \"floor\"\n";
    let floor = "v -2 -1 -2\nv -2 -1 2\nv 2 -1 2\nv 2 -1 -2\nf 1 2 3 4\n";
    let sc = scene(toml, &[("junk.obj", JUNK_OBJ), ("floor.obj", floor)]);
    for (k, mode) in MODES.into_iter().enumerate() {
        let s = stress_settings(mode, 16, 5, 600 + k as u64);
        let out = run(&sc, &s, &format!("junk lights {mode:?}"));
        assert!(out.pixels.iter().any(|p| p.luminance() > 0.0));
    }
}

/// `extra` TOML placing a flat-faceted sphere of radius 0.4 at the point the furnace
/// camera looks at, with material `m`.
fn sphere_in_furnace(material: &str) -> String {
    format!(
        "{material}\n[[shape]]\nobj = \"sphere.obj\"\nmaterial = \"m\"\n\
         transform = {{ scale = 0.4, translate = [0.3, -0.2, -0.6] }}\n"
    )
}

/// The furnace (16 x 16, narrow view) with the camera's whole view on a sphere of `material`.
fn furnace_with_sphere(material: &str) -> Scene {
    let toml = furnace_toml(1.0, 0.5, 0.5, 16, &sphere_in_furnace(material)).replace(
        "look_at = [3e-1, -2e-1, -1e0]\nfov = 70.0",
        "look_at = [3e-1, -2e-1, -6e-1]\nfov = 30.0",
    );
    assert!(toml.contains("fov = 30.0"));
    scene(
        &toml,
        &[("furnace.obj", FURNACE_OBJ), ("sphere.obj", SPHERE_OBJ)],
    )
}

/// Smooth glass of IOR 1.0001 and 3.0 in the furnace: lossless, so what the camera sees
/// through it is the furnace's 1 (depth 1000).
#[test]
fn glass_with_extreme_ior() {
    for (k, ior) in [1.0001, 3.0].into_iter().enumerate() {
        let sc = furnace_with_sphere(&format!(
            "[materials.m]\ntype = \"dielectric\"\nior = {ior}\n"
        ));
        let modes = [(Mode::Pt, 32), (Mode::Bdpt, 8), (Mode::Veach, 64)];
        for (j, (mode, spp)) in modes.into_iter().enumerate() {
            let depth = mode.depth_cap().unwrap_or(1000).min(1000);
            let s = stress_settings(mode, spp, depth, 700 + 10 * k as u64 + j as u64);
            check_furnace(&sc, &s, 1.0, &format!("glass ior {ior}"));
        }
    }
}

/// Expected image of a camera at the centre of a glass cube of index `n` (looking along
/// -z, fov 90, `res` x `res`) in the furnace of radiance 1. Specular reflection at the faces
/// only flips the signs of the direction's components, so a ray leaves the cube only if
/// some |d_i| exceeds cos(critical angle) = sqrt(1 - 1/n^2) (then it meets that face
/// again and again, refracting out 1 - F each time: it escapes in full); otherwise it is
/// trapped by total internal reflection forever and carries nothing. Inside glass the
/// radiance of escaping directions is n^2 (radiance / n^2 is invariant). On the image's
/// tangent plane (x, y in [-1, 1]) only the z component can exceed the bound (|d_x| is at
/// most 1/sqrt(2) < sqrt(5)/3 for n >= 1.5): escaping rays fill the disk
/// x^2 + y^2 < 1 / (n^2 - 1). Pixel value = n^2 times the disk's share of the pixel (64 x 64
/// points per pixel).
fn inside_cube_expected(n: f64, res: usize) -> Vec<f64> {
    let r2 = 1.0 / (n * n - 1.0);
    let q = 64;
    let mut out = vec![0.0; res * res];
    for py in 0..res {
        for px in 0..res {
            let mut inside = 0;
            for k in 0..q * q {
                let x = 2.0 * (px as f64 + ((k % q) as f64 + 0.5) / q as f64) / res as f64 - 1.0;
                let y = 2.0 * (py as f64 + ((k / q) as f64 + 0.5) / q as f64) / res as f64 - 1.0;
                if x * x + y * y < r2 {
                    inside += 1;
                }
            }
            out[py * res + px] = n * n * inside as f64 / (q * q) as f64;
        }
    }
    out
}

/// A camera inside a glass cube (IOR 1.5 and 3.0) in the furnace, its wide view meeting the
/// faces at up to 55 degrees, beyond the critical angle (42 and 19 degrees): total internal
/// reflection traps the rays outside a disk of the image, which has radiance n^2 (see
/// [`inside_cube_expected`]); pt and bdpt per pixel (image and 8 x 8 blocks within 4.5
/// standard errors of the pixel differences), pssmlt on the mean.
#[test]
fn total_internal_reflection_inside_glass() {
    for (k, ior) in [1.5f64, 3.0].into_iter().enumerate() {
        let extra = format!(
            "[materials.glass]\ntype = \"dielectric\"\nior = {ior}\n\n[[shape]]\n\
             obj = \"cube.obj\"\nmaterial = \"glass\"\ntransform = {{ scale = 0.5 }}\n"
        );
        let toml = furnace_toml(1.0, 0.5, 0.5, 16, &extra)
            .replace("eye = [0.0, 0.0, 5e-1]", "eye = [0.0, 0.0, 0.0]")
            .replace(
                "look_at = [3e-1, -2e-1, -1e0]",
                "look_at = [0.0, 0.0, -1.0]",
            )
            .replace("fov = 70.0", "fov = 90.0");
        assert!(toml.contains("fov = 90.0") && toml.contains("look_at = [0.0, 0.0, -1.0]"));
        let sc = scene(
            &toml,
            &[("furnace.obj", FURNACE_OBJ), ("cube.obj", CUBE_OBJ)],
        );
        let expected = inside_cube_expected(ior, 16);
        let exp_mean = expected.iter().sum::<f64>() / expected.len() as f64;
        // The disk of escaping rays holds few pixels at n = 3: more samples there.
        // Trapped rays run to the depth limit: 200 bounces (the escaping ones meet their
        // exit face ~90 times by then, keeping at most F^90 of their light inside), and
        // pssmlt at n = 1.5 only.
        let more = if ior > 2.0 { 8 } else { 1 };
        let modes: &[(Mode, u32)] = if ior > 2.0 {
            &[(Mode::Pt, 16), (Mode::Bdpt, 4)]
        } else {
            &[(Mode::Pt, 16), (Mode::Bdpt, 4), (Mode::Pssmlt, 64)]
        };
        for (j, &(mode, spp)) in modes.iter().enumerate() {
            let spp = spp * more;
            let what = format!("inside glass ior {ior} {mode:?}");
            let s = stress_settings(mode, spp, 200, 800 + 10 * k as u64 + j as u64);
            let out = run(&sc, &s, &what);
            assert_eq!(out.counters.nonfinite, 0, "{what}");
            if mode == Mode::Pssmlt {
                let (m, se) = mean_and_se(&out, &all_pixels(&out));
                assert_close(m, se, exp_mean, 0.05, &what);
            } else {
                assert_same_image(&luminance(&out.pixels), &expected, 16, 16, &what, 0.02);
            }
        }
    }
}

/// Rough conductors (F = 1) and rough dielectrics at alpha 1e-3 (rendered as the smooth,
/// lossless interface: 1 exactly), just above it (1.001e-3: a microfacet lobe a thousandth
/// wide) and 1, as a sphere filling the furnace camera's view: never brighter than the
/// furnace (energy conservation), and bdpt agrees with pt.
#[test]
fn microfacet_roughness_extremes() {
    let mut k = 0u64;
    for ty in ["roughconductor", "roughdielectric"] {
        for alpha in [1e-3, 1.001e-3, 1.0] {
            k += 1;
            let what = format!("{ty} alpha {alpha}");
            let sc = furnace_with_sphere(&format!(
                "[materials.m]\ntype = \"{ty}\"\ndistribution = \"ggx\"\nalpha = {alpha}\n"
            ));
            let pt = run(&sc, &stress_settings(Mode::Pt, 32, 1000, 900 + k), &what);
            let bd = run(&sc, &stress_settings(Mode::Bdpt, 8, 1000, 950 + k), &what);
            assert_eq!(pt.counters.nonfinite + bd.counters.nonfinite, 0, "{what}");
            let (mp, sp) = mean_and_se(&pt, &all_pixels(&pt));
            let (mb, sb) = mean_and_se(&bd, &all_pixels(&bd));
            assert!(mp <= 1.0 + 4.5 * sp, "{what}: pt {mp} (se {sp}) above 1");
            let tol = 4.5 * (sp * sp + sb * sb).sqrt();
            assert!(
                (mp - mb).abs() < tol,
                "{what}: pt {mp} (se {sp}) vs bdpt {mb} (se {sb})"
            );
            if alpha == 1e-3 {
                assert_close(mp, sp, 1.0, 0.02, &format!("{what} pt"));
            }
        }
    }
}

/// A camera at height 0.5 looking straight down (fov 20, 32 x 32) at a diffuse floor of
/// albedo 0.5, with a square emitter facing down at height `h` = 1 over the floor's centre
/// and behind the camera: expected radiance per pixel (4 x 4 points per pixel).
fn small_emitter_expected(le: f64, area: f64) -> Vec<f64> {
    let (n, fov, cam_h, h) = (32usize, 20f64.to_radians(), 0.5, 1.0);
    let half = cam_h * (fov / 2.0).tan();
    let mut out = vec![0.0; n * n];
    for py in 0..n {
        for px in 0..n {
            let mut s = 0.0;
            for k in 0..16 {
                let u = (px as f64 + (k % 4) as f64 * 0.25 + 0.125) / n as f64;
                let v = (py as f64 + (k / 4) as f64 * 0.25 + 0.125) / n as f64;
                let (x, z) = ((2.0 * u - 1.0) * half, (2.0 * v - 1.0) * half);
                let r2 = x * x + z * z + h * h;
                s += 0.5 / std::f64::consts::PI * le * area * h * h / (r2 * r2);
            }
            out[py * n + px] = s / 16.0;
        }
    }
    out
}

fn emitter_scene(lamp_obj: &str, floor_obj: &str, le: f64) -> Scene {
    let toml = format!(
        "[camera]\neye = [0.0, 0.5, 0.0]\nlook_at = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, 1.0]\n\
         fov = 20.0\nwidth = 32\nheight = 32\n\n[materials.floor]\ntype = \"diffuse\"\n\
         reflectance = [0.5, 0.5, 0.5]\n\n[materials.lamp]\ntype = \"diffuse\"\n\
         reflectance = [0.0, 0.0, 0.0]\nemission = [{le:e}, {le:e}, {le:e}]\n\n\
         [[shape]]\nobj = \"floor.obj\"\nmaterial = \"floor\"\n\n[[shape]]\n\
         obj = \"lamp.obj\"\nmaterial = \"lamp\"\n"
    );
    scene(&toml, &[("floor.obj", floor_obj), ("lamp.obj", lamp_obj)])
}

/// A lamp of area 1e-6 and radiance 1e8 (a square 1e-3 on a side at height 1, facing the
/// floor) against the analytic radiance per pixel (pt, bdpt: image and 8 x 8 blocks within
/// 4.5 standard errors of the pixel differences; MLT: the image mean).
#[test]
fn tiny_emitter_with_huge_radiance() {
    let lamp = "v -0.0005 1 -0.0005\nv 0.0005 1 -0.0005\nv 0.0005 1 0.0005\nv -0.0005 1 0.0005\n\
                f 1 2 3 4\n";
    let floor = "v -3 0 -3\nv -3 0 3\nv 3 0 3\nv 3 0 -3\nf 1 2 3 4\n";
    let sc = emitter_scene(lamp, floor, 1e8);
    let expected = small_emitter_expected(1e8, 1e-6);
    check_emitter_scene(&sc, &expected, "tiny lamp", 1000);
}

/// A lamp of radiance 1e-8 over 4e8 square units (+-1e4 at height 1, facing the floor): the
/// floor under it has radiance a Le (to 1e-4: the lamp covers all but ~h/R of the sky).
#[test]
fn huge_emitter_with_tiny_radiance() {
    let lamp = "v -1e4 1 -1e4\nv 1e4 1 -1e4\nv 1e4 1 1e4\nv -1e4 1 1e4\nf 1 2 3 4\n";
    let floor = "v -1e4 0 -1e4\nv -1e4 0 1e4\nv 1e4 0 1e4\nv 1e4 0 -1e4\nf 1 2 3 4\n";
    let sc = emitter_scene(lamp, floor, 1e-8);
    let expected = vec![0.5e-8; 32 * 32];
    check_emitter_scene(&sc, &expected, "huge lamp", 1100);
}

fn check_emitter_scene(sc: &Scene, expected: &[f64], what: &str, seed: u64) {
    let exp_mean = expected.iter().sum::<f64>() / expected.len() as f64;
    for (k, mode) in MODES.into_iter().enumerate() {
        let what = format!("{what} {mode:?}");
        let spp = match mode {
            Mode::Pt | Mode::Bdpt => 4,
            _ => 16,
        };
        let out = run(sc, &stress_settings(mode, spp, 3, seed + k as u64), &what);
        assert_eq!(out.counters.nonfinite, 0, "{what}");
        match mode {
            Mode::Pt | Mode::Bdpt => {
                assert_same_image(&luminance(&out.pixels), expected, 32, 32, &what, 0.02)
            }
            _ => {
                let (m, se) = mean_and_se(&out, &all_pixels(&out));
                assert_close(m, se, exp_mean, 0.05, &what);
            }
        }
    }
}

/// One-pixel images (the furnace at depth 3, 1 - 1/16): pt and bdpt over 16 seeds (the
/// runs' values as independent estimates), the MLT modes with their chain groups.
#[test]
fn one_pixel_images() {
    let sc = furnace(1.0, 0.5, 0.5, 1);
    let expected = furnace_radiance(0.5, 0.5, 3);
    for mode in [Mode::Pt, Mode::Bdpt] {
        let v: Vec<f64> = (0..16)
            .map(|seed| {
                let out = run(&sc, &stress_settings(mode, 64, 3, 1200 + seed), "1x1");
                assert_eq!(out.counters.nonfinite, 0);
                out.pixels[0].luminance() as f64
            })
            .collect();
        let (m, se) = mean_se(&v);
        assert_close(m, se, expected, 0.02, &format!("1x1 {mode:?}"));
    }
    for mode in [Mode::Pssmlt, Mode::Mmlt] {
        let s = stress_settings(mode, 65536, 3, 1250);
        check_furnace(&sc, &s, expected, "1x1");
    }
}

/// A 4096 x 4096 film at one sample per pixel in the furnace at depth 0 (pt: exactly 0.5
/// everywhere) finishes in seconds.
#[test]
fn a_4096_square_film() {
    let sc = furnace(1.0, 0.5, 0.5, 4096);
    let t0 = Instant::now();
    let out = run(&sc, &stress_settings(Mode::Pt, 1, 0, 1300), "4096x4096 pt");
    let secs = t0.elapsed().as_secs_f64();
    assert_eq!(out.pixels.len(), 4096 * 4096);
    assert!(
        out.pixels
            .iter()
            .all(|p| (p.luminance() - 0.5).abs() < 1e-5),
        "depth 0 in the furnace is exactly Le"
    );
    assert!(secs < 60.0, "4096 x 4096 at 1 spp took {secs} s");
}

/// A scene where a bootstrap sample carries light only by hitting a small lamp through a
/// mirror: the mirror floor is a delta, so no connection reaches the lamp and only camera
/// rays that happen to reflect into it (s = 0) carry light.
fn mirror_lamp_scene() -> Scene {
    let toml = "[camera]\neye = [0.0, 1.0, 2.0]\nlook_at = [0.0, 0.0, 0.0]\nfov = 40.0\n\
                width = 16\nheight = 16\n\n[materials.mirror]\ntype = \"mirror\"\n\n\
                [materials.lamp]\ntype = \"diffuse\"\nreflectance = [0.0, 0.0, 0.0]\n\
                emission = [1e8, 1e8, 1e8]\n\n[[shape]]\nobj = \"floor.obj\"\n\
                material = \"mirror\"\n\n[[shape]]\nobj = \"lamp.obj\"\nmaterial = \"lamp\"\n";
    let floor = "v -3 0 -3\nv -3 0 3\nv 3 0 3\nv 3 0 -3\nf 1 2 3 4\n";
    let lamp = "v -0.03 1 -2.03\nv 0.03 1 -2.03\nv 0.03 1 -1.97\nv -0.03 1 -1.97\nf 1 2 3 4\n";
    scene(toml, &[("floor.obj", floor), ("lamp.obj", lamp)])
}

/// pssmlt whose bootstrap holds exactly one light-carrying sample (the size chosen from
/// the bootstrap's own samples, which do not depend on its size): b is that sample's f over
/// the bootstrap size (before the large steps refine it), every chain starts from it, and
/// the render is finite and not black.
/// mmlt on the same scene copes with depths that carry no light (depth 0 sees the lamp edge
/// on), and with a bootstrap of one sample per depth in the furnace.
#[test]
fn mlt_bootstrap_with_a_single_light_carrying_sample() {
    let sc = mirror_lamp_scene();
    let (depth, seed) = (1u32, 1400u64);
    let window = RasterWindow::new(&sc, Filter::new(FilterKind::Box).radius);
    let mut c = Counters::default();
    let probe = Bootstrap::run(
        &sc,
        Target::Pssmlt { max_depth: depth },
        0,
        100_000,
        seed,
        &window,
        depth,
        &mut c,
    );
    let hits: Vec<usize> = (0..probe.f.len()).filter(|&i| probe.f[i] > 0.0).collect();
    assert!(
        hits.len() >= 2,
        "the probe found {} light paths",
        hits.len()
    );
    println!("light-carrying bootstrap samples: {} of 100000", hits.len());
    let n = hits[1];
    let mut s = stress_settings(Mode::Pssmlt, 64, depth, seed);
    s.metropolis.bootstrap = n;
    let out = run(&sc, &s, "single light path pssmlt");
    let m = out.mlt.as_ref().unwrap();
    let b1 = probe.f[hits[0]] as f64 / n as f64;
    assert!(
        (m.b_bootstrap - b1).abs() <= 1e-6 * b1,
        "bootstrap b {} vs {b1}",
        m.b_bootstrap
    );
    // The large steps refine it: many more samples, still finite and positive.
    assert!(
        m.b_samples > n as u64 && m.b > 0.0 && m.b.is_finite(),
        "{m:?}"
    );
    assert!(
        out.pixels.iter().any(|p| p.luminance() > 0.0),
        "black image"
    );
    assert_eq!(out.counters.nonfinite, 0);

    let mut s = stress_settings(Mode::Mmlt, 64, depth, seed);
    s.metropolis.bootstrap = 20_000;
    let out = run(&sc, &s, "mirror lamp mmlt");
    let m = out.mlt.as_ref().unwrap();
    assert!(
        m.depths_without_light.contains(&0),
        "{:?}",
        m.depths_without_light
    );

    let sc = furnace(1.0, 0.5, 0.5, 8);
    // One sample per depth (single-strategy bootstrap) or one BDPT sample shared by all
    // depths, and no second try where it carried no light (re-sampling only then would bias
    // b_k up): such a depth is reported and gets no chain.
    for (kind, samples) in [(MmltBootstrap::Single, 3), (MmltBootstrap::Bdpt, 1)] {
        let mut s = stress_settings(Mode::Mmlt, 16, 2, seed);
        s.metropolis.bootstrap = 1;
        s.pssmlt.mmlt_bootstrap = kind;
        let out = run(&sc, &s, "one-sample bootstrap mmlt");
        let m = out.mlt.as_ref().unwrap();
        assert_eq!(m.bootstrap_samples, samples, "{kind:?}: {m:?}");
        for t in &m.targets {
            let dark = t.b_bootstrap == 0.0;
            assert_eq!(dark, t.chains == 0, "{kind:?}: {m:?}");
            assert_eq!(
                dark,
                m.depths_without_light.contains(&t.depth),
                "{kind:?}: {m:?}"
            );
        }
    }
    assert!(out.pixels.iter().all(|p| p.is_valid()));
}

/// Every mode reports its discarded non-finite samples in the stats file
/// (`nonfinite_discarded` and `counters.nonfinite`): zero in the plain furnace, and more
/// than zero with emission 3e38, near f32::MAX, where a sample's sum of strategies
/// overflows.
///
/// Only the plain film is checked finite for every mode: with finite estimates near
/// f32::MAX the film's f32 sums of several samples (bdpt's splats, MLT's) can themselves
/// overflow. pt, whose every sample overflows here and is discarded, keeps a finite film.
#[test]
fn nonfinite_samples_are_reported_for_every_mode() {
    let plain = furnace(1.0, 0.5, 0.5, 8);
    let hot = furnace(1.0, 0.5, 3e38, 8);
    for (k, mode) in MODES.into_iter().enumerate() {
        for (sc, overflow) in [(&plain, false), (&hot, true)] {
            let what = format!("{mode:?} overflow {overflow}");
            let s = stress_settings(mode, 4, 2, 1500 + k as u64);
            let out = match mlt::render::render(sc, &s, &|_, _| {}) {
                Ok(o) => o,
                Err(e) => panic!("{what}: {e}"),
            };
            if !overflow || mode == Mode::Pt {
                assert!(out.pixels.iter().all(|p| p.is_valid()), "{what}: film");
            }
            let stats = RenderStats::new("stress", &s, &out, 2, 0.0, 0.0, 0.0);
            let json: serde_json::Value =
                serde_json::from_str(&serde_json::to_string(&stats).unwrap()).unwrap();
            assert_eq!(json["mode"], mode.name());
            assert_eq!(
                json["nonfinite_discarded"], out.counters.nonfinite,
                "{what}"
            );
            assert_eq!(
                json["counters"]["nonfinite"], out.counters.nonfinite,
                "{what}"
            );
            assert_eq!(out.counters.nonfinite > 0, overflow, "{what}");
            println!("{what}: {} non-finite discarded", out.counters.nonfinite);
        }
    }
}

/// Fuzzing the parsers: mutations of real scene files never panic.
mod fuzz {
    use super::*;
    use proptest::prelude::*;
    use proptest::test_runner::{Config, RngAlgorithm, RngSeed};

    const CORNELL_TOML: &str = include_str!("../scenes/cornell-box.toml");
    const CORNELL_OBJ: &str = include_str!("../scenes/cornell-box.obj");
    const CORNELL_MTL: &str = include_str!("../scenes/cornell-box.mtl");
    const GLOSSY_TOML: &str = include_str!("../scenes/glossy.toml");
    const MITSUBA_XML: &str = include_str!("data/stress-mitsuba.xml");

    /// Tokens that mean something to one of the parsers, spliced in at random places.
    const TOKENS: &[&str] = &[
        "\n",
        " ",
        "=",
        "[",
        "]",
        "[[",
        "]]",
        "{",
        "}",
        ",",
        "\"",
        "#",
        "/",
        "//",
        "<",
        ">",
        "/>",
        "</",
        "0",
        "-1",
        "1e38",
        "-1e38",
        "1e-45",
        "nan",
        "inf",
        "-inf",
        "4294967296",
        "16384",
        "16385",
        "0.0",
        "true",
        "v ",
        "vt ",
        "vn ",
        "f ",
        "f 1 2 3\n",
        "f -1 -2 -3\n",
        "f 1/1/1 2//2 3/3\n",
        "o ",
        "g ",
        "s 1\n",
        "mtllib ",
        "usemtl ",
        "newmtl ",
        "Kd ",
        "Ke ",
        "Ks ",
        "Ni ",
        "illum ",
        "map_Kd ",
        "[camera]",
        "[render]",
        "[materials.x]",
        "[[shape]]",
        "[[light]]",
        "type",
        "obj",
        "material",
        "transform",
        "matrix",
        "scale",
        "rotate",
        "translate",
        "emission",
        "reflectance",
        "texture",
        "checkerboard",
        "uv_scale",
        "alpha",
        "alpha_u",
        "ior",
        "metal",
        "eta",
        "k",
        "fov",
        "width",
        "max_depth",
        "<shape type=\"sphere\">",
        "<bsdf type=\"roughconductor\">",
        "<float name=\"radius\" value=\"",
        "<rgb name=\"radiance\" value=\"",
        "<ref id=\"",
        "<default name=\"",
        "$",
        "<transform name=\"to_world\">",
        "<lookat origin=\"",
        "<matrix value=\"",
        "<emitter type=\"area\">",
        "</shape>",
        "</bsdf>",
        "\u{0}",
        "\u{feff}",
        "é",
    ];

    #[derive(Clone, Debug)]
    enum Mutation {
        Flip(usize, u8),
        Truncate(usize),
        Delete(usize, usize),
        /// Copy a piece of the file elsewhere (a duplicated or misplaced line).
        Splice(usize, usize, usize),
        Insert(usize, usize),
    }

    fn mutation() -> impl Strategy<Value = Mutation> {
        let at = any::<usize>();
        prop_oneof![
            (at, 1..=255u8).prop_map(|(i, b)| Mutation::Flip(i, b)),
            at.prop_map(Mutation::Truncate),
            (at, 1..64usize).prop_map(|(i, n)| Mutation::Delete(i, n)),
            (at, 1..200usize, any::<usize>()).prop_map(|(i, n, j)| Mutation::Splice(i, n, j)),
            (at, 0..TOKENS.len()).prop_map(|(i, t)| Mutation::Insert(i, t)),
        ]
    }

    /// Apply `ms` in order (positions taken modulo the current length).
    fn mutate(text: &str, ms: &[Mutation]) -> Vec<u8> {
        let mut b = text.as_bytes().to_vec();
        for m in ms {
            let len = b.len().max(1);
            match *m {
                Mutation::Flip(i, x) => {
                    if !b.is_empty() {
                        b[i % len] ^= x;
                    }
                }
                Mutation::Truncate(i) => b.truncate(i % len),
                Mutation::Delete(i, n) => {
                    let i = (i % len).min(b.len());
                    let e = (i + n).min(b.len());
                    b.drain(i..e);
                }
                Mutation::Splice(i, n, j) => {
                    let i = (i % len).min(b.len());
                    let piece = b[i..(i + n).min(b.len())].to_vec();
                    let j = (j % len).min(b.len());
                    b.splice(j..j, piece);
                }
                Mutation::Insert(i, t) => {
                    let i = (i % len).min(b.len());
                    b.splice(i..i, TOKENS[t].bytes());
                }
            }
        }
        b
    }

    fn mutations() -> impl Strategy<Value = Vec<Mutation>> {
        prop::collection::vec(mutation(), 1..8)
    }

    /// Bounded and reproducible: a fixed seed and algorithm, a few hundred cases, and no
    /// failure file written into the repository.
    fn config(cases: u32) -> Config {
        Config {
            cases,
            rng_algorithm: RngAlgorithm::ChaCha,
            rng_seed: RngSeed::Fixed(0x0571_2e55),
            failure_persistence: None,
            max_shrink_iters: 2048,
            ..Config::default()
        }
    }

    fn lossy(b: &[u8]) -> String {
        String::from_utf8_lossy(b).into_owned()
    }

    /// Parse a (possibly broken) native scene with the Cornell box's files in memory.
    fn parse_native(toml: &str, obj: &[u8], mtl: &[u8]) -> bool {
        let (obj, mtl) = (lossy(obj), lossy(mtl));
        try_scene(
            toml,
            &[("cornell-box.obj", &obj), ("cornell-box.mtl", &mtl)],
        )
        .is_ok()
    }

    #[test]
    fn the_unmutated_files_load() {
        assert!(parse_native(
            CORNELL_TOML,
            CORNELL_OBJ.as_bytes(),
            CORNELL_MTL.as_bytes()
        ));
        assert!(parse_mitsuba(MITSUBA_XML.as_bytes()));
        let glossy = mlt::scene::toml::load_scene(&scenes_dir().join("glossy.toml"));
        assert!(glossy.is_ok());
    }

    /// The files the fuzzed XML may name, in memory.
    const XML_FILES: &[(&str, &[u8])] = &[
        ("cube.obj", CUBE_OBJ.as_bytes()),
        ("furnace.obj", FURNACE_OBJ.as_bytes()),
    ];

    fn parse_mitsuba(xml: &[u8]) -> bool {
        let files = XML_FILES;
        mlt::scene::mitsuba::parse_scene(
            &lossy(xml),
            Path::new("stress.xml"),
            &Source::Embedded(files),
            &[("spp".to_string(), "4".to_string())],
        )
        .is_ok()
    }

    proptest! {
        #![proptest_config(config(300))]

        #[test]
        fn native_toml_never_panics(ms in mutations(), glossy in any::<bool>()) {
            let base = if glossy { GLOSSY_TOML } else { CORNELL_TOML };
            // The glossy scene's OBJs are not in memory: only its TOML is exercised.
            let text = lossy(&mutate(base, &ms));
            parse_native(&text, CORNELL_OBJ.as_bytes(), CORNELL_MTL.as_bytes());
        }

        #[test]
        fn obj_never_panics(ms in mutations()) {
            let obj = mutate(CORNELL_OBJ, &ms);
            parse_native(CORNELL_TOML, &obj, CORNELL_MTL.as_bytes());
        }

        #[test]
        fn mtl_never_panics(ms in mutations()) {
            let mtl = mutate(CORNELL_MTL, &ms);
            parse_native(CORNELL_TOML, CORNELL_OBJ.as_bytes(), &mtl);
        }

        #[test]
        fn mitsuba_xml_never_panics(ms in mutations()) {
            parse_mitsuba(&mutate(MITSUBA_XML, &ms));
        }
    }
}

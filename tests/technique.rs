//! The map between the path-space chain's states and mmlt's primary samples
//! (`mlt::veach::technique`, issue 17), on paths mmlt makes from random numbers, in scenes
//! that between them have every kind of vertex: diffuse, rough conductor and dielectric,
//! smooth glass (delta vertices), area, point and environment lights, pinhole and thin lens.
//!
//! - x -> u -> x: the primary sample the inverse gives makes the same path (same strategy,
//!   vertices, value), for every strategy of every depth tried;
//! - the value mmlt assigns a state, n_k w_s C*_s, is the path-space quantity the Veach
//!   mutations use: the power-heuristic weight from the path's own densities times
//!   C*_s = f(x) / p_s(x) from its vertex factors (for paths without delta vertices, whose
//!   f and p are distributions). The fused chain's Kelemen steps and Veach mutations then
//!   target the same f.

mod common;

use common::{POINT_LIGHT_PLANE, load, scene_from_text};
use mlt::bdpt::BdptScratch;
use mlt::metropolis::RasterWindow;
use mlt::path::Counters;
use mlt::path::contribution::{contribution_over_pdf, path_pdfs};
use mlt::path::mis::PathPdfs;
use mlt::pssmlt::eval::Contributions;
use mlt::sampler::{Explicit, Stream};
use mlt::scene::Scene;
use mlt::veach::local::ChainRng;
use mlt::veach::state::VeachPath;
use mlt::veach::technique::{generate, invert, strategy_weights};
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// A cube in a constant environment, seen through a thin lens focused on it, on a glossy
/// floor: environment vertices (escaped camera rays, light subpaths from the environment's
/// disk), lens sampling, microfacet reflection.
const CUBE_LENS: &str = r#"
[camera]
eye = [0.0, 2.0, 6.0]
look_at = [0.0, 0.0, 0.0]
fov = 35
width = 32
height = 24
lens_radius = 0.2
focus_distance = 6.3

[materials.grey]
type = "diffuse"
reflectance = [0.6, 0.6, 0.6]

[materials.metal]
type = "roughconductor"
metal = "Cu"
alpha = 0.2

[[shape]]
obj = "../tests/data/cube.obj"
material = "grey"
transform = { rotate = [0, 1, 0, 30] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "metal"
transform = { scale = 4.0, rotate = [1, 0, 0, -90], translate = [0.0, -1.0, 0.0] }

[[light]]
type = "environment"
radiance = [1.0, 0.8, 0.5]
"#;

struct Tally {
    /// Paths made from random numbers, and of those round-tripped within tolerance.
    made: usize,
    round_trips: usize,
    /// Paths whose mmlt value was compared with the path-space one.
    compared: usize,
    /// Preimages that made no path, or another strategy's (failed round trips).
    lost_round_trips: usize,
    /// Strategies of positive weight that remade their path, and the largest total weight
    /// of those that did not, on one path.
    weighted: usize,
    lost_max: f32,
    /// Sums over the paths made of f(x) and of f(x) times the weight lost on x: their ratio
    /// is the share of the image the fused step's loss touches (its bias is below it).
    f_sum: f64,
    f_lost: f64,
    /// (depth, s) pairs seen.
    strategies: std::collections::BTreeSet<(u32, usize)>,
}

/// Random primary samples at each depth of `depths`, `per_depth` each: every path mmlt
/// makes is mapped back and forward again, and compared (see the module comment).
/// With `strict`, the strategies of positive weight that do not remake their path must
/// carry under 1e-6 of the paths' f (weight lost times f, over f: the most the fused step
/// can be biased by); otherwise it is only reported.
fn check(
    scene: &Scene,
    name: &str,
    depths: std::ops::RangeInclusive<u32>,
    per_depth: usize,
    strict: bool,
) -> Tally {
    let margin = mlt::filter::Filter::new(scene.defaults.filter).radius;
    let window = RasterWindow::new(scene, margin);
    let max_depth = *depths.end();
    let mut scratch = BdptScratch::new(max_depth);
    let mut c = Counters::default();
    let (mut out, mut out2) = (Contributions::default(), Contributions::default());
    let mut pdfs = PathPdfs::with_capacity(max_depth as usize + 2);
    let (mut u, mut u2) = (Explicit::new(), Explicit::new());
    let mut x = VeachPath::default();
    let mut path2 = Vec::new();
    let mut weights = Vec::new();
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x7EC4);
    let mut chain_rng = ChainRng(Xoshiro256PlusPlus::seed_from_u64(0x1A7));
    let mut tally = Tally {
        made: 0,
        round_trips: 0,
        compared: 0,
        weighted: 0,
        lost_max: 0.0,
        f_sum: 0.0,
        f_lost: 0.0,
        lost_round_trips: 0,
        strategies: Default::default(),
    };
    let mut worst = 0.0f64;
    for depth in depths {
        for _ in 0..per_depth {
            u.clear();
            for stream in [Stream::Camera, Stream::Light, Stream::Connection] {
                for _ in 0..3 * (max_depth as usize + 4) {
                    u.push(stream, (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32);
                }
            }
            let Some(s) = generate(
                scene,
                &window,
                depth,
                &mut u,
                &mut scratch,
                &mut c,
                &mut out,
                &mut x.x,
            ) else {
                continue;
            };
            tally.made += 1;
            let n = x.x.len();
            assert_eq!(n, depth as usize + 2);
            assert!(
                x.update(scene, margin, &mut pdfs),
                "{name}: mmlt's path is a valid state"
            );
            assert!(
                invert(scene, &window, &x, s, &mut u2, &mut chain_rng),
                "{name}: depth {depth}, s {s}: no preimage"
            );
            let s2 = generate(
                scene,
                &window,
                depth,
                &mut u2,
                &mut scratch,
                &mut c,
                &mut out2,
                &mut path2,
            );
            assert_eq!(u2.overrun, 0, "{name}: the inverse fills every number read");
            // A preimage that makes no path, or another strategy's, is a failed round trip
            // (for example a ray from the environment's disk grazing an edge on its way back
            // to x_1); they count against the 1 in 50 below.
            if s2 != Some(s) {
                tally.lost_round_trips += 1;
                continue;
            }
            let scale = |p: glam::Vec3| 1.0 + p.length();
            let moved =
                x.x.iter()
                    .zip(&path2)
                    .map(|(a, b)| (a.p - b.p).length() / scale(a.p))
                    .fold(0.0f32, f32::max);
            let dv = (out2.f as f64 / out.f as f64 - 1.0).abs();
            // f32 walks: the same path to 1e-3 of the scene's size and value, except where
            // a grazing or near-critical vertex amplifies rounding (allowed for 1 path in 50).
            if moved < 1e-3 && dv < 1e-3 {
                tally.round_trips += 1;
            }
            tally.strategies.insert((depth, s));
            // The fused step draws the strategy by these weights: each one it can draw must
            // be one mmlt makes this path with (a weight on a strategy that connects at a
            // specular vertex, which no walk can, would bias the step), and they sum to one.
            strategy_weights(scene, &x, &mut pdfs, &mut weights);
            let total: f32 = weights.iter().sum();
            assert!((total - 1.0).abs() < 1e-4, "{name}: weights {weights:?}");
            // A strategy of negligible weight (2e-17: the camera walk hitting a light it
            // reaches by rounding alone) may fail to remake the path; what fails must weigh
            // under 1e-4 in all.
            let mut lost = 0.0f32;
            for (k, &wk) in weights.iter().enumerate() {
                if wk > 0.0 {
                    let remade = invert(scene, &window, &x, k, &mut u2, &mut chain_rng)
                        && generate(
                            scene,
                            &window,
                            depth,
                            &mut u2,
                            &mut scratch,
                            &mut c,
                            &mut out2,
                            &mut path2,
                        ) == Some(k);
                    if remade {
                        tally.weighted += 1;
                    } else {
                        lost += wk;
                    }
                }
            }
            tally.lost_max = tally.lost_max.max(lost);
            tally.f_sum += out.f as f64;
            tally.f_lost += out.f as f64 * lost as f64;
            if x.delta.iter().any(|&d| d) {
                continue;
            }
            pdfs.rr = None;
            path_pdfs(scene, &x.x, &mut pdfs);
            let t = n - s;
            let window_ratio = if t >= 2 { window.area_ratio } else { 1.0 };
            let cstar = contribution_over_pdf(scene, &x.x, &pdfs, s, margin) * window_ratio;
            let want = cstar.luminance() as f64 * pdfs.weight(s) as f64 * n as f64;
            let rel = (out.f as f64 / want - 1.0).abs();
            worst = worst.max(rel);
            assert!(
                rel < 1e-2,
                "{name}: depth {depth}, s {s}: mmlt's value {} against n_k w_s f / p_s = {want}",
                out.f
            );
            tally.compared += 1;
        }
    }
    // The fused step over-weights a path by 1 / (1 - lost weight), so the share of f(x)
    // carried by lost weight bounds its bias.
    let f_lost = tally.f_lost / tally.f_sum.max(1e-300);
    assert!(
        !strict || f_lost < 1e-6,
        "{name}: strategies that do not make their path carry {f_lost:.1e} of f (largest weight lost on one path {})",
        tally.lost_max
    );
    assert!(
        tally.round_trips * 50 >= tally.made * 49,
        "{name}: {} of {} paths round-tripped",
        tally.round_trips,
        tally.made
    );
    eprintln!(
        "{name}: {} paths, {} round trips ({} made no path or another strategy's), {} compared (worst {worst:.1e}), {} weighted strategies remade (largest weight lost on a path {:.1e}, the lost weights' share of f {f_lost:.1e}), strategies {:?}",
        tally.made,
        tally.round_trips,
        tally.lost_round_trips,
        tally.compared,
        tally.weighted,
        tally.lost_max,
        tally.strategies
    );
    tally
}

/// Every strategy of the depths tried appears (the test covers s = 0, s = 1 and t = 1,
/// which read their own numbers) where the scene allows it.
fn assert_all_strategies(t: &Tally, name: &str, depth: u32, skip: &[usize]) {
    for s in 0..depth as usize + 2 {
        if !skip.contains(&s) {
            assert!(
                t.strategies.contains(&(depth, s)),
                "{name}: no path of depth {depth} with s = {s} was made: {:?}",
                t.strategies
            );
        }
    }
}

#[test]
fn diffuse_and_area_light_paths_map_both_ways() {
    let scene = load("cornell-box.toml");
    let t = check(&scene, "cornell-box", 0..=4, 4000, true);
    assert!(t.compared >= 300, "{}", t.compared);
    for d in 1..=4 {
        assert_all_strategies(&t, "cornell-box", d, &[]);
    }
}

/// Some glossy paths' light-tracing strategy (t = 1) has a weight from the path's
/// densities (up to 0.14) but mmlt makes no contribution from its preimage: their f is
/// about 1e-38, the BSDF's value far out of its lobe, and the t = 1 product underflows f32.
/// The strict check measures what matters, the share of f those weights carry: 1e-21 here,
/// 1e-20 on the thin-lens cube.
#[test]
fn microfacet_paths_map_both_ways() {
    let scene = load("glossy.toml");
    let t = check(&scene, "glossy", 1..=4, 2000, true);
    assert!(t.compared >= 300, "{}", t.compared);
    assert_all_strategies(&t, "glossy", 2, &[]);
}

/// Smooth glass: delta vertices, which only the strategies that do not connect at them
/// make (their u is free, their lobe an interval).
#[test]
fn specular_paths_map_both_ways() {
    let scene = load("caustic.toml");
    let t = check(&scene, "caustic", 1..=5, 2000, true);
    assert!(t.made >= 300, "{}", t.made);
}

/// A point light: never hit (no s = 0), its position reads numbers it ignores.
#[test]
fn point_light_paths_map_both_ways() {
    let scene = scene_from_text("plane-point.toml", POINT_LIGHT_PLANE);
    let t = check(&scene, "point light", 1..=1, 2000, true);
    assert!(t.compared >= 200, "{}", t.compared);
    assert_all_strategies(&t, "point light", 1, &[0]);
}

/// The environment and a thin lens: escaped camera rays (s = 0), light subpaths from the
/// environment's disk (s >= 2), lens points in the camera and connection streams (t = 1).
#[test]
fn environment_and_thin_lens_paths_map_both_ways() {
    let scene = scene_from_text("cube-lens.toml", CUBE_LENS);
    let t = check(&scene, "cube-lens", 0..=3, 4000, true);
    assert!(t.compared >= 300, "{}", t.compared);
    assert_all_strategies(&t, "cube-lens", 1, &[]);
    assert_all_strategies(&t, "cube-lens", 2, &[]);
}

/// A mirror cube on a diffuse floor in a constant environment: E D S L paths (the sky seen
/// off the mirror on the floor), whose strategies that would connect at the mirror must get
/// no weight. Counted in area measure against the environment's solid angle, their weights
/// would not be negligible here (about (p_env / 4 pi)^2), unlike with area lights at the
/// canonical scale.
const MIRROR_SKY: &str = r#"
[camera]
eye = [0.0, 2.0, 6.0]
look_at = [0.0, 0.0, 0.0]
fov = 35
width = 32
height = 24

[materials.grey]
type = "diffuse"
reflectance = [0.6, 0.6, 0.6]

[materials.chrome]
type = "mirror"
reflectance = [0.9, 0.9, 0.9]

[[shape]]
obj = "../tests/data/cube.obj"
material = "chrome"
transform = { rotate = [0, 1, 0, 30] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "grey"
transform = { scale = 4.0, rotate = [1, 0, 0, -90], translate = [0.0, -1.0, 0.0] }

[[light]]
type = "environment"
radiance = [1.0, 0.8, 0.5]
"#;

#[test]
fn mirror_and_environment_paths_map_both_ways() {
    let scene = scene_from_text("mirror-sky.toml", MIRROR_SKY);
    let t = check(&scene, "mirror-sky", 1..=3, 4000, true);
    assert!(t.made >= 1000, "{}", t.made);
}

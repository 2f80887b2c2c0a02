//! BDPT: MIS weights, the path-space core's consistency (walk densities = densities recomputed
//! from the vertices; C*_{s,t} = f(x) / p_{s,t}(x)), strategies agreeing with each other,
//! and BDPT agreeing with the path tracer.

mod common;

use common::*;
use glam::Vec2;
use mlt::filter::FilterKind;
use mlt::path::Counters;
use mlt::path::contribution::{contribution_over_pdf, path_contribution, path_pdfs, strategy_pdf};
use mlt::path::mis::RR_START;
use mlt::path::walk::{camera_subpath, light_subpath};
use mlt::path::{PathPdfs, Vertex, VertexKind, connect, fill_pdfs};
use mlt::render::{Mode, RenderSettings};
use mlt::sampler::{Independent, Sampler, Stream};

fn rel(a: f32, b: f32) -> f32 {
    (a - b).abs() / a.abs().max(b.abs()).max(1e-30)
}

/// For many random subpath pairs in a scene with glass, a mirror and smooth normals, with and
/// without Russian roulette: every
/// strategy's weights over all strategies of its path sum to one; for paths without delta
/// vertices the densities from the walks equal those recomputed from the vertices, and the
/// unweighted estimate equals f(x) / p_{s,t}(x).
#[test]
fn mis_weights_and_path_space_core_are_consistent() {
    let mut scene = load("glass-mirror.toml");
    scene.set_resolution(32, 32);
    for rr in [None, Some(RR_START)] {
        let (sum, delta, core, _) = check_path_space_core(&scene, 4000, rr);
        assert!(
            sum > 2000 && delta > 50 && core > 1000,
            "rr {rr:?}: {sum} {delta} {core}"
        );
    }
}

/// The same with every emitter kind at once: the glass-and-mirror scene with a point light
/// inside and a constant environment entering through the open front, so that paths start
/// on area lights, point lights and environment directions and camera subpaths end on the
/// environment (the escaped-ray vertex).
#[test]
fn path_space_core_is_consistent_with_point_and_environment_lights() {
    let text = std::fs::read_to_string(scenes_dir().join("glass-mirror.toml")).unwrap()
        + "\n[[light]]\ntype = \"point\"\nposition = [0.3, 0.4, 0.25]\nintensity = [0.05, 0.05, 0.05]\n"
        + "\n[[light]]\ntype = \"environment\"\nradiance = [0.3, 0.3, 0.3]\n";
    let mut scene = scene_from_text("glass-mirror-lights.toml", &text);
    scene.set_resolution(32, 32);
    let (sum, delta, core, by_origin) = check_path_space_core(&scene, 4000, Some(RR_START));
    eprintln!("checked {sum} weight sums, {delta} delta paths, {core} identities {by_origin:?}");
    assert!(
        sum > 2000 && delta > 50 && core > 1000,
        "{sum} {delta} {core}"
    );
    // Identities checked on paths from each kind of emitter: area, point, environment
    // through an escaped camera subpath (s = 0) and through a light subpath starting on it.
    assert!(by_origin.iter().all(|&n| n > 100), "{by_origin:?}");
}

/// Paths whose f32 evaluation is ill-conditioned, where the walk's values (from sampled
/// directions) and those recomputed from vertex positions legitimately differ by more than
/// the comparison's 0.5%: a direction within 1e-3 of a vertex's shading or geometric
/// horizon (rounding of the hit point, ~1e-6 relative, is then 0.1% or more of the cosine),
/// or a refraction through a rough dielectric near grazing on its micronormal (near the
/// critical angle 1 - F has infinite slope; see `near_critical` in `tests/microfacet.rs`).
fn ill_conditioned(x: &[Vertex]) -> bool {
    use mlt::bsdf::Bsdf;
    for i in 1..x.len().saturating_sub(1) {
        let v = &x[i];
        let Some(b) = v.bsdf else { continue };
        let a = (x[i - 1].p - v.p).normalize();
        let c = (x[i + 1].p - v.p).normalize();
        for w in [a, c] {
            if w.dot(v.ns).abs() < 1e-3 || w.dot(v.ng).abs() < 1e-3 {
                return true;
            }
        }
        if let Bsdf::RoughDielectric { eta, .. } = b.bsdf {
            let (lo, li) = (b.shading.to_local(a), b.shading.to_local(c));
            if lo.z * li.z < 0.0 {
                let etap = if lo.z > 0.0 { eta } else { 1.0 / eta };
                let h = (lo + li * etap).normalize();
                if lo.dot(h).abs().min(li.dot(h).abs()) < 0.1 {
                    return true;
                }
            }
        }
    }
    false
}

/// Walk random subpath pairs of `scene` (with Russian roulette when `rr`: then the densities
/// and C* both include survival) and check every strategy (see above); returns how
/// many weight sums, delta paths and path-space identities were checked, the last also by
/// the emitter the path starts on (area, point, environment with s = 0, environment with
/// s >= 2).
fn check_path_space_core(
    scene: &mlt::scene::Scene,
    pairs: u64,
    rr: Option<usize>,
) -> (usize, usize, usize, [usize; 4]) {
    let mut by_origin = [0usize; 4];
    let (mut cam, mut light) = (Vec::new(), Vec::new());
    let mut pdfs = PathPdfs::default();
    let mut fresh = PathPdfs::default();
    pdfs.rr = rr;
    fresh.rr = rr;
    let mut weights = Vec::new();
    let mut c = Counters::default();
    let (mut checked_sum, mut with_delta, mut checked_core) = (0, 0, 0);
    let mut skipped = 0usize;
    for i in 0..pairs {
        let mut smp = Independent::new(17, i, 0);
        smp.start_stream(Stream::Camera);
        let raster = Vec2::new(smp.next_1d() * 32.0, smp.next_1d() * 32.0);
        camera_subpath(scene, raster, &mut smp, 8, rr, &mut cam, &mut c);
        light_subpath(scene, &mut smp, 8, rr, &mut light, &mut c);
        smp.start_stream(Stream::Connection);
        for t in 1..=cam.len() {
            for s in 0..=light.len() {
                if s + t < 2 || (s == 0 && t == 1) || s + t > 10 {
                    continue;
                }
                let Some(conn) = connect(
                    scene, &light, &cam, s, t, &mut smp, 1.0, true, &mut pdfs, &mut c,
                ) else {
                    continue;
                };
                if s == 1 || t == 1 {
                    // Sampled endpoints: the weights still sum to one over strategies.
                    pdfs.weights(&mut weights);
                    let sum: f32 = weights.iter().sum();
                    assert!((sum - 1.0).abs() < 1e-4, "({s},{t}): weights {weights:?}");
                    checked_sum += 1;
                    continue;
                }
                fill_pdfs(scene, &light, &cam, s, t, None, &mut pdfs);
                pdfs.weights(&mut weights);
                let sum: f32 = weights.iter().sum();
                assert!(
                    (sum - 1.0).abs() < 1e-4,
                    "({s},{t}): weights {weights:?} sum {sum}"
                );
                assert!((weights[s] - conn.weight).abs() < 1e-6);
                checked_sum += 1;
                if pdfs.delta[..pdfs.n].iter().any(|&d| d) {
                    with_delta += 1;
                    continue;
                }
                // The full path, light to camera.
                let x: Vec<Vertex> = light[..s]
                    .iter()
                    .chain(cam[..t].iter().rev())
                    .copied()
                    .collect();
                path_pdfs(scene, &x, &mut fresh);
                for k in 0..pdfs.n - 1 {
                    assert!(
                        rel(pdfs.p_light[k], fresh.p_light[k]) < 2e-3,
                        "({s},{t}) p_light[{k}]: {} vs {}",
                        pdfs.p_light[k],
                        fresh.p_light[k]
                    );
                    if k < pdfs.n - 2 || t > 1 {
                        assert!(
                            rel(pdfs.p_eye[k], fresh.p_eye[k]) < 2e-3,
                            "({s},{t}) p_eye[{k}]: {} vs {}",
                            pdfs.p_eye[k],
                            fresh.p_eye[k]
                        );
                    }
                }
                if ill_conditioned(&x) {
                    skipped += 1;
                    continue;
                }
                let expect = contribution_over_pdf(scene, &x, &fresh, s, 1.0);
                let f = path_contribution(scene, &x, 1.0);
                if s + t <= 4 && f.r > 1e6 * f32::MIN_POSITIVE {
                    // Short paths: f and p separately are still representable in f32 (unless
                    // f itself is nearly subnormal, as for a path in a lobe's far tail).
                    let direct = f / strategy_pdf(&fresh, s);
                    assert!(
                        rel(direct.r, expect.r) < 5e-3,
                        "({s},{t}): {direct:?} vs {expect:?}"
                    );
                }
                for (a, b) in [
                    (conn.l.r, expect.r),
                    (conn.l.g, expect.g),
                    (conn.l.b, expect.b),
                ] {
                    assert!(
                        rel(a, b) < 5e-3,
                        "({s},{t}): C* {:?} vs f/p {:?}",
                        conn.l,
                        expect
                    );
                }
                checked_core += 1;
                by_origin[match x[0].kind {
                    VertexKind::PointLight => 1,
                    VertexKind::Environment if s == 0 => 2,
                    VertexKind::Environment => 3,
                    _ => 0,
                }] += 1;
            }
        }
    }
    // Ill-conditioned paths are rare; a test that skipped most of its paths would say little.
    assert!(
        skipped * 20 <= checked_core.max(1),
        "{skipped} ill-conditioned paths skipped against {checked_core} checked"
    );
    (checked_sum, with_delta, checked_core, by_origin)
}

fn bdpt_settings(
    spp: u32,
    max_depth: u32,
    seed: u64,
    strategy: Option<(u32, u32)>,
) -> RenderSettings {
    let mut s = settings(Mode::Bdpt, spp, max_depth, FilterKind::Box, seed);
    s.bdpt.strategy = strategy;
    s
}

/// The same on the glossy scene, whose every non-diffuse BSDF is a microfacet lobe (rough
/// conductors of roughness 0.02-0.3, GGX and Beckmann, one anisotropic; a rough dielectric),
/// several on spheres with smooth shading normals: their densities are not symmetric in
/// (wo, wi), and their vertices are not delta, so the shading-normal BSDF of the path-space
/// f(x) (Veach 5.3.3) is checked against the estimators' shading cosines.
#[test]
fn path_space_core_is_consistent_with_microfacets() {
    let mut scene = load("glossy.toml");
    scene.set_resolution(32, 32);
    for rr in [None, Some(RR_START)] {
        let (sum, _, core, _) = check_path_space_core(&scene, 3000, rr);
        assert!(sum > 2000 && core > 1000, "rr {rr:?}: {sum} {core}");
    }
}

/// On a scene without delta BSDFs, for paths of exactly 3 edges, each strategy alone
/// (unweighted) converges to the same image.
#[test]
fn each_strategy_alone_gives_the_same_image() {
    let mut scene = load("cornell-box.toml");
    scene.set_resolution(32, 32);
    let img = |st, seed| luminance(&render(&scene, &bdpt_settings(256, 2, seed, Some(st))).pixels);
    let base = img((1, 3), 1);
    for (k, st) in [(0, 4), (2, 2), (3, 1)].into_iter().enumerate() {
        let other = img(st, 10 + k as u64);
        // Unweighted single strategies are heavy-tailed: judged by their noise alone.
        assert_same_image(
            &other,
            &base,
            32,
            32,
            &format!("strategy {st:?} vs (1, 3)"),
            f64::INFINITY,
        );
    }
}

/// BDPT and PT converge to the same image on the Cornell box, the glass and mirror scene
/// and the glossy (microfacet) scene (mean within 1%, blocks within their noise).
#[test]
fn bdpt_matches_pt() {
    for (name, bdpt_spp, pt_spp) in [
        ("cornell-box.toml", 32, 128),
        ("glass-mirror.toml", 64, 256),
        ("glossy.toml", 64, 256),
    ] {
        let mut scene = load(name);
        scene.set_resolution(48, 48);
        let b = render(&scene, &bdpt_settings(bdpt_spp, 8, 3, None));
        assert_eq!(b.counters.nonfinite, 0);
        let p = render(&scene, &settings(Mode::Pt, pt_spp, 8, FilterKind::Box, 4));
        assert_same_image(
            &luminance(&b.pixels),
            &luminance(&p.pixels),
            48,
            48,
            name,
            0.01,
        );
    }
}

/// `--strategy-images`: one layer per (s, t) up to the maximum depth, and the layers add up
/// to the image.
#[test]
fn strategy_images_sum_to_the_image() {
    use mlt::bdpt::{layer_count, layer_of, strategy_of};
    for d in 0..6usize {
        for s in 0..=d + 1 {
            let l = layer_of(s, d + 2 - s);
            assert_eq!(strategy_of(l), (s, d + 2 - s));
        }
    }
    assert_eq!(layer_count(3), 2 + 3 + 4 + 5);
    let mut scene = load("glass-mirror.toml");
    scene.set_resolution(24, 24);
    let mut st = bdpt_settings(4, 3, 5, None);
    st.bdpt.strategy_images = true;
    st.filter = FilterKind::Tent;
    let out = render(&scene, &st);
    assert_eq!(out.layers.len(), layer_count(3));
    for (i, p) in out.pixels.iter().enumerate() {
        let sum = out
            .layers
            .iter()
            .fold(mlt::color::Rgb::ZERO, |a, l| a + l[i]);
        for (a, b) in [(p.r, sum.r), (p.g, sum.g), (p.b, sum.b)] {
            assert!(
                (a - b).abs() <= 1e-4 * a.abs().max(1e-3),
                "pixel {i}: {p:?} vs layers {sum:?}"
            );
        }
    }
    // Light tracing (t = 1) layers carry energy: the splats land on the film.
    let t1: f32 = (1..=4)
        .map(|s| {
            out.layers[layer_of(s, 1) as usize - 1]
                .iter()
                .map(|c| c.luminance())
                .sum::<f32>()
        })
        .sum();
    assert!(t1 > 0.0);
}

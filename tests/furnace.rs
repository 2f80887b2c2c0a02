//! The closed-box furnace: Kd = 0.5 and Le = 0.5 on every surface gives radiance
//! 1 - 0.5^(D + 1) at every pixel for D bounces, whatever the geometry.

mod common;

use common::*;
use mlt::filter::FilterKind;
use mlt::render::{Mode, RenderOutput, RenderSettings};

fn check_furnace(filter: FilterKind, max_depth: u32, spp: u32, seed: u64) {
    check_furnace_mode(Mode::Pt, filter, max_depth, spp, seed);
}

fn check_furnace_mode(mode: Mode, filter: FilterKind, max_depth: u32, spp: u32, seed: u64) {
    check_furnace_settings(&settings(mode, spp, max_depth, filter, seed));
}

/// Check the render `s` of the furnace (see [`check_furnace_mode`]) and return it.
fn check_furnace_settings(s: &RenderSettings) -> RenderOutput {
    let (filter, max_depth) = (s.filter, s.max_depth);
    let scene = load("furnace.toml");
    let out = render(&scene, s);
    assert_eq!(out.counters.nonfinite, 0);
    let expected = 1.0 - 0.5f64.powi(max_depth as i32 + 1);
    let (w, h) = (out.width as usize, out.height as usize);
    let lum = luminance(&out.pixels);
    // Pixels are independent estimates: the standard error of the image mean follows from
    // their spread.
    let (mean, se) = mean_se(&lum);
    let err = (mean - expected).abs();
    assert!(
        err < 4.0 * se,
        "{filter:?}: mean {mean} vs {expected}, se {se}"
    );
    assert!(
        err < 0.02 * expected,
        "{filter:?}: mean {mean} off by more than 2%"
    );
    // Flat to the border: each 8x8 block (the border ones included) and each edge row and
    // column within 4.5 standard errors of the analytic value (64 blocks, 4 edges: a
    // 4.5-sigma bound keeps the family-wise false-alarm rate below 1e-3).
    let pixel_sd = se * (lum.len() as f64).sqrt();
    let block_se = pixel_sd / 8.0;
    for (i, b) in block_means(&lum, w, h, 8).iter().enumerate() {
        assert!(
            (b - expected).abs() < 4.5 * block_se,
            "{filter:?}: block {i} mean {b} vs {expected} (se {block_se})"
        );
    }
    let edge_se = pixel_sd / (w as f64).sqrt();
    let row = |y: usize| (0..w).map(|x| lum[y * w + x]).sum::<f64>() / w as f64;
    let col = |x: usize| (0..h).map(|y| lum[y * w + x]).sum::<f64>() / h as f64;
    for (name, v) in [
        ("top", row(0)),
        ("bottom", row(h - 1)),
        ("left", col(0)),
        ("right", col(w - 1)),
    ] {
        assert!(
            (v - expected).abs() < 4.5 * edge_se,
            "{filter:?}: {name} edge mean {v} vs {expected} (se {edge_se})"
        );
    }
    out
}

#[test]
fn furnace_box_filter() {
    check_furnace(FilterKind::Box, 5, 32, 1);
}

#[test]
fn furnace_tent_filter() {
    check_furnace(FilterKind::Tent, 5, 32, 2);
}

#[test]
fn furnace_gaussian_filter() {
    check_furnace(FilterKind::Gaussian, 5, 32, 3);
}

#[test]
fn furnace_depth_zero_and_deep() {
    // D = 0: only emission, exactly 0.5 everywhere (no variance at all).
    let scene = load("furnace.toml");
    let out = render(&scene, &settings(Mode::Pt, 2, 0, FilterKind::Box, 4));
    for p in &out.pixels {
        assert!((p.luminance() - 0.5).abs() < 1e-5, "{p:?}");
    }
    // D = 40 exercises Russian roulette: expected 1 - 2^-41.
    check_furnace(FilterKind::Box, 40, 32, 5);
}

/// `bdpt --rr-depth`: walks without Russian roulette (pbrt's) and roulette from the first
/// bounce both sum to the analytic radiance (the survivors' 1/q compensation is right
/// wherever roulette starts), and `off` really runs full walks: in the closed furnace
/// every camera walk then traces D + 1 rays and every light walk D, while roulette from
/// the first bounce with survival 0.5 cuts them to well under 70%.
#[test]
fn furnace_bdpt_russian_roulette_depths() {
    let depth = 8;
    for (rr_depth, seed) in [(None, 21), (Some(1), 22)] {
        let mut s = settings(Mode::Bdpt, 4, depth, FilterKind::Box, seed);
        s.bdpt.rr_depth = rr_depth;
        let out = check_furnace_settings(&s);
        let full = out.counters.samples * (2 * depth as u64 + 1);
        if rr_depth.is_none() {
            // A walk also ends where a BSDF sample is lost (a handful of grazing samples).
            assert!(
                out.counters.rays > full * 999 / 1000,
                "{} of {full}",
                out.counters.rays
            );
        } else {
            assert!(
                out.counters.rays < full * 7 / 10,
                "{} of {full}",
                out.counters.rays
            );
        }
    }
}

/// BDPT in the furnace: every strategy, light tracing splats included, sums to the analytic
/// radiance, flat to the border.
#[test]
fn furnace_bdpt() {
    check_furnace_mode(Mode::Bdpt, FilterKind::Box, 4, 8, 6);
    check_furnace_mode(Mode::Bdpt, FilterKind::Tent, 4, 8, 7);
}

/// A lossless glass sphere (flat facets, ior 1.5) inside the furnace changes nothing:
/// radiance through it is still 1 with enough bounces (pt at depth 1000, against 1), and at
/// depth 64, where rays trapped between facets lose about 0.25%, bdpt (whose light
/// subpaths refract through the glass in importance transport) agrees with pt. Checked on
/// the block of pixels that see the sphere's middle.
#[test]
fn glass_in_the_furnace_changes_nothing() {
    let text = std::fs::read_to_string(scenes_dir().join("furnace.toml")).unwrap()
        + "\n[materials.glass]\ntype = \"dielectric\"\nior = 1.5\n\n[[shape]]\n\
           obj = \"../tests/data/flat-sphere.obj\"\nmaterial = \"glass\"\n\
           transform = { scale = 0.4, translate = [0.3, -0.2, -0.6] }\n";
    let mut scene = scene_from_text("glass-furnace.toml", &text);
    scene.set_resolution(32, 32);
    // The camera looks at the sphere's centre: the middle 8x8 pixels see through it.
    let centre = |mode, spp, depth, seed| {
        let out = render(&scene, &settings(mode, spp, depth, FilterKind::Box, seed));
        assert_eq!(out.counters.nonfinite, 0);
        let lum = luminance(&out.pixels);
        let c: Vec<f64> = (12..20)
            .flat_map(|y| (12..20).map(move |x| y * 32 + x))
            .map(|i| lum[i])
            .collect();
        mean_se(&c)
    };
    let (m, se) = centre(Mode::Pt, 1024, 1000, 11);
    assert!(
        (m - 1.0).abs() < 4.5 * se,
        "pt through the glass: {m} (se {se}) vs 1"
    );
    let (mp, sp) = centre(Mode::Pt, 1024, 64, 12);
    let (mb, sb) = centre(Mode::Bdpt, 256, 64, 13);
    let tol = 4.5 * (sp * sp + sb * sb).sqrt();
    assert!(
        (mp - mb).abs() < tol,
        "depth 64 through the glass: pt {mp} (se {sp}) vs bdpt {mb} (se {sb})"
    );
}

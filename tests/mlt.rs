//! Primary-sample-space MLT (`pssmlt`) and multiplexed MLT (`mmlt`): the furnace, agreement
//! with BDPT, convergence, statistics.

mod common;

use common::chains::*;
use common::*;
use mlt::filter::FilterKind;
use mlt::image_io::{Image, compare};
use mlt::render::RenderOutput;
use mlt::render::{Mode, RenderSettings};

fn check_furnace(mode: Mode) {
    check_furnace_with(mlt_settings(mode, 16, 4, 3, 256, 20_000));
}

fn check_furnace_with(settings: RenderSettings) {
    let mode = settings.mode;
    let scene = load("furnace.toml");
    let max_depth = settings.max_depth;
    let out = render(&scene, &settings);
    let stats = out.mlt.as_ref().unwrap();
    assert_eq!(stats.replay_mismatches, 0);
    assert_eq!(out.counters.nonfinite, 0);
    let expected = 1.0 - 0.5f64.powi(max_depth as i32 + 1);
    let lum = luminance(&out.pixels);
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    assert!(
        (mean / expected - 1.0).abs() < 0.02,
        "{mode:?}: mean {mean} vs {expected}"
    );
    // b estimates the integral of f over the raster window (the image widened by the box
    // filter's 0.5 px), whose camera-side part carries the window/image area ratio; in the
    // furnace every strategy sees radiance `expected`, so b lies between expected and
    // expected * ratio.
    let ratio = (65.0f64 / 64.0).powi(2);
    assert!(
        stats.b > expected * (1.0 - 4.0 * stats.b_se)
            && stats.b < expected * ratio + 4.0 * stats.b_se,
        "{mode:?}: b {} +- {}",
        stats.b,
        stats.b_se
    );
    let (blocks, se) = blocks_with_se(&out);
    for (j, (b, s)) in blocks.iter().zip(&se).enumerate() {
        assert!(
            (b - mean).abs() < 4.5 * s + 1e-6,
            "{mode:?}: block {j} = {b}, image mean {mean}, se {s}"
        );
    }
}

#[test]
fn pssmlt_furnace() {
    check_furnace(Mode::Pssmlt);
}

#[test]
fn mmlt_furnace() {
    check_furnace(Mode::Mmlt);
}

/// The other knobs keep the estimator unbiased: Kelemen's large-step weighting and the
/// Gaussian small-step kernel.
#[test]
fn pssmlt_furnace_with_kelemen_weights_and_gaussian_kernel() {
    let mut s = mlt_settings(Mode::Pssmlt, 16, 4, 4, 256, 20_000);
    s.pssmlt.kelemen_weights = true;
    check_furnace_with(s);
    let mut s = mlt_settings(Mode::Mmlt, 16, 4, 5, 256, 20_000);
    s.pssmlt.small_step = mlt::pssmlt::SmallStepKind::Gaussian;
    s.pssmlt.large_step = 0.1;
    check_furnace_with(s);
}

#[test]
fn pssmlt_and_mmlt_match_bdpt() {
    for name in ["cornell-box.toml", "glass-mirror.toml"] {
        let mut scene = load(name);
        scene.set_resolution(32, 32);
        check_against_bdpt(&scene, Mode::Pssmlt, name);
        check_against_bdpt(&scene, Mode::Mmlt, name);
    }
}

/// Error against a long BDPT render falls as mutations per pixel grow.
#[test]
fn error_decreases_with_mutations() {
    let mut scene = load("cornell-box.toml");
    scene.set_resolution(32, 32);
    let img = |o: RenderOutput| Image::new(o.width as usize, o.height as usize, o.pixels);
    let reference = img(render(
        &scene,
        &settings(Mode::Bdpt, 512, 6, FilterKind::Box, 1),
    ));
    for mode in [Mode::Pssmlt, Mode::Mmlt] {
        let e: Vec<f64> = [4, 64]
            .iter()
            .map(|&mpp| {
                compare(
                    &img(render(&scene, &mlt_settings(mode, mpp, 6, 2, 256, 20_000))),
                    &reference,
                )
                .unwrap()
                .relmse
            })
            .collect();
        assert!(
            e[1] < 0.5 * e[0],
            "{mode:?}: relMSE {e:?} does not fall with 16x the mutations"
        );
    }
}

/// `--debug-images`: the per-depth images add up to the image, and the visit density counts
/// each mutation at most once (states in the window's margin fall outside the image).
#[test]
fn debug_images_are_consistent() {
    let mut scene = load("cornell-box.toml");
    scene.set_resolution(32, 32);
    let mut s = mlt_settings(Mode::Mmlt, 8, 4, 5, 64, 10_000);
    s.metropolis.debug_images = true;
    let out = render(&scene, &s);
    let dbg = out.mlt_debug.as_ref().expect("debug images");
    assert_eq!(dbg.per_target.len(), 5);
    for (i, p) in out.pixels.iter().enumerate() {
        let sum = dbg
            .per_target
            .iter()
            .fold(0.0f32, |a, img| a + img[i].luminance());
        assert!(
            (sum - p.luminance()).abs() <= 1e-4 * p.luminance().max(1e-3),
            "pixel {i}"
        );
    }
    let visits = dbg.visits.iter().map(|v| v.r as f64).sum::<f64>() / dbg.visits.len() as f64;
    assert!(
        visits > 0.0 && visits <= 1.0 + 1e-6,
        "mean visit density {visits}"
    );
}

/// `--mmlt-alloc cost` shares the chains in proportion to b_k / sqrt(k + 2) and `b` in
/// proportion to b_k: with equal b_k at depths 0..=6 the cost rule gives depth 0 twice
/// depth 6's chains (sqrt(8 / 2)), the b rule the same to each, both within the rounding.
#[test]
fn mmlt_allocation_follows_its_rule() {
    use mlt::pssmlt::{MmltAlloc, share_chains};
    for rule in [MmltAlloc::B, MmltAlloc::Cost] {
        let w: Vec<f64> = (0..7).map(|k| rule.weight(1.0, k)).collect();
        let total: f64 = w.iter().sum();
        let a = share_chains(&w, 10_000, false);
        assert_eq!(a.iter().sum::<usize>(), 10_000);
        for (k, (&n, wk)) in a.iter().zip(&w).enumerate() {
            let expect = 10_000.0 * wk / total;
            assert!(
                (n as f64 - expect).abs() <= 1.0,
                "{rule:?} depth {k}: {n} for {expect}"
            );
        }
        let ratio = a[0] as f64 / a[6] as f64;
        let want = if rule == MmltAlloc::Cost { 2.0 } else { 1.0 };
        assert!(
            (ratio - want).abs() < 0.01,
            "{rule:?}: depth 0 / depth 6 = {ratio}"
        );
    }
    // A dark depth gets none; a live one at least one chain.
    assert_eq!(share_chains(&[1.0, 0.0, 1e-9], 100, false)[1..], [0, 1]);
}

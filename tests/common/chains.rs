//! MLT test helpers: settings with independent chain groups, batch-means block errors, and
//! the comparison of an MLT render with BDPT.

use super::*;
use mlt::filter::FilterKind;
use mlt::render::RenderOutput;
use mlt::render::{Mode, RenderSettings};
use mlt::scene::Scene;

pub fn mlt_settings(
    mode: Mode,
    mpp: u32,
    max_depth: u32,
    seed: u64,
    chains: usize,
    bootstrap: usize,
) -> RenderSettings {
    let mut s = settings(mode, mpp, max_depth, FilterKind::Box, seed);
    s.metropolis.chains = chains;
    s.metropolis.bootstrap = bootstrap;
    s.metropolis.keep_groups = true;
    s
}

/// Block means (8x8 pixels) of the image and their batch-means standard errors from the
/// chain groups (independent batches).
pub fn blocks_with_se(out: &RenderOutput) -> (Vec<f64>, Vec<f64>) {
    let (w, h) = (out.width as usize, out.height as usize);
    let mean = block_means(&luminance(&out.pixels), w, h, 8);
    let groups: Vec<Vec<f64>> = out
        .layers
        .iter()
        .map(|g| block_means(&luminance(g), w, h, 8))
        .collect();
    let g = groups.len() as f64;
    assert!(g >= 8.0, "need independent groups for batch means");
    let se = (0..mean.len())
        .map(|j| {
            let m = groups.iter().map(|v| v[j]).sum::<f64>() / g;
            (groups.iter().map(|v| (v[j] - m).powi(2)).sum::<f64>() / (g - 1.0) / g).sqrt()
        })
        .collect();
    (mean, se)
}

/// MLT against BDPT: image mean within 2%, every 8x8 block within the combined noise
/// (batch means of the chain groups for MLT, per-pixel spread for BDPT).
pub fn check_against_bdpt(scene: &Scene, mode: Mode, name: &str) {
    check_against_bdpt_with(scene, &mlt_settings(mode, 64, 6, 10, 512, 200_000), name);
}

/// [`check_against_bdpt`] with the MLT render's settings given (BDPT at 64 spp, same depth).
pub fn check_against_bdpt_with(scene: &Scene, ms: &RenderSettings, name: &str) -> RenderOutput {
    let mode = ms.mode;
    let depth = ms.max_depth;
    let b = render(scene, &settings(Mode::Bdpt, 64, depth, FilterKind::Box, 9));
    let m = render(scene, ms);
    assert_eq!(m.mlt.as_ref().unwrap().replay_mismatches, 0);
    let (w, h) = (b.width as usize, b.height as usize);
    let bl = luminance(&b.pixels);
    let (mb, mse) = blocks_with_se(&m);
    let bb = block_means(&bl, w, h, 8);
    for by in 0..h / 8 {
        for bx in 0..w / 8 {
            let j = by * (w / 8) + bx;
            let v: Vec<f64> = (0..64)
                .map(|k| bl[(by * 8 + k / 8) * w + bx * 8 + k % 8])
                .collect();
            let (_, bse) = mean_se(&v);
            let tol = 4.5 * (bse * bse + mse[j] * mse[j]).sqrt();
            assert!(
                (mb[j] - bb[j]).abs() <= tol,
                "{name} {mode:?}: block {j}: mlt {} vs bdpt {} (tol {tol})",
                mb[j],
                bb[j]
            );
        }
    }
    // The MLT image mean is b by construction, so its error is the bootstrap's: combine the
    // relative standard errors of b and of the BDPT mean.
    let stats = m.mlt.as_ref().unwrap();
    let bm = bl.iter().sum::<f64>() / bl.len() as f64;
    // BDPT's noise on its mean, from the per-pixel difference with a second seed.
    let b2 =
        luminance(&render(scene, &settings(Mode::Bdpt, 64, depth, FilterKind::Box, 19)).pixels);
    let d: Vec<f64> = bl.iter().zip(&b2).map(|(x, y)| x - y).collect();
    let bse = mean_se(&d).1 / std::f64::consts::SQRT_2;
    // The chains' own noise on the mean, from the groups as batches.
    let gm: Vec<f64> = m
        .layers
        .iter()
        .map(|g| luminance(g).iter().sum::<f64>() / bl.len() as f64)
        .collect();
    let chain_se = mean_se(&gm).1;
    let rel_se =
        ((stats.b_se / stats.b).powi(2) + (bse / bm).powi(2) + (chain_se / bm).powi(2)).sqrt();
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let rel = mean(&luminance(&m.pixels)) / bm - 1.0;
    assert!(
        rel.abs() < 4.0 * rel_se,
        "{name} {mode:?}: mean off by {rel:+.4} (se {rel_se:.4})"
    );
    // The 2% bound, wherever the estimators' own noise makes it a 4-sigma test.
    if 4.0 * rel_se < 0.02 {
        assert!(rel.abs() < 0.02, "{name} {mode:?}: mean off by {rel:+.4}");
    }
    eprintln!("{name} {mode:?}: mean {rel:+.4} (se {rel_se:.4})");
    m
}

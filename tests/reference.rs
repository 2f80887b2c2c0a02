//! The path tracer against a converged render nobody on this project made: the Cornell box
//! of `scenes/classic` (Tungsten, CC0), through a native replica of its geometry
//! (`tests/data/shared-cornell.toml`).

mod common;

use common::*;
use mlt::filter::FilterKind;
use mlt::image_io::{Image, read_exr};
use mlt::render::Mode;
use mlt::scene::toml::load_scene;
use std::path::Path;

#[test]
fn pt_matches_the_shared_cornell_reference() {
    let reference = read_exr(&classic_scenes().join("cornell-box/reference.exr")).unwrap();
    let reference = reference.downsample(reference.width / 64);
    let scene =
        load_scene(&Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/shared-cornell.toml"))
            .unwrap();
    // Two independent renders: their difference measures our own noise, block by block.
    let runs: Vec<Image> = [1u64, 2]
        .iter()
        .map(|&seed| {
            let o = render(&scene, &settings(Mode::Pt, 256, 64, FilterKind::Tent, seed));
            assert_eq!(o.counters.nonfinite, 0);
            Image::new(64, 64, o.pixels)
        })
        .collect();
    let lum = |img: &Image| luminance(&img.pixels);
    let (a, b, r) = (lum(&runs[0]), lum(&runs[1]), lum(&reference));
    let (ba, bb, br) = (
        block_means(&a, 64, 64, 8),
        block_means(&b, 64, 64, 8),
        block_means(&r, 64, 64, 8),
    );
    // Pooled relative standard deviation of one render's block mean: var(A - B) = 2 var(A).
    let s2: f64 = ba
        .iter()
        .zip(&bb)
        .map(|(x, y)| ((x - y) / (0.5 * (x + y))).powi(2) / 2.0)
        .sum::<f64>()
        / ba.len() as f64;
    let sigma_avg = (s2 / 2.0).sqrt(); // of the average of the two renders
    // The reference's own luminance floor: three RGB renderers agree with it within ~1-2%
    // (scenes/classic/README.md); allow 2% on top of 4.5 sigma of our noise.
    let bound = 0.02 + 4.5 * sigma_avg;
    for i in 0..br.len() {
        let ours = 0.5 * (ba[i] + bb[i]);
        let rel = ours / br[i] - 1.0;
        assert!(
            rel.abs() < bound,
            "block {i}: ours {ours:.4} vs reference {:.4} ({rel:+.4}, bound {bound:.4})",
            br[i]
        );
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len() as f64;
    let rel_mean = 0.5 * (mean(&a) + mean(&b)) / mean(&r) - 1.0;
    eprintln!("mean {rel_mean:+.4}, bound {bound:.4}");
    assert!(rel_mean.abs() < 0.02, "image mean off by {rel_mean:+.4}");
}

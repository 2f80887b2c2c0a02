//! The normaliser b of `veach` and `fused` (issue 28, `src/veach/normaliser.rs`): BDPT
//! samples interleaved through the run, alone (the default) or bridged with the chains'
//! states.
//!
//! - b's error falls with the run: over seeds, the default estimate's spread at 4x the work
//!   is about half that at 1x (the bootstrap's b, the same at any length, fails it), and
//!   the reported standard error matches the spread.
//! - The bridge's bias (a ratio of means; the chains start away from f / b) is bounded: at
//!   small work, over many seeds, the bridge against the plain BDPT mean of the same
//!   samples (unbiased) is within 4 of the paired differences' standard errors.

mod common;

use common::chains::mlt_settings;
use common::*;
use mlt::render::{Mode, RenderOutput};
use mlt::scene::Scene;
use mlt::veach::normaliser::Normaliser;

fn small(name: &str) -> Scene {
    let mut scene = load(name);
    scene.set_resolution(32, 32);
    scene
}

const CHAINS: usize = 64;

fn run(scene: &Scene, norm: Normaliser, mpp: u32, bootstrap: usize, seed: u64) -> RenderOutput {
    let mut s = mlt_settings(Mode::Veach, mpp, 6, seed, CHAINS, bootstrap);
    s.metropolis.keep_groups = false;
    s.veach.normaliser = norm;
    s.veach.interleave = 16;
    render(scene, &s)
}

fn spread(v: &[f64]) -> f64 {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// b over `seeds` seeds at `mpp` and 4 `mpp` mutations per pixel: (spread at 1x, at 4x,
/// mean reported standard error at 4x).
fn b_over_seeds(norm: Normaliser, seeds: u64, mpp: u32) -> (f64, f64, f64) {
    let scene = small("glass-mirror.toml");
    let (mut b1, mut b4, mut se4) = (Vec::new(), Vec::new(), 0.0);
    for k in 0..seeds {
        let seed = 100 + 31 * k;
        b1.push(run(&scene, norm, mpp, 1000, seed).mlt.unwrap().b);
        let m = run(&scene, norm, 4 * mpp, 1000, seed).mlt.unwrap();
        b4.push(m.b);
        se4 += m.b_se / seeds as f64;
    }
    (spread(&b1), spread(&b4), se4)
}

/// With 1,000 bootstrap samples and one BDPT sample per 16 iterations, the 1x run
/// (64 mutations per pixel: 65,536 iterations, 4,096 interleaved samples) has 5 BDPT
/// samples for the bootstrap's one and the 4x run 17: b's spread falls by sqrt(17 / 5) =
/// 1.84x. 24 seeds estimate each spread within about 15%, so the ratio of the two lies in
/// 1.3-2.6 with margin; a b that ignores the run (the bootstrap's) gives exactly 1. The
/// reported standard error must match the spread at 4x (0.7-1.45: the spread's own error).
#[test]
fn b_tightens_with_work() {
    let norm = Normaliser::default();
    let (s1, s4, se4) = b_over_seeds(norm, 24, 64);
    let ratio = s1 / s4;
    eprintln!(
        "normaliser | {norm:?}: spread of b {s1:.3e} at 1x, {s4:.3e} at 4x (ratio {ratio:.2}); reported se at 4x {se4:.3e}"
    );
    assert!(
        (1.3..2.6).contains(&ratio),
        "{norm:?}: b's spread fell {ratio:.2}x with 4x the work, not about 2x"
    );
    let calibration = se4 / s4;
    assert!(
        (0.7..1.45).contains(&calibration),
        "{norm:?}: reported se {se4:.3e} against a spread of {s4:.3e}"
    );
}

/// At small work (500 bootstrap samples, 16 mutations per pixel: 16,384 chain states and
/// 1,024 interleaved samples), over 96 seeds: the bridge against the plain BDPT mean of
/// the same BDPT samples, which is unbiased. Their paired difference's mean is the bridge's
/// bias (a ratio of means, O(1 / n); the chains' start), bounded by 4 of its standard
/// errors.
#[test]
fn bridge_bias_is_bounded_at_small_work() {
    let scene = small("glass-mirror.toml");
    let (mut d, mut level) = (Vec::new(), 0.0);
    let seeds = 96;
    for k in 0..seeds {
        let out = run(&scene, Normaliser::Bridge, 16, 500, 5000 + 17 * k);
        let n = out.veach.expect("veach figures").normaliser;
        assert!(n.chain_states > 0 && n.interleaved_samples > 0);
        d.push(n.b - n.b_bdpt);
        level += n.b_bdpt / seeds as f64;
    }
    let (m, se) = mean_se(&d);
    eprintln!(
        "normaliser | bridge - bdpt at small work: {:+.3}% +- {:.3}% of b over {seeds} seeds",
        100.0 * m / level,
        100.0 * se / level
    );
    assert!(m.abs() < 4.0 * se, "bridge bias {m:.3e} (se {se:.3e})");
}

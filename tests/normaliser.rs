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
//! - The default's start term (its interleaved share against the bootstrap's own b, which
//!   alone is exact for chains started from the bootstrap) is bounded the same way.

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
    s.veach.b_share = 1.0;
    render(scene, &s)
}

fn spread(v: &[f64]) -> f64 {
    let m = v.iter().sum::<f64>() / v.len() as f64;
    (v.iter().map(|x| (x - m).powi(2)).sum::<f64>() / (v.len() - 1) as f64).sqrt()
}

/// b over seeds at one work: the seeds' b, their mean reported standard error and their
/// mean BDPT sample count.
struct Runs {
    b: Vec<f64>,
    se: f64,
    samples: f64,
}

fn b_over_seeds(norm: Normaliser, seeds: u64, mpp: u32) -> Runs {
    let scene = small("glass-mirror.toml");
    let mut r = Runs {
        b: Vec::new(),
        se: 0.0,
        samples: 0.0,
    };
    for k in 0..seeds {
        let m = run(&scene, norm, mpp, 250, 100 + 31 * k).mlt.unwrap();
        r.b.push(m.b);
        r.se += m.b_se / seeds as f64;
        r.samples += m.b_samples as f64 / seeds as f64;
    }
    r
}

/// With 250 bootstrap samples and the BDPT samples' rays equal to the chains'
/// (`--b-share 1`), the 1x run (64 mutations per pixel, 65,536 iterations) has about 21x
/// the bootstrap's samples (5,300) and the 4x run about 83x (20,700), so b's standard error
/// falls by about 1.9x (1.84x measured). Two checks, each with power against the break "b from the bootstrap only" (whose
/// error is the same at any work):
/// - the reported standard error falls 1.7-2.1x (a mean over 24 seeds of a figure each
///   run computes from thousands of samples: precise);
/// - the reported error is the real one: the seeds' spread over the mean reported error,
///   at 1x and at 4x, lies in 0.7-1.4 (24 seeds estimate a spread within about 15%).
#[test]
fn b_tightens_with_work() {
    let norm = Normaliser::default();
    let (r1, r4) = (b_over_seeds(norm, 24, 64), b_over_seeds(norm, 24, 256));
    let (s1, s4) = (spread(&r1.b), spread(&r4.b));
    eprintln!(
        "normaliser | {norm:?}: samples {:.0} and {:.0}; reported se {:.3e} and {:.3e} \
         (ratio {:.2}); spread over seeds {s1:.3e} and {s4:.3e} (ratio {:.2})",
        r1.samples,
        r4.samples,
        r1.se,
        r4.se,
        r1.se / r4.se,
        s1 / s4
    );
    let ratio = r1.se / r4.se;
    assert!(
        (1.7..2.1).contains(&ratio),
        "{norm:?}: b's error fell {ratio:.2}x with 4x the work, not about 2x"
    );
    for (s, r) in [(s1, &r1), (s4, &r4)] {
        assert!(
            (0.7..1.4).contains(&(s / r.se)),
            "{norm:?}: seeds' spread {s:.3e} against a reported se of {:.3e}",
            r.se
        );
    }
}

/// At small work (500 bootstrap samples, 16 mutations per pixel: 16,384 chain states and
/// about 1,300 interleaved samples), over 96 seeds: the bridge against the plain BDPT mean of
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

/// The default normaliser's one first-order term, the chains' start (`papers/normaliser.md`):
/// the chains start from the bootstrap's paths resampled in proportion to F, so only the
/// bootstrap's own b0 makes the image exactly unbiased (Veach 11.3.4); the interleaved
/// samples' share w1 of b carries the start's bias, -w1 Cov(b0, H) for the chains' image H
/// of a region, until the chains mix. The chains are the same whatever the normaliser (the
/// interleaved samples have random numbers of their own), so the default image times
/// b0 / b is the exact one, and the mean over seeds of their difference, region by region,
/// measures that bias. At small work on the glass and mirror box (500 bootstrap samples,
/// `--b-share 1`, 16 mutations per pixel: w1 about 0.7, 256 iterations per chain), over 96
/// seeds, each quadrant's is bounded by 4 of its standard errors (measured: +0.4% to
/// +0.8%, -0.8%, se 0.6-1.0%). Break: an interleaved sample's F without its last
/// strategy's path, -8.6% +- 0.4%.
#[test]
fn the_start_bias_is_bounded_at_small_work() {
    let scene = small("glass-mirror.toml");
    let seeds = 96;
    let (mut diff, mut level) = (vec![Vec::new(); 4], [0.0; 4]);
    for k in 0..seeds {
        let out = run(&scene, Normaliser::Bdpt, 16, 500, 9000 + 13 * k);
        let m = out.mlt.as_ref().unwrap();
        let exact = m.b_bootstrap / m.b;
        let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
        let mut q = [0.0f64; 4];
        for (i, p) in out.pixels.iter().enumerate() {
            let (x, y) = (i % w, i / w);
            q[(2 * x / w) + 2 * (2 * y / h)] += p.luminance() as f64;
        }
        for r in 0..4 {
            diff[r].push(q[r] * (1.0 - exact));
            level[r] += q[r] * exact / seeds as f64;
        }
    }
    for r in 0..4 {
        let (m, se) = mean_se(&diff[r]);
        eprintln!(
            "normaliser | start bias, quadrant {r}: {:+.3}% +- {:.3}% of the exact image over {seeds} seeds",
            100.0 * m / level[r],
            100.0 * se / level[r]
        );
        assert!(
            m.abs() < 4.0 * se,
            "quadrant {r}: bias {m:.3e} (se {se:.3e})"
        );
    }
}

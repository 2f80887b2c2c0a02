//! Veach path-space MLT (`veach`): each mutation's proposals against the transition density
//! its acceptance uses, detailed balance end to end, the furnace, and agreement with BDPT on
//! the Cornell box, a caustic scene and a scene seen only through a mirror.

mod common;

use common::chains::*;
use common::veach_chain::Chain;
use common::*;
use mlt::bdpt::BdptScratch;
use mlt::filter::FilterKind;
use mlt::path::contribution::path_pdfs;
use mlt::path::mis::PathPdfs;
use mlt::render::RenderOutput;
use mlt::render::{Mode, RenderSettings};
use mlt::veach::DirectKind;
use mlt::veach::params::{Mutation, MutationMix, lens_radii};
use mlt::veach::seed::{BootstrapSpec, PathBootstrap};
use mlt::veach::state::{VeachPath, normalized};
use mlt::veach::{Outcome, bidir, lens_subpath, perturb};

/// A mirror turned 45 degrees towards an area light outside the field of view, above a
/// grey floor: the light is seen only through the mirror (paths E S L, which neither
/// perturbation can move), the floor directly and in the mirror.
const MIRROR: &str = r#"
[camera]
eye = [0.0, 0.0, 3.0]
look_at = [0.0, 0.0, 0.0]
fov = 30
width = 32
height = 32

[render]
max_depth = 4

[materials.grey]
type = "diffuse"
reflectance = [0.5, 0.5, 0.5]

[materials.chrome]
type = "mirror"
reflectance = [0.9, 0.9, 0.9]

[materials.lamp]
type = "diffuse"
reflectance = [0.0, 0.0, 0.0]
emission = [20.0, 20.0, 20.0]

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "chrome"
transform = { scale = 0.6, rotate = [0, 1, 0, 45] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "lamp"
transform = { scale = 0.3, rotate = [0, 1, 0, -90], translate = [3.0, 0.2, 0.0] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "grey"
transform = { scale = 5.0, rotate = [1, 0, 0, -90], translate = [0.0, -1.5, 0.0] }
"#;

/// The default mixture before issue 29 (without the manifold perturbation).
const VEACH_FIVE: &str = "bidir=0.4,lens=0.2,caustic=0.2,multichain=0.1,lenssubpath=0.1";

fn veach_settings(
    mpp: u32,
    max_depth: u32,
    seed: u64,
    chains: usize,
    bootstrap: usize,
) -> RenderSettings {
    let mut s = mlt_settings(Mode::Veach, mpp, max_depth, seed, chains, bootstrap);
    s.veach.check = true;
    s
}

/// `--check` saw no mismatch, no reverse move of density zero, no non-finite sample.
fn assert_checked(out: &RenderOutput, name: &str) {
    let v = out.veach.as_ref().expect("veach stats");
    let c = v.check.expect("check ran");
    assert_eq!(c.mismatches, 0, "{name}: {c:?}");
    assert_eq!(c.zero_reverse, 0, "{name}: {c:?}");
    assert_eq!(out.counters.nonfinite, 0, "{name}");
    assert_eq!(c.unchecked, 0, "{name}: {c:?}");
    eprintln!(
        "{name}: {} proposals checked ({} with delta vertices, {} ill-conditioned), max relative error {:.1e}",
        c.checked, c.checked_delta, c.ill_conditioned, c.max_relative_error
    );
    for m in Mutation::ALL.map(|m| c.of(m)) {
        eprintln!(
            "  {:<12} checked {:>7} with delta vertices {:>7} max relative error {:.1e}",
            m.name, m.checked, m.checked_delta, m.max_relative_error
        );
    }
}

/// `--check` judged proposals with delta vertices of every mutation in `kinds`.
fn assert_delta_checked(out: &RenderOutput, name: &str, kinds: &[Mutation]) {
    let v = out.veach.as_ref().unwrap();
    let c = v.check.expect("check ran");
    for &m in kinds {
        let k = c.of(m);
        assert!(
            k.checked_delta > 0,
            "{name}: no {} proposal with delta vertices checked: {c:?}",
            m.name()
        );
    }
}

impl Chain {
    /// A start path of `n` vertices whose raster lies near `near` (pixels).
    fn start(&mut self, n: usize, near: glam::Vec2) -> VeachPath {
        let spec = BootstrapSpec {
            seed: 1,
            window: self.window,
            min_depth: 0,
            max_depth: self.max_depth,
        };
        let seeds = PathBootstrap::run(&self.scene, spec, 4000, false, &mut self.counters);
        let mut scratch = BdptScratch::new(self.max_depth);
        let mut path = Vec::new();
        for i in 0..100_000 {
            let u = |k: u64| ((i * 7919 + k * 104_729) % 10_007) as f32 / 10_007.0;
            let Some(c) = seeds.start_path(
                &self.scene,
                u(1),
                u(2),
                &mut scratch,
                &mut self.counters,
                &mut path,
            ) else {
                continue;
            };
            let mut x = VeachPath {
                x: path.clone(),
                ..Default::default()
            };
            if path.len() == n
                && x.update(&self.scene, 0.5, &mut self.pdfs)
                && (x.raster - near).length() < 4.0
            {
                x.color = normalized(c.to_dvec3()).expect("positive");
                return x;
            }
        }
        panic!("no start path of {n} vertices near {near}");
    }
}

/// Chi-square statistic of observed counts against expected ones (cells with expected >= 5).
fn chi2(obs: &[f64], exp: &[f64]) -> (f64, usize) {
    let mut s = 0.0;
    let mut dof = 0usize;
    for (o, e) in obs.iter().zip(exp) {
        if *e >= 5.0 {
            s += (o - e) * (o - e) / e;
            dof += 1;
        }
    }
    (s, dof.saturating_sub(1))
}

/// Upper 1e-4 quantile of chi-square with `dof` degrees of freedom (Wilson-Hilferty).
fn chi2_bound(dof: usize) -> f64 {
    let k = dof as f64;
    let z = 3.72; // one-sided 1e-4
    k * (1.0 - 2.0 / (9.0 * k) + z * (2.0 / (9.0 * k)).sqrt()).powi(3)
}

/// Bidirectional mutation, one new vertex between the light and the lens (kd = ka = 2,
/// l = 0) on the plane: the new floor point's histogram over a grid matches N times the
/// integral over each cell of T = (p_light + p_eye) / 2 (the sum over both splits), with
/// the densities recomputed by the path-space core, not the mutation's factored form.
#[test]
fn bidirectional_proposals_follow_their_transition_density() {
    let mut b = Chain::new(scene_from_text("plane.toml", POINT_LIGHT_PLANE), 1);
    let x = b.start(3, glam::Vec2::new(16.0, 16.0));
    // The grid: the floor square [-1.2, 1.2]^2 (the view covers about +-1.4), in the
    // scene's internal units.
    let (g, half) = (6usize, 1.2f32 * b.scene.scale);
    let cell = |p: glam::Vec3| -> Option<usize> {
        let (i, j) = (
            ((p.x + half) / (2.0 * half) * g as f32).floor(),
            ((p.z + half) / (2.0 * half) * g as f32).floor(),
        );
        (i >= 0.0 && j >= 0.0 && (i as usize) < g && (j as usize) < g)
            .then(|| j as usize * g + i as usize)
    };
    let mut obs = vec![0.0f64; g * g];
    let mut attempts = 0u64;
    let mut y = VeachPath::default();
    for _ in 0..800_000 {
        let mut ctx = b.ctx();
        let out = bidir::propose(&mut ctx, &x, &mut y);
        let rec = ctx.replaced;
        if (rec.kd, rec.l, rec.ka) != (2, 0, 2) {
            continue;
        }
        attempts += 1;
        if let Outcome::Proposed { ratio: a } = out {
            assert!(a > 0.0, "reverse move without density");
            if let Some(c) = cell(y.x[1].p) {
                obs[c] += 1.0;
            }
        }
    }
    assert!(
        attempts > 10_000,
        "{attempts} attempts with the tested parameters"
    );
    // Expected: attempts * integral over the cell of T(y) dA, by a midpoint rule.
    let q = 24;
    let mut yy = x.clone();
    let mut pdfs = PathPdfs::default();
    let area_ratio = b.window.area_ratio as f64;
    let exp: Vec<f64> = (0..g * g)
        .map(|c| {
            let (ci, cj) = (c % g, c / g);
            let mut sum = 0.0;
            for k in 0..q * q {
                let px =
                    -half + (ci as f32 + ((k % q) as f32 + 0.5) / q as f32) * 2.0 * half / g as f32;
                let pz =
                    -half + (cj as f32 + ((k / q) as f32 + 0.5) / q as f32) * 2.0 * half / g as f32;
                yy.x[1].p = glam::Vec3::new(px, 0.0, pz);
                path_pdfs(&b.scene, &yy.x, &mut pdfs);
                // In the image (plus the window) or it is not proposed.
                if !yy.update(&b.scene, 0.5, &mut PathPdfs::default()) {
                    continue;
                }
                let t = 0.5 * (pdfs.p_light[1] as f64 + pdfs.p_eye[1] as f64 / area_ratio);
                sum += t;
            }
            let cell_area = (2.0 * half as f64 / g as f64).powi(2);
            attempts as f64 * sum / (q * q) as f64 * cell_area
        })
        .collect();
    let (s, dof) = chi2(&obs, &exp);
    eprintln!("bidir: {attempts} attempts, chi2 {s:.1} on {dof} dof");
    assert!(s < chi2_bound(dof), "chi2 {s} on {dof} dof");
}

/// Lens perturbation on the plane: the raster offsets are log-uniform in length between
/// r1 = 0.1 px and r2 (5% of the image) and uniform in angle, the density whose symmetry
/// the acceptance relies on; and the factored acceptance equals the direct one (`--check`).
#[test]
fn lens_and_caustic_perturbations_follow_their_densities() {
    let mut b = Chain::new(scene_from_text("plane.toml", POINT_LIGHT_PLANE), 1);
    let x = b.start(3, glam::Vec2::new(16.0, 16.0));
    let radii = lens_radii(32, 32);
    let bins = 10;
    let (mut r_obs, mut phi_obs) = (vec![0.0; bins], vec![0.0; bins]);
    let (mut a_obs, mut n) = (vec![0.0; bins], 0.0);
    let mut y = VeachPath::default();
    let w_old = (x.x[1].p.as_dvec3() - x.x[0].p.as_dvec3()).normalize();
    // Veach's range: the lens perturbation's raster distances as angles from the camera,
    // times the eye distance over the light-side length.
    let range = perturb::caustic_range(&b.scene.camera, &x, 0);
    for _ in 0..40_000 {
        let mut ctx = b.ctx();
        let Outcome::Proposed { ratio: a } = perturb::lens(&mut ctx, &x, &mut y) else {
            panic!("every lens perturbation of the plane's centre path is valid");
        };
        assert!(a > 0.0);
        let d = y.raster - x.raster;
        let u = (d.length() / radii.lo).ln() / (radii.hi / radii.lo).ln();
        r_obs[((u * bins as f32) as usize).min(bins - 1)] += 1.0;
        let phi = d.y.atan2(d.x) / std::f32::consts::TAU + 0.5;
        phi_obs[((phi * bins as f32) as usize).min(bins - 1)] += 1.0;
        let mut ctx = b.ctx();
        if let Outcome::Proposed { .. } = perturb::caustic(&mut ctx, &x, &mut y) {
            // In f64 and by atan2: acos of an f32 dot product cannot resolve 1e-4 rad.
            let w = (y.x[1].p.as_dvec3() - y.x[0].p.as_dvec3()).normalize();
            let theta = w.cross(w_old).length().atan2(w.dot(w_old)) as f32;
            assert!(
                theta >= range.lo * 0.999 && theta <= range.hi * 1.001,
                "angle {theta} outside {range:?}"
            );
            let u = (theta / range.lo).ln() / (range.hi / range.lo).ln();
            a_obs[((u * bins as f32) as usize).min(bins - 1)] += 1.0;
            n += 1.0;
        }
    }
    let flat = |total: f64, k: usize| vec![total / bins as f64; k];
    // The largest caustic angles are also rejected where they fall outside the reverse
    // move's range (y's eye / light distance ratio is a few percent off x's); the lower 80%
    // of the log range is far from it and must be flat.
    let low: f64 = a_obs[..8].iter().sum();
    for (name, obs, expect) in [
        ("radius", &r_obs[..], flat(40_000.0, bins)),
        ("angle", &phi_obs[..], flat(40_000.0, bins)),
        ("caustic angle", &a_obs[..8], flat(low * 10.0 / 8.0, 8)),
    ] {
        let (s, dof) = chi2(obs, &expect);
        eprintln!("{name}: chi2 {s:.1} on {dof} dof");
        assert!(
            s < chi2_bound(dof),
            "{name}: chi2 {s} on {dof} dof: {obs:?}"
        );
    }
    let top = a_obs[9] / (low / 8.0);
    assert!(
        top > 0.6 && top < 1.05,
        "top caustic angle bin at {top} of the flat share"
    );
    // Caustic proposals whose image point leaves the window are lost; the angles of the
    // smallest perturbations never do.
    assert!(n > 30_000.0, "{n} caustic proposals");
}

/// Lens subpath mutation: the i-th raster points of all chains form one shifted lattice
/// (every 8x8 block of a 32x32 image gets its share within a few samples, far tighter than
/// random), while one chain's points over i are independent and uniform (a chi-square over
/// the blocks; consecutive points uncorrelated), which is what T assumes.
#[test]
fn lens_subpath_points_are_stratified_across_chains_and_uniform_per_chain() {
    let mut b = Chain::new(scene_from_text("plane.toml", POINT_LIGHT_PLANE), 1);
    let x = b.start(3, glam::Vec2::new(16.0, 16.0));
    let mut y = VeachPath::default();
    let n = 16_000u64;
    let mut blocks = |pts: &mut dyn FnMut(u64) -> glam::Vec2| {
        let mut counts = vec![0.0f64; 16];
        for i in 0..n {
            let mut ctx = b.ctx();
            if let Outcome::Proposed { ratio: a } =
                lens_subpath::propose(&mut ctx, &x, &mut y, pts(i))
            {
                assert!(a > 0.0);
                let r = y.raster;
                if r.x >= 0.0 && r.y >= 0.0 && r.x < 32.0 && r.y < 32.0 {
                    counts[(r.y as usize / 8) * 4 + r.x as usize / 8] += 1.0;
                }
            }
        }
        counts
    };
    // Across chains at one proposal index.
    let across = blocks(&mut |j| lens_subpath::lattice_point(1, j, 5));
    let mean = across.iter().sum::<f64>() / 16.0;
    for c in &across {
        // Poisson noise would be ~sqrt(900) = 30; the lattice keeps it near 1.
        assert!((c - mean).abs() < 8.0, "block counts {across:?}");
    }
    // One chain over its proposals: uniform, no tighter than chance (chi-square in range).
    let along = blocks(&mut |i| lens_subpath::lattice_point(1, 3, i));
    let mean = along.iter().sum::<f64>() / 16.0;
    let (s, dof) = chi2(&along, &[mean; 16]);
    assert!(
        s < chi2_bound(dof) && s > 2.0,
        "chi2 {s} on {dof}: {along:?}"
    );
    // Consecutive points of one chain are uncorrelated (a lattice sequence would be 1).
    let k = 20_000u64;
    let (mut sxy, mut sx, mut sxx) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..k {
        let (p, q) = (
            lens_subpath::lattice_point(1, 3, i).x as f64,
            lens_subpath::lattice_point(1, 3, i + 1).x as f64,
        );
        sxy += p * q;
        sx += p;
        sxx += p * p;
    }
    let m = sx / k as f64;
    let r = (sxy / k as f64 - m * m) / (sxx / k as f64 - m * m);
    assert!(r.abs() < 4.0 / (k as f64).sqrt(), "lag-1 correlation {r}");
}

/// Furnace (Kd = 0.5, Le = 0.5, radiance 1 - 0.5^(D+1) at depth D): mean within 2%, every
/// 8x8 block within its batch-means error, every proposal checked.
#[test]
fn veach_furnace() {
    let scene = load("furnace.toml");
    let s = veach_settings(16, 4, 3, 256, 20_000);
    let out = render(&scene, &s);
    assert_checked(&out, "furnace");
    let expected = 1.0 - 0.5f64.powi(5);
    let lum = luminance(&out.pixels);
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    assert!(
        (mean / expected - 1.0).abs() < 0.02,
        "mean {mean} vs {expected}"
    );
    let (blocks, se) = blocks_with_se(&out);
    for (j, (b, s)) in blocks.iter().zip(&se).enumerate() {
        assert!(
            (b - mean).abs() < 4.5 * s + 1e-6,
            "block {j} = {b}, mean {mean}, se {s}"
        );
    }
    // The whole-path regenerations estimate the same b independently of the bootstrap.
    let m = out.mlt.as_ref().unwrap();
    let v = out.veach.as_ref().unwrap();
    let tol = 4.0 * (m.b_se.powi(2) + v.b_se_regenerated.powi(2)).sqrt();
    assert!(v.b_regenerated_samples > 1000, "{v:?}");
    assert!(
        (v.b_regenerated - m.b).abs() < tol,
        "regenerated b {} +- {} vs bootstrap {} +- {}",
        v.b_regenerated,
        v.b_se_regenerated,
        m.b,
        m.b_se
    );
    eprintln!(
        "furnace: b {:.5} +- {:.5}, regenerated {:.5} +- {:.5} ({} samples)",
        m.b, m.b_se, v.b_regenerated, v.b_se_regenerated, v.b_regenerated_samples
    );
}

/// Detailed balance end to end: the chains' time per pixel is proportional to the image
/// (the integral of f over the pixel), checked per 8x8 block against BDPT, with the chain
/// groups as batches for the visits' error.
#[test]
fn chains_visit_states_in_proportion_to_f() {
    let mut scene = load("cornell-box.toml");
    scene.set_resolution(32, 32);
    let mut s = veach_settings(64, 4, 5, 512, 100_000);
    s.metropolis.debug_images = true;
    let out = render(&scene, &s);
    let dbg = out.mlt_debug.as_ref().expect("visits");
    let bdpt = render(&scene, &settings(Mode::Bdpt, 256, 4, FilterKind::Box, 2));
    let (w, h) = (32, 32);
    let bl = luminance(&bdpt.pixels);
    let target = block_means(&bl, w, h, 8);
    let t_sum: f64 = target.iter().sum();
    let groups: Vec<Vec<f64>> = dbg
        .group_visits
        .iter()
        .map(|v| {
            let b = block_means(&v.iter().map(|&c| c as f64).collect::<Vec<_>>(), w, h, 8);
            let total: f64 = b.iter().sum();
            b.iter().map(|x| x / total).collect()
        })
        .collect();
    assert_eq!(groups.len(), 16);
    for j in 0..target.len() {
        let vals: Vec<f64> = groups.iter().map(|v| v[j]).collect();
        let (m, se) = mean_se(&vals);
        let want = target[j] / t_sum;
        // BDPT's error on the block share, from the spread of its pixels.
        let (bx, by) = (j % (w / 8), j / (w / 8));
        let px: Vec<f64> = (0..64)
            .map(|k| bl[(by * 8 + k / 8) * w + bx * 8 + k % 8])
            .collect();
        let bse = mean_se(&px).1 / t_sum;
        let tol = 4.5 * (se * se + bse * bse).sqrt();
        assert!(
            (m - want).abs() < tol,
            "block {j}: visits {m:.4} +- {se:.4} vs f {want:.4} +- {bse:.4}"
        );
    }
}

/// Against BDPT: mean within 2% and every block within the combined noise, on the Cornell
/// box, a caustic scene (glass and mirror spheres: E S* D paths), and the mirror scene.
#[test]
fn veach_matches_bdpt() {
    for (name, mut scene, depth) in [
        ("cornell-box", load("cornell-box.toml"), 6),
        ("glass-mirror", load("glass-mirror.toml"), 6),
        ("mirror", scene_from_text("mirror.toml", MIRROR), 4),
    ] {
        scene.set_resolution(32, 32);
        let mut s = veach_settings(64, depth, 10, 512, 200_000);
        // Veach's five mutations: the manifold perturbation's `--check` has its own test on
        // torus-cube (its finite differences cannot judge every chain through the glass
        // ball), and the default mixture is checked against references in
        // `tests/unbiased.rs`.
        s.veach.mutations = MutationMix::parse(VEACH_FIVE).unwrap();
        let out = check_against_bdpt_with(&scene, &s, name);
        assert_checked(&out, name);
        if name == "glass-mirror" {
            // Multi-chain paths (E S+ D S+ D) are too rare here: see the caustic test.
            let kinds = [
                Mutation::Bidirectional,
                Mutation::Lens,
                Mutation::Caustic,
                Mutation::LensSubpath,
            ];
            assert_delta_checked(&out, name, &kinds);
        }
        let v = out.veach.as_ref().unwrap();
        for m in &v.mutations {
            eprintln!(
                "  {:<12} p {:.2} proposed {:>7} n/a {:>7} lost {:>7} accepted {:>7} mean a {:.3}",
                m.name,
                m.probability,
                m.proposed,
                m.not_applicable,
                m.rejected_early,
                m.accepted,
                m.mean_a
            );
        }
    }
}

/// The fused chain (primary-sample steps with probability 0.2, the Veach mixture the rest)
/// against BDPT on the Cornell box, every proposal's acceptance recomputed by `--check`:
/// the primary-sample steps' F(y) / F(x) from the paths' densities and vertex factors, not
/// through mmlt's evaluation.
#[test]
fn fused_matches_bdpt() {
    let mut scene = load("cornell-box.toml");
    scene.set_resolution(32, 32);
    let mut s = veach_settings(64, 6, 10, 512, 200_000);
    s.mode = Mode::Fused;
    let out = check_against_bdpt_with(&scene, &s, "cornell-box fused");
    assert_checked(&out, "cornell-box fused");
    let v = out.veach.as_ref().unwrap();
    let pss = v.check.unwrap().of(Mutation::PrimarySample);
    assert!(pss.checked > 1000, "{pss:?}");
    let m = &v.mutations[Mutation::PrimarySample.index()];
    // The multi-chain and manifold perturbations (0.8 x 0.1 / 1.05 and 0.8 x 0.05 / 1.05 of
    // the default fused mix) never apply here and are switched off; the rest renormalise.
    let off = 0.8 * (0.1 + 0.05) / 1.05;
    assert!(
        (m.probability - 0.2 / (1.0 - off)).abs() < 1e-6,
        "{}",
        m.probability
    );
    assert!(
        m.accepted > 0 && m.accepted < m.proposed,
        "{} of {}",
        m.accepted,
        m.proposed
    );
}

/// `--check` on specular paths: on the caustic scene (a glass ball on a floor under a small
/// lamp: L S S D E caustics, E S S D seen through the ball, and E S S D S S D, the
/// multi-chain form), proposals with delta vertices of every mutation, multi-chain
/// included, have their acceptance recomputed directly (lobe coefficients and probabilities
/// from the BSDF parameters, the discrete part of T from its formulas) with no mismatch.
#[test]
fn check_covers_specular_paths_and_multi_chain() {
    let mut scene = load("caustic.toml");
    scene.set_resolution(32, 32);
    let mut s = veach_settings(64, 12, 13, 256, 50_000);
    s.veach.mutations =
        MutationMix::parse("bidir=0.3,lens=0.2,caustic=0.2,multichain=0.2,lenssubpath=0.1")
            .unwrap();
    let out = render(&scene, &s);
    assert_checked(&out, "caustic");
    assert_delta_checked(&out, "caustic", &Mutation::VEACH);
    let c = out.veach.as_ref().unwrap().check.unwrap();
    let mc = c.of(Mutation::MultiChain);
    assert!(mc.checked >= 20, "{mc:?}");
}

/// `--check` on the manifold perturbation: on the torus in the glass cube (E S D S L, the
/// light chain refracted into the cube's flat faces and landing on the tessellated torus),
/// every proposal's acceptance is recomputed with the generalised geometric term measured
/// by finite differences of retraced rays, not by the walk's derivatives: no mismatch
/// beyond 1e-3 and the differences' own error estimate, none left unjudged. (Breaks: G
/// inverted 2,294 mismatches, G dropped 1,924.)
#[test]
fn check_covers_the_manifold_perturbation() {
    let mut scene = load("torus-cube.toml");
    scene.set_resolution(32, 24);
    let mut s = veach_settings(64, 12, 17, 256, 50_000);
    s.veach.mutations = MutationMix::parse("bidir=0.5,manifold=0.5").unwrap();
    let out = render(&scene, &s);
    assert_checked(&out, "torus-cube manifold");
    let m = out
        .veach
        .as_ref()
        .unwrap()
        .check
        .unwrap()
        .of(Mutation::Manifold);
    assert!(m.checked_delta >= 200, "{m:?}");
}

/// `--check` on the manifold perturbation from the light end (`--manifold-start light`) on
/// torus-cube: the lamp's direction turned, the light chain retraced, the eye chain walked
/// to the next diffuse vertex or to the lens, and the acceptance recomputed with
/// G_gen(x_k <-> x_d) measured by turned rays from x_k: no mismatch, none unjudged.
/// (Breaks: G_gen dropped from Q, 489 of 720 mismatch; the turned direction's |cos| and
/// area conversion dropped, 481 of 769.)
#[test]
fn check_covers_the_light_start() {
    let mut scene = load("torus-cube.toml");
    scene.set_resolution(32, 24);
    let mut s = veach_settings(64, 12, 17, 256, 50_000);
    s.veach.mutations = MutationMix::parse("bidir=0.5,manifold=0.5").unwrap();
    s.veach.manifold_start = mlt::veach::params::ManifoldStart::Light;
    let out = render(&scene, &s);
    assert_checked(&out, "torus-cube manifold from the light");
    let v = out.veach.as_ref().unwrap();
    let m = v.check.unwrap().of(Mutation::Manifold);
    eprintln!("light start: {m:?}, {:?}", v.manifold);
    assert!(m.checked_delta >= 200, "{m:?}");
    assert!(v.manifold.light_starts > 1000, "{:?}", v.manifold);
}

/// `--check` on the manifold perturbation through glossy vertices (`--manifold-glossy`, the
/// default) on the glossy scene's tessellated rough spheres, torus and floor, both chains
/// and the empty light chain's connections: no mismatch, none with a reverse move of density
/// zero (proposals whose turned rays all leave the path's triangles stay unjudged). Break:
/// the check's turned rays taking each hit's own reference axes instead of the path's (the
/// first version) gives 3 mismatches of 11,074 here, by up to 77x, where a sphere's normal
/// changes its closest world axis within a triangle.
#[test]
fn check_covers_glossy_chains_on_curved_surfaces() {
    let mut scene = load("glossy.toml");
    scene.set_resolution(64, 36);
    let mut s = veach_settings(64, 12, 5, 1024, 20_000);
    s.veach.mutations = MutationMix::parse("bidir=0.5,manifold=0.5").unwrap();
    let out = render(&scene, &s);
    let v = out.veach.as_ref().expect("veach stats");
    let c = v.check.expect("check ran");
    let m = c.of(Mutation::Manifold);
    eprintln!("glossy manifold: {m:?}, {:?}", v.manifold);
    assert_eq!((c.mismatches, c.zero_reverse), (0, 0), "{c:?}");
    assert!(m.checked > 8_000, "{m:?}");
    assert!(v.manifold.connections > 4_000, "{:?}", v.manifold);
}

/// `--direct separate`: direct lighting by light and BSDF sampling, the chain for two or
/// more bounces; the sum matches BDPT.
#[test]
fn direct_separate_matches_bdpt() {
    let mut scene = load("cornell-box.toml");
    scene.set_resolution(32, 32);
    let mut s = veach_settings(64, 6, 11, 512, 200_000);
    s.veach.direct = DirectKind::Separate;
    // Enough direct samples that their noise on the mean is well below the chains'.
    s.veach.direct_spp = 256;
    let out = check_against_bdpt_with(&scene, &s, "cornell-box separate");
    let v = out.veach.as_ref().unwrap();
    assert_eq!(v.direct_spp, Some(256));
    assert!(
        v.time_share_by_depth.iter().take(2).all(|&t| t == 0.0),
        "{:?}",
        v.time_share_by_depth
    );
}

/// Only bidirectional mutations (the ergodic one alone) still converge, and a mixture
/// without multi-chain in a scene without delta BSDFs is left as it is.
#[test]
fn bidirectional_mutation_alone_converges() {
    let mut scene = load("cornell-box.toml");
    scene.set_resolution(32, 32);
    let mut s = veach_settings(64, 6, 12, 512, 200_000);
    s.veach.mutations = MutationMix::parse("bidir=1").unwrap();
    let out = check_against_bdpt_with(&scene, &s, "cornell-box bidir only");
    let v = out.veach.as_ref().unwrap();
    assert!(v.switched_off.is_empty());
    assert_eq!(v.mutations[0].proposed, out.mlt.as_ref().unwrap().mutations);
}

/// The same seed gives a bit-identical image for any thread count.
#[test]
fn veach_is_deterministic_across_threads() {
    let mut scene = load("glass-mirror.toml");
    scene.set_resolution(24, 24);
    let s = veach_settings(8, 6, 3, 64, 5_000);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| render(&scene, &s).pixels)
    };
    let (a, b) = (run(1), run(2));
    assert!(
        a.iter().zip(&b).all(|(p, q)| p == q),
        "images differ between 1 and 2 threads"
    );
}

/// Multi-chain perturbation on a path of the form E S+ D S+ D (D|L) found in the glass and
/// mirror scene's bootstrap: its proposals keep the form, keep the vertices beyond the last
/// chain, have reverse moves of non-zero density, and move the raster point by the lens
/// perturbation's distances (in [r1, r2]; most large moves of a path through two small
/// spheres change its form and are lost, so the distances are not tested for their law).
#[test]
fn multi_chain_perturbation_keeps_its_form() {
    let mut scene = load("glass-mirror.toml");
    scene.set_resolution(32, 32);
    let mut b = Chain::new(scene, 8);
    let x = b
        .first_start(4, perturb::multi_chain)
        .expect("a path of the multi-chain form in the bootstrap");
    let mut y = VeachPath::default();
    let radii = lens_radii(32, 32);
    let (mut proposed, mut bins) = (0, vec![0.0; 5]);
    for _ in 0..20_000 {
        let mut ctx = b.ctx();
        if let Outcome::Proposed { ratio: a } = perturb::multi_chain(&mut ctx, &x, &mut y) {
            let r = ctx.replaced;
            assert!(a > 0.0 && a.is_finite());
            assert_eq!(y.len(), x.len(), "form kept");
            assert!(y.delta == x.delta, "same S/D sequence");
            assert!(
                (0..=r.l as usize).all(|i| y.x[i].p == x.x[i].p),
                "kept vertices"
            );
            let d = (y.raster - x.raster).length();
            assert!(d >= radii.lo * 0.999 && d <= radii.hi * 1.001, "offset {d}");
            let u = (d / radii.lo).ln() / (radii.hi / radii.lo).ln();
            bins[((u * 5.0) as usize).min(4)] += 1.0;
            proposed += 1;
        }
    }
    assert!(proposed > 200, "{proposed} multi-chain proposals");
    eprintln!(
        "multichain: {proposed} proposals from a path of {} vertices, offsets {bins:?}",
        x.len()
    );
}

/// `mlt info` says which mutations can apply: all five and the manifold perturbation with
/// delta BSDFs, no multi-chain without (the glossy scene's microfacets are not delta; the
/// manifold perturbation applies there through them, which it says, unless
/// `--manifold-glossy off`), none of the perturbations at depth 0; and it lists the
/// features and the BVH build time.
#[test]
fn info_lists_the_mutations_that_apply() {
    let with = mlt::info::summary(&load("glass-mirror.toml"));
    assert!(
        with.contains(
            "mutations    veach: bidir, lens, caustic, multichain, lenssubpath, manifold\n"
        ),
        "{with}"
    );
    assert!(with.contains("specular true, glossy false"), "{with}");
    assert!(with.contains("bvh          built in"), "{with}");
    let glossy = mlt::info::summary(&load("glossy.toml"));
    assert!(
        glossy.contains(
            "lenssubpath, manifold (never apply here: multichain); manifold through glossy vertices only (--manifold-glossy off: never)"
        ),
        "{glossy}"
    );
    assert!(glossy.contains("specular false, glossy true"), "{glossy}");
    let mut flat = load("cornell-box.toml");
    flat.defaults.max_depth = 0;
    let flat = mlt::info::summary(&flat);
    assert!(
        flat.contains(
            "veach: bidir, lenssubpath (never apply here: lens, caustic, multichain, manifold)"
        ),
        "{flat}"
    );
}

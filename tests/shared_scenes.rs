//! BDPT against converged renders nobody on this project made: the four scenes of
//! `scenes/classic` (Tungsten references, CC0), each loaded from its `scene.xml` through
//! the Mitsuba importer and resized as `mlt render scene.xml --width W --height H` does, at
//! the reference's resolution divided by an integer factor, with the box filter: each of
//! our pixels then estimates the mean over its square, which is the reference averaged
//! down (box) by that factor. (The reference itself carries its tent filter of one
//! full-resolution pixel; that blurs sharp edges by a fraction of one of our pixels.)
//!
//! Checks, on luminance (the references agree with other renderers on luminance, not on
//! per-channel values at the 1% level; see `scenes/classic/README.md`):
//! - the image mean within [`MEAN_TOLERANCE`];
//! - the mean of every block of a grid tiling the image within
//!   [`REFERENCE_FLOOR`] + [`SIGMAS`] sigma, where sigma combines the block's relative
//!   standard error of our render, estimated from two renders with independent seeds (see
//!   [`Noise`]), and the reference's own, estimated from its full-resolution pixels (see
//!   [`reference_noise`]: veach-bidir's reference still has fireflies inside the egg).
//!
//! Both leave out the pixels whose footprint in the full-resolution reference holds a
//! pixel brighter than [`HOT`] times the reference's mean: small, very bright emitters seen
//! directly or through glass. veach-bidir's wall lamp seen through the glass egg is the case
//! in point: only camera paths that happen to hit the lamp through the egg carry that light
//! (7 reference pixels, 47% of their 64x64 block), a test-sized render hits it about once
//! in four tries, and a hit or none moves the block by +190% or -45%, which two renders
//! cannot predict.
//!
//! They also leave out the pixels seen through (or in) a delta surface ([`through_delta`]:
//! any of 4 x 4 camera rays per pixel first hits a smooth dielectric or mirror), for the
//! same reason in a milder form. Light that reaches a diffuse surface through glass and is
//! then seen through glass, E S D S+ L, has no BDPT strategy but the camera walk hitting
//! the light (s = 0): every connection would touch a delta vertex. veach-bidir's caustic on
//! the table seen through the egg is such light: in its five brightest pixels a path tracer
//! at 3 M samples per pixel finds 0.54 at depth 5 (the reference: 0.57), of which
//! E S D S S S L alone carries 0.08, and BDPT at 1024 spp finds 0.41; the block was 10%
//! short with a noise that two renders put at 1.3%. Those pixels
//! are judged by the path tracer instead, with enough samples per pixel
//! ([`check_through_delta`]); the Cornell box and veach-mis have no delta surfaces.
//!
//! The references were rendered by Tungsten from the author's original scene files, and
//! the Mitsuba 3 XML beside them is a conversion that need not say the same everywhere.
//! Mitsuba 3 itself (3.9.1, `pip install mitsuba`) rendering veach-ajar's XML agrees with us
//! and not with the reference in two places: the glass teapot (Mitsuba 3 +27% over the
//! pixels that see it, ours +26%) and the wall around the painting (-8%, ours -7%), while
//! over the whole image our path tracer (20 000 spp) and Mitsuba 3 (2 x 32768 spp) agree
//! block by block: median deviation 0.7%, largest 3.0%, image mean ratio 0.9986. So veach-ajar's tests carry two Mitsuba 3 renders of the XML at the test
//! size (`tests/data/veach-ajar-mitsuba3-s*.exr`, made by `tests/data/mitsuba3_render.py`)
//! and judge against them the blocks (and the through-glass pixels) where they and the
//! reference disagree beyond both their noise; every other block is judged against the
//! reference, and the report names the blocks that were not.
//!
//! The references were rendered with bounce limits that neither the XML nor the scenes'
//! README states; measured against them, veach-mis is direct lighting only (max depth 1:
//! every block within noise there, the walls 10-40% too bright from depth 2 on),
//! veach-bidir stops at 5 bounces (image mean -2.8% at 4, -0.02% at 5, +1.6% at 6, all
//! blocks within noise only at 5; the caustic seen through the egg agrees: path tracing
//! gives 0.69, 0.95 and 1.15 of the reference there at 4, 5 and 64 bounces) and veach-ajar at about 11 (with the bitmaps the
//! right way up: mean -2% at 10, -0.7% at 11, +1% at 12, +6% at 64). In each case that is
//! the XML's `max_depth` minus two edges (3, 7, 13), one less than Mitsuba's own reading
//! (edges - 1 bounces), which suggests the converter's depth was off by one. The Cornell box
//! has converged by depth 16 (to 0.02%), so its limit cannot be told and it renders at 64.
//!
//! Every test prints a report (shown on failure, or with `--nocapture`): importer warnings,
//! mean and per-channel ratios, the noise, how well mirrored images fit, the worst blocks
//! with their position and per-channel ratios, and a map of the block deviations. Set
//! `MLT_TEST_DUMP` (to a folder, or to `1` for `$TMPDIR/mlt-shared-scenes`) to also write
//! our render, the averaged-down reference and an error heatmap as EXR and PNG.

mod common;

use common::shared::*;
use common::*;
use mlt::filter::FilterKind;
use mlt::image_io::{self, Image, read_exr};
use mlt::render::Mode;
use std::fmt::Write as _;
use std::time::Instant;

/// How close the image means must be.
const MEAN_TOLERANCE: f64 = 0.03;
/// The reference's own luminance floor: three RGB renderers agree with the Cornell box
/// reference within about 1-2% on blocks (`scenes/classic/README.md`).
const REFERENCE_FLOOR: f64 = 0.02;
/// Standard errors of our noise allowed on top of the floor, per block.
const SIGMAS: f64 = 4.5;
/// Blocks darker than this fraction of the reference's image mean are measured relative to
/// it rather than to themselves, so that near-black blocks do not turn into huge ratios.
const DARK: f64 = 0.01;
/// Reference pixels brighter than this many image means mark their pixel as left out. The
/// Cornell box's light (92) and veach-bidir's lamp opening (74) stay in; veach-bidir's lamp
/// refracted by the egg reaches 508, veach-mis's smallest sphere 4882 (and its sharpest
/// reflections, up to 334, go too).
const HOT: f64 = 100.0;

/// One scene's test parameters.
struct Case {
    name: &'static str,
    /// The mode under test: bdpt, or a Metropolis mode (then `spp` is mutations per pixel).
    mode: Mode,
    /// The reference's size, as the scene's film states it.
    size: (usize, usize),
    /// Our resolution is the reference's divided by this.
    factor: usize,
    /// Samples per pixel of each of the two renders.
    spp: u32,
    max_depth: u32,
    /// Blocks across and down; they tile our image exactly.
    blocks: (usize, usize),
    /// Two renders of the scene's own XML by Mitsuba 3 at our size ([`Mitsuba3`]), for the
    /// scenes whose reference was not rendered from that XML.
    mitsuba3: Option<Mitsuba3>,
}

fn check(case: &Case) {
    let start = Instant::now();
    let dir = classic_scenes().join(case.name);
    let full = read_exr(&dir.join("reference.exr")).unwrap();
    assert_eq!(
        (full.width, full.height),
        case.size,
        "{}: reference size",
        case.name
    );
    let f = case.factor;
    let (w, h) = (case.size.0 / f, case.size.1 / f);
    assert_eq!(
        (w * f, h * f),
        case.size,
        "{}: factor must divide",
        case.name
    );
    let reference = full.downsample(f);

    // What `mlt render scene.xml --width W --height H` does: import, then set the size.
    let (mut scene, warnings) =
        mlt::scene::mitsuba::load_scene(&dir.join("scene.xml"), &[]).unwrap();
    assert_eq!(
        (scene.camera.width as usize, scene.camera.height as usize),
        case.size,
        "{}: the film size the importer read",
        case.name
    );
    scene.set_resolution(w as u32, h as u32);

    let hot = HOT * full.mean().luminance() as f64;
    let mut keep = vec![true; w * h];
    for (i, p) in full.pixels.iter().enumerate() {
        if p.luminance() as f64 > hot {
            keep[(i / full.width / f) * w + (i % full.width) / f] = false;
        }
    }
    let left_out_hot = keep.iter().filter(|k| !**k).count();
    let through = through_delta(&scene, 4);
    for (k, t) in keep.iter_mut().zip(&through) {
        *k &= !t;
    }
    let left_out = keep.iter().filter(|k| !**k).count();
    let grid = Grid::new(w, h, case.blocks, keep);

    let renders: Vec<Image> = [1u64, 2]
        .iter()
        .map(|&seed| {
            let mut s = settings(case.mode, case.spp, case.max_depth, FilterKind::Box, seed);
            s.metropolis.bootstrap = 50_000;
            s.metropolis.chains = 256;
            let o = render(&scene, &s);
            assert_eq!(o.counters.nonfinite, 0, "{}: non-finite samples", case.name);
            Image::new(w, h, o.pixels)
        })
        .collect();
    let seconds = start.elapsed().as_secs_f64();
    let ours = Image::new(
        w,
        h,
        renders[0]
            .pixels
            .iter()
            .zip(&renders[1].pixels)
            .map(|(&a, &b)| (a + b) * 0.5)
            .collect(),
    );

    let (la, lb) = (luminance(&renders[0].pixels), luminance(&renders[1].pixels));
    let (lo, lr) = (luminance(&ours.pixels), luminance(&reference.pixels));
    let (bo, br) = (grid.means(&lo), grid.means(&lr));
    let nz = noise(&la, &lb, &grid);
    let (mean_o, mean_r) = (grid.combine(&bo, false), grid.combine(&br, false));
    let rel_mean = mean_o / mean_r - 1.0;
    // The image mean's relative standard error, outliers included ...
    let sigma_mean = grid.combine(&nz.var, true).sqrt() / mean_o;
    let used: Vec<usize> = grid.used().collect();
    let ref_var = reference_noise(&full, f, &grid);
    // Where Mitsuba 3 rendering the scene's XML disagrees with the reference beyond both
    // their noise, the reference is not a render of that XML there: judge those blocks
    // against Mitsuba 3 instead, with its noise.
    let (target, target_var, swapped) = match &case.mitsuba3 {
        None => (br.clone(), ref_var.clone(), vec![false; grid.len()]),
        Some(m3) => {
            let [a, b] = m3.load(w, h);
            let (l1, l2) = (luminance(&a.pixels), luminance(&b.pixels));
            let avg: Vec<f64> = l1.iter().zip(&l2).map(|(x, y)| (x + y) * 0.5).collect();
            let bm = grid.means(&avg);
            let vm = noise(&l1, &l2, &grid).var;
            let swapped: Vec<bool> = (0..grid.len())
                .map(|i| {
                    apart(
                        (bm[i], vm[i]),
                        (br[i], ref_var[i]),
                        br[i].max(DARK * mean_r),
                    )
                })
                .collect();
            let pick = |x: &[f64], y: &[f64]| -> Vec<f64> {
                (0..grid.len())
                    .map(|i| if swapped[i] { x[i] } else { y[i] })
                    .collect()
            };
            (pick(&bm, &br), pick(&vm, &ref_var), swapped)
        }
    };
    let denom: Vec<f64> = target.iter().map(|r| r.max(DARK * mean_r)).collect();
    let dev: Vec<f64> = (0..grid.len())
        .map(|i| (bo[i] - target[i]) / denom[i])
        .collect();
    let sigma: Vec<f64> = (0..grid.len())
        .map(|i| (nz.var[i] + target_var[i]).sqrt() / denom[i])
        .collect();
    let bound: Vec<f64> = sigma.iter().map(|s| REFERENCE_FLOOR + SIGMAS * s).collect();
    let mut sorted: Vec<f64> = used.iter().map(|&i| sigma[i]).collect();
    sorted.sort_by(f64::total_cmp);
    // ... and for typical blocks: a rare bright path may raise sigma_mean in one render and
    // not the next, but the settings must keep the typical noise well inside the tolerance.
    let sigma_typical = sorted[sorted.len() / 2] / (used.len() as f64).sqrt();
    let mut order = used.clone();
    order.sort_by(|&i, &j| (dev[j].abs() / bound[j]).total_cmp(&(dev[i].abs() / bound[i])));
    let failing = order.iter().filter(|&&i| dev[i].abs() >= bound[i]).count();

    let mut r = String::new();
    let _ = writeln!(
        r,
        "{}: {w}x{h} (reference / {f}), {} {} spp x 2 seeds, max depth {}, {}x{} blocks \
         of {}x{} pixels, {left_out} pixels left out ({left_out_hot} with the reference above \
         {HOT} x its mean, the others seen through a delta surface), {seconds:.1} s",
        case.name,
        case.mode.name(),
        case.spp,
        case.max_depth,
        grid.nx,
        grid.ny,
        grid.bw,
        grid.bh
    );
    for wn in &warnings {
        let _ = writeln!(r, "  importer: {wn}");
    }
    let (co, cr) = (ours.mean().to_array(), reference.mean().to_array());
    let _ = writeln!(
        r,
        "  mean luminance ours {mean_o:.5} reference {mean_r:.5}: {rel_mean:+.4} \
         (sigma {sigma_mean:.4}, typical {sigma_typical:.4}; tolerance {MEAN_TOLERANCE}); \
         channel ratios (all pixels) {}",
        ratios(co.map(f64::from), cr.map(f64::from))
    );
    let worst_ratio = dev[order[0]].abs() / bound[order[0]];
    let _ = writeln!(
        r,
        "  block sigma median {:.4} max {:.4}, bound = {REFERENCE_FLOOR} + {SIGMAS} sigma; \
         noise check chi2/dof {:.2}; {failing} of {} blocks outside their bound \
         (worst at {worst_ratio:.2} x its bound)",
        sorted[sorted.len() / 2],
        sorted[sorted.len() - 1],
        nz.chi2,
        used.len()
    );
    // A handedness or orientation bug shows up as a mirrored image fitting better.
    let (nx, ny) = (grid.nx, grid.ny);
    let fit = |map: &dyn Fn(usize, usize) -> (usize, usize)| {
        let mut s = 0.0;
        for &i in &used {
            let (mx, my) = map(i % nx, i / nx);
            s += ((bo[my * nx + mx] - br[i]) / denom[i]).abs();
        }
        s / used.len() as f64
    };
    let _ = writeln!(
        r,
        "  mean |block deviation|: ours {:.4}, ours mirrored left-right {:.4}, upside down \
         {:.4}",
        fit(&|x, y| (x, y)),
        fit(&|x, y| (nx - 1 - x, y)),
        fit(&|x, y| (x, ny - 1 - y))
    );
    let (ro, rr) = (grid.rgb_means(&ours), grid.rgb_means(&reference));
    let _ = writeln!(
        r,
        "  worst blocks: (column,row) our pixels | reference pixels: ours vs reference \
         luminance, deviation / bound (sigma); channel ratios"
    );
    for &i in order.iter().take(8) {
        let (bx, by) = (i % nx, i / nx);
        let (x0, y0) = (bx * grid.bw, by * grid.bh);
        let (x1, y1) = (x0 + grid.bw, y0 + grid.bh);
        let _ = writeln!(
            r,
            "    ({bx},{by}) x {x0}..{x1} y {y0}..{y1} | x {}..{} y {}..{}: {:.5} vs {:.5}{}, \
             {:+.4} / {:.4} ({:.4}); {}",
            x0 * f,
            x1 * f,
            y0 * f,
            y1 * f,
            bo[i],
            target[i],
            if swapped[i] { " (Mitsuba 3)" } else { "" },
            dev[i],
            bound[i],
            sigma[i],
            ratios(ro[i], rr[i])
        );
    }
    for i in (0..grid.len()).filter(|&i| swapped[i]) {
        let _ = writeln!(
            r,
            "  block ({},{}): the reference ({:.5}) is not a render of the XML here: Mitsuba 3 \
             rendering it gives {:.5} ({:+.4}); judged against Mitsuba 3",
            i % nx,
            i / nx,
            br[i],
            target[i],
            target[i] / br[i] - 1.0
        );
    }
    let _ = writeln!(
        r,
        "  block deviations in percent (ours / reference - 1, or / Mitsuba 3 where marked m), \
         top row first; * = outside the bound, - = every pixel left out:"
    );
    for y in 0..ny {
        let row: String = (0..nx)
            .map(|x| {
                let i = y * nx + x;
                if grid.count[i] == 0 {
                    return format!("{:>5} ", "-");
                }
                let mark = if dev[i].abs() >= bound[i] {
                    '*'
                } else if swapped[i] {
                    'm'
                } else {
                    ' '
                };
                format!("{:>5.0}{mark}", 100.0 * dev[i])
            })
            .collect();
        let _ = writeln!(r, "   {row}");
    }
    if let Some(d) = dump_dir() {
        for (img, tag) in [(&ours, "ours"), (&reference, "reference")] {
            let p = d.join(format!("{}-{tag}.exr", case.name));
            image_io::write_exr(&p, img, &[]).unwrap();
            image_io::write_png(&p.with_extension("png"), &image_io::to_srgb8(img)).unwrap();
        }
        let p = d.join(format!("{}-heatmap.png", case.name));
        image_io::write_png(&p, &image_io::heatmap(&ours, &reference)).unwrap();
        let _ = writeln!(r, "  images written to {}", d.display());
    }
    eprint!("{r}");

    assert!(
        sigma_typical * SIGMAS < MEAN_TOLERANCE,
        "{}: too noisy for the mean check (typical sigma {sigma_typical:.4}): raise spp",
        case.name
    );
    assert!(
        rel_mean.abs() < MEAN_TOLERANCE && failing == 0,
        "{}: image mean off by {rel_mean:+.4} (tolerance {MEAN_TOLERANCE}), {failing} of {} \
         blocks outside their bound (report above)",
        case.name,
        used.len()
    );
}

#[test]
fn bdpt_matches_shared_cornell_box() {
    check(&cornell_box(Mode::Bdpt, 32, 64));
}

/// The Cornell box at 128 x 128 with 16 x 16 blocks, `spp` samples (or mutations) per pixel.
fn cornell_box(mode: Mode, spp: u32, max_depth: u32) -> Case {
    Case {
        name: "cornell-box",
        mode,
        size: (1024, 1024),
        factor: 8,
        spp,
        max_depth,
        blocks: (16, 16),
        mitsuba3: None,
    }
}

/// The Metropolis modes on the Cornell box, judged like BDPT: where the energy lands, block
/// by block against the reference (each mode's image mean is its b, so only the blocks test
/// the chains).
#[test]
fn mlt_modes_match_shared_cornell_box() {
    for mode in [Mode::Pssmlt, Mode::Mmlt, Mode::Veach] {
        // Converged by 16 bounces (to 0.02%, see the module comment); mmlt's 65 depths
        // would leave each a bootstrap of a few hundred samples.
        check(&cornell_box(mode, 64, 16));
    }
}

/// veach (glass egg: every mutation applies) and mmlt on veach-bidir at its reference's
/// depth, with BDPT's blocks and bounds.
#[test]
fn mlt_modes_match_shared_veach_bidir() {
    for mode in [Mode::Veach, Mode::Mmlt] {
        check(&veach_bidir(mode));
    }
}

/// veach-bidir at 128 x 128 and its reference's 5 bounces, 128 samples (or mutations) per
/// pixel, 16 x 16 blocks.
fn veach_bidir(mode: Mode) -> Case {
    Case {
        name: "veach-bidir",
        mode,
        size: (1024, 1024),
        factor: 8,
        spp: 128,
        max_depth: 5,
        blocks: (16, 16),
        mitsuba3: None,
    }
}

/// veach-ajar's reference is not a render of its XML everywhere (see the module comment),
/// so this test carries Mitsuba 3's own renders of the XML ([`VEACH_AJAR_MITSUBA3`]) and
/// judges against them the blocks where they and the reference disagree beyond both their
/// noise: 6 of 50, three on the wall around the painting (Mitsuba 3 -5% to -8% from the
/// reference; on the painting's block our path tracer at 100 000 samples per pixel gives
/// 0.935 +- 0.006 of the reference, Mitsuba 3 0.92), two on the left of the room (-5%, +6%)
/// and one beside the teapot (-6%), whose pixels seen through the glass
/// [`pt_matches_shared_veach_ajar_through_the_teapot`] judges. Against the reference alone
/// the painting's block was -13% and failed (BDPT at 256 spp also has a heavy tail there:
/// 0.867 of the reference, 0.93 at 2 x 1024 spp). The image mean: -0.9% at depth 11 (-2% at
/// 10, +1% at 12).
#[test]
fn bdpt_matches_shared_veach_ajar() {
    check(&Case {
        name: "veach-ajar",
        mode: Mode::Bdpt,
        size: (1280, 720),
        factor: 16,
        spp: 256,
        max_depth: 11,
        blocks: (10, 5),
        mitsuba3: Some(VEACH_AJAR_MITSUBA3),
    });
}

/// The one block that failed here before the pixels seen through a delta surface were left
/// out, the caustic that the glass egg throws on the table (-10%; R 0.89, G 0.90, B 0.92), is
/// seen through the egg: see [`pt_matches_shared_veach_bidir_through_the_egg`], which judges
/// those pixels with the path tracer and matches the reference there.
#[test]
fn bdpt_matches_shared_veach_bidir() {
    check(&veach_bidir(Mode::Bdpt));
}

#[test]
fn bdpt_matches_shared_veach_mis() {
    check(&Case {
        name: "veach-mis",
        mode: Mode::Bdpt,
        size: (1280, 720),
        factor: 8,
        spp: 256,
        max_depth: 1,
        blocks: (20, 9),
        mitsuba3: None,
    });
}

/// Do two estimates (mean, variance of the mean) of one quantity disagree beyond
/// [`REFERENCE_FLOOR`] of `scale` + [`SIGMAS`] sigma of both? Used to tell where a
/// reference is not a render of its scene's XML ([`Case::mitsuba3`]).
fn apart(a: (f64, f64), b: (f64, f64), scale: f64) -> bool {
    (a.0 - b.0).abs() > REFERENCE_FLOOR * scale + SIGMAS * (a.1 + b.1).sqrt()
}

/// A window of a shared scene's pixels seen through a delta surface, for the path tracer.
struct GlassCase {
    name: &'static str,
    size: (usize, usize),
    factor: usize,
    max_depth: u32,
    /// Our pixels x0..x1, y0..y1; of these, the ones seen through a delta surface count.
    window: (usize, usize, usize, usize),
    /// Path-tracing samples per pixel.
    spp: u64,
    /// As [`Case::mitsuba3`].
    mitsuba3: Option<Mitsuba3>,
}

/// The pixels [`check`] leaves out because they are seen through a delta surface, judged
/// instead by the path tracer with enough samples per pixel for E S D S+ L paths (found
/// there by BSDF sampling that happens to hit the light), against the reference over the
/// same pixels: mean luminance within [`REFERENCE_FLOOR`] + [`SIGMAS`] sigma, sigma from the
/// samples' own variance and the reference's noise ([`reference_noise`]).
fn check_through_delta(case: &GlassCase) {
    let start = Instant::now();
    let dir = classic_scenes().join(case.name);
    let full = read_exr(&dir.join("reference.exr")).unwrap();
    let f = case.factor;
    let (w, h) = (case.size.0 / f, case.size.1 / f);
    let reference = full.downsample(f);
    let (mut scene, _) = mlt::scene::mitsuba::load_scene(&dir.join("scene.xml"), &[]).unwrap();
    scene.set_resolution(w as u32, h as u32);
    let through = through_delta(&scene, 4);
    let (x0, x1, y0, y1) = case.window;
    let pixels: Vec<usize> = (y0..y1)
        .flat_map(|y| (x0..x1).map(move |x| y * w + x))
        .filter(|&p| through[p])
        .collect();
    assert!(
        pixels.len() >= 8,
        "{}: only {} pixels of the window are seen through a delta surface",
        case.name,
        pixels.len()
    );
    let est = pt_pixels(&scene, &pixels, case.spp, case.max_depth);
    let m = pixels.len() as f64;
    let ours = est.iter().map(|e| e.0).sum::<f64>() / m;
    let var_ours = est.iter().map(|e| e.1).sum::<f64>() / (m * m);
    let mut keep = vec![false; w * h];
    for &p in &pixels {
        keep[p] = true;
    }
    let one = Grid::new(w, h, (1, 1), keep);
    let reference_mean = one.means(&luminance(&reference.pixels))[0];
    let reference_var = reference_noise(&full, f, &one)[0];
    // As in [`check`]: where Mitsuba 3 rendering the XML disagrees with the reference
    // beyond both their noise, the XML's own render is the target.
    let mut against = "reference";
    let (mut theirs, mut var_theirs) = (reference_mean, reference_var);
    if let Some(m3) = &case.mitsuba3 {
        let [a, b] = m3.load(w, h);
        let (l1, l2) = (luminance(&a.pixels), luminance(&b.pixels));
        let mean = pixels.iter().map(|&p| (l1[p] + l2[p]) * 0.5).sum::<f64>() / m;
        // Var of the mean of (a + b) / 2 over m independent pixels: sum (a - b)^2 / (4 m^2).
        let var = pixels.iter().map(|&p| (l1[p] - l2[p]).powi(2)).sum::<f64>() / (4.0 * m * m);
        let apart = apart((mean, var), (reference_mean, reference_var), reference_mean);
        eprintln!(
            "{}: Mitsuba 3 ({} spp x 2) gives {mean:.5} over these pixels, the reference \
             {reference_mean:.5} ({:+.4}){}",
            case.name,
            m3.spp,
            mean / reference_mean - 1.0,
            if apart {
                ": not a render of the XML here, judged against Mitsuba 3"
            } else {
                ""
            }
        );
        if apart {
            (theirs, var_theirs, against) = (mean, var, "Mitsuba 3");
        }
    }
    let sigma = (var_ours + var_theirs).sqrt() / theirs;
    let dev = ours / theirs - 1.0;
    let bound = REFERENCE_FLOOR + SIGMAS * sigma;
    eprintln!(
        "{}: {} pixels seen through a delta surface in x {x0}..{x1} y {y0}..{y1} of {w}x{h}, \
         pt {} spp, max depth {}: ours {ours:.5} vs {against} {theirs:.5}, {dev:+.4} / \
         {bound:.4} (sigma {sigma:.4}: ours {:.4}, {against} {:.4}), {:.1} s",
        case.name,
        pixels.len(),
        case.spp,
        case.max_depth,
        var_ours.sqrt() / theirs,
        var_theirs.sqrt() / theirs,
        start.elapsed().as_secs_f64()
    );
    assert!(
        dev.abs() < bound,
        "{}: pixels seen through a delta surface off by {dev:+.4} (bound {bound:.4})",
        case.name
    );
}

/// The caustic that veach-bidir's glass egg throws on the table, seen through the egg: the
/// one region the BDPT test cannot judge (its blocks were 10% and 6% short at 8x8 blocks).
/// Its light is E S D S+ L: camera, egg, table, egg (two to four specular events), lamp.
/// BDPT can sample it only by the camera walk hitting the lamp after the egg (s = 0; every
/// connection would touch a delta vertex), so its estimate there is carried by rare samples:
/// in the five brightest pixels BDPT at 1024 spp gives 0.41, the path tracer at 3 M samples
/// per pixel 0.537 +- 0.022 and the reference 0.566 (path tracing at depth 4: 0.389, at 64:
/// 0.649, so the reference's bounce limit of 5 holds here too). At 400 000 samples per pixel
/// over the 73 pixels of the two blocks seen through the egg: +1.6% against a bound of 17%
/// (sigma 3.3%, 40 s on two cores).
#[test]
fn pt_matches_shared_veach_bidir_through_the_egg() {
    check_through_delta(&GlassCase {
        name: "veach-bidir",
        size: (1024, 1024),
        factor: 8,
        max_depth: 5,
        window: (64, 80, 80, 88),
        spp: 400_000,
        mitsuba3: None,
    });
}

/// The glass teapot of veach-ajar, which [`bdpt_matches_shared_veach_ajar`] leaves out: the
/// reference is 21% darker than Mitsuba 3 rendering the XML over the 49 pixels that see it
/// (Mitsuba 3 +27%, our path tracer +26%), so it is judged against Mitsuba 3. Against the reference
/// our path tracer, BDPT and `veach` all disagreed the same way (the teapot's 8x9 block: pt
/// 0.700 +- 0.006, bdpt 0.696, veach +17%, reference 0.599); its light crosses four glass
/// interfaces (the body is a hollow shell) and the reference fits an XML render with glass
/// that absorbs about 7% per interface, or with three bounces fewer there. What was ruled
/// out on our side before Mitsuba 3 settled it: the winding and vertex normals of both
/// teapot meshes, the wall thickness against the ray offsets (every interface is hit), the
/// shading-normal rejection.
#[test]
fn pt_matches_shared_veach_ajar_through_the_teapot() {
    check_through_delta(&GlassCase {
        name: "veach-ajar",
        size: (1280, 720),
        factor: 16,
        max_depth: 11,
        window: (36, 52, 22, 36),
        spp: 20_000,
        mitsuba3: Some(VEACH_AJAR_MITSUBA3),
    });
}

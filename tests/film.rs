//! The film's single estimator convention, the camera's importance and raster map, thin
//! lens, and textures.

mod common;

use common::*;
use glam::{Vec2, Vec3};
use mlt::color::Rgb;
use mlt::driver::Run;
use mlt::driver::passes;
use mlt::driver::snapshot::SnapshotPlan;
use mlt::film::Film;
use mlt::film::Splat;
use mlt::filter::{Filter, FilterKind};
use mlt::path::Counters;
use mlt::render::Mode;
use mlt::sampler::{Independent, Sampler};
use mlt::scene::Scene;
use mlt::texture::Bitmap;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::sync::atomic::{AtomicU64, Ordering};

fn uniform(rng: &mut Xoshiro256PlusPlus) -> f32 {
    (rng.next_u64() >> 40) as f32 / (1u64 << 24) as f32
}

/// Splatting a constant contribution C at N = spp W H raster points drawn uniformly over the
/// image widened by the filter radius, then scaling by 1/spp, gives C at every pixel, the
/// border included: the same estimator convention as camera samples.
#[test]
fn uniform_splats_give_a_flat_image_for_every_filter() {
    for kind in [FilterKind::Box, FilterKind::Tent, FilterKind::Gaussian] {
        let (w, h, spp) = (24u32, 16u32, 400u32);
        let filter = Filter::new(kind);
        let r = filter.radius;
        let mut film = Film::new(w, h, filter);
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(5);
        // Widened domain area relative to the image: each splat carries that factor.
        let (ww, wh) = (w as f32 + 2.0 * r, h as f32 + 2.0 * r);
        let area_ratio = ww * wh / (w * h) as f32;
        let n = spp * w * h;
        for _ in 0..n {
            let p = Vec2::new(uniform(&mut rng) * ww - r, uniform(&mut rng) * wh - r);
            film.splat(p, Rgb::splat(area_ratio));
        }
        let img = film.image(1.0 / spp as f32);
        let lum: Vec<f64> = img.iter().map(|p| p.luminance() as f64).collect();
        let (mean, se) = mean_se(&lum);
        assert!(
            (mean - 1.0).abs() < 4.0 * se + 1e-3,
            "{kind:?}: mean {mean} se {se}"
        );
        let sd = se * (lum.len() as f64).sqrt();
        for (i, v) in lum.iter().enumerate() {
            assert!(
                (v - 1.0).abs() < 5.0 * sd.max(0.02),
                "{kind:?}: pixel {i} = {v}"
            );
        }
        // The corners see their whole filter too.
        let corners = [
            0,
            (w - 1) as usize,
            ((h - 1) * w) as usize,
            (w * h - 1) as usize,
        ];
        let c: f64 = corners.iter().map(|&i| lum[i]).sum::<f64>() / 4.0;
        assert!(
            (c - 1.0).abs() < 5.0 * sd / 2.0,
            "{kind:?}: corner mean {c}"
        );
    }
}

/// Filters integrate to one. Box and tent are partitions of unity, so one splat's weights
/// sum to exactly 1 anywhere inside; the Gaussian's shifted copies ripple (~2.5%), so there
/// the sum is 1 on average over positions.
#[test]
fn splat_weights_sum_to_one() {
    for kind in [FilterKind::Box, FilterKind::Tent, FilterKind::Gaussian] {
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(9);
        let n = 4000;
        let mut total = 0.0f64;
        for _ in 0..n {
            let mut film = Film::new(9, 9, Filter::new(kind));
            let p = Vec2::new(3.0 + 3.0 * uniform(&mut rng), 3.0 + 3.0 * uniform(&mut rng));
            film.splat(p, Rgb::ONE);
            let s: f32 = film.image(1.0).iter().map(|c| c.r).sum();
            if kind != FilterKind::Gaussian {
                assert!((s - 1.0).abs() < 1e-5, "{kind:?} at {p}: {s}");
            }
            total += s as f64;
        }
        let avg = total / n as f64;
        assert!((avg - 1.0).abs() < 2e-3, "{kind:?}: average sum {avg}");
    }
}

/// A light path reaching a surface point projects onto the pixel whose camera ray hits it;
/// We integrates to one over the image (Veach 8.2.2 normalisation).
#[test]
fn camera_importance_and_raster_map() {
    let scene = load("cornell-box.toml");
    let cam = &scene.camera;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(3);
    for _ in 0..200 {
        let r = Vec2::new(
            uniform(&mut rng) * cam.width as f32,
            uniform(&mut rng) * cam.height as f32,
        );
        let ray = cam.generate_ray(r, Vec2::splat(0.5));
        let Some(hit) = scene.intersect(&ray) else {
            continue;
        };
        let c = cam
            .sample_wi(hit.p, Vec2::splat(0.5), 0.0)
            .expect("visible point connects");
        assert!((c.raster - r).length() < 2e-3, "{r} -> {}", c.raster);
        assert!(c.we > 0.0 && c.pdf > 0.0);
    }
    // Integral of We cos over directions (pinhole): MC over uniform raster positions.
    let n = 20000;
    let mut sum = 0.0f64;
    for _ in 0..n {
        let r = Vec2::new(
            uniform(&mut rng) * cam.width as f32,
            uniform(&mut rng) * cam.height as f32,
        );
        let d = cam.generate_ray(r, Vec2::ZERO).d;
        let (we, _) = cam.we(cam.pos, d, 0.0);
        let (_, pdf_dir) = cam.pdf_we(d);
        sum += (we * d.dot(cam.frame.n) / pdf_dir) as f64;
    }
    let integral = sum / n as f64;
    assert!(
        (integral - 1.0).abs() < 1e-3,
        "integral of We cos = {integral}"
    );
}

/// The furnace holds through a thin lens too (any sensor sees radiance 1 - 0.5^(D+1)).
#[test]
fn thin_lens_furnace() {
    let text = std::fs::read_to_string(scenes_dir().join("furnace.toml"))
        .unwrap()
        .replace(
            "height = 64",
            "height = 64\nlens_radius = 0.2\nfocus_distance = 1.2",
        );
    let scene = scene_from_text("thinlens.toml", &text);
    assert!(scene.features.thin_lens);
    let out = render(&scene, &settings(Mode::Pt, 16, 3, FilterKind::Tent, 21));
    let lum = luminance(&out.pixels);
    let (mean, se) = mean_se(&lum);
    let expected = 1.0 - 0.5f64.powi(4);
    assert!(
        (mean - expected).abs() < 4.0 * se,
        "mean {mean} vs {expected} (se {se})"
    );
    let ray = scene
        .camera
        .generate_ray(Vec2::new(10.0, 20.0), Vec2::new(0.9, 0.1));
    assert!(
        ray.o.distance(scene.camera.pos) > 0.0,
        "lens samples move the origin"
    );
    let back = scene.camera.raster_of_ray(ray.o, ray.d).unwrap();
    assert!((back - Vec2::new(10.0, 20.0)).length() < 1e-2, "{back}");
    let _ = Vec3::ZERO;
}

/// Bitmaps decode sRGB to linear (unless raw) and filter bilinearly with v up.
#[test]
fn bitmap_decoding_and_lookup() {
    let mut img = image::RgbImage::new(2, 2);
    img.put_pixel(0, 0, image::Rgb([255, 0, 0])); // top-left
    img.put_pixel(1, 0, image::Rgb([0, 255, 0]));
    img.put_pixel(0, 1, image::Rgb([0, 0, 255])); // bottom-left
    img.put_pixel(1, 1, image::Rgb([188, 188, 188]));
    let mut bytes = Vec::new();
    img.write_to(
        &mut std::io::Cursor::new(&mut bytes),
        image::ImageFormat::Png,
    )
    .unwrap();
    let b = Bitmap::decode(&bytes, false, std::path::Path::new("t.png")).unwrap();
    // Texel centres: (u, v) = (0.25, 0.75) is the top-left texel (v up).
    assert_eq!(b.lookup(Vec2::new(0.25, 0.75)), Rgb::new(1.0, 0.0, 0.0));
    assert_eq!(b.lookup(Vec2::new(0.25, 0.25)), Rgb::new(0.0, 0.0, 1.0));
    // sRGB 188 is linear 0.5029.
    assert!((b.lookup(Vec2::new(0.75, 0.25)).r - 0.50289).abs() < 1e-4);
    // Halfway between the two left texels: their average.
    let mid = b.lookup(Vec2::new(0.25, 0.5));
    assert!((mid.r - 0.5).abs() < 1e-6 && (mid.b - 0.5).abs() < 1e-6);
    let raw = Bitmap::decode(&bytes, true, std::path::Path::new("t.png")).unwrap();
    assert!((raw.lookup(Vec2::new(0.75, 0.25)).r - 188.0 / 255.0).abs() < 1e-6);
    // Repeats outside [0, 1).
    assert_eq!(
        b.lookup(Vec2::new(1.25, 1.75)),
        b.lookup(Vec2::new(0.25, 0.75))
    );
}

/// The settings of a pt-like pass loop: `spp` passes, or until `time` seconds.
fn pass_run(spp: u32, time: Option<f64>) -> Run {
    Run {
        spp,
        time,
        seed: 7,
        max_depth: 4,
        filter: FilterKind::Box,
        shard: None,
    }
}

/// A snapshot's image holds every pass its time paid for, and is taken at the first pass
/// boundary after its budget: with a clock that reads one second per pass rendered, the
/// snapshot of budget b reads ceil(b) seconds and holds ceil(b) passes, and its image is
/// that of a render of ceil(b) passes. (Before the fix a budget crossed inside a batch
/// of eight was timed at the batch's end but held the image of its first pass.)
#[test]
fn a_snapshot_holds_the_passes_its_time_paid_for() {
    let scene = scene_from_text("plane.toml", POINT_LIGHT_PLANE);
    let pixels = (scene.camera.width * scene.camera.height) as u64;
    let f = |_: &Scene,
             _: Vec2,
             s: &mut Independent,
             _: &mut (),
             _: &mut Counters,
             _: &mut Vec<Splat>| {
        // Multiples of 1/256, whose sums are exact in any order (blocks differ with spp).
        let v = (s.next_1d() * 256.0).floor() / 256.0;
        Rgb::new(v, v * v, 1.0 - v)
    };
    let render_with = |run: &Run, plan: &mut SnapshotPlan| {
        let calls = AtomicU64::new(0);
        let counted = |sc: &Scene,
                       r: Vec2,
                       s: &mut Independent,
                       t: &mut (),
                       c: &mut Counters,
                       o: &mut Vec<Splat>| {
            calls.fetch_add(1, Ordering::Relaxed);
            f(sc, r, s, t, c, o)
        };
        let clock = || (calls.load(Ordering::Relaxed) / pixels) as f64;
        passes::render_clocked(&scene, run, 0, &|_, _| {}, plan, || (), counted, clock)
    };
    let budgets = [2.5, 4.5, 20.5, 30.0];
    let mut plan = SnapshotPlan::new(&budgets);
    let timed = render_with(&pass_run(1000, Some(30.0)), &mut plan);
    assert_eq!(timed.spp_done, 30);
    let snaps = plan.into_snapshots();
    assert_eq!(snaps.len(), budgets.len());
    for s in &snaps {
        let passes = s.samples / pixels;
        assert_eq!(s.seconds, passes as f64, "budget {}: {s:?}", s.budget);
        assert_eq!(s.seconds, s.budget.ceil(), "budget {}", s.budget);
        let fixed = render_with(&pass_run(passes as u32, None), &mut SnapshotPlan::default());
        assert!(
            s.pixels.iter().zip(&fixed.pixels).all(|(a, b)| a == b),
            "budget {}: the snapshot is not the {passes}-pass image",
            s.budget
        );
    }
}

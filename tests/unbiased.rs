//! Unbiasedness against closed forms, judged by the seeds' own noise.
//!
//! An MLT image's mean is the bootstrap's estimate b by construction, so a test of image
//! means cannot see a chain whose stationary law is wrong: it moves light between pixels
//! and keeps the total. These tests compare small pixel regions with their exact expected
//! values instead. Every scene has a closed-form radiance at every point the checked
//! regions see, and the expected value of a pixel under the box filter is the average of
//! that radiance over the pixel's raster square (`film.rs`), integrated numerically here
//! (16 x 16 camera rays per pixel, through `scene.camera`).
//!
//! Per case (scene, estimator, region) each of [`SEEDS`] independent renders (MLT:
//! [`MPP`] mutations per pixel, [`VEACH_MPP`] for veach, [`CHAINS`] chains, [`BOOTSTRAP`]
//! bootstrap samples) gives the ratio
//! (region mean) / (expected region mean); the case fails when the seeds' mean ratio is
//! more than 4 of its own standard errors (from the spread of the seeds' ratios) from 1.
//! Every case prints one table line: `unbiased | scene region estimator | ratio | se | off`.
//!
//! The scenes (all grey, so luminance is the value):
//! - `floor`: a one-sided square emitter (side 0.3, Le 10, reflectance 0) at height 0.4
//!   facing down over a diffuse floor (albedo 0.5), seen from below the emitter (height 0.2,
//!   120 degree field of view) looking straight down: every path is E D L (a plane cannot
//!   light itself; the emitter is black), the radiance is rho Le F with F the
//!   point-to-rectangle form factor, falling to a third towards the image corners.
//! - `oblique`: `floor` seen from beside the emitter, below it, looking down 14 degrees
//!   (60 degree view): the raster-to-floor Jacobian varies over the image, which it does not
//!   under a camera looking straight down at a plane (there a lens perturbation that drops
//!   it goes unnoticed).
//! - `point`: [`POINT_LIGHT_PLANE`], radiance I cos / r^2 rho / pi.
//! - `mirror`: a floor lit like `floor` (emitter of side 1 at height 1) seen in a vertical
//!   mirror (reflectance 0.8) at max depth 2: the checked pixels carry E S D L only (value 0.8 rho Le F at the reflected
//!   floor point; the light is never seen in the mirror there, and the mirror shadows
//!   nothing they see). Longer paths (floor -> mirror -> floor) exist in the scene, so the
//!   depth cap is part of the closed form.
//! - `slab`: the floor seen through a thin vertical glass slab (two parallel faces, ior 1.5)
//!   above the emitter's plane (no light reaches the slab but from the floor, and whatever
//!   the slab reflects or passes upward escapes), max depth 6: the camera ray passes with
//!   weight (1 - R)^2 R^(2k) after 2k internal reflections, k = 0, 1 within the depth cap
//!   (each bounce pair adds 2 to the depth 3 of E S S D L); the radiance scalings of entry
//!   and exit (1 / eta^2, eta^2) cancel. Caustic and multi-chain perturbations never apply
//!   to its paths (E S S D L), so those mixes behave as bidir with rejections.
//!
//! Estimators: `pt` and `bdpt` (controls), `pssmlt`, `mmlt`, `veach` with its default
//! mixture (under `--mutation-select fixed` and `applicable`) and with each ergodic subset
//! (bidir alone; bidir with one other mutation).
//!
//! Last, the glass and mirror Cornell box against a committed BDPT reference, block by
//! block, by a test robust to heavy tails ([`check_against_reference`]).
//!
//! Before the fix of issue 13 (lens subpath points from a per-chain R2 sequence) every
//! `veach default` and `veach bidir=1,lenssubpath=1` case here failed (up to +65 se, the
//! mirror's centre at 1.30 of its closed form) and so did the reference test (median |t|
//! 3.15); the breaks listed in the issue's closing note fail them too.

mod common;

use common::chains::mlt_settings;
use common::closed_form::*;
use common::*;
use glam::{DVec3, Vec2};
use mlt::color::Rgb;
use mlt::filter::FilterKind;
use mlt::image_io::{Image, read_exr, write_exr};
use mlt::pssmlt::{MmltBootstrap, SmallStepKind};
use mlt::render::{Mode, RenderSettings};
use mlt::scene::Scene;
use mlt::veach::params::{ManifoldStart, MutationMix};
use mlt::veach::select::MutationSelect;

/// Independent renders per case.
const SEEDS: u64 = 16;
/// Mutations per pixel of the MLT renders (veach: [`VEACH_MPP`]; its mutations are cheap).
const MPP: u32 = 128;
const VEACH_MPP: u32 = 256;
const CHAINS: usize = 256;
const BOOTSTRAP: usize = 20_000;
/// Samples per pixel of the BDPT control.
const BDPT_SPP: u32 = 64;

/// `MLT_UNBIASED_SCALE=K` multiplies every render's work by K and `MLT_UNBIASED_SEEDS=N`
/// sets the closed-form cases' seeds (measurement runs for tighter figures, e.g. the
/// issue's table; the suite runs at 1 and [`SEEDS`]).
fn work_scale() -> u32 {
    std::env::var("MLT_UNBIASED_SCALE")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(1)
}

/// The materials `floor`, `mirror` and `slab` share: the grey floor (albedo [`RHO`]) and the
/// black one-sided emitter (Le 10).
macro_rules! grey_floor_and_lamp_materials {
    () => {
        r#"[materials.floor]
type = "diffuse"
reflectance = [0.5, 0.5, 0.5]

[materials.lamp]
type = "diffuse"
reflectance = [0.0, 0.0, 0.0]
emission = [10.0, 10.0, 10.0]
"#
    };
}

/// [`LAMP`]: the emitter of side 1 at height 1 facing down, of `mirror` and `slab`.
macro_rules! lamp_of_side_one {
    () => {
        r#"[[shape]]
obj = "../tests/data/rectangle.obj"
material = "lamp"
transform = { scale = 0.5, rotate = [1, 0, 0, 90], translate = [0.0, 1.0, 0.0] }
"#
    };
}

const FLOOR: &str = concat!(
    r#"
[camera]
eye = [0.0, 0.2, 0.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov = 120
width = 32
height = 32

"#,
    grey_floor_and_lamp_materials!(),
    r#"

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "floor"
transform = { scale = 3.0, rotate = [1, 0, 0, -90] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "lamp"
transform = { scale = 0.15, rotate = [1, 0, 0, 90], translate = [0.0, 0.4, 0.0] }
"#
);

/// The camera sits under the emitter (at height 0.5, between it and the floor) and looks
/// at the mirror x = 1.5 (spanning y in [0.05, 0.95], z in [-1, 1]); the upper part of the
/// image sees the floor in the mirror, the lower part the floor directly.
const MIRROR: &str = concat!(
    r#"
[camera]
eye = [0.0, 0.5, 0.0]
look_at = [1.5, 0.2, 0.0]
up = [0.0, 1.0, 0.0]
fov = 30
width = 32
height = 32

"#,
    grey_floor_and_lamp_materials!(),
    r#"

[materials.chrome]
type = "mirror"
reflectance = [0.8, 0.8, 0.8]

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "floor"
transform = { scale = 3.0, rotate = [1, 0, 0, -90] }

"#,
    lamp_of_side_one!(),
    r#"

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "chrome"
transform = { scale = [1.0, 0.45, 1.0], rotate = [0, 1, 0, -90], translate = [1.5, 0.5, 0.0] }
"#
);

/// The camera, above the emitter's plane and beside it, looks down at the floor under the
/// emitter through the slab: its front face x = 2.2 faces the camera (+x), its back face
/// x = 2.15 faces away, both spanning y in [1.05, 1.55], z in [-0.5, 0.5]. The floor ends
/// at x = 1.5, so what the slab reflects towards +x finds nothing.
const SLAB: &str = concat!(
    r#"
[camera]
eye = [2.5, 1.6, 0.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 1.0, 0.0]
fov = 25
width = 32
height = 32

"#,
    grey_floor_and_lamp_materials!(),
    r#"

[materials.glass]
type = "dielectric"
ior = 1.5

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "floor"
transform = { scale = 1.5, rotate = [1, 0, 0, -90] }

"#,
    lamp_of_side_one!(),
    r#"

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "glass"
transform = { scale = [0.5, 0.25, 1.0], rotate = [0, 1, 0, 90], translate = [2.2, 1.3, 0.0] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "glass"
transform = { scale = [0.5, 0.25, 1.0], rotate = [0, 1, 0, -90], translate = [2.15, 1.3, 0.0] }
"#
);

/// `mirror` with the lamp moved to x = -2 and turned to face up, under a mirror ceiling
/// at height 1.5 (reflectance 0.8, facing down): the floor is lit only by the lamp's image
/// in the ceiling (a square of side 1 at height 2, facing down), so the checked pixels,
/// which see the floor in the vertical mirror, carry E S D S L only (max depth 3): a
/// specular vertex on both sides of the diffuse one, the manifold perturbation's form. The
/// floor points they see have x > -0.5, where the lamp itself shadows nothing of its image.
const MIRRORS: &str = concat!(
    r#"
[camera]
eye = [0.0, 0.5, 0.0]
look_at = [1.5, 0.2, 0.0]
up = [0.0, 1.0, 0.0]
fov = 30
width = 32
height = 32

"#,
    grey_floor_and_lamp_materials!(),
    r#"

[materials.chrome]
type = "mirror"
reflectance = [0.8, 0.8, 0.8]

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "floor"
transform = { scale = 3.0, rotate = [1, 0, 0, -90] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "lamp"
transform = { scale = 0.5, rotate = [1, 0, 0, -90], translate = [-2.0, 1.0, 0.0] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "chrome"
transform = { scale = 3.0, rotate = [1, 0, 0, 90], translate = [0.0, 1.5, 0.0] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "chrome"
transform = { scale = [1.0, 0.45, 1.0], rotate = [0, 1, 0, -90], translate = [1.5, 0.5, 0.0] }
"#
);

const RHO: f64 = 0.5;
/// The emitter of `floor`.
const FLOOR_LAMP: SquareLight = SquareLight {
    cx: 0.0,
    cz: 0.0,
    half: 0.15,
    height: 0.4,
    le: 10.0,
};
/// The emitter of `mirror` and `slab`.
const LAMP: SquareLight = SquareLight {
    cx: 0.0,
    cz: 0.0,
    half: 0.5,
    height: 1.0,
    le: 10.0,
};

/// The floor y = 0 of half-size `half` hit by the ray, lit by `lamp`; `None` when the ray
/// misses it or passes through the emitter's square first.
fn lit_floor(lamp: &SquareLight, o: DVec3, d: DVec3, half: f64) -> Option<f64> {
    if let Some(t) = hit_plane(o, d, 1, lamp.height) {
        let q = o + t * d;
        let blocked = (q.x - lamp.cx).abs() <= lamp.half && (q.z - lamp.cz).abs() <= lamp.half;
        if blocked {
            return None;
        }
    }
    let p = o + hit_plane(o, d, 1, 0.0)? * d;
    (p.x.abs() <= half && p.z.abs() <= half).then(|| lamp.floor_radiance(p, RHO))
}

fn floor_radiance(o: DVec3, d: DVec3) -> f64 {
    lit_floor(&FLOOR_LAMP, o, d, 3.0).expect("the checked pixels see the lit floor")
}

fn point_radiance(o: DVec3, d: DVec3) -> f64 {
    let p = o + hit_plane(o, d, 1, 0.0).expect("floor") * d;
    assert!(p.x.abs() <= 10.0 && p.z.abs() <= 10.0);
    point_light_radiance(p, DVec3::new(0.3, 1.0, -0.2), 4.0, RHO)
}

const MIRROR_R: f64 = 0.8;

fn mirror_radiance(o: DVec3, d: DVec3) -> f64 {
    let q = o + hit_plane(o, d, 0, 1.5).expect("towards the mirror") * d;
    assert!(
        q.y >= 0.05 && q.y <= 0.95 && q.z.abs() <= 1.0,
        "the checked pixels see the mirror ({q})"
    );
    let r = DVec3::new(-d.x, d.y, d.z);
    assert!(r.y < 0.0, "the mirror shows the floor");
    let p = q + hit_plane(q, r, 1, 0.0).unwrap() * r;
    MIRROR_R
        * lit_floor(&LAMP, q, r, 3.0)
            .unwrap_or_else(|| panic!("the floor in the mirror is lit ({q} {p})"))
}

/// The lamp of `mirrors` as its image in the ceiling sees the floor.
const MIRRORS_IMAGE: SquareLight = SquareLight {
    cx: -2.0,
    cz: 0.0,
    half: 0.5,
    height: 2.0,
    le: 10.0,
};

fn mirrors_radiance(o: DVec3, d: DVec3) -> f64 {
    let q = o + hit_plane(o, d, 0, 1.5).expect("towards the mirror") * d;
    assert!(
        q.y >= 0.05 && q.y <= 0.95 && q.z.abs() <= 1.0,
        "the checked pixels see the mirror ({q})"
    );
    let r = DVec3::new(-d.x, d.y, d.z);
    assert!(r.y < 0.0, "the mirror shows the floor");
    let p = q + hit_plane(q, r, 1, 0.0).unwrap() * r;
    // The segment from the image (x in [-2.5, -1.5], height 2) to p crosses the lamp's
    // height 1 at its midpoint, clear of the lamp (x in [-2.5, -1.5]) when p.x > -0.5.
    assert!(
        p.x > -0.5 && p.x.abs() <= 3.0 && p.z.abs() <= 3.0,
        "an unshadowed floor point ({p})"
    );
    MIRROR_R * MIRROR_R * MIRRORS_IMAGE.floor_radiance(p, RHO)
}

const SLAB_DEPTH: u32 = 6;
const ETA: f64 = 1.5;

fn slab_radiance(o: DVec3, d: DVec3) -> f64 {
    let in_face = |p: DVec3| p.y >= 1.05 && p.y <= 1.55 && p.z.abs() <= 0.5;
    let (front, back) = (2.2, 2.15);
    let p = o + hit_plane(o, d, 0, front).expect("towards the slab") * d;
    assert!(in_face(p), "the checked pixels see the slab ({p})");
    let r = fresnel_dielectric(-d.x, ETA);
    let mut dt = refract(d, DVec3::X, ETA);
    let mut p = p;
    let mut sum = 0.0;
    // E S S D L has depth 3; each pair of internal reflections adds 2.
    let mut k = 0;
    while 3 + 2 * k <= SLAB_DEPTH {
        p += hit_plane(p, dt, 0, back).expect("inside") * dt;
        assert!(in_face(p), "an internal path leaves the slab's faces ({p})");
        // Leaving: the same direction as the camera ray (parallel faces).
        let out = refract(dt, DVec3::X, 1.0 / ETA);
        assert!((out - d).length() < 1e-9);
        let w = (1.0 - r).powi(2) * r.powi(2 * k as i32);
        sum += w * lit_floor(&LAMP, p, out, 1.5).expect("the floor through the slab is lit");
        // Reflect at the back face and at the front face.
        dt.x = -dt.x;
        p += hit_plane(p, dt, 0, front).expect("inside") * dt;
        assert!(in_face(p), "an internal path leaves the slab's faces ({p})");
        dt.x = -dt.x;
        k += 1;
    }
    sum
}

/// A scene, its depth cap, the regions checked and their expected means.
struct Setup {
    name: &'static str,
    scene: Scene,
    max_depth: u32,
    regions: Vec<(Region, f64)>,
    /// Samples per pixel of each of [`check_against_bdpt`]'s BDPT renders.
    reference_spp: u32,
}

fn setup(
    name: &'static str,
    text: &str,
    max_depth: u32,
    regions: &[Region],
    radiance: &dyn Fn(DVec3, DVec3) -> f64,
) -> Setup {
    let scene = scene_from_text(&format!("unbiased-{name}.toml"), text);
    let regions = regions
        .iter()
        .map(|r| (*r, region_expectation(&scene, r, radiance)))
        .collect();
    Setup {
        name,
        scene,
        max_depth,
        regions,
        reference_spp: BDPT_REFERENCE_SPP,
    }
}

const fn region(name: &'static str, x0: u32, y0: u32) -> Region {
    Region {
        name,
        x0,
        y0,
        size: 4,
    }
}

fn floor() -> Setup {
    let regions = [
        region("centre", 14, 14),
        region("corner", 2, 2),
        region("side", 26, 14),
    ];
    setup("floor", FLOOR, 4, &regions, &floor_radiance)
}

/// `floor` seen obliquely (from beside the emitter, below it, looking down 14 degrees at
/// the point under it): the raster-to-floor Jacobian varies over the image, as it does not
/// under a camera that looks straight down at a plane, so a lens perturbation or lens
/// subpath that got it wrong would show here.
fn floor_oblique() -> Setup {
    let text = FLOOR.replace(
        "eye = [0.0, 0.2, 0.0]\nlook_at = [0.0, 0.0, 0.0]\nup = [0.0, 0.0, -1.0]\nfov = 120",
        "eye = [0.6, 0.15, 0.0]\nlook_at = [0.0, 0.0, 0.0]\nup = [0.0, 1.0, 0.0]\nfov = 60",
    );
    assert_ne!(text, FLOOR, "camera replaced");
    let regions = [
        region("centre", 14, 14),
        region("near", 14, 27),
        region("right", 26, 20),
    ];
    setup("oblique", &text, 4, &regions, &floor_radiance)
}

fn point() -> Setup {
    let regions = [
        region("centre", 14, 14),
        region("corner", 2, 26),
        region("side", 20, 4),
    ];
    setup("point", POINT_LIGHT_PLANE, 4, &regions, &point_radiance)
}

fn mirror() -> Setup {
    let regions = [
        region("centre", 14, 14),
        region("high", 14, 11),
        region("left", 3, 17),
    ];
    setup("mirror", MIRROR, 2, &regions, &mirror_radiance)
}

fn mirrors() -> Setup {
    let regions = [
        region("centre", 14, 14),
        region("low", 14, 17),
        region("left", 3, 17),
    ];
    setup("mirrors", MIRRORS, 3, &regions, &mirrors_radiance)
}

/// `mirrors` with a rough ceiling (GGX, alpha 0.05, reflectance 0.8): the checked pixels
/// carry E S D G L, whose glossy vertex the manifold perturbation can walk as specular
/// (`--manifold-glossy on`). No closed form: the expectation is BDPT's over seeds (an
/// estimator the closed-form cases hold unbiased), see [`check_against_bdpt`].
fn rough_mirrors() -> Setup {
    let ceiling = "material = \"chrome\"\ntransform = { scale = 3.0, rotate = [1, 0, 0, 90]";
    rough_variant("rough", &[(ceiling, ceiling.replace("chrome", "rough"))])
}

/// `mirrors` with each `(from, to)` of `edits` made (each must be found) and [`ROUGH`]
/// added, checked in the mirrors' three regions against BDPT's expectation.
fn rough_variant(name: &'static str, edits: &[(&str, String)]) -> Setup {
    let text = mirrors_with(name, edits);
    let regions = [
        region("centre", 14, 14),
        region("low", 14, 17),
        region("left", 3, 17),
    ];
    setup(name, &(text + ROUGH), 3, &regions, &|_, _| 1.0)
}

/// [`MIRRORS`] with each `(from, to)` of `edits` made (each must be found).
fn mirrors_with(name: &str, edits: &[(&str, String)]) -> String {
    let mut text = MIRRORS.to_string();
    for (from, to) in edits {
        assert!(text.contains(from), "{name}: {from} in the mirrors scene");
        text = text.replace(from, to);
    }
    text
}

/// A rough conductor named `rough` (GGX, alpha 0.05, reflectance 0.8) for the `mirrors`
/// variants.
const ROUGH: &str = r#"
[materials.rough]
type = "roughconductor"
metal = "none"
reflectance = [0.8, 0.8, 0.8]
distribution = "ggx"
alpha = 0.05
"#;

/// `mirrors` with the wall mirror the checked pixels see made rough: they carry E G D S L,
/// whose glossy vertex sits on the eye side of the diffuse one (the manifold perturbation
/// retraces it at its offset and walks the ceiling's specular chain). BDPT's expectation.
fn rough_wall() -> Setup {
    rough_variant("wall", &[(WALL, WALL.replace("chrome", "rough"))])
}

/// The wall mirror's shape in [`MIRRORS`].
const WALL: &str = "material = \"chrome\"\ntransform = { scale = [1.0, 0.45, 1.0]";

/// [`rough_wall`] with the lamp turned down onto the floor (and so away from the ceiling):
/// the checked pixels carry E G D L, whose light chain is empty (the perturbation connects
/// the new diffuse vertex to the lamp).
fn rough_wall_lit() -> Setup {
    let lamp = "rotate = [1, 0, 0, -90], translate = [-2.0, 1.0, 0.0]";
    let edits = [
        (WALL, WALL.replace("chrome", "rough")),
        (lamp, lamp.replace("-90", "90")),
    ];
    rough_variant("walllit", &edits)
}

/// A lamp facing down at height 0.3 lights the floor; a grey panel facing up (height 0.5,
/// x in [1, 2.5], z in [-0.5, 0.5], beside the lamp) sees the floor only in the mirror
/// ceiling at height 1.5, and the camera looks down at the panel. The panel cannot see the
/// floor (below its plane), the lamp (which emits downwards) or the lamp's image (which
/// emits upwards), so at three bounces every path the checked pixels carry is L D S D E:
/// from the light, the light start's form with an empty light chain (b the floor point,
/// x_k the panel point), and the eye start's. The regions run from the panel's end nearest
/// the lamp to its far end, where G(b <-> x_k) through the ceiling differs most. BDPT's
/// expectation.
fn periscope() -> Setup {
    let regions = [
        region("near", 14, 26),
        region("centre", 14, 14),
        region("far", 14, 2),
    ];
    let camera = "eye = [0.0, 0.5, 0.0]\nlook_at = [1.5, 0.2, 0.0]\nup = [0.0, 1.0, 0.0]\nfov = 30";
    let lamp = "scale = 0.5, rotate = [1, 0, 0, -90], translate = [-2.0, 1.0, 0.0]";
    let wall = format!("{WALL}, rotate = [0, 1, 0, -90], translate = [1.5, 0.5, 0.0] }}");
    let edits = [
        (
            camera,
            "eye = [1.75, 1.3, 0.0]\nlook_at = [1.75, 0.5, 0.0]\n\
             up = [1.0, 0.0, 0.0]\nfov = 70"
                .into(),
        ),
        (
            lamp,
            "scale = 0.25, rotate = [1, 0, 0, 90], translate = [0.0, 0.3, 0.0]".into(),
        ),
        (
            &wall,
            "material = \"floor\"\ntransform = { scale = [0.75, 0.5, 1.0], \
             rotate = [1, 0, 0, -90], translate = [1.75, 0.5, 0.0] }"
                .into(),
        ),
    ];
    // A quarter of the usual BDPT work: its standard error (2%) is still under half the
    // chains' (4-5%).
    Setup {
        reference_spp: BDPT_REFERENCE_SPP / 4,
        ..setup(
            "periscope",
            &mirrors_with("periscope", &edits),
            3,
            &regions,
            &|_, _| 1.0,
        )
    }
}

/// [`check`] with the expectation from [`BDPT_SEEDS`] BDPT renders of [`BDPT_REFERENCE_SPP`]
/// each (computed once per test process and setup): a region fails when the two estimates' difference is more than 4 standard errors
/// of the difference (both estimates' seed spreads).
fn check_against_bdpt(setup: fn() -> Setup, est: Estimator) {
    let su = setup();
    let means = |e: Estimator, seeds: u64, base: u64| {
        let v = region_means(&su, seeds, |k| {
            let mut s = e.settings(su.max_depth, base + 7919 * k);
            if matches!(e, Estimator::Bdpt) {
                s.spp = su.reference_spp;
            }
            s
        });
        v.iter().map(|x| mean_se(x)).collect::<Vec<_>>()
    };
    // One expectation per setup, computed by the first test that needs it.
    type Cell = std::sync::Arc<std::sync::OnceLock<Vec<(f64, f64)>>>;
    static REFERENCES: std::sync::Mutex<Vec<(&'static str, Cell)>> =
        std::sync::Mutex::new(Vec::new());
    let cell = {
        let mut all = REFERENCES.lock().expect("no test panicked holding it");
        match all.iter().find(|(name, _)| *name == su.name) {
            Some((_, c)) => c.clone(),
            None => {
                all.push((su.name, Cell::default()));
                all.last().expect("pushed").1.clone()
            }
        }
    };
    let reference = cell.get_or_init(|| means(Estimator::Bdpt, BDPT_SEEDS, 5000));
    let tested = means(est, SEEDS, 1000);
    let lines = su.regions.iter().zip(reference).zip(&tested);
    judge(lines.map(|(((r, _), (mr, ser)), (m, se))| {
        let off = (m - mr) / (se * se + ser * ser).sqrt();
        let line = format!(
            "unbiased | {:<6} {:<6} {:<26} | bdpt {mr:.4} (se {ser:.4}) | ratio {:.4} | se {:.4} | {off:+6.1} se",
            su.name,
            r.name,
            est.name(),
            m / mr,
            se / mr,
        );
        (line, off)
    }));
}

/// Each region's mean over `seeds` renders of `su` (render k by `settings(k)`), per
/// region a value per seed; no render may discard a non-finite sample or, in an MLT mode,
/// fail to replay.
fn region_means(su: &Setup, seeds: u64, settings: impl Fn(u64) -> RenderSettings) -> Vec<Vec<f64>> {
    let w = su.scene.camera.width as usize;
    let mut v = vec![Vec::new(); su.regions.len()];
    for k in 0..seeds {
        let out = render(&su.scene, &settings(k));
        assert_eq!(out.counters.nonfinite, 0);
        if let Some(m) = &out.mlt {
            assert_eq!(m.replay_mismatches, 0);
        }
        let lum = luminance(&out.pixels);
        for (j, (r, _)) in su.regions.iter().enumerate() {
            v[j].push(r.mean(&lum, w));
        }
    }
    v
}

/// Print every region's line (with its offset in standard errors, `off`), and fail listing
/// those more than 4 standard errors off.
fn judge(lines: impl Iterator<Item = (String, f64)>) {
    let mut failed = Vec::new();
    for (line, off) in lines {
        let bad = off.abs() > 4.0;
        let line = if bad { format!("{line} | FAIL") } else { line };
        eprintln!("{line}");
        if bad {
            failed.push(line);
        }
    }
    assert!(failed.is_empty(), "biased:\n{}", failed.join("\n"));
}

/// The BDPT expectation of [`check_against_bdpt`]: its seeds and samples per pixel.
const BDPT_SEEDS: u64 = 16;
const BDPT_REFERENCE_SPP: u32 = 1024;

fn slab() -> Setup {
    let regions = [region("centre", 14, 14), region("low", 14, 24)];
    setup("slab", SLAB, SLAB_DEPTH, &regions, &slab_radiance)
}

/// The estimators under test: BDPT (the control), the two primary-sample-space MLTs, and
/// Veach's MLT with a mutation mixture (`None`: the default mix).
#[derive(Clone, Copy, Debug)]
enum Estimator {
    Pt,
    Bdpt,
    Pssmlt,
    /// mmlt with the single-strategy bootstrap (`--mmlt-bootstrap single`).
    Mmlt,
    /// mmlt with its default all-strategies (BDPT) bootstrap.
    MmltBdpt,
    Veach(Option<&'static str>),
    /// A Veach mixture (`None`: the default) with `--manifold-glossy on`.
    VeachGlossy(Option<&'static str>),
    /// The default mixture with `--mutation-select applicable`.
    VeachApplicable,
    /// A Veach mixture (`None`: the default) with the manifold perturbation's starts
    /// (`--manifold-start`).
    VeachStart(Option<&'static str>, ManifoldStart),
    /// mmlt (all-strategies bootstrap) with a gradient-informed small step
    /// (`--small-step h2mc` or `langevin`, issue 30) at `--small-step-scale`: large enough
    /// here that the steps are shaped by the derivatives (at the default H2MC's prior,
    /// sigma = 0.01, outweighs these smooth scenes' Hessians and the step is isotropic,
    /// symmetric, and blind to a wrong proposal density).
    MmltStep(SmallStepKind, f32),
    /// The fused chain: `--fused-mix` primary-sample steps with the given Veach mixture
    /// (`None`: the defaults; `Some("pss=1")`: primary-sample steps alone, which keep each
    /// chain at its start depth).
    Fused(Option<&'static str>),
}

impl Estimator {
    fn name(self) -> String {
        match self {
            Estimator::Pt => "pt".into(),
            Estimator::Bdpt => "bdpt".into(),
            Estimator::Pssmlt => "pssmlt".into(),
            Estimator::Mmlt => "mmlt single bootstrap".into(),
            Estimator::MmltBdpt => "mmlt bdpt bootstrap".into(),
            Estimator::MmltStep(k, scale) => format!("mmlt {} x{scale}", k.name()),
            Estimator::Veach(None) => "veach default".into(),
            Estimator::Veach(Some(m)) => format!("veach {m}"),
            Estimator::VeachApplicable => "veach applicable".into(),
            Estimator::VeachGlossy(None) => "veach default glossy".into(),
            Estimator::VeachGlossy(Some(m)) => format!("veach {m} glossy"),
            Estimator::VeachStart(m, start) => {
                format!("veach {} start {start:?}", m.unwrap_or("default"))
            }
            Estimator::Fused(None) => "fused default".into(),
            Estimator::Fused(Some(m)) => format!("fused {m}"),
        }
    }

    fn settings(self, max_depth: u32, seed: u64) -> RenderSettings {
        let mlt = |mode| {
            let mut s = mlt_settings(mode, MPP * work_scale(), max_depth, seed, CHAINS, BOOTSTRAP);
            s.metropolis.keep_groups = false;
            s
        };
        match self {
            Estimator::Pt => settings(
                Mode::Pt,
                BDPT_SPP * work_scale(),
                max_depth,
                FilterKind::Box,
                seed,
            ),
            Estimator::Bdpt => settings(
                Mode::Bdpt,
                BDPT_SPP * work_scale(),
                max_depth,
                FilterKind::Box,
                seed,
            ),
            Estimator::Pssmlt => mlt(Mode::Pssmlt),
            Estimator::Mmlt => {
                let mut s = mlt(Mode::Mmlt);
                s.pssmlt.mmlt_bootstrap = MmltBootstrap::Single;
                s
            }
            Estimator::MmltBdpt => {
                let mut s = mlt(Mode::Mmlt);
                s.pssmlt.mmlt_bootstrap = MmltBootstrap::Bdpt;
                // A BDPT sample evaluates every strategy: a tenth as many cost about the same.
                s.metropolis.bootstrap = BOOTSTRAP / 10;
                s
            }
            Estimator::MmltStep(kind, scale) => {
                let mut s = Estimator::MmltBdpt.settings(max_depth, seed);
                s.pssmlt.small_step = kind;
                s.pssmlt.small_step_scale = scale;
                s
            }
            Estimator::Veach(mix) => {
                let mut s = mlt(Mode::Veach);
                s.spp = VEACH_MPP * work_scale();
                if let Some(m) = mix {
                    s.veach.mutations = MutationMix::parse(m).unwrap();
                }
                s
            }
            Estimator::VeachApplicable => {
                let mut s = Estimator::Veach(None).settings(max_depth, seed);
                s.veach.mutation_select = MutationSelect::Applicable;
                s
            }
            Estimator::VeachGlossy(mix) => {
                let mut s = Estimator::Veach(mix).settings(max_depth, seed);
                s.veach.manifold_glossy = true;
                // Twice the work: a dropped Jacobian of the offsets moves the low region by
                // 20%, which one unit resolves at about 4 se.
                s.spp *= 2;
                s
            }
            Estimator::Fused(mix) => {
                let mut s = Estimator::Veach(mix).settings(max_depth, seed);
                s.mode = Mode::Fused;
                s
            }
            Estimator::VeachStart(mix, start) => {
                let mut s = Estimator::Veach(mix).settings(max_depth, seed);
                s.veach.manifold_start = start;
                s
            }
        }
    }
}

/// Render the setup [`SEEDS`] times and judge every region by the seeds' own standard
/// error; print a table line per region, fail listing the regions off by more than 4 se.
fn check(setup: fn() -> Setup, est: Estimator) {
    let su = setup();
    let seeds = std::env::var("MLT_UNBIASED_SEEDS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(SEEDS);
    let means = region_means(&su, seeds, |k| est.settings(su.max_depth, 1000 + 7919 * k));
    judge(su.regions.iter().zip(&means).map(|((r, e), v)| {
        let ratios: Vec<f64> = v.iter().map(|m| m / e).collect();
        let (m, se) = mean_se(&ratios);
        let off = (m - 1.0) / se;
        let line = format!(
            "unbiased | {:<6} {:<6} {:<26} | expected {e:.4} | ratio {m:.4} | se {se:.4} | {off:+6.1} se",
            su.name,
            r.name,
            est.name(),
        );
        (line, off)
    }));
}

macro_rules! cases {
    ($scene:ident { $($test:ident => $est:expr),* $(,)? }) => {
        mod $scene {
            use super::*;
            $(
                #[test]
                fn $test() {
                    check(super::$scene, $est);
                }
            )*
        }
    };
}

/// The ergodic mixtures every scene runs (the bidirectional mutation alone is ergodic;
/// each other mutation is added to it alone), and the controls.
macro_rules! all_cases {
    ($scene:ident { $($extra:ident => $est:expr),* $(,)? }) => {
        cases!($scene {
            pt => Estimator::Pt,
            bdpt => Estimator::Bdpt,
            pssmlt => Estimator::Pssmlt,
            mmlt => Estimator::Mmlt,
            mmlt_bdpt => Estimator::MmltBdpt,
            veach_default => Estimator::Veach(None),
            veach_applicable => Estimator::VeachApplicable,
            veach_bidir => Estimator::Veach(Some("bidir=1")),
            veach_bidir_lens => Estimator::Veach(Some("bidir=1,lens=1")),
            veach_bidir_caustic => Estimator::Veach(Some("bidir=1,caustic=1")),
            veach_bidir_lenssubpath => Estimator::Veach(Some("bidir=1,lenssubpath=1")),
            fused_default => Estimator::Fused(None),
            fused_pss => Estimator::Fused(Some("pss=1")),
            $($extra => $est,)*
        });
    };
}

// The manifold perturbation's closed form (E S D S L; issue 29): the bidirectional mutation
// alone (ergodic: its eye subpath can hit the lamp's image), with the manifold
// perturbation from each end, and the default mixture (manifold 0.05 in it, from either
// end since the light start; also with the eye start alone, the default before it).
cases!(mirrors {
    bdpt => Estimator::Bdpt,
    veach_bidir => Estimator::Veach(Some("bidir=1")),
    veach_bidir_manifold => Estimator::VeachStart(Some("bidir=1,manifold=1"), ManifoldStart::Eye),
    veach_default => Estimator::Veach(None),
    // From the light end (`--manifold-start`): the ceiling's chain retraced from the turned
    // lamp direction, the wall mirror's walked to the lens (the image point moves).
    veach_bidir_manifold_light => Estimator::VeachStart(Some("bidir=1,manifold=1"), ManifoldStart::Light),
    veach_default_eye => Estimator::VeachStart(None, ManifoldStart::Eye),
});

// The manifold perturbation through a glossy vertex (`--manifold-glossy on`, E S D G L),
// against BDPT: alone with the bidirectional mutation, and in the default mixture.
mod rough_mirrors {
    use super::*;
    #[test]
    fn veach_bidir_manifold_glossy() {
        check_against_bdpt(
            super::rough_mirrors,
            Estimator::VeachGlossy(Some("bidir=1,manifold=1")),
        );
    }
    #[test]
    fn veach_default_glossy() {
        check_against_bdpt(super::rough_mirrors, Estimator::VeachGlossy(None));
    }
}

// Glossy vertices on the eye side: the wall seen through is rough (E G D S L), and with the
// lamp on the floor (E G D L, an empty light chain).
mod rough_wall {
    use super::*;
    #[test]
    fn veach_bidir_manifold_glossy() {
        check_against_bdpt(
            super::rough_wall,
            Estimator::VeachGlossy(Some("bidir=1,manifold=1")),
        );
    }
    #[test]
    fn veach_default_glossy() {
        check_against_bdpt(super::rough_wall, Estimator::VeachGlossy(None));
    }
    #[test]
    fn lit_veach_bidir_manifold_glossy() {
        check_against_bdpt(
            super::rough_wall_lit,
            Estimator::VeachGlossy(Some("bidir=1,manifold=1")),
        );
    }
}

// The manifold perturbation from the light end (`--manifold-start`) with a diffuse x_k
// (L D S D E): both starts in the default mixture. (Alone with the bidirectional mutation
// the light start cannot move the image point here, so the seeds' spread is the
// bidirectional mutation's, 11-13%: the `mirrors` case above is the one with power, and
// `--check` covers this form, `tests/veach.rs`.)
mod periscope {
    use super::*;
    #[test]
    fn veach_default_both() {
        check_against_bdpt(
            super::periscope,
            Estimator::VeachStart(None, ManifoldStart::Both),
        );
    }
}

/// `--check` on `rough_mirrors` with `--manifold-glossy on`: every manifold proposal's
/// acceptance recomputed apart, the offsets' Jacobian by differences of the check's own
/// bend and G_gen by turned rays that keep the offsets (`src/veach/check/manifold.rs`): no
/// mismatch, and most proposals walk a glossy vertex. (Break: the Jacobian dropped from Q,
/// 5,690 of 15,225 mismatch.)
#[test]
fn check_covers_the_glossy_manifold_perturbation() {
    let (c, m, manifold) = manifold_checked(&rough_mirrors());
    assert_eq!(
        (c.mismatches, c.unchecked, c.zero_reverse),
        (0, 0, 0),
        "{c:?}"
    );
    assert!(m.checked > 10_000, "{m:?}");
    assert!(manifold.glossy_chains * 10 > m.checked * 8, "{manifold:?}");
}

/// `--check` on the rough-wall scenes: the glossy vertex on the eye side retraced at its
/// offset, its Jacobian by differences of the check's own bend, the connection of an empty
/// light chain by its G, and the decisions' probabilities (the wall's and the floor's): no
/// mismatch, and a quarter of the proposals at least hold the glossy eye vertex (the others
/// are the pixels that see the floor directly), in the lit scene as connections.
#[test]
fn check_covers_glossy_eye_chains() {
    for (su, connections) in [(rough_wall(), false), (rough_wall_lit(), true)] {
        let (c, m, manifold) = manifold_checked(&su);
        assert_eq!((c.mismatches, c.zero_reverse), (0, 0), "{c:?}");
        assert!(m.checked > 5_000, "{m:?}");
        let (glossy, connected) = (manifold.glossy_chains, manifold.connections);
        assert!(glossy * 4 > m.checked, "{manifold:?}");
        assert_eq!(connected * 4 > m.checked, connections, "{manifold:?}");
    }
}

/// A `--check` render of `su` by bidir=0.5, manifold=0.5 with `--manifold-glossy on` (64
/// mutations per pixel, 1,024 chains, seed 1): the check's figures, the manifold
/// perturbation's share of them, and its own stats.
fn manifold_checked(
    su: &Setup,
) -> (
    mlt::veach::stats::CheckStats,
    mlt::veach::stats::MutationCheck,
    mlt::veach::stats::ManifoldStats,
) {
    let est = Estimator::VeachGlossy(Some("bidir=0.5,manifold=0.5"));
    let mut s = est.settings(su.max_depth, 1);
    (s.veach.check, s.spp, s.metropolis.chains) = (true, 64, 1024);
    let out = render(&su.scene, &s);
    let v = out.veach.as_ref().expect("veach stats");
    let c = v.check.expect("check ran");
    let m = c.of(mlt::veach::params::Mutation::Manifold);
    eprintln!(
        "{}: {} manifold proposals checked, {:?}, max relative error {:.1e}",
        su.name, m.checked, v.manifold, m.max_relative_error
    );
    (c, m, v.manifold)
}

all_cases!(floor {
    mmlt_h2mc => Estimator::MmltStep(SmallStepKind::H2mc, 10.0),
    mmlt_langevin => Estimator::MmltStep(SmallStepKind::Langevin, 5.0),
});
all_cases!(floor_oblique {});
all_cases!(point {});
// The gradient steps (issue 30) on three of the five: a diffuse floor, a mirror (delta
// vertices the replay follows), a glass slab (refraction); the point light and the oblique
// floor add no kind of vertex (`tests/replay.rs` covers the point light).
all_cases!(mirror {
    mmlt_h2mc => Estimator::MmltStep(SmallStepKind::H2mc, 10.0),
    mmlt_langevin => Estimator::MmltStep(SmallStepKind::Langevin, 5.0),
});
// Multi-chain applies only with delta surfaces and depth >= 4: here alone.
all_cases!(slab {
    veach_bidir_multichain => Estimator::Veach(Some("bidir=1,multichain=1")),
    mmlt_h2mc => Estimator::MmltStep(SmallStepKind::H2mc, 10.0),
    mmlt_langevin => Estimator::MmltStep(SmallStepKind::Langevin, 5.0),
});

/// The closed forms themselves: the form factor against a midpoint quadrature of
/// cos cos / (pi r^2) over the emitter, and the scenes' first hits along the checked
/// pixels' centre rays against the renderer's own intersection (so the geometry the
/// expected values assume is the scene's).
#[test]
fn closed_forms_match_quadrature_and_scene_geometry() {
    let n = 400;
    for p in [
        DVec3::ZERO,
        DVec3::new(0.3, 0.0, -0.2),
        DVec3::new(1.7, 0.0, 0.4),
    ] {
        let mut s = 0.0;
        for k in 0..n * n {
            let x = -0.5 + ((k % n) as f64 + 0.5) / n as f64;
            let z = -0.5 + ((k / n) as f64 + 0.5) / n as f64;
            let d = DVec3::new(x, 1.0, z) - p;
            let r2 = d.length_squared();
            s += (d.y * d.y / r2) / (std::f64::consts::PI * r2);
        }
        let f = s / (n * n) as f64;
        let closed = LAMP.floor_radiance(p, 1.0) / LAMP.le;
        assert!(closed > 0.0);
        assert!((closed / f - 1.0).abs() < 1e-4, "at {p}: {closed} vs {f}");
    }
    // The first surface along the centre ray of every checked pixel.
    let first = |s: &Setup, expect: &dyn Fn(DVec3, DVec3) -> (&'static str, DVec3)| {
        for (r, _) in &s.regions {
            for (x, y) in r.pixels() {
                let raster = Vec2::new(x as f32 + 0.5, y as f32 + 0.5);
                let ray = s.scene.camera.generate_ray(raster, Vec2::ZERO);
                let hit = s.scene.intersect(&ray).expect("a hit");
                let name = &s.scene.materials[hit.material as usize].name;
                let (o, d) = camera_ray(&s.scene, raster);
                let (want, at) = expect(o, d);
                let p = hit.p.as_dvec3() / s.scene.scale as f64;
                assert_eq!(name, want, "{} ({x}, {y})", s.name);
                assert!(
                    (p - at).length() < 1e-4,
                    "{} ({x}, {y}): {p} vs {at}",
                    s.name
                );
            }
        }
    };
    let on =
        |axis: usize, c: f64| move |o: DVec3, d: DVec3| o + hit_plane(o, d, axis, c).unwrap() * d;
    first(&floor(), &|o, d| ("floor", on(1, 0.0)(o, d)));
    first(&point(), &|o, d| ("grey", on(1, 0.0)(o, d)));
    first(&mirror(), &|o, d| ("chrome", on(0, 1.5)(o, d)));
    first(&slab(), &|o, d| ("glass", on(0, 2.2)(o, d)));
    // Every expected value is positive and finite.
    for s in [floor(), point(), mirror(), slab()] {
        for (r, e) in &s.regions {
            assert!(*e > 0.0 && e.is_finite(), "{} {}: {e}", s.name, r.name);
            eprintln!("{} {}: expected {e:.5}", s.name, r.name);
        }
    }
}

// ---------------------------------------------------------------------------------------
// Against a converged reference: the glass and mirror Cornell box.

/// `scenes/glass-mirror.toml` at 32 x 32, box filter, max depth 6: two independent BDPT
/// renders of [`REF_SPP`] samples per pixel (seeds 1 and 2) stacked into one 32 x 64 EXR
/// (top half seed 1), so that the reference's own noise is known pixel by pixel. Written by
/// `cargo test --release --test unbiased -- --ignored write_glass_mirror_reference`.
const REFERENCE: &str = "tests/data/unbiased-glass-mirror-bdpt.exr";
const REF_SPP: u32 = 8192;
const GLASS_DEPTH: u32 = 6;

fn glass_mirror() -> Scene {
    let mut scene = load("glass-mirror.toml");
    scene.set_resolution(32, 32);
    scene
}

fn reference_path() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join(REFERENCE)
}

#[test]
#[ignore = "writes the committed reference (about 3 minutes on 2 cores)"]
fn write_glass_mirror_reference() {
    let scene = glass_mirror();
    let mut px = Vec::new();
    for seed in [1, 2] {
        let s = settings(Mode::Bdpt, REF_SPP, GLASS_DEPTH, FilterKind::Box, seed);
        px.extend(render(&scene, &s).pixels);
    }
    let note = format!(
        "glass-mirror.toml 32x32, bdpt {REF_SPP} spp, max depth {GLASS_DEPTH}, box filter; \
         rows 0-31 seed 1, rows 32-63 seed 2"
    );
    write_exr(
        &reference_path(),
        &Image::new(32, 64, px),
        &[("reference".into(), note)],
    )
    .unwrap();
}

/// Blocks of 8 x 8 pixels of a 32 x 32 image as shares of the image mean.
fn block_shares(px: &[Rgb]) -> (Vec<f64>, f64) {
    let lum = luminance(px);
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    let shares = block_means(&lum, 32, 32, 8)
        .iter()
        .map(|b| b / mean)
        .collect();
    (shares, mean)
}

/// The seeds' mean image against the reference, block by block, by a test robust to heavy
/// tails.
///
/// Each of [`SEEDS`] renders gives its image mean (the level; for MLT the bootstrap's b)
/// and its 16 8x8 block means as shares of that mean (the shape). MLT renders share the
/// factor b across their blocks, so their block errors are correlated; the shares take
/// that common factor out, leaving nearly independent block errors. Per block, t = (the
/// seeds' mean share - the reference's share) / sqrt(se_seeds^2 + se_ref^2), with se_seeds
/// from the spread of the seeds and se_ref from the reference's two independent halves
/// (per-pixel differences within the block: BDPT pixels are independent under the box
/// filter). With 16 seeds each t is about Student t with 15 degrees of freedom when the
/// estimator is unbiased. The test fails when
/// - the median of |t| over the 16 blocks exceeds 2 (under the null P(|t_15| > 2) = 0.064,
///   so 8 of 16 blocks beyond 2 has probability below 1e-5; a few heavy-tailed blocks
///   cannot move the median), or
/// - more than 2 blocks have |t| > 3.5 (each has probability 0.003), or
/// - the level is more than 4 of its standard errors from the reference's.
fn check_against_reference(est: Estimator, seeds: u64, mpp: u32) {
    let scene = glass_mirror();
    let r = read_exr(&reference_path()).expect("the committed reference");
    assert_eq!((r.width, r.height), (32, 64));
    let (a, b) = r.pixels.split_at(32 * 32);
    let avg: Vec<Rgb> = a.iter().zip(b).map(|(x, y)| (*x + *y) * 0.5).collect();
    let (ref_share, ref_mean) = block_shares(&avg);
    let d: Vec<f64> = luminance(a)
        .iter()
        .zip(luminance(b))
        .map(|(x, y)| x - y)
        .collect();
    // se of a block mean of (a + b) / 2 is sd(d) / (2 sqrt(64)); of the image mean
    // sd(d) / (2 sqrt(1024)).
    let block_se = |bx: usize, by: usize| {
        let v: Vec<f64> = (0..64)
            .map(|k| d[(by * 8 + k / 8) * 32 + bx * 8 + k % 8])
            .collect();
        mean_se(&v).1 / 2.0
    };
    let ref_mean_se = mean_se(&d).1 / 2.0;
    let mut shares = vec![Vec::new(); 16];
    let mut levels = Vec::new();
    for k in 0..seeds {
        let mut s = est.settings(GLASS_DEPTH, 2000 + 7919 * k);
        s.spp = mpp * work_scale();
        let out = render(&scene, &s);
        let (s, m) = block_shares(&out.pixels);
        for (j, v) in s.into_iter().enumerate() {
            shares[j].push(v);
        }
        levels.push(m);
    }
    let mut t = Vec::new();
    let mut rows = String::new();
    for by in 0..4 {
        for bx in 0..4 {
            let j = by * 4 + bx;
            let (m, se) = mean_se(&shares[j]);
            let rse = block_se(bx, by) / ref_mean;
            let tj = (m - ref_share[j]) / (se * se + rse * rse).sqrt();
            rows += &format!(" {:+5.1}%({:+5.1})", (m / ref_share[j] - 1.0) * 100.0, tj);
            t.push(tj);
        }
        rows += "\n";
    }
    let (lm, lse) = mean_se(&levels);
    let t_level = (lm - ref_mean) / (lse * lse + ref_mean_se * ref_mean_se).sqrt();
    let mut abs: Vec<f64> = t.iter().map(|x| x.abs()).collect();
    abs.sort_by(f64::total_cmp);
    let median = 0.5 * (abs[7] + abs[8]);
    let beyond = abs.iter().filter(|&&x| x > 3.5).count();
    let bad = median > 2.0 || beyond > 2 || t_level.abs() > 4.0;
    let line = format!(
        "unbiased | glass-mirror {:<26} | level {:.4} | median |t| {median:.2} | {beyond} blocks |t| > 3.5 | level {t_level:+.1} se{}",
        est.name(),
        lm / ref_mean,
        if bad { " | FAIL" } else { "" }
    );
    eprintln!("{line}\nblock share error % (t):\n{rows}");
    assert!(!bad, "{line}\n{rows}");
}

#[test]
fn glass_mirror_bdpt() {
    check_against_reference(Estimator::Bdpt, SEEDS, BDPT_SPP);
}

#[test]
fn glass_mirror_veach_default() {
    check_against_reference(Estimator::Veach(None), 32, 1024);
}

#[test]
fn glass_mirror_pssmlt() {
    check_against_reference(Estimator::Pssmlt, SEEDS, MPP);
}

#[test]
fn glass_mirror_mmlt() {
    check_against_reference(Estimator::Mmlt, SEEDS, MPP);
}

#[test]
fn glass_mirror_fused_default() {
    check_against_reference(Estimator::Fused(None), 32, 1024);
}

#[test]
fn glass_mirror_mmlt_bdpt() {
    check_against_reference(Estimator::MmltBdpt, SEEDS, MPP);
}

/// The manifold perturbation with the bidirectional mutation on curved glass and a mirror
/// sphere (interpolated normals, chains through the glass ball: E S S D S S L among them),
/// against the converged reference. Breaks: with the walk back from y not required to
/// return x (the reversibility check removed) this still passes (level 1.0029, median |t|
/// 0.87): of 524,170 manifold proposals at 1,024 per pixel only 378 are irreversible, too
/// few to move a block by its standard error.
#[test]
fn glass_mirror_veach_manifold() {
    check_against_reference(Estimator::Veach(Some("bidir=0.5,manifold=0.5")), 32, 1024);
}

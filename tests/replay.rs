//! mmlt's target replayed over a scalar (`mlt::pssmlt::replay`, issue 30), on paths mmlt
//! makes from random numbers in scenes that between them have every vertex the replay
//! follows: diffuse, rough conductors (GGX and Beckmann, anisotropic), rough and smooth
//! dielectrics, mirrors, area and point lights, pinhole and thin lens.
//!
//! - The f64 replay equals mmlt's own f32 value, n_k w_s C*_s, for every strategy of every
//!   depth tried. The bound is f32's: a path's value is a product of O(10) factors per
//!   vertex, each from a few dozen operations, so its relative rounding is O(depth x 1e-5)
//!   and a grazing vertex amplifies it; 99% of paths must agree to 1e-3 and all to 0.1 (a
//!   broken factor is off by O(1) on most paths).
//! - The gradient and Hessian of log F from `Dual2` equal central differences of the f64
//!   replay, with the bound derived from the step as in `tests/autodiff.rs`, on states where
//!   the differences stay on the same path (same slots, no kink crossed).

mod common;

use common::{POINT_LIGHT_PLANE, load, scene_from_text};
use mlt::bdpt::BdptScratch;
use mlt::metropolis::RasterWindow;
use mlt::path::Counters;
use mlt::pssmlt::eval::{Contributions, Target, evaluate};
use mlt::pssmlt::replay::{Buffers, Context, Derivatives, Fixed, Slot, derivatives, replay};
use mlt::sampler::{Explicit, Stream};
use mlt::scene::Scene;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// A Cornell-like box seen through a thin lens, lit by an area light, with a rough glass
/// slab: the lens variables and rough refraction.
const LENS_GLASS: &str = r#"
[camera]
eye = [0.0, 2.0, 6.0]
look_at = [0.0, 0.0, 0.0]
fov = 35
width = 32
height = 24
lens_radius = 0.2
focus_distance = 6.3

[materials.grey]
type = "diffuse"
reflectance = [0.6, 0.6, 0.6]

[materials.frosted]
type = "roughdielectric"
ior = 1.5
alpha = 0.2

[materials.lamp]
type = "diffuse"
reflectance = [0.0, 0.0, 0.0]
emission = [8.0, 8.0, 8.0]

[[shape]]
obj = "../tests/data/cube.obj"
material = "frosted"
transform = { rotate = [0, 1, 0, 30] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "grey"
transform = { scale = 4.0, rotate = [1, 0, 0, -90], translate = [0.0, -1.0, 0.0] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "lamp"
transform = { scale = 1.0, rotate = [1, 0, 0, 90], translate = [0.0, 3.0, 0.0] }
"#;

/// One random state per try at `depth`: mmlt's evaluation of it, and the path it made.
struct Made {
    u: Explicit,
    f: f32,
    s: usize,
    sampled: Option<mlt::path::Vertex>,
    light: Vec<mlt::path::Vertex>,
    cam: Vec<mlt::path::Vertex>,
}

fn make(
    scene: &Scene,
    window: &RasterWindow,
    depth: u32,
    rng: &mut Xoshiro256PlusPlus,
) -> Option<Made> {
    let mut u = Explicit::new();
    for stream in [Stream::Camera, Stream::Light, Stream::Connection] {
        for _ in 0..3 * (depth as usize + 4) {
            u.push(stream, (rng.next_u32() >> 8) as f32 / (1u32 << 24) as f32);
        }
    }
    let mut scratch = BdptScratch::new(depth);
    let mut c = Counters::default();
    let mut out = Contributions::default();
    evaluate(
        scene,
        Target::Mmlt { depth },
        window,
        &mut u,
        &mut scratch,
        &mut c,
        &mut out,
    );
    (out.f > 0.0).then(|| Made {
        u,
        f: out.f,
        s: out.strategy as usize,
        sampled: out.sampled,
        light: scratch.light.clone(),
        cam: scratch.cam.clone(),
    })
}

fn fixed(m: &Made, depth: u32) -> Fixed<'_> {
    Fixed {
        light: &m.light,
        cam: &m.cam,
        s: m.s,
        t: depth as usize + 2 - m.s,
        sampled: m.sampled,
    }
}

/// Compare the f64 replay with mmlt's value on `tries` states per depth; returns the
/// strategies seen.
fn values_agree(
    scene: &Scene,
    name: &str,
    depths: std::ops::RangeInclusive<u32>,
    tries: usize,
) -> usize {
    let margin = mlt::filter::Filter::new(scene.defaults.filter).radius;
    let window = RasterWindow::new(scene, margin);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0x5E91);
    let (mut made, mut close, mut followed) = (0usize, 0usize, 0usize);
    let mut seen = std::collections::BTreeSet::new();
    let (mut slots, mut bufs): (Vec<Slot>, Buffers) = (Vec::new(), Buffers::default());
    for depth in depths {
        let ctx = Context {
            scene,
            window: &window,
            depth,
        };
        for _ in 0..tries {
            let Some(m) = make(scene, &window, depth, &mut rng) else {
                continue;
            };
            made += 1;
            let Some(f) = replay::<f64>(&ctx, &m.u, &fixed(&m, depth), &mut slots, &mut bufs)
            else {
                continue;
            };
            followed += 1;
            seen.insert((depth, m.s));
            let d = (f / m.f as f64 - 1.0).abs();
            assert!(
                d < 0.1,
                "{name}: depth {depth}, s {}: replay {f} against mmlt {}",
                m.s,
                m.f
            );
            if d < 1e-3 {
                close += 1;
            }
        }
    }
    eprintln!(
        "{name}: {made} made, {followed} followed, {close} within 1e-3, {} strategies",
        seen.len()
    );
    assert!(made >= 20, "{name}: only {made} paths made");
    assert!(
        followed * 100 >= made * 95,
        "{name}: the replay followed {followed} of {made} paths"
    );
    assert!(
        close * 100 >= followed * 99,
        "{name}: {close} of {followed} within 1e-3"
    );
    seen.len()
}

#[test]
fn replay_equals_mmlt_on_diffuse_paths() {
    let scene = load("cornell-box.toml");
    let seen = values_agree(&scene, "cornell-box", 1..=4, 150);
    assert!(seen >= 12, "strategies seen: {seen}");
}

#[test]
fn replay_equals_mmlt_on_glossy_paths() {
    let scene = load("glossy.toml");
    assert!(values_agree(&scene, "glossy", 1..=4, 150) >= 12);
}

#[test]
fn replay_equals_mmlt_on_specular_paths() {
    assert!(values_agree(&load("caustic.toml"), "caustic", 1..=4, 300) >= 8);
    assert!(values_agree(&load("glass-mirror.toml"), "glass-mirror", 1..=4, 200) >= 8);
}

#[test]
fn replay_equals_mmlt_with_point_light_thin_lens_and_rough_glass() {
    let plane = scene_from_text("plane-point.toml", POINT_LIGHT_PLANE);
    assert!(values_agree(&plane, "plane-point", 1..=1, 100) >= 2);
    let glass = scene_from_text("lens-glass.toml", LENS_GLASS);
    assert!(values_agree(&glass, "lens-glass", 1..=4, 1000) >= 10);
}

/// log F of the f64 replay at the state `m.u` with the variables moved by `moves`, `None`
/// when the move changes the path's variables (another layout) or loses it.
fn log_f_at(
    ctx: &Context,
    m: &Made,
    depth: u32,
    slots: &[Slot],
    moves: &[(usize, f64)],
) -> Option<f64> {
    let mut u = m.u.clone();
    let mut v: Vec<Vec<f32>> = [Stream::Camera, Stream::Light, Stream::Connection]
        .iter()
        .map(|&s| u.stream(s).to_vec())
        .collect();
    for &(i, d) in moves {
        let (s, k) = slots[i];
        let x = v[s as usize][k] as f64 + d;
        if !(0.0..1.0).contains(&x) {
            return None;
        }
        v[s as usize][k] = x as f32;
    }
    u.clear();
    for (si, s) in [Stream::Camera, Stream::Light, Stream::Connection]
        .iter()
        .enumerate()
    {
        for &x in &v[si] {
            u.push(*s, x);
        }
    }
    let mut sl = Vec::new();
    let f = replay::<f64>(ctx, &u, &fixed(m, depth), &mut sl, &mut Buffers::default())?;
    (sl == slots).then(|| f.ln())
}

/// Gradients and Hessians of log F against central differences. The state's numbers are
/// f32 multiples of 2^-24, so a step of h = 2^-12 (or 2h) lands exactly on another f32:
/// the differences see the moves they were asked for. The bound is the truncation error of
/// D(h) estimated by (D(2h) - D(h)) / 3 (the error is O(h^2)), doubled for the higher
/// orders, plus the rounding of the differences, 2 eps / 2h and 4 eps / h^2, with eps the
/// f64 replay's rounding of log F.
fn derivatives_agree(
    scene: &Scene,
    name: &str,
    depths: std::ops::RangeInclusive<u32>,
    want: usize,
) {
    let margin = mlt::filter::Filter::new(scene.defaults.filter).radius;
    let window = RasterWindow::new(scene, margin);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0xD1FF);
    let (mut d, mut d1) = (Derivatives::default(), Derivatives::default());
    let (mut checked, mut skipped) = (0, 0);
    let h = 1.0 / 4096.0;
    'outer: for depth in depths.clone().cycle().take(50 * want) {
        if checked >= want {
            break;
        }
        let ctx = Context {
            scene,
            window: &window,
            depth,
        };
        let Some(m) = make(scene, &window, depth, &mut rng) else {
            continue;
        };
        let x = fixed(&m, depth);
        if derivatives(&ctx, &m.u, &x, None, true, &mut d).is_none() {
            continue;
        }
        let n = d.slots.len();
        // The gradient alone (`Dual1`, the Langevin step's) is the same gradient.
        assert!(derivatives(&ctx, &m.u, &x, None, false, &mut d1).is_some());
        assert_eq!(d1.slots, d.slots);
        assert!(d1.h.is_empty());
        for (a, b) in d1.g.iter().zip(&d.g) {
            assert!(
                (a - b).abs() <= 1e-9 * b.abs().max(1.0),
                "{name}: Dual1 {a} against Dual2 {b}"
            );
        }
        let lf = |mv: &[(usize, f64)]| log_f_at(&ctx, &m, depth, &d.slots, mv);
        let Some(f0) = lf(&[]) else { continue };
        let mut grad_fd = vec![[0.0f64; 2]; n];
        let mut hess_fd = vec![[0.0f64; 2]; n * n];
        for (k, step) in [h, 2.0 * h].iter().enumerate() {
            for i in 0..n {
                let (Some(a), Some(b)) = (lf(&[(i, *step)]), lf(&[(i, -*step)])) else {
                    continue 'outer;
                };
                grad_fd[i][k] = (a - b) / (2.0 * step);
                for j in 0..n {
                    let hij = if i == j {
                        (a - 2.0 * f0 + b) / (step * step)
                    } else {
                        let q = |si: f64, sj: f64| lf(&[(i, si * step), (j, sj * step)]);
                        let (Some(pp), Some(pm), Some(mp), Some(mm)) =
                            (q(1.0, 1.0), q(1.0, -1.0), q(-1.0, 1.0), q(-1.0, -1.0))
                        else {
                            continue 'outer;
                        };
                        (pp - pm - mp + mm) / (4.0 * step * step)
                    };
                    hess_fd[i * n + j][k] = hij;
                }
            }
        }
        // A kink inside the stencil (a lobe's edge, a clamp) shows as differences that do
        // not converge; such states are skipped, not judged.
        let smooth = grad_fd
            .iter()
            .chain(&hess_fd)
            .all(|p| (p[1] - p[0]).abs() <= 0.05 * p[0].abs().max(1.0));
        if !smooth {
            skipped += 1;
            continue;
        }
        // f64 rounding of log F, with room for the cancellation of a long product.
        let eps = 1e-12 * f0.abs().max(1.0);
        for i in 0..n {
            let bound = 2.0 * (grad_fd[i][1] - grad_fd[i][0]).abs() / 3.0 + eps / h;
            assert!(
                (d.g[i] - grad_fd[i][0]).abs() <= bound,
                "{name}: depth {depth} s {}: g[{i}] {} against {} (bound {bound})",
                m.s,
                d.g[i],
                grad_fd[i][0]
            );
            for j in 0..n {
                let p = hess_fd[i * n + j];
                let bound = 2.0 * (p[1] - p[0]).abs() / 3.0 + 4.0 * eps / (h * h);
                assert!(
                    (d.h[i * n + j] - p[0]).abs() <= bound,
                    "{name}: depth {depth} s {}: H[{i},{j}] {} against {} (bound {bound})",
                    m.s,
                    d.h[i * n + j],
                    p[0]
                );
            }
        }
        checked += 1;
    }
    eprintln!("{name}: {checked} states checked, {skipped} skipped");
    assert!(checked >= want, "{name}: only {checked} states checked");
}

#[test]
fn derivatives_match_finite_differences() {
    derivatives_agree(&load("cornell-box.toml"), "cornell-box", 1..=3, 15);
    derivatives_agree(&load("glossy.toml"), "glossy", 1..=3, 15);
    let glass = scene_from_text("lens-glass.toml", LENS_GLASS);
    derivatives_agree(&glass, "lens-glass", 1..=3, 10);
}

/// Counts the allocations of the thread that asks, for the test below.
struct Counting;

thread_local! {
    static ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}

unsafe impl std::alloc::GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: std::alloc::Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { std::alloc::System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(p, l) }
    }
}

#[global_allocator]
static COUNTING: Counting = Counting;

/// A warm replay allocates nothing (the hot-loop rule): once a state's derivatives have
/// been made, making them again, both kinds, and the f64 pass, take no allocation, since
/// the vertices and pdf arrays live in the `Derivatives`' buffers between calls.
#[test]
fn a_warm_replay_allocates_nothing() {
    let scene = load("glossy.toml");
    let margin = mlt::filter::Filter::new(scene.defaults.filter).radius;
    let window = RasterWindow::new(&scene, margin);
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(0xA110C);
    let mut d = Derivatives::default();
    let mut checked = 0;
    for depth in (1..=3).cycle().take(600) {
        let ctx = Context {
            scene: &scene,
            window: &window,
            depth,
        };
        let Some(m) = make(&scene, &window, depth, &mut rng) else {
            continue;
        };
        let x = fixed(&m, depth);
        let warm = |d: &mut Derivatives| {
            let h = derivatives(&ctx, &m.u, &x, None, true, d).is_some();
            let g = derivatives(&ctx, &m.u, &x, None, false, d).is_some();
            h && g && !d.slots.is_empty()
        };
        if !warm(&mut d) {
            continue;
        }
        let before = ALLOCATIONS.with(|c| c.get());
        for _ in 0..3 {
            assert!(warm(&mut d));
        }
        let made = ALLOCATIONS.with(|c| c.get()) - before;
        assert_eq!(made, 0, "depth {depth}, {} variables", d.slots.len());
        checked += 1;
    }
    assert!(checked >= 20, "states checked: {checked}");
}

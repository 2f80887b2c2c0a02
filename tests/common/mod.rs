//! Shared helpers for the integration tests.
#![allow(dead_code)]

use mlt::color::Rgb;
use mlt::filter::FilterKind;
use mlt::render::{self, Mode, RenderOutput, RenderSettings};
use mlt::scene::Scene;
use mlt::scene::source::Source;
use mlt::scene::toml::parse_scene;
use std::path::{Path, PathBuf};

pub mod chains;
pub mod closed_form;
pub mod shared;
pub mod veach_chain;

/// A 20 x 20 diffuse plane at y = 0 (albedo 0.5; its largest coordinate 10 makes the
/// internal scale 2^8, so the intensity is stored times 2^16), seen from 3 above, lit by a
/// point light of intensity 4 at (0.3, 1, -0.2): every path is E D L, and nothing can block
/// one.
pub const POINT_LIGHT_PLANE: &str = r#"
[camera]
eye = [0.0, 3.0, 0.0]
look_at = [0.0, 0.0, 0.0]
up = [0.0, 0.0, -1.0]
fov = 50
width = 32
height = 32

[materials.grey]
type = "diffuse"
reflectance = [0.5, 0.5, 0.5]

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "grey"
transform = { scale = 10.0, rotate = [1, 0, 0, -90] }

[[light]]
type = "point"
position = [0.3, 1.0, -0.2]
intensity = [4.0, 4.0, 4.0]
"#;

/// Run the `mlt` binary with `args` in `dir`.
pub fn mlt(args: &[&str], dir: &Path) -> std::process::Output {
    std::process::Command::new(env!("CARGO_BIN_EXE_mlt"))
        .args(args)
        .current_dir(dir)
        .output()
        .expect("runs")
}

pub fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// The crate's `scenes/` folder.
pub fn scenes_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes")
}

/// Load a scene from TOML text as if it were the file `scenes/<name>`, so relative OBJ
/// paths resolve against `scenes/`.
pub fn scene_from_text(name: &str, text: &str) -> Scene {
    parse_scene(text, &scenes_dir().join(name), &Source::Disk).expect("scene loads")
}

pub fn load(name: &str) -> Scene {
    mlt::scene::toml::load_scene(&scenes_dir().join(name)).expect("scene loads")
}

pub fn settings(
    mode: Mode,
    spp: u32,
    max_depth: u32,
    filter: FilterKind,
    seed: u64,
) -> RenderSettings {
    RenderSettings {
        mode,
        spp,
        time: None,
        seed,
        threads: 0,
        max_depth,
        filter,
        bdpt: Default::default(),
        metropolis: mode.metropolis_defaults(),
        pssmlt: Default::default(),
        veach: Default::default(),
        shard: None,
    }
}

pub fn render(scene: &Scene, s: &RenderSettings) -> RenderOutput {
    render::render(scene, s, &|_, _| {}).expect("render succeeds")
}

/// Mean and standard error of the mean of a set of independent values.
pub fn mean_se(v: &[f64]) -> (f64, f64) {
    let n = v.len() as f64;
    let m = v.iter().sum::<f64>() / n;
    let var = v.iter().map(|x| (x - m) * (x - m)).sum::<f64>() / (n - 1.0);
    (m, (var / n).sqrt())
}

pub fn luminance(px: &[Rgb]) -> Vec<f64> {
    px.iter().map(|p| p.luminance() as f64).collect()
}

/// Means of `b` x `b` pixel blocks of a `w` x `h` image of values.
pub fn block_means(v: &[f64], w: usize, h: usize, b: usize) -> Vec<f64> {
    let (bw, bh) = (w / b, h / b);
    let mut out = vec![0.0; bw * bh];
    for by in 0..bh {
        for bx in 0..bw {
            let mut s = 0.0;
            for y in 0..b {
                for x in 0..b {
                    s += v[(by * b + y) * w + bx * b + x];
                }
            }
            out[by * bw + bx] = s / (b * b) as f64;
        }
    }
    out
}

/// Per-pixel difference of two unbiased images: its mean and every 8x8 block mean must be
/// zero within 4.5 standard errors estimated from the differences themselves (box filter:
/// pixels are independent).
pub fn assert_same_image(
    a: &[f64],
    b: &[f64],
    w: usize,
    h: usize,
    what: &str,
    rel_mean_bound: f64,
) {
    let d: Vec<f64> = a.iter().zip(b).map(|(x, y)| x - y).collect();
    let (m, se) = mean_se(&d);
    let mean_b = b.iter().sum::<f64>() / b.len() as f64;
    assert!(m.abs() < 4.0 * se, "{what}: mean difference {m} (se {se})");
    assert!(
        m.abs() < rel_mean_bound * mean_b,
        "{what}: mean off by {:.4}",
        m / mean_b
    );
    for by in 0..h / 8 {
        for bx in 0..w / 8 {
            let v: Vec<f64> = (0..64)
                .map(|k| d[(by * 8 + k / 8) * w + bx * 8 + k % 8])
                .collect();
            let (bm, bse) = mean_se(&v);
            assert!(
                bm.abs() <= 4.5 * bse + 1e-9,
                "{what}: block ({bx},{by}) differs by {bm} (se {bse})"
            );
        }
    }
}

/// A fresh empty folder under the system temp dir.
pub fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("mlt-test-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `scenes/classic`: the four classic scenes (CC0) with their reference renders, in the
/// repository. Panics with a clear message when missing, so a test that needs them can never
/// pass silently.
pub fn classic_scenes() -> PathBuf {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/classic");
    assert!(
        p.join("cornell-box/reference.exr").exists(),
        "classic scenes not found at {}",
        p.display()
    );
    p
}

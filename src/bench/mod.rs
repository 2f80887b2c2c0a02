//! `mlt bench`: the time-vs-error harness. Every scene is rendered in every mode (with its
//! parameters) once per seed up to the largest time budget, on one thread pool, with a
//! snapshot at each budget ([`crate::render::render_with_snapshots`]); each snapshot is
//! compared with the scene's reference ([`image_io::compare`]: mean, RMSE, relMSE). The
//! results go to `DIR/results.csv`, a log-log plot of relMSE against time per scene, crops
//! of the images with their error heatmaps, and `DIR/report.md`, which ranks the modes per
//! scene by efficiency 1 / (relMSE x time) at each budget.
//!
//! References: `--reference SCENE=REF.exr`, or rendered by `bdpt` for a multiple of the
//! largest budget and cached in `DIR/cache/` under a hash of the files the scene read, the
//! renderer's version, the resolution and the reference's settings ([`cache::key`]).

pub mod cache;
pub mod cli;
pub mod modes;
pub mod plot;
pub mod report;

use crate::driver::snapshot::Snapshot;
use crate::error::InputError;
use crate::image_io::{self, Image};
use crate::render;
use crate::render::Mode;
use crate::scene::Scene;
pub use modes::{ModeSpec, parse_modes};
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Seed of rendered references: apart from the bench seeds, so their noise is independent.
const REFERENCE_SEED: u64 = 0x5EF_E7E7CE;

/// What `mlt bench` was asked to do.
#[derive(Clone, Debug)]
pub struct BenchConfig {
    pub scenes: Vec<PathBuf>,
    pub modes: Vec<ModeSpec>,
    /// Budgets in seconds, ascending.
    pub times: Vec<f64>,
    pub seeds: u64,
    pub out: PathBuf,
    /// `(scene label or path, reference EXR)`.
    pub references: Vec<(String, PathBuf)>,
    pub threads: usize,
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// Rendered references run `bdpt` for this many times the largest budget.
    pub reference_factor: f64,
    /// The command line, for the report.
    pub command_line: String,
}

/// Why a bench stopped: bad input (exit 2) or a failure (exit 1).
#[derive(Debug)]
pub enum BenchError {
    Input(String),
    Failed(String),
}

impl From<InputError> for BenchError {
    fn from(e: InputError) -> Self {
        BenchError::Input(e.to_string())
    }
}

/// One snapshot of one run, compared with the reference.
#[derive(Clone, Debug)]
pub struct Row {
    pub scene: String,
    pub mode: ModeSpec,
    pub seed: u64,
    pub snapshot: Snapshot,
    pub comparison: image_io::Comparison,
}

/// A scene with its reference, as the report needs it.
pub struct SceneResult {
    pub label: String,
    pub path: PathBuf,
    pub width: usize,
    pub height: usize,
    pub max_depth: u32,
    /// Where the reference came from, for the report.
    pub reference_note: String,
    pub reference: Image,
    /// Seed 0's images at the smallest and largest budget, per mode (for the crops).
    pub images: Vec<(ModeSpec, Image, Image)>,
    /// Runs that failed (mode, seed, message).
    pub failures: Vec<(String, u64, String)>,
}

/// The label a scene goes by: its file stem, or the folder's name for `.../NAME/scene.xml`
/// (a label given twice gets -2, -3, ... in order).
pub fn scene_label(path: &Path) -> String {
    let stem = path
        .file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    match path.parent().and_then(|p| p.file_name()) {
        Some(dir) if stem == "scene" => dir.to_string_lossy().into_owned(),
        _ => stem,
    }
}

fn load(path: &Path, cfg: &BenchConfig) -> Result<Scene, BenchError> {
    let mut scene = crate::app::load::load(Some(path))?;
    // One side given: the other keeps the scene's aspect ratio.
    let (sw, sh) = (scene.camera.width as f64, scene.camera.height as f64);
    let size = match (cfg.width, cfg.height) {
        (Some(w), Some(h)) => Some((w, h)),
        (Some(w), None) => Some((w, ((w as f64 * sh / sw).round() as u32).max(1))),
        (None, Some(h)) => Some((((h as f64 * sw / sh).round() as u32).max(1), h)),
        (None, None) => None,
    };
    if let Some((w, h)) = size {
        scene.set_resolution(w, h);
    }
    Ok(scene)
}

/// Check everything that can be checked before the first render (exit 2 on any of it).
fn validate(cfg: &BenchConfig) -> Result<Vec<(String, PathBuf, Scene)>, BenchError> {
    let bad = |m: String| Err(BenchError::Input(m));
    if cfg.times.is_empty() || cfg.times.iter().any(|&t| !(t > 0.0) || !t.is_finite()) {
        return bad("--times must be positive numbers of seconds".into());
    }
    if cfg.seeds == 0 {
        return bad("--seeds must be at least 1".into());
    }
    if cfg.scenes.is_empty() {
        return bad("no scene given".into());
    }
    let mut scenes = Vec::new();
    for p in &cfg.scenes {
        // A label already taken gets a suffix: -2, -3, ...
        let base = scene_label(p);
        let taken = |l: &str| {
            scenes
                .iter()
                .any(|(t, _, _): &(String, PathBuf, Scene)| t == l)
        };
        let mut label = base.clone();
        let mut k = 2;
        while taken(&label) {
            label = format!("{base}-{k}");
            k += 1;
        }
        let scene = load(p, cfg)?;
        let max = *cfg.times.last().expect("checked");
        for m in &cfg.modes {
            m.settings(&scene.defaults, 0, max, cfg.threads)
                .map_err(|e| BenchError::Input(format!("{}: {e}", p.display())))?;
        }
        scenes.push((label, p.clone(), scene));
    }
    for (key, r) in &cfg.references {
        if !scenes
            .iter()
            .any(|(l, p, _)| l == key || p.to_string_lossy() == key.as_str())
        {
            return bad(format!(
                "--reference {key}: no such scene among those given"
            ));
        }
        if !r.is_file() {
            return bad(format!("{}: reference not found", r.display()));
        }
    }
    std::fs::create_dir_all(cfg.out.join("cache"))
        .map_err(|e| BenchError::Input(format!("{}: cannot create: {e}", cfg.out.display())))?;
    image_io::check_writable(&cfg.out.join("results.csv"))
        .map_err(|e| BenchError::Input(format!("{}: cannot write: {e}", cfg.out.display())))?;
    Ok(scenes)
}

/// Run the bench: renders, comparisons, `results.csv`, plots, crops, `report.md`.
pub fn run(cfg: &BenchConfig) -> Result<(), BenchError> {
    let mut cfg = cfg.clone();
    cfg.times.sort_by(f64::total_cmp);
    cfg.times.dedup();
    let scenes = validate(&cfg)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.threads)
        .build()
        .map_err(|e| BenchError::Failed(format!("cannot start threads: {e}")))?;
    let max = *cfg.times.last().expect("validated");
    let (first, last) = (cfg.times[0], max);
    let mut rows: Vec<Row> = Vec::new();
    let mut results = Vec::new();
    for (label, path, scene) in &scenes {
        let (reference, reference_note) = reference(&cfg, label, path, scene, &pool)?;
        let mut res = SceneResult {
            label: label.clone(),
            path: path.clone(),
            width: scene.camera.width as usize,
            height: scene.camera.height as usize,
            max_depth: scene.defaults.max_depth,
            reference_note,
            reference,
            images: Vec::new(),
            failures: Vec::new(),
        };
        for spec in &cfg.modes {
            for seed in 0..cfg.seeds {
                let s = spec.settings(&scene.defaults, seed, max, cfg.threads)?;
                let out = match pool
                    .install(|| render::render_with_snapshots(scene, &s, &|_, _| {}, &cfg.times))
                {
                    Ok(o) => o,
                    Err(e) => {
                        log::warn!("{label} {} seed {seed}: failed: {e}", spec.label());
                        res.failures.push((spec.label(), seed, e));
                        continue;
                    }
                };
                if out.interrupted {
                    return Err(BenchError::Failed("interrupted".into()));
                }
                let (w, h) = (res.width, res.height);
                for snap in out.snapshots {
                    let img = Image::new(w, h, snap.pixels.clone());
                    let comparison = image_io::compare(&img, &res.reference)
                        .map_err(|e| BenchError::Failed(format!("{label}: {e}")))?;
                    eprintln!(
                        "{label} {} seed {seed} {:>5} s: {:.2} s, {:.1} spp, relMSE {:.4e}",
                        spec.label(),
                        snap.budget,
                        snap.seconds,
                        snap.spp,
                        comparison.relmse
                    );
                    if seed == 0 && snap.budget == first {
                        res.images.push((spec.clone(), img.clone(), img.clone()));
                    }
                    if seed == 0
                        && snap.budget == last
                        && let Some(e) = res.images.last_mut()
                    {
                        e.2 = img;
                    }
                    rows.push(Row {
                        scene: label.clone(),
                        mode: spec.clone(),
                        seed,
                        snapshot: Snapshot {
                            pixels: Vec::new(),
                            ..snap
                        },
                        comparison,
                    });
                }
            }
        }
        results.push(res);
    }
    report::write_all(&cfg, &rows, &results).map_err(|e| BenchError::Failed(format!("{e:#}")))
}

/// The scene's reference at its (bench) resolution, and a note on where it came from.
fn reference(
    cfg: &BenchConfig,
    label: &str,
    path: &Path,
    scene: &Scene,
    pool: &rayon::ThreadPool,
) -> Result<(Image, String), BenchError> {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let given = cfg
        .references
        .iter()
        .find(|(k, _)| k == label || path.to_string_lossy() == k.as_str());
    if let Some((_, r)) = given {
        let img = image_io::read_exr(r).map_err(|e| BenchError::Input(format!("{e:#}")))?;
        let img = image_io::fit_reference(w, h, img)
            .map_err(|e| BenchError::Input(format!("{}: {e}", r.display())))?;
        return Ok((img, format!("given: `{}`", r.display())));
    }
    let seconds = cfg.reference_factor * cfg.times.last().expect("validated");
    let s = ModeSpec::plain(Mode::Bdpt).settings(
        &scene.defaults,
        REFERENCE_SEED,
        seconds,
        cfg.threads,
    )?;
    let key = cache::key(&scene.inputs, &s, scene.camera.width, scene.camera.height)
        .map_err(|e| BenchError::Input(e.to_string()))?;
    let file = cfg.out.join("cache").join(format!("{label}-{key}.exr"));
    let note = format!(
        "rendered by bdpt for {seconds:.0} s ({}x the largest budget, seed {REFERENCE_SEED:#x}) at {w}x{h}, max depth {}",
        cfg.reference_factor, scene.defaults.max_depth
    );
    if let Ok(img) = image_io::read_exr(&file)
        && img.width == w
        && img.height == h
    {
        return Ok((
            img,
            format!("{note}; cached in `cache/{}`", file_name(&file)),
        ));
    }
    eprintln!("{label}: rendering the reference (bdpt, {seconds:.0} s)");
    let t0 = Instant::now();
    let out = pool
        .install(|| render::render(scene, &s, &|_, _| {}))
        .map_err(|e| BenchError::Failed(format!("{label}: reference: {e}")))?;
    if out.interrupted {
        return Err(BenchError::Failed("interrupted".into()));
    }
    let img = Image::new(w, h, out.pixels);
    image_io::write_exr(&file, &img, &[]).map_err(|e| BenchError::Failed(format!("{e:#}")))?;
    eprintln!(
        "{label}: reference done, {} spp in {:.1} s",
        out.spp_done,
        t0.elapsed().as_secs_f64()
    );
    Ok((img, format!("{note}, {} spp", out.spp_done)))
}

fn file_name(p: &Path) -> String {
    p.file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default()
}

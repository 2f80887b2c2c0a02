//! `mlt bench`: the time-vs-error harness. Every scene is rendered in every mode (with its
//! parameters) once per seed up to the largest time budget, on one thread pool, with a
//! snapshot at each budget ([`crate::render::render_with_snapshots`]); each snapshot is
//! compared with the scene's reference ([`image_io::compare`]: mean, RMSE, relMSE). The
//! results go to `DIR/results.csv` and `DIR/diagnostics.csv`, a log-log plot of relMSE
//! against time per scene, crops of the images with their error heatmaps, `DIR/report.md`
//! and `DIR/report.html`, which rank the modes per scene by efficiency 1 / (relMSE x time)
//! at each budget.
//!
//! References ([`reference`]): given, committed (`--reference-dir`), or rendered as two
//! independent halves, whose noise is taken out of every relMSE; cached in `DIR/cache/`
//! under a hash of the files the scene read, the renderer's version, the resolution and the
//! reference's settings ([`cache::key`]). Figures over seeds carry 95% intervals and a
//! winner is named only where its interval excludes a tie ([`stats`]); `report.html`
//! ([`html`]) shows it all with the images.

pub mod cache;
pub mod cells;
pub mod cli;
pub mod diagnostics;
pub mod html;
pub mod modes;
pub mod plot;
pub mod reference;
pub mod report;
pub mod stats;
pub mod summary;

use crate::driver::snapshot::Snapshot;
use crate::error::InputError;
use crate::image_io::{self, Image};
use crate::render;
use crate::scene::Scene;
pub use diagnostics::Diagnostics;
pub use modes::{ModeSpec, parse_modes};
pub use reference::Reference;
use std::path::{Path, PathBuf};

/// What `mlt bench` was asked to do.
#[derive(Clone, Debug)]
pub struct BenchConfig {
    pub scenes: Vec<PathBuf>,
    pub modes: Vec<ModeSpec>,
    /// Budgets in seconds, ascending.
    pub times: Vec<f64>,
    pub seeds: u64,
    pub out: PathBuf,
    /// `(scene label or path, reference EXR or its two halves)`.
    pub references: Vec<(String, Vec<PathBuf>)>,
    /// Committed references: `DIR/LABEL-WxH.{a,b}.exr` ([`reference`]).
    pub reference_dir: Option<PathBuf>,
    /// The mode that renders missing references, and the one that cross-checks them.
    pub reference_mode: ModeSpec,
    pub reference_check: Option<ModeSpec>,
    pub threads: usize,
    pub width: Option<u32>,
    pub height: Option<u32>,
    /// Rendered references run for this many times the largest budget (both halves).
    pub reference_factor: f64,
    /// Draw a progress bar on the terminal.
    pub progress: bool,
    /// The command line, for the report.
    pub command_line: String,
    /// The whole bench, or one part of a bench split into cells ([`cells`]).
    pub cells: Cells,
}

/// Which part of a bench to run.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Cells {
    /// Everything: references, runs, report.
    All,
    /// `--count-cells`: print the number of cells and stop.
    Count,
    /// `--cell I`: run cell I alone and write it to `OUT/cells/I/`.
    One(usize),
    /// `--references-only`: make (or find) the references and stop.
    ReferencesOnly,
    /// `--from-cells`: the references, then every run read from `OUT/cells/`, and the
    /// report.
    FromCells,
}

/// One run's snapshots (with their images) and figures, or why it failed.
type Outcome = Result<(Vec<Snapshot>, Diagnostics), String>;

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
    /// relMSE less the reference's noise ([`Reference::corrected`]), and whether the
    /// reference's noise is most of the raw figure.
    pub relmse: f64,
    pub reference_limited: bool,
    /// The run's final figures (the same for every budget of a run).
    pub diagnostics: Diagnostics,
}

impl Row {
    /// Efficiency 1 / (relMSE x seconds) of this snapshot (corrected relMSE).
    pub fn efficiency(&self) -> f64 {
        1.0 / (self.relmse * self.snapshot.seconds).max(1e-300)
    }
}

/// A scene with its reference, as the report needs it.
pub struct SceneResult {
    pub label: String,
    pub path: PathBuf,
    pub width: usize,
    pub height: usize,
    pub max_depth: u32,
    pub reference: Reference,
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
    crate::app::load::fit_size(
        &mut scene,
        cfg.width,
        cfg.height,
        crate::scene::toml::MAX_RESOLUTION,
    )
    .map_err(|e| BenchError::Input(format!("{}: {e}", path.display())))?;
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
        for m in cfg
            .modes
            .iter()
            .chain([&cfg.reference_mode])
            .chain(&cfg.reference_check)
        {
            m.settings(&scene.defaults, 0, max, cfg.threads)
                .map_err(|e| BenchError::Input(format!("{}: {e}", p.display())))?;
        }
        scenes.push((label, p.clone(), scene));
    }
    for (key, files) in &cfg.references {
        if !scenes
            .iter()
            .any(|(l, p, _)| l == key || p.to_string_lossy() == key.as_str())
        {
            return bad(format!(
                "--reference {key}: no such scene among those given"
            ));
        }
        if files.is_empty() || files.len() > 2 {
            return bad(format!(
                "--reference {key}: give one image or its two halves, A.exr,B.exr"
            ));
        }
        if let Some(r) = files.iter().find(|r| !r.is_file()) {
            return bad(format!("{}: reference not found", r.display()));
        }
    }
    if let Some(d) = &cfg.reference_dir
        && !d.is_dir()
    {
        return bad(format!("{}: --reference-dir is not a folder", d.display()));
    }
    std::fs::create_dir_all(cfg.out.join("cache"))
        .map_err(|e| BenchError::Input(format!("{}: cannot create: {e}", cfg.out.display())))?;
    image_io::check_writable(&cfg.out.join("results.csv"))
        .map_err(|e| BenchError::Input(format!("{}: cannot write: {e}", cfg.out.display())))?;
    Ok(scenes)
}

/// Runs to make: a reference per scene (its halves and check counted as runs) and every
/// mode and seed per scene.
fn total_runs(cfg: &BenchConfig, scenes: usize) -> u64 {
    let refs = 2 + 2 * cfg.reference_check.is_some() as u64;
    scenes as u64 * (refs + cfg.modes.len() as u64 * cfg.seeds)
}

/// A progress bar over every run (hidden without a terminal or with `progress` off): the
/// position counts runs, the message names the current one.
fn progress_bar(cfg: &BenchConfig, runs: u64) -> indicatif::ProgressBar {
    use std::io::IsTerminal;
    if !cfg.progress || !std::io::stderr().is_terminal() {
        return indicatif::ProgressBar::hidden();
    }
    let b = indicatif::ProgressBar::new(runs);
    if let Ok(style) = indicatif::ProgressStyle::with_template(
        "{elapsed_precise} [{bar:30}] {pos}/{len} runs (eta {eta}) {msg}",
    ) {
        b.set_style(style.progress_chars("=> "));
    }
    b
}

/// Run the bench: renders, comparisons, `results.csv`, plots, crops, `report.md`,
/// `report.html`.
pub fn run(cfg: &BenchConfig) -> Result<(), BenchError> {
    let mut cfg = cfg.clone();
    cfg.times.sort_by(f64::total_cmp);
    cfg.times.dedup();
    let scenes = validate(&cfg)?;
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(cfg.threads)
        .build()
        .map_err(|e| BenchError::Failed(format!("cannot start threads: {e}")))?;
    match cfg.cells {
        Cells::Count => {
            crate::app::emit(&format!("{}\n", cells::count(&cfg, scenes.len())));
            return Ok(());
        }
        Cells::One(i) => return run_cell(&cfg, &scenes, i, &pool),
        _ => {}
    }
    let max = *cfg.times.last().expect("validated");
    let (first, last) = (cfg.times[0], max);
    let bar = progress_bar(&cfg, total_runs(&cfg, scenes.len()));
    let mut rows: Vec<Row> = Vec::new();
    let mut results = Vec::new();
    for (label, path, scene) in &scenes {
        let announce = |what: &str| {
            if bar.is_hidden() {
                eprintln!("{label}: rendering the reference: {what}");
            }
            bar.set_message(format!("{label}: reference {what}"));
            bar.inc(1);
        };
        let reference = reference::reference(&cfg, label, path, scene, &pool, &announce)?;
        let line = format!("{label}: reference {}", reference.note);
        if bar.is_hidden() {
            eprintln!("{line}");
        } else {
            bar.println(line);
        }
        let mut res = SceneResult {
            label: label.clone(),
            path: path.clone(),
            width: scene.camera.width as usize,
            height: scene.camera.height as usize,
            max_depth: scene.defaults.max_depth,
            reference,
            images: Vec::new(),
            failures: Vec::new(),
        };
        if cfg.cells == Cells::ReferencesOnly {
            continue;
        }
        let bench = cells::fingerprint(&cfg);
        let scene_index = results.len();
        // Seeds outside, modes inside: a drift of the machine's speed during the bench then
        // falls on every mode alike instead of on the modes that ran late.
        for seed in 0..cfg.seeds {
            for (mode_index, spec) in cfg.modes.iter().enumerate() {
                bar.set_message(format!("{label} {} seed {seed}", spec.label()));
                let outcome = if cfg.cells == Cells::FromCells {
                    let i = (scene_index * cfg.seeds as usize + seed as usize) * cfg.modes.len()
                        + mode_index;
                    let (c, images) = cells::read(&cfg, &bench, i)?;
                    match c.failure {
                        Some(e) => Err(e),
                        None => Ok((
                            c.snapshots
                                .into_iter()
                                .zip(images)
                                .map(|(s, img)| Snapshot {
                                    pixels: img.pixels,
                                    ..s
                                })
                                .collect(),
                            c.diagnostics,
                        )),
                    }
                } else {
                    run_one(&cfg, scene, spec, seed, &pool)?
                };
                bar.inc(1);
                let (snapshots, diagnostics) = match outcome {
                    Ok(o) => o,
                    Err(e) => {
                        log::warn!("{label} {} seed {seed}: failed: {e}", spec.label());
                        res.failures.push((spec.label(), seed, e));
                        continue;
                    }
                };
                let (w, h) = (res.width, res.height);
                for snap in snapshots {
                    let img = Image::new(w, h, snap.pixels.clone());
                    let comparison = image_io::compare(&img, &res.reference.image)
                        .map_err(|e| BenchError::Failed(format!("{label}: {e}")))?;
                    let (relmse, reference_limited) = res.reference.corrected(comparison.relmse);
                    if bar.is_hidden() {
                        eprintln!(
                            "{label} {} seed {seed} {:>5} s: {:.2} s, {:.1} spp, relMSE {:.4e}",
                            spec.label(),
                            snap.budget,
                            snap.seconds,
                            snap.spp,
                            relmse
                        );
                    }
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
                        relmse,
                        reference_limited,
                        diagnostics: diagnostics.clone(),
                    });
                }
            }
        }
        results.push(res);
    }
    bar.finish_and_clear();
    if cfg.cells == Cells::ReferencesOnly {
        return Ok(());
    }
    report::write_all(&cfg, &rows, &results).map_err(|e| BenchError::Failed(format!("{e:#}")))?;
    html::write(&cfg, &rows, &results).map_err(|e| BenchError::Failed(format!("{e:#}")))
}

/// One run of `spec` on `scene` with `seed`, snapshotted at every budget.
fn run_one(
    cfg: &BenchConfig,
    scene: &Scene,
    spec: &ModeSpec,
    seed: u64,
    pool: &rayon::ThreadPool,
) -> Result<Outcome, BenchError> {
    let max = *cfg.times.last().expect("validated");
    let s = spec.settings(&scene.defaults, seed, max, cfg.threads)?;
    let out = pool.install(|| render::render_with_snapshots(scene, &s, &|_, _| {}, &cfg.times));
    let out = match out {
        Ok(o) => o,
        Err(e) => return Ok(Err(e)),
    };
    if out.interrupted {
        return Err(BenchError::Failed("interrupted".into()));
    }
    let d = diagnostics::of(&out);
    Ok(Ok((out.snapshots, d)))
}

/// `--cell I`: run cell I and write it to `OUT/cells/I/`.
fn run_cell(
    cfg: &BenchConfig,
    scenes: &[(String, PathBuf, Scene)],
    i: usize,
    pool: &rayon::ThreadPool,
) -> Result<(), BenchError> {
    let n = cells::count(cfg, scenes.len());
    if i >= n {
        return Err(BenchError::Input(format!(
            "--cell {i}: this bench has {n} cells, 0..={}",
            n.saturating_sub(1)
        )));
    }
    let c = cells::cell(cfg, i);
    let (label, _, scene) = &scenes[c.scene];
    let spec = &cfg.modes[c.mode];
    let outcome = run_one(cfg, scene, spec, c.seed, pool)?;
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let (snapshots, diagnostics, failure) = match &outcome {
        Ok((s, d)) => (s.clone(), d.clone(), None),
        Err(e) => (Vec::new(), Vec::new(), Some(e.clone())),
    };
    let images: Vec<(usize, usize, &[crate::color::Rgb])> =
        snapshots.iter().map(|s| (w, h, &s.pixels[..])).collect();
    let file = cells::CellFile {
        bench: cells::fingerprint(cfg),
        index: i,
        scene: label.clone(),
        mode: spec.label(),
        seed: c.seed,
        snapshots: snapshots
            .iter()
            .map(|s| Snapshot {
                pixels: Vec::new(),
                ..s.clone()
            })
            .collect(),
        diagnostics,
        failure,
    };
    cells::write(cfg, &file, &images)?;
    eprintln!(
        "cell {i} of {n}: {label} {} seed {}: {} snapshots -> {}",
        spec.label(),
        c.seed,
        file.snapshots.len(),
        cfg.out.join("cells").join(i.to_string()).display()
    );
    Ok(())
}

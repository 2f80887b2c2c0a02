//! The `mlt bench` command line: its arguments and their checks, turned into a
//! [`BenchConfig`].

use super::{BenchConfig, BenchError, Cells, ModeSpec, parse_modes};
use crate::app::load::parse_define;
use crate::scene::toml::MAX_RESOLUTION;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub struct BenchArgs {
    /// Scene files (.toml or .xml).
    #[arg(required = true)]
    pub scenes: Vec<PathBuf>,
    /// Modes with optional parameters: mode[:key=value[;key=value]],... (keys: the render
    /// flags of `mlt render` that apply to the mode, without dashes, e.g. max-depth, filter,
    /// large-step, small-step, bootstrap, chains, kelemen-weights=true, mutations, direct).
    #[arg(long, default_value = "pt,bdpt,pssmlt,mmlt,veach")]
    pub modes: String,
    /// Time budgets in seconds [default: 5,10,20,40,60; --quick: 1,3,10].
    #[arg(long, value_delimiter = ',')]
    pub times: Option<Vec<f64>>,
    /// Runs per mode and scene (seeds 0..N): at least 4 for intervals worth reading
    /// [default: 4].
    #[arg(long)]
    pub seeds: Option<u64>,
    /// A preset that answers in minutes: budgets 1,3,10 s, 4 seeds, 72 pixels high, a
    /// reference of 60 s (each explicit flag still wins).
    #[arg(long)]
    pub quick: bool,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// SCENE=REF.exr or SCENE=A.exr,B.exr: the scene's reference, or two independent halves
    /// of it (their noise is then estimated and taken out of every relMSE). SCENE: its
    /// label (the file stem, or for .../NAME/scene.xml the folder name) or its path.
    #[arg(long, value_parser = parse_define)]
    pub reference: Vec<(String, String)>,
    /// A folder of references, LABEL-WxH.a.exr and LABEL-WxH.b.exr (as the bench writes to
    /// OUT/references/), used where they match the scene and size; e.g. benches/references.
    #[arg(long)]
    pub reference_dir: Option<PathBuf>,
    /// The mode (with parameters, as in --modes) that renders missing references.
    #[arg(long, default_value = "bdpt")]
    pub reference_mode: String,
    /// A second mode that cross-checks each rendered reference (for the same time).
    #[arg(long)]
    pub reference_check: Option<String>,
    /// Rendered references take this many times the largest budget, both halves together
    /// [default: 16; --quick: 6].
    #[arg(long)]
    pub reference_factor: Option<f64>,
    /// No progress bar.
    #[arg(long)]
    pub no_progress: bool,
    /// Worker threads for every run (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Image width (alone: the height keeps the scene's aspect ratio).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height (alone: the width keeps the scene's aspect ratio).
    #[arg(long)]
    pub height: Option<u32>,
    /// Run only cell I of the bench (one scene, mode and seed; numbered scene by scene,
    /// seed by seed, mode by mode) and write it to OUT/cells/I/: a Slurm array task.
    #[arg(long, conflicts_with_all = ["count_cells", "from_cells", "references_only"])]
    pub cell: Option<usize>,
    /// Print the number of cells (for `sbatch --array=0-(N-1)`) and stop.
    #[arg(long, conflicts_with_all = ["from_cells", "references_only"])]
    pub count_cells: bool,
    /// Make (or find) the references in OUT and stop: the job that runs beside the cells.
    #[arg(long, conflicts_with = "from_cells")]
    pub references_only: bool,
    /// Write the report from the cells in OUT/cells/ (every one must be there) instead of
    /// running them.
    #[arg(long)]
    pub from_cells: bool,
}

/// One mode specification (`--reference-mode`, `--reference-check`).
fn one_mode(flag: &str, text: &str) -> Result<ModeSpec, BenchError> {
    let mut m = parse_modes(text).map_err(|e| BenchError::Input(format!("{flag}: {e}")))?;
    if m.len() != 1 {
        return Err(BenchError::Input(format!(
            "{flag}: give one mode, got {text:?}"
        )));
    }
    Ok(m.remove(0))
}

pub fn run(a: BenchArgs) -> Result<(), BenchError> {
    let quick = a.quick;
    let times = a.times.clone().unwrap_or_else(|| {
        if quick {
            vec![1.0, 3.0, 10.0]
        } else {
            vec![5.0, 10.0, 20.0, 40.0, 60.0]
        }
    });
    let height = a.height.or((quick && a.width.is_none()).then_some(72));
    let reference_factor = a.reference_factor.unwrap_or(if quick { 6.0 } else { 16.0 });
    for (v, name) in [(a.width, "--width"), (height, "--height")] {
        if let Some(v) = v
            && (v == 0 || v > MAX_RESOLUTION)
        {
            return Err(BenchError::Input(format!(
                "{name} must be 1..={MAX_RESOLUTION}, got {v}"
            )));
        }
    }
    if !(reference_factor > 0.0) {
        return Err(BenchError::Input(
            "--reference-factor must be positive".into(),
        ));
    }
    let cfg = BenchConfig {
        scenes: a.scenes,
        modes: parse_modes(&a.modes).map_err(|e| BenchError::Input(e.to_string()))?,
        times,
        seeds: a.seeds.unwrap_or(4),
        out: a.out,
        references: a
            .reference
            .into_iter()
            .map(|(k, v)| (k, super::reference::parse_files(&v)))
            .collect(),
        reference_dir: a.reference_dir,
        reference_mode: one_mode("--reference-mode", &a.reference_mode)?,
        reference_check: a
            .reference_check
            .map(|c| one_mode("--reference-check", &c))
            .transpose()?,
        threads: a.threads,
        width: a.width,
        height,
        reference_factor,
        progress: !a.no_progress,
        command_line: std::iter::once("mlt".to_string())
            .chain(std::env::args().skip(1))
            .collect::<Vec<_>>()
            .join(" "),
        cells: match (a.cell, a.count_cells, a.references_only, a.from_cells) {
            (Some(i), ..) => Cells::One(i),
            (_, true, ..) => Cells::Count,
            (_, _, true, _) => Cells::ReferencesOnly,
            (.., true) => Cells::FromCells,
            _ => Cells::All,
        },
    };
    super::run(&cfg)
}

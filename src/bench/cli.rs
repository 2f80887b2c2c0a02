//! The `mlt bench` command line: its arguments and their checks, turned into a
//! [`BenchConfig`].

use super::{BenchConfig, BenchError, parse_modes};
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
    /// Time budgets in seconds.
    #[arg(long, value_delimiter = ',', default_value = "5,10,20,40")]
    pub times: Vec<f64>,
    /// Runs per mode and scene (seeds 0..N).
    #[arg(long, default_value_t = 3)]
    pub seeds: u64,
    /// Output folder.
    #[arg(long)]
    pub out: PathBuf,
    /// SCENE=REF.exr: the scene's reference (SCENE: its label, the file stem or for
    /// .../NAME/scene.xml the folder name, or its path); otherwise bdpt renders one.
    #[arg(long, value_parser = parse_define)]
    pub reference: Vec<(String, String)>,
    /// Rendered references run bdpt for this many times the largest budget.
    #[arg(long, default_value_t = 16.0)]
    pub reference_factor: f64,
    /// Worker threads for every run (0: one per core).
    #[arg(long, default_value_t = 0)]
    pub threads: usize,
    /// Image width (alone: the height keeps the scene's aspect ratio).
    #[arg(long)]
    pub width: Option<u32>,
    /// Image height (alone: the width keeps the scene's aspect ratio).
    #[arg(long)]
    pub height: Option<u32>,
}

pub fn run(a: BenchArgs) -> Result<(), BenchError> {
    for (v, name) in [(a.width, "--width"), (a.height, "--height")] {
        if let Some(v) = v
            && (v == 0 || v > MAX_RESOLUTION)
        {
            return Err(BenchError::Input(format!(
                "{name} must be 1..={MAX_RESOLUTION}, got {v}"
            )));
        }
    }
    if !(a.reference_factor > 0.0) {
        return Err(BenchError::Input(
            "--reference-factor must be positive".into(),
        ));
    }
    let cfg = BenchConfig {
        scenes: a.scenes,
        modes: parse_modes(&a.modes).map_err(|e| BenchError::Input(e.to_string()))?,
        times: a.times,
        seeds: a.seeds,
        out: a.out,
        references: a
            .reference
            .into_iter()
            .map(|(k, v)| (k, PathBuf::from(v)))
            .collect(),
        threads: a.threads,
        width: a.width,
        height: a.height,
        reference_factor: a.reference_factor,
        command_line: std::iter::once("mlt".to_string())
            .chain(std::env::args().skip(1))
            .collect::<Vec<_>>()
            .join(" "),
    };
    super::run(&cfg)
}

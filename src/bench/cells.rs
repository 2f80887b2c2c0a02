//! A bench split into cells that other machines run (`--cell I`, `--from-cells`; the Slurm
//! scripts of `scripts/slurm/` run one cell per array task).
//!
//! A cell is one run: one scene, one mode (with its parameters) and one seed, rendered up
//! to the largest budget with a snapshot at each. Cells are numbered scene by scene, then
//! seed by seed, then mode by mode (the order of an unsplit bench, so that a drift of the
//! machine's speed falls on every mode alike): I = (scene x seeds + seed) x modes + mode.
//! A cell writes `OUT/cells/I/` (each snapshot as `snapK.exr`, then `cell.json` last, so a
//! cell that crashed has no `cell.json`); `--from-cells` compares them with the references
//! and writes the report as an unsplit bench would, naming any cell that is missing or that
//! another bench made.

use super::{BenchConfig, BenchError, Diagnostics};
use crate::driver::snapshot::Snapshot;
use crate::image_io::{self, Image};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// Where a cell is: scene, seed and mode index.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Cell {
    pub scene: usize,
    pub seed: u64,
    pub mode: usize,
}

/// The number of cells of `cfg` over `scenes` scenes.
pub fn count(cfg: &BenchConfig, scenes: usize) -> usize {
    scenes * cfg.seeds as usize * cfg.modes.len()
}

/// Cell `i` (below [`count`]).
pub fn cell(cfg: &BenchConfig, i: usize) -> Cell {
    let modes = cfg.modes.len();
    let seeds = cfg.seeds as usize;
    Cell {
        scene: i / (modes * seeds),
        seed: ((i / modes) % seeds) as u64,
        mode: i % modes,
    }
}

/// What a cell's `cell.json` says.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct CellFile {
    /// [`fingerprint`] of the bench it belongs to.
    pub bench: String,
    pub index: usize,
    pub scene: String,
    pub mode: String,
    pub seed: u64,
    /// The run's snapshots (their images beside, `snapK.exr`), or why it failed.
    pub snapshots: Vec<Snapshot>,
    pub diagnostics: Diagnostics,
    pub failure: Option<String>,
}

/// 16 hex digits naming everything a cell's result depends on but the cell: scenes, modes,
/// budgets, seeds, size, threads and the renderer's commit.
pub fn fingerprint(cfg: &BenchConfig) -> String {
    let text = format!(
        "{:?}|{:?}|{:?}|{}|{:?}|{:?}|{}|{}",
        cfg.scenes,
        cfg.modes.iter().map(|m| m.label()).collect::<Vec<_>>(),
        cfg.times,
        cfg.seeds,
        cfg.width,
        cfg.height,
        cfg.threads,
        env!("MLT_COMMIT")
    );
    blake3::hash(text.as_bytes()).to_hex()[..16].to_string()
}

fn dir(out: &Path, i: usize) -> PathBuf {
    out.join("cells").join(i.to_string())
}

fn failed(e: impl std::fmt::Display) -> BenchError {
    BenchError::Failed(e.to_string())
}

/// Write cell `c`'s result: the snapshot images, then `cell.json`.
pub fn write(
    cfg: &BenchConfig,
    c: &CellFile,
    images: &[(usize, usize, &[crate::color::Rgb])],
) -> Result<(), BenchError> {
    let d = dir(&cfg.out, c.index);
    std::fs::create_dir_all(&d).map_err(|e| failed(format!("{}: {e}", d.display())))?;
    for (k, &(w, h, px)) in images.iter().enumerate() {
        let img = Image::new(w, h, px.to_vec());
        image_io::write_exr(&d.join(format!("snap{k}.exr")), &img, &[]).map_err(failed)?;
    }
    let json = serde_json::to_string_pretty(c).map_err(failed)?;
    let p = d.join("cell.json");
    image_io::write_atomically(&p, |tmp| Ok(std::fs::write(tmp, json.as_bytes())?))
        .map_err(|e| failed(format!("{e:#}")))
}

/// Read cell `i` of the bench `cfg` (whose fingerprint is `bench`) with its images; an
/// absent or foreign cell is an error naming it.
pub fn read(
    cfg: &BenchConfig,
    bench: &str,
    i: usize,
) -> Result<(CellFile, Vec<Image>), BenchError> {
    let d = dir(&cfg.out, i);
    let p = d.join("cell.json");
    let text = std::fs::read_to_string(&p).map_err(|_| {
        BenchError::Input(format!(
            "{}: cell {i} is missing (its run did not finish, or has not run)",
            p.display()
        ))
    })?;
    let c: CellFile = serde_json::from_str(&text)
        .map_err(|e| BenchError::Input(format!("{}: {e}", p.display())))?;
    if c.bench != bench || c.index != i {
        return Err(BenchError::Input(format!(
            "{}: cell {i} belongs to another bench (scenes, modes, budgets, seeds, size, threads or commit differ)",
            p.display()
        )));
    }
    let images = (0..c.snapshots.len())
        .map(|k| {
            let q = d.join(format!("snap{k}.exr"));
            image_io::read_exr(&q).map_err(|e| BenchError::Input(format!("{e:#}")))
        })
        .collect::<Result<_, _>>()?;
    Ok((c, images))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cells_run_in_the_benchs_order() {
        let cfg = BenchConfig {
            scenes: vec!["a.toml".into(), "b.toml".into()],
            modes: super::super::parse_modes("pt,bdpt,veach").unwrap(),
            times: vec![1.0],
            seeds: 2,
            out: "out".into(),
            references: Vec::new(),
            reference_dir: None,
            reference_mode: super::super::parse_modes("bdpt").unwrap().remove(0),
            reference_check: None,
            threads: 0,
            width: None,
            height: None,
            reference_factor: 1.0,
            progress: false,
            command_line: String::new(),
            cells: super::super::Cells::All,
        };
        let all: Vec<Cell> = (0..count(&cfg, 2)).map(|i| cell(&cfg, i)).collect();
        let mut want = Vec::new();
        for scene in 0..2 {
            for seed in 0..2 {
                for mode in 0..3 {
                    want.push(Cell { scene, seed, mode });
                }
            }
        }
        assert_eq!(all, want);
    }
}

//! The bench's written results: `results.csv` (one row per run and budget), the plots and
//! crop sheets, and `report.md` (the machine, the command, the references, a table per
//! scene and the ranking of the modes by efficiency 1 / (relMSE x time) at each budget).

use super::plot::{self, Axes, Curve};
use super::{BenchConfig, Row, SceneResult};
use crate::image_io::write_atomically;
use anyhow::Result;
use std::fmt::Write as _;

/// The header of `results.csv`.
pub const CSV_HEADER: &str = "scene,mode,parameters,seed,budget,seconds,samples,spp,rays,shadow_rays,mean_r,mean_g,mean_b,rmse_r,rmse_g,rmse_b,relmse,acceptance";

/// One line of `results.csv`; the field names are the header ([`CSV_HEADER`]). Numbers are
/// written at the precision the report shows, so they go in as formatted text.
#[derive(serde::Serialize)]
struct CsvRow<'a> {
    scene: &'a str,
    mode: &'static str,
    parameters: String,
    seed: u64,
    budget: String,
    seconds: String,
    samples: u64,
    spp: String,
    rays: u64,
    shadow_rays: u64,
    mean_r: String,
    mean_g: String,
    mean_b: String,
    rmse_r: String,
    rmse_g: String,
    rmse_b: String,
    relmse: String,
    /// Empty for pt and bdpt.
    acceptance: String,
}

impl<'a> CsvRow<'a> {
    fn new(r: &'a Row) -> Self {
        let (s, c) = (&r.snapshot, &r.comparison);
        let f6 = |v: f64| format!("{v:.6}");
        CsvRow {
            scene: &r.scene,
            mode: r.mode.mode.name(),
            parameters: r.mode.parameters(),
            seed: r.seed,
            budget: s.budget.to_string(),
            seconds: format!("{:.4}", s.seconds),
            samples: s.samples,
            spp: format!("{:.3}", s.spp),
            rays: s.rays,
            shadow_rays: s.shadow_rays,
            mean_r: f6(c.mean[0]),
            mean_g: f6(c.mean[1]),
            mean_b: f6(c.mean[2]),
            rmse_r: f6(c.rmse[0]),
            rmse_g: f6(c.rmse[1]),
            rmse_b: f6(c.rmse[2]),
            relmse: format!("{:.6e}", c.relmse),
            acceptance: s.acceptance.map(|a| format!("{a:.4}")).unwrap_or_default(),
        }
    }
}

/// `results.csv`: [`CSV_HEADER`], then one line per row.
pub fn csv(rows: &[Row]) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    if rows.is_empty() {
        // Serde writes the header with the first record; without one, write it alone.
        w.write_record(CSV_HEADER.split(','))?;
    }
    for r in rows {
        w.serialize(CsvRow::new(r))?;
    }
    Ok(String::from_utf8(w.into_inner()?)?)
}

/// The seeds of one (scene, mode, budget), summarised.
#[derive(Clone, Debug)]
pub struct Summary {
    pub mode: String,
    pub budget: f64,
    pub seconds: f64,
    pub spp: f64,
    pub relmse: f64,
    pub relmse_min: f64,
    pub relmse_max: f64,
    pub acceptance: Option<f64>,
    /// 1 / (mean relMSE x mean seconds).
    pub efficiency: f64,
}

/// Means over seeds per mode (in `--modes` order) and budget, for one scene.
pub fn summarise(cfg: &BenchConfig, rows: &[Row], scene: &str) -> Vec<Vec<Summary>> {
    cfg.modes
        .iter()
        .map(|m| {
            let label = m.label();
            cfg.times
                .iter()
                .filter_map(|&b| {
                    let sel: Vec<&Row> = rows
                        .iter()
                        .filter(|r| {
                            r.scene == scene && r.mode.label() == label && r.snapshot.budget == b
                        })
                        .collect();
                    if sel.is_empty() {
                        return None;
                    }
                    let n = sel.len() as f64;
                    let mean = |f: &dyn Fn(&Row) -> f64| sel.iter().map(|r| f(r)).sum::<f64>() / n;
                    let relmse = mean(&|r| r.comparison.relmse);
                    let seconds = mean(&|r| r.snapshot.seconds);
                    let rel = sel.iter().map(|r| r.comparison.relmse);
                    Some(Summary {
                        mode: label.clone(),
                        budget: b,
                        seconds,
                        spp: mean(&|r| r.snapshot.spp),
                        relmse,
                        relmse_min: rel.clone().fold(f64::MAX, f64::min),
                        relmse_max: rel.fold(f64::MIN, f64::max),
                        acceptance: sel[0]
                            .snapshot
                            .acceptance
                            .map(|_| mean(&|r| r.snapshot.acceptance.unwrap_or(0.0))),
                        efficiency: 1.0 / (relmse * seconds).max(1e-300),
                    })
                })
                .collect()
        })
        .collect()
}

/// The modes at `budget`, most efficient first.
pub fn ranking(summaries: &[Vec<Summary>], budget: f64) -> Vec<&Summary> {
    let mut at: Vec<&Summary> = summaries
        .iter()
        .flatten()
        .filter(|s| s.budget == budget)
        .collect();
    at.sort_by(|a, b| b.efficiency.total_cmp(&a.efficiency));
    at
}

/// The CPU model from `/proc/cpuinfo` (as `lscpu` names it) and the number of cores.
fn machine() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, v)| v.trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism().map_or(0, |n| n.get());
    format!("{cores} cores (`nproc`), {model}")
}

fn fmt_e(v: f64) -> String {
    format!("{v:.3e}")
}

/// Write `results.csv`, the pictures and `report.md` into the bench's folder.
pub fn write_all(cfg: &BenchConfig, rows: &[Row], scenes: &[SceneResult]) -> Result<()> {
    let dir = &cfg.out;
    let text = csv(rows)?;
    write_atomically(&dir.join("results.csv"), |t| Ok(std::fs::write(t, &text)?))?;
    let all: Vec<_> = scenes
        .iter()
        .map(|s| (s, summarise(cfg, rows, &s.label)))
        .collect();
    let mut md = introduction(cfg, &all);
    for (s, sum) in &all {
        md.push_str(&scene_section(cfg, s, sum)?);
    }
    if scenes
        .iter()
        .any(|s| s.reference_note.starts_with("rendered"))
    {
        let _ = writeln!(
            md,
            "References rendered by bdpt (not the shared scenes' reference.exr files) because the shared references carry a colour floor of 1-3%. A rendered reference has noise of its own, which adds about the same amount to every mode's expected relMSE: where it dominates (look at the reference column of the crop sheets) the differences between modes are compressed, and the lowest errors are upper bounds."
        );
    }
    write_atomically(&dir.join("report.md"), |t| Ok(std::fs::write(t, &md)?))
}

/// The report's opening: the command, the machine and the method, the headline table (the
/// three most efficient modes per scene at the largest budget), and how to read the pictures.
fn introduction(cfg: &BenchConfig, all: &[(&SceneResult, Vec<Vec<Summary>>)]) -> String {
    let mut md = String::new();
    let threads = if cfg.threads == 0 {
        "one per core".to_string()
    } else {
        cfg.threads.to_string()
    };
    let _ = writeln!(md, "# Time against error\n");
    let _ = writeln!(md, "Command: `{}`\n", cfg.command_line);
    let _ = writeln!(
        md,
        "Machine: {}; threads: {threads}. Budgets {:?} s, seeds 0..{} per mode. Each run renders up to the largest budget and is snapshotted at the first pass (pt, bdpt) or round (MLT) boundary after each budget; time is wall-clock from the start of rendering (scene loaded, BVH built; the MLT bootstrap counts). relMSE = mean((x - r)^2 / (r^2 + 0.01)) over pixels and channels; efficiency = 1 / (relMSE x seconds), higher is better; spp counts camera samples (pt, bdpt) or mutations (MLT modes) per pixel; time and spp are means over seeds. All rows: `results.csv`.\n",
        machine(),
        cfg.times,
        cfg.seeds
    );
    let last = *cfg.times.last().unwrap_or(&0.0);
    let _ = writeln!(md, "## Headline: the most efficient mode at {last} s\n");
    let _ = writeln!(md, "| scene | 1st | 2nd | 3rd |\n|---|---|---|---|");
    for (s, sum) in all {
        let r = ranking(sum, last);
        let cell = |i: usize| {
            r.get(i)
                .map(|x| format!("{} (relMSE {})", x.mode, fmt_e(x.relmse)))
                .unwrap_or_default()
        };
        let _ = writeln!(
            md,
            "| {} | {} | {} | {} |",
            s.label,
            cell(0),
            cell(1),
            cell(2)
        );
    }
    let _ = writeln!(
        md,
        "\nPlots (SVG): relMSE against seconds, both logarithmic, one colour per mode as the legend says; gridlines at each power of ten (labelled) and at 2 and 5 times it. A line joins the means over seeds, the bars span min to max.\n"
    );
    let _ = writeln!(
        md,
        "Crop sheets: columns the reference, then each mode in order (seed 0); rows the image and its relative-squared-error heatmap (log scale, 1e-4 black to 1 white, as `mlt compare --heatmap`) at {} s, then the same at {last} s.\n",
        cfg.times.first().unwrap_or(&0.0)
    );
    md
}

/// One scene's section: its plot and crop sheet (written beside the report), the table of
/// every mode at every budget, the ranking at each budget and the runs that failed.
fn scene_section(cfg: &BenchConfig, s: &SceneResult, sum: &[Vec<Summary>]) -> Result<String> {
    let mut md = String::new();
    let curves: Vec<Curve> = cfg
        .modes
        .iter()
        .zip(sum)
        .map(|(spec, m)| Curve {
            label: spec.label(),
            points: m
                .iter()
                .map(|x| (x.seconds, x.relmse, x.relmse_min, x.relmse_max))
                .collect(),
        })
        .collect();
    let axes = Axes::around(&curves);
    let plot_name = format!("{}.relmse.svg", s.label);
    let title = format!("{}: relMSE against time", s.label);
    plot::plot(&cfg.out.join(&plot_name), &title, &curves, &axes)?;
    let crops_name = format!("{}.crops.png", s.label);
    plot::crops(&cfg.out.join(&crops_name), s)?;
    let _ = writeln!(md, "## {}\n", s.label);
    let _ = writeln!(
        md,
        "`{}` at {}x{}, max depth {}. Reference: {}.\n",
        s.path.display(),
        s.width,
        s.height,
        s.max_depth,
        s.reference_note
    );
    let _ = writeln!(md, "![relMSE against time]({plot_name})\n");
    let _ = writeln!(
        md,
        "| mode | budget s | time s | spp | relMSE mean | min | max | acceptance | efficiency | rank |\n|---|---|---|---|---|---|---|---|---|---|"
    );
    for x in sum.iter().flatten() {
        let rank = ranking(sum, x.budget)
            .iter()
            .position(|y| y.mode == x.mode)
            .map_or(0, |p| p + 1);
        let acc = x.acceptance.map(|a| format!("{a:.3}")).unwrap_or_default();
        let _ = writeln!(
            md,
            "| {} | {} | {:.2} | {:.1} | {} | {} | {} | {acc} | {:.3} | {rank} |",
            x.mode,
            x.budget,
            x.seconds,
            x.spp,
            fmt_e(x.relmse),
            fmt_e(x.relmse_min),
            fmt_e(x.relmse_max),
            x.efficiency,
        );
    }
    let _ = writeln!(md, "\nRanking by efficiency:\n");
    for &b in &cfg.times {
        let r: Vec<String> = ranking(sum, b).iter().map(|x| x.mode.clone()).collect();
        let _ = writeln!(md, "- {b} s: {}", r.join(" > "));
    }
    let _ = writeln!(md, "\n![crops]({crops_name})\n");
    for (m, seed, e) in &s.failures {
        let _ = writeln!(md, "- failed: {m} seed {seed}: {e}");
    }
    Ok(md)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::ModeSpec;
    use crate::driver::snapshot::Snapshot;
    use crate::image_io::Comparison;
    use crate::render::Mode;

    fn row(scene: &str, mode: ModeSpec, acceptance: Option<f64>) -> Row {
        Row {
            scene: scene.into(),
            mode,
            seed: 2,
            snapshot: Snapshot {
                budget: 5.0,
                seconds: 5.123456,
                samples: 1234,
                spp: 1.23456,
                rays: 99,
                shadow_rays: 77,
                acceptance,
                pixels: Vec::new(),
            },
            comparison: Comparison {
                mean: [0.1, 0.2, 0.3],
                reference_mean: [0.0; 3],
                rmse: [0.01, 0.02, 0.03],
                relmse: 1.5e-3,
                max_abs_diff: 0.0,
            },
        }
    }

    /// The header is [`CSV_HEADER`] with or without rows, numbers keep their precision, and
    /// a field with a comma or a quote is quoted (a `--mutations` parameter has commas).
    #[test]
    fn csv_keeps_the_header_and_quotes_what_needs_it() {
        assert_eq!(csv(&[]).unwrap(), format!("{CSV_HEADER}\n"));
        let veach = ModeSpec {
            mode: Mode::Veach,
            params: vec![("mutations".into(), "bidir=1,lens=1".into())],
        };
        let text = csv(&[
            row("a\"b", ModeSpec::plain(Mode::Pt), None),
            row("c", veach, Some(0.25)),
        ])
        .unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], CSV_HEADER);
        assert_eq!(
            lines[1],
            "\"a\"\"b\",pt,,2,5,5.1235,1234,1.235,99,77,0.100000,0.200000,0.300000,0.010000,0.020000,0.030000,1.500000e-3,"
        );
        assert_eq!(
            lines[2],
            "c,veach,\"mutations=bidir=1,lens=1\",2,5,5.1235,1234,1.235,99,77,0.100000,0.200000,0.300000,0.010000,0.020000,0.030000,1.500000e-3,0.2500"
        );
    }
}

//! The bench's written results: `results.csv` (one row per run and budget),
//! `diagnostics.csv` (one row per run and figure), the plots and crop sheets, and
//! `report.md` (the machine, the command, the references, a table per scene with 95%
//! intervals over seeds, and at each budget the winner by efficiency 1 / (relMSE x time)
//! where its interval against every other mode excludes a tie), laid out from
//! [`super::summary`].

use super::plot::{self, Axes};
use super::summary::{
    Summary, TABLE_HEADER, curves, figures, ranking, summarise, table, verdict_line, verdicts,
};
use super::{BenchConfig, Row, SceneResult};
use crate::image_io::write_atomically;
use anyhow::Result;
use std::fmt::Write as _;

/// The header of `results.csv`.
pub const CSV_HEADER: &str = "scene,mode,parameters,seed,budget,seconds,samples,spp,rays,shadow_rays,mean_r,mean_g,mean_b,rmse_r,rmse_g,rmse_b,relmse_raw,relmse,reference_limited,acceptance";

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
    /// Against the reference as it is.
    relmse_raw: String,
    /// With the reference's noise taken out (what the report uses).
    relmse: String,
    reference_limited: bool,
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
            relmse_raw: format!("{:.6e}", c.relmse),
            relmse: format!("{:.6e}", r.relmse),
            reference_limited: r.reference_limited,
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

/// `diagnostics.csv`: scene, mode, parameters, seed, name, value, one row per run and
/// figure (the final figures of the run, taken at its largest budget).
pub fn diagnostics_csv(cfg: &BenchConfig, rows: &[Row]) -> Result<String> {
    let last = cfg.times.last().copied().unwrap_or(0.0);
    let mut w = csv::Writer::from_writer(Vec::new());
    w.write_record(["scene", "mode", "parameters", "seed", "name", "value"])?;
    for r in rows.iter().filter(|r| r.snapshot.budget == last) {
        for (k, v) in &r.diagnostics {
            w.write_record([
                r.scene.as_str(),
                r.mode.mode.name(),
                &r.mode.parameters(),
                &r.seed.to_string(),
                k,
                &format!("{v:.6e}"),
            ])?;
        }
    }
    Ok(String::from_utf8(w.into_inner()?)?)
}

/// The CPU model from `/proc/cpuinfo` (as `lscpu` names it) and the number of cores.
pub fn machine() -> String {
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

/// Write `results.csv`, `diagnostics.csv`, the pictures and `report.md` into the bench's
/// folder.
pub fn write_all(cfg: &BenchConfig, rows: &[Row], scenes: &[SceneResult]) -> Result<()> {
    let dir = &cfg.out;
    let text = csv(rows)?;
    write_atomically(&dir.join("results.csv"), |t| Ok(std::fs::write(t, &text)?))?;
    let diag = diagnostics_csv(cfg, rows)?;
    write_atomically(&dir.join("diagnostics.csv"), |t| {
        Ok(std::fs::write(t, &diag)?)
    })?;
    let all: Vec<_> = scenes
        .iter()
        .map(|s| (s, summarise(cfg, rows, &s.label)))
        .collect();
    let mut md = introduction(cfg, &all);
    for (s, sum) in &all {
        md.push_str(&scene_section(cfg, s, sum)?);
    }
    write_atomically(&dir.join("report.md"), |t| Ok(std::fs::write(t, &md)?))
}

/// How the figures are made, in one paragraph (the markdown and the HTML report share it).
pub fn method(cfg: &BenchConfig) -> String {
    let threads = if cfg.threads == 0 {
        "one per core".to_string()
    } else {
        cfg.threads.to_string()
    };
    format!(
        "Machine: {}; threads: {threads}. Budgets {:?} s, seeds 0..{} per mode. Each run renders up to the largest budget and is snapshotted at the first pass (pt, bdpt, whose parallel batches of passes stop at each budget) or round (MLT, rounds of at most a fiftieth of the run) boundary after each budget, with the image and the clock read there; time is wall-clock from the start of rendering (scene loaded, BVH built; the MLT bootstrap counts). relMSE = mean((x - r)^2 / (r^2 + 0.01)) over pixels and channels, less the reference's own noise (estimated from its two independent halves: E[(x - r)^2] = error + Var(r)); efficiency = 1 / (relMSE x seconds), higher is better. Figures over seeds are geometric means with 95% t-intervals on the logarithm; a mode is named the winner at a budget only where the 95% paired interval (a t-interval on the per-seed log ratios: runs of one seed can share randomness) of its efficiency ratio to every other mode excludes 1 (95% per comparison), and the modes are called a tie otherwise; modes with under two usable seeds take no part. spp counts camera samples (pt, bdpt) or mutations (MLT modes) per pixel. All rows: `results.csv` (one per seed and budget) and `diagnostics.csv`.",
        machine(),
        cfg.times,
        cfg.seeds
    )
}

/// The report's opening: the command, the machine and the method, the headline (the
/// verdict per scene at the largest budget), and how to read the pictures.
fn introduction(cfg: &BenchConfig, all: &[(&SceneResult, Vec<Vec<Summary>>)]) -> String {
    let mut md = String::new();
    let _ = writeln!(md, "# Time against error\n");
    let _ = writeln!(md, "Command: `{}`\n", cfg.command_line);
    let _ = writeln!(md, "{}\n", method(cfg));
    let last = *cfg.times.last().unwrap_or(&0.0);
    let _ = writeln!(md, "## Headline: the verdict at {last} s\n");
    let _ = writeln!(
        md,
        "| scene | verdict | most efficient, in order |\n|---|---|---|"
    );
    for (s, sum) in all {
        let v = verdict_line(sum, last).unwrap_or_default();
        let order: Vec<String> = ranking(sum, last).iter().map(|x| x.mode.clone()).collect();
        let _ = writeln!(md, "| {} | {v} | {} |", s.label, order.join(" > "));
    }
    let _ = writeln!(
        md,
        "\nPlots (SVG): relMSE against seconds, both logarithmic, one colour per mode as the legend says; gridlines at each power of ten (labelled) and at 2 and 5 times it. A line joins the geometric means over seeds, the bars are their 95% intervals.\n"
    );
    let _ = writeln!(
        md,
        "Crop sheets: columns the reference, then each mode in order (seed 0); rows the image and its relative-squared-error heatmap (log scale, 1e-4 black to 1 white, as `mlt compare --heatmap`) at {} s, then the same at {last} s. `report.html` shows the whole images, to flip and zoom.\n",
        cfg.times.first().unwrap_or(&0.0)
    );
    md
}

/// One scene's section: its plot and crop sheet (written beside the report), the table of
/// every mode at every budget with intervals, the verdict at each budget, the figures of
/// each mode at the largest budget, and the runs that failed.
fn scene_section(cfg: &BenchConfig, s: &SceneResult, sum: &[Vec<Summary>]) -> Result<String> {
    let mut md = String::new();
    let curves = curves(cfg, sum);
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
        s.reference.note
    );
    let _ = writeln!(md, "![relMSE against time]({plot_name})\n");
    let _ = writeln!(md, "| {} |", TABLE_HEADER.join(" | "));
    let _ = writeln!(md, "|{}", "---|".repeat(TABLE_HEADER.len()));
    for (_, cells) in table(sum) {
        let _ = writeln!(md, "| {} |", cells.join(" | "));
    }
    let _ = writeln!(md, "\nVerdict by budget:\n");
    for (b, v) in verdicts(cfg, sum) {
        let _ = writeln!(md, "- {b} s: {v}");
    }
    let f = figures(cfg, sum);
    if !f.is_empty() {
        let last = *cfg.times.last().unwrap_or(&0.0);
        let _ = writeln!(md, "\nRun figures at {last} s (means over seeds):\n");
        for (mode, text) in f {
            let _ = writeln!(md, "- {mode}: {text}");
        }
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
            relmse: 1.25e-3,
            reference_limited: false,
            diagnostics: Vec::new(),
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
            "\"a\"\"b\",pt,,2,5,5.1235,1234,1.235,99,77,0.100000,0.200000,0.300000,0.010000,0.020000,0.030000,1.500000e-3,1.250000e-3,false,"
        );
        assert_eq!(
            lines[2],
            "c,veach,\"mutations=bidir=1,lens=1\",2,5,5.1235,1234,1.235,99,77,0.100000,0.200000,0.300000,0.010000,0.020000,0.030000,1.500000e-3,1.250000e-3,false,0.2500"
        );
    }
}

//! The bench's written results: `results.csv` (one row per run and budget),
//! `diagnostics.csv` (one row per run and figure), the plots and crop sheets, and
//! `report.md` (the machine, the command, the references, a table per scene with 95%
//! intervals over seeds, and at each budget the winner by efficiency 1 / (relMSE x time)
//! where its interval against the runner-up excludes a tie).

use super::diagnostics::{self, Diagnostics};
use super::plot::{self, Axes, Curve};
use super::stats::{self, LogInterval, Verdict};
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

/// The seeds of one (scene, mode, budget), summarised.
#[derive(Clone, Debug)]
pub struct Summary {
    pub mode: String,
    pub budget: f64,
    /// Means over seeds.
    pub seconds: f64,
    pub spp: f64,
    /// Corrected relMSE: geometric mean and 95% interval over seeds, and the arithmetic
    /// mean (the MSE; above the geometric mean by about exp(s^2 / 2)).
    pub relmse: LogInterval,
    pub relmse_mean: f64,
    /// Seeds left out because their relMSE was not a positive number (an exact image, or a
    /// NaN), named in the table.
    pub dropped: usize,
    /// Efficiency 1 / (relMSE x seconds) per seed, and its interval.
    pub efficiencies: Vec<f64>,
    pub efficiency: LogInterval,
    pub acceptance: Option<f64>,
    /// Seeds whose figure the reference's noise dominates.
    pub reference_limited: usize,
    /// Means over seeds of the runs' figures.
    pub diagnostics: Diagnostics,
}

/// A point interval for one seed (the plot needs finite bars).
fn finite(i: LogInterval) -> LogInterval {
    if i.lo.is_finite() && i.hi.is_finite() && i.lo > 0.0 {
        i
    } else {
        LogInterval {
            lo: i.mean,
            hi: i.mean,
            ..i
        }
    }
}

/// Per mode (in `--modes` order) and budget, for one scene, the seeds summarised.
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
                    let all = sel.len();
                    let sel: Vec<&Row> = sel
                        .into_iter()
                        .filter(|r| r.relmse > 0.0 && r.relmse.is_finite())
                        .collect();
                    if sel.is_empty() {
                        return None;
                    }
                    let n = sel.len() as f64;
                    let mean = |f: &dyn Fn(&Row) -> f64| sel.iter().map(|r| f(r)).sum::<f64>() / n;
                    let rel: Vec<f64> = sel.iter().map(|r| r.relmse).collect();
                    let eff: Vec<f64> = sel.iter().map(|r| r.efficiency()).collect();
                    Some(Summary {
                        relmse_mean: mean(&|r| r.relmse),
                        dropped: all - sel.len(),
                        mode: label.clone(),
                        budget: b,
                        seconds: mean(&|r| r.snapshot.seconds),
                        spp: mean(&|r| r.snapshot.spp),
                        relmse: LogInterval::of(&rel)?,
                        efficiency: LogInterval::of(&eff)?,
                        efficiencies: eff,
                        acceptance: sel[0]
                            .snapshot
                            .acceptance
                            .map(|_| mean(&|r| r.snapshot.acceptance.unwrap_or(0.0))),
                        reference_limited: sel.iter().filter(|r| r.reference_limited).count(),
                        diagnostics: diagnostics::mean(
                            &sel.iter().map(|r| &r.diagnostics).collect::<Vec<_>>(),
                        ),
                    })
                })
                .collect()
        })
        .collect()
}

/// The modes at `budget`, most efficient (geometric mean over seeds) first.
pub fn ranking(summaries: &[Vec<Summary>], budget: f64) -> Vec<&Summary> {
    let mut at: Vec<&Summary> = summaries
        .iter()
        .flatten()
        .filter(|s| s.budget == budget)
        .collect();
    at.sort_by(|a, b| b.efficiency.mean.total_cmp(&a.efficiency.mean));
    at
}

/// The verdict at `budget` ([`stats::verdict`] over the modes' per-seed efficiencies).
pub fn verdict_at(summaries: &[Vec<Summary>], budget: f64) -> Option<Verdict> {
    let modes: Vec<(String, Vec<f64>)> = summaries
        .iter()
        .flatten()
        .filter(|s| s.budget == budget)
        .map(|s| (s.mode.clone(), s.efficiencies.clone()))
        .collect();
    stats::verdict(&modes)
}

/// A verdict in words: "**veach** wins over bdpt: 2.31x as efficient (95% 1.80-2.96x)" or
/// "tie: a, b (a / b = 1.10x, 95% 0.80-1.51x)".
pub fn verdict_text(v: &Verdict) -> String {
    let iv = |r: &LogInterval| format!("{:.2}x, 95% {:.2}-{:.2}x", r.mean, r.lo, r.hi);
    match v {
        Verdict::Wins {
            winner,
            over,
            ratio,
        } => format!("**{winner}** wins over {over}: {}", iv(ratio)),
        Verdict::Tie { modes, ratio } => match (ratio, modes.as_slice()) {
            (Some(r), [a, b, ..]) => format!("tie: {} ({a} / {b} = {})", modes.join(", "), iv(r)),
            _ => format!("tie: {} (too few seeds to tell)", modes.join(", ")),
        },
        Verdict::Alone(m) => format!("{m} (the only mode with two seeds or more)"),
    }
}

/// An interval as "1.23e-2 (1.01e-2-1.50e-2)".
pub fn fmt_interval(i: &LogInterval) -> String {
    if i.n < 2 {
        return format!("{} (one seed)", fmt_e(i.mean));
    }
    format!("{} ({}-{})", fmt_e(i.mean), fmt_e(i.lo), fmt_e(i.hi))
}

/// The relMSE curves of one scene's modes: geometric means with their 95% intervals.
pub fn curves(cfg: &BenchConfig, sum: &[Vec<Summary>]) -> Vec<Curve> {
    cfg.modes
        .iter()
        .zip(sum)
        .map(|(spec, m)| Curve {
            label: spec.label(),
            points: m
                .iter()
                .map(|x| {
                    let i = finite(x.relmse);
                    (x.seconds, i.mean, i.lo, i.hi)
                })
                .collect(),
        })
        .collect()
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

pub fn fmt_e(v: f64) -> String {
    format!("{v:.3e}")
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
        "Machine: {}; threads: {threads}. Budgets {:?} s, seeds 0..{} per mode. Each run renders up to the largest budget and is snapshotted at the first pass (pt, bdpt) or round (MLT) boundary after each budget; time is wall-clock from the start of rendering (scene loaded, BVH built; the MLT bootstrap counts). relMSE = mean((x - r)^2 / (r^2 + 0.01)) over pixels and channels, less the reference's own noise (estimated from its two independent halves: E[(x - r)^2] = error + Var(r)); efficiency = 1 / (relMSE x seconds), higher is better. Figures over seeds are geometric means with 95% t-intervals on the logarithm; a mode is named the winner at a budget only where the 95% Welch interval of its efficiency ratio to every other mode excludes 1 (95% per comparison), and the modes are called a tie otherwise; modes with under two usable seeds take no part. spp counts camera samples (pt, bdpt) or mutations (MLT modes) per pixel. All rows: `results.csv` (one per seed and budget) and `diagnostics.csv`.",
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

/// The diagnostics of a summary as "b 0.972, b_se 1.07e-2, ess 123, ..." (three
/// significant digits), leaving out figures a mode does not compute (0) and depths that
/// hold under 1% of the chains' time.
pub fn diagnostics_text(d: &Diagnostics) -> String {
    d.iter()
        .filter(|(k, v)| *v != 0.0 && !(k.starts_with("share_depth") && *v < 0.01))
        .map(|(k, v)| {
            if v.abs() >= 0.1 && v.abs() < 1e4 {
                format!("{k} {v:.3}")
            } else {
                format!("{k} {v:.2e}")
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The verdict in words at each budget, marked where a mode it names has seeds whose
/// figure the reference's noise dominates, or where modes had too few seeds to take part.
pub fn verdicts(cfg: &BenchConfig, sum: &[Vec<Summary>]) -> Vec<(f64, String)> {
    cfg.times
        .iter()
        .filter_map(|&b| verdict_line(sum, b).map(|v| (b, v)))
        .collect()
}

/// The verdict at `budget` in words, with the marks of [`verdicts`] (the headline uses it
/// too, so that both say the same).
pub fn verdict_line(sum: &[Vec<Summary>], b: f64) -> Option<String> {
    let v = verdict_at(sum, b)?;
    let named: Vec<&str> = match &v {
        Verdict::Wins { winner, over, .. } => vec![winner, over],
        Verdict::Tie { modes, .. } => modes.iter().map(|m| m.as_str()).collect(),
        Verdict::Alone(m) => vec![m],
    };
    let at = || sum.iter().flatten().filter(|x| x.budget == b);
    let mut text = verdict_text(&v);
    if at().any(|x| x.reference_limited > 0 && named.contains(&x.mode.as_str())) {
        text.push_str(
            " [reference-limited: the reference's noise is half the figure or more in some seeds]",
        );
    }
    let few: Vec<&str> = at()
        .filter(|x| x.relmse.n < 2)
        .map(|x| x.mode.as_str())
        .collect();
    if !few.is_empty() {
        text.push_str(&format!(
            " [not compared, under two seeds: {}]",
            few.join(", ")
        ));
    }
    Some(text)
}

/// Whether the mode ranked first at `budget` is the named winner (the tables mark it).
pub fn winner_at(sum: &[Vec<Summary>], budget: f64, mode: &str) -> bool {
    matches!(verdict_at(sum, budget), Some(Verdict::Wins { winner, .. }) if winner == mode)
}

/// Each mode's run figures at the largest budget (modes without any left out).
pub fn figures(cfg: &BenchConfig, sum: &[Vec<Summary>]) -> Vec<(String, String)> {
    let last = *cfg.times.last().unwrap_or(&0.0);
    sum.iter()
        .flatten()
        .filter(|x| x.budget == last && !x.diagnostics.is_empty())
        .map(|x| (x.mode.clone(), diagnostics_text(&x.diagnostics)))
        .collect()
}

/// The columns of a scene's table ([`table`]).
pub const TABLE_HEADER: [&str; 9] = [
    "mode",
    "budget s",
    "time s",
    "spp",
    "relMSE: geometric mean (95%)",
    "relMSE: mean",
    "efficiency (95%)",
    "acceptance",
    "rank",
];

/// A scene's table, a row per mode and budget: the summary and its cells as text (in
/// [`TABLE_HEADER`] order; the markdown and the HTML report lay them out).
pub fn table(sum: &[Vec<Summary>]) -> Vec<(&Summary, [String; 9])> {
    sum.iter()
        .flatten()
        .map(|x| {
            let rank = ranking(sum, x.budget)
                .iter()
                .position(|y| y.mode == x.mode)
                .map_or(0, |p| p + 1);
            let mut notes = String::new();
            if x.reference_limited > 0 {
                notes += &format!(" (reference-limited in {} seeds)", x.reference_limited);
            }
            if x.dropped > 0 {
                notes += &format!(" ({} seeds left out: relMSE not positive)", x.dropped);
            }
            let cells = [
                x.mode.clone(),
                x.budget.to_string(),
                format!("{:.2}", x.seconds),
                format!("{:.1}", x.spp),
                format!("{}{notes}", fmt_interval(&x.relmse)),
                fmt_e(x.relmse_mean),
                fmt_interval(&x.efficiency),
                x.acceptance.map(|a| format!("{a:.3}")).unwrap_or_default(),
                rank.to_string(),
            ];
            (x, cells)
        })
        .collect()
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

//! The seeds of each (scene, mode, budget) summarised for the reports: geometric means and
//! 95% intervals ([`super::stats`]), the ranking by efficiency 1 / (relMSE x time), the
//! verdict at each budget in words, the table rows and plot curves that `report.md` and
//! `report.html` both lay out.

use super::diagnostics::{self, Diagnostics};
use super::plot::Curve;
use super::stats::{self, LogInterval, Verdict};
use super::{BenchConfig, Row};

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
    /// Efficiency 1 / (relMSE x seconds) per seed as (seed, value), and its interval.
    pub efficiencies: Vec<(u64, f64)>,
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
                    let seeded = sel
                        .iter()
                        .map(|r| r.seed)
                        .zip(eff.iter().copied())
                        .collect();
                    Some(Summary {
                        relmse_mean: mean(&|r| r.relmse),
                        dropped: all - sel.len(),
                        mode: label.clone(),
                        budget: b,
                        seconds: mean(&|r| r.snapshot.seconds),
                        spp: mean(&|r| r.snapshot.spp),
                        relmse: LogInterval::of(&rel)?,
                        efficiency: LogInterval::of(&eff)?,
                        efficiencies: seeded,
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
/// Reference-limited seeds take part: leaving them out would drop the best runs of the most
/// accurate mode (its error is what the reference's noise outgrows), a bias against it; the
/// verdict line marks them instead.
pub fn verdict_at(summaries: &[Vec<Summary>], budget: f64) -> Option<Verdict> {
    let modes: Vec<(String, stats::Seeded)> = summaries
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

pub fn fmt_e(v: f64) -> String {
    format!("{v:.3e}")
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
    let at = || sum.iter().flatten().filter(|x| x.budget == b);
    let mut text = verdict_text(&v);
    // " [what: mode (n), ...]" for the modes with n > 0 such seeds at this budget.
    let mut note = |what: &str, n: &dyn Fn(&Summary) -> usize| {
        let listed: Vec<String> = at()
            .filter(|x| n(x) > 0)
            .map(|x| format!("{} ({})", x.mode, n(x)))
            .collect();
        if !listed.is_empty() {
            text.push_str(&format!(" [{what}: {}]", listed.join(", ")));
        }
    };
    note(
        "reference-limited seeds, the reference's noise half their figure or more (their figure a floor at 1/20 of the raw one)",
        &|x| x.reference_limited,
    );
    note("seeds left out, their relMSE not a positive number", &|x| {
        x.dropped
    });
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::{Cells, parse_modes};
    use crate::driver::snapshot::Snapshot;
    use crate::image_io::Comparison;

    fn cfg() -> BenchConfig {
        BenchConfig {
            scenes: vec!["s.toml".into()],
            modes: parse_modes("pt,bdpt").unwrap(),
            times: vec![5.0],
            seeds: 4,
            out: "out".into(),
            references: Vec::new(),
            reference_dir: None,
            reference_mode: parse_modes("bdpt").unwrap().remove(0),
            reference_check: None,
            threads: 0,
            width: None,
            height: None,
            reference_factor: 1.0,
            progress: false,
            command_line: String::new(),
            cells: Cells::All,
        }
    }

    fn row(cfg: &BenchConfig, mode: usize, seed: u64, relmse: f64, limited: bool) -> Row {
        Row {
            scene: "s".into(),
            mode: cfg.modes[mode].clone(),
            seed,
            snapshot: Snapshot {
                budget: 5.0,
                seconds: 5.0,
                samples: 1,
                spp: 1.0,
                rays: 1,
                shadow_rays: 1,
                acceptance: None,
                pixels: Vec::new(),
            },
            comparison: Comparison {
                mean: [0.0; 3],
                reference_mean: [0.0; 3],
                rmse: [0.0; 3],
                relmse,
                max_abs_diff: 0.0,
            },
            relmse,
            reference_limited: limited,
            diagnostics: Vec::new(),
        }
    }

    /// The efficiencies keep their seeds when one is dropped (pt's seed 1 is a NaN), so the
    /// ratio pairs seed with seed: bdpt is 2x pt's relMSE at every seed while the seeds span
    /// 8x, which only pairing resolves; the verdict line names the dropped seed and the
    /// reference-limited one.
    #[test]
    fn seeds_stay_paired_and_the_verdict_names_what_it_lost() {
        let cfg = cfg();
        let base = [1e-3, 2e-3, 4e-3, 8e-3];
        let mut rows = Vec::new();
        for (seed, &v) in base.iter().enumerate() {
            let pt = if seed == 1 { f64::NAN } else { v };
            rows.push(row(&cfg, 0, seed as u64, pt, false));
            rows.push(row(
                &cfg,
                1,
                seed as u64,
                2.0 * v * (1.0 + 0.01 * seed as f64),
                seed == 3,
            ));
        }
        let sum = summarise(&cfg, &rows, "s");
        assert_eq!(sum[0][0].dropped, 1);
        assert_eq!(
            sum[0][0]
                .efficiencies
                .iter()
                .map(|e| e.0)
                .collect::<Vec<_>>(),
            vec![0, 2, 3]
        );
        match verdict_at(&sum, 5.0).unwrap() {
            Verdict::Wins { winner, ratio, .. } => {
                assert_eq!(winner, "pt");
                assert_eq!(ratio.n, 3);
                assert!(ratio.lo > 1.9 && ratio.hi < 2.2, "{ratio:?}");
            }
            v => panic!("{v:?}"),
        }
        let line = verdict_line(&sum, 5.0).unwrap();
        assert!(
            line.contains("seeds left out") && line.contains("pt (1)"),
            "{line}"
        );
        assert!(
            line.contains("reference-limited") && line.contains("bdpt (1)"),
            "{line}"
        );
    }
}

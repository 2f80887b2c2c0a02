//! Per-run figures beside the error, so that a report can say why a mode wins: acceptance
//! (per mutation for veach, small and large steps for pssmlt and mmlt), where the chains
//! spend their time by path depth, the effective sample size of the image regions, the
//! normaliser b with its standard error, and the largest share of b one start path holds.
//! Taken from the run's final statistics (the largest budget), as named numbers: one list
//! for every mode, so the CSV and the report need no per-mode columns.

use crate::render::RenderOutput;

/// One run's figures: `(name, value)` in a fixed order per mode.
pub type Diagnostics = Vec<(String, f64)>;

/// The figures of `out` (empty for pt and bdpt, which have none of these).
pub fn of(out: &RenderOutput) -> Diagnostics {
    let mut d = Diagnostics::new();
    if let Some(m) = &out.mlt {
        d.push(("b".into(), m.b));
        d.push(("b_se".into(), m.b_se));
        d.push(("b_samples".into(), m.b_samples as f64));
        d.push(("ess".into(), m.effective_sample_size));
        d.push(("acceptance".into(), m.acceptance));
        if m.small_steps + m.large_steps > 0 {
            d.push(("acceptance_small".into(), m.acceptance_small));
            d.push(("acceptance_large".into(), m.acceptance_large));
        }
        d.push(("bootstrap_s".into(), m.bootstrap_seconds));
        // The share of b the chains start with on one bootstrap path: where it is large,
        // that many chains may hold a bright path for the whole run (the start-up error).
        d.push(("bootstrap_top_share".into(), m.bootstrap_top_share));
        // mmlt: the mutations of each depth's chains (every chain makes the same number, so
        // this is the share of chains; the time share grows with depth beyond it).
        let total: u64 = m.targets.iter().map(|t| t.mutations).sum();
        if m.targets.len() > 1 && total > 0 {
            for t in m.targets.iter().filter(|t| t.mutations > 0) {
                d.push((
                    format!("share_depth{}", t.depth),
                    t.mutations as f64 / total as f64,
                ));
            }
        }
    }
    if let Some(v) = &out.veach {
        for m in v.mutations.iter().filter(|m| m.proposed > 0) {
            d.push((
                format!("acceptance_{}", m.name),
                m.accepted as f64 / m.proposed as f64,
            ));
        }
        for (depth, &s) in v.time_share_by_depth.iter().enumerate() {
            if s > 0.0 {
                d.push((format!("share_depth{depth}"), s));
            }
        }
    }
    d
}

/// The mean over runs of each figure, in the order of first appearance.
pub fn mean(runs: &[&Diagnostics]) -> Diagnostics {
    let mut out: Vec<(String, f64, usize)> = Vec::new();
    for d in runs {
        for (k, v) in d.iter() {
            match out.iter_mut().find(|e| &e.0 == k) {
                Some(e) => {
                    e.1 += v;
                    e.2 += 1;
                }
                None => out.push((k.clone(), *v, 1)),
            }
        }
    }
    out.into_iter().map(|(k, s, n)| (k, s / n as f64)).collect()
}

#[cfg(test)]
mod tests {
    #[test]
    fn mean_keeps_the_order_and_averages_per_name() {
        let a = vec![("b".to_string(), 1.0), ("ess".to_string(), 10.0)];
        let b = vec![("b".to_string(), 3.0), ("x".to_string(), 5.0)];
        let m = super::mean(&[&a, &b]);
        assert_eq!(
            m,
            vec![
                ("b".to_string(), 2.0),
                ("ess".to_string(), 10.0),
                ("x".to_string(), 5.0)
            ]
        );
    }
}

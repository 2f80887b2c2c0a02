//! Confidence over seeds: intervals for a mode's relMSE and for the efficiency ratio of two
//! modes, and the verdict (a winner, or a tie) that the report states.
//!
//! relMSE and time are positive and their spread over seeds is multiplicative (an MLT
//! mode's relMSE spans 2x over seeds where BDPT's spans 10%), so both intervals are
//! Student t-intervals on the logarithm: for per-seed values v_i, y_i = ln v_i, the interval
//! exp(mean(y) +- t_{0.975, n-1} s_y / sqrt(n)) holds the geometric mean with 95%
//! confidence when ln v is roughly normal. The geometric mean is the typical run's figure,
//! exp E[ln v]; it sits below the arithmetic mean (for relMSE, the MSE) by about
//! exp(s^2 / 2) for a log-spread s, so the report shows the arithmetic mean beside it. Two
//! modes' runs are independent renders (the same seed numbers drive different algorithms;
//! the bench interleaves modes within each seed so that drift of the machine's speed
//! spreads over all of them), so their log-efficiency difference gets Welch's interval
//! (unequal variances, Welch-Satterthwaite degrees of freedom, rounded down: conservative).

/// A positive quantity over seeds: its geometric mean and 95% interval, from `n` values.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogInterval {
    pub mean: f64,
    pub lo: f64,
    pub hi: f64,
    pub n: usize,
}

/// Two-sided 95% quantile of Student's t with `df` degrees of freedom, rounded down to the
/// nearest tabulated value (conservative): the table up to 30, then 30, 40, 60 and 120, and
/// the normal's from 1000.
pub fn t975(df: f64) -> f64 {
    const TABLE: [f64; 30] = [
        12.706, 4.303, 3.182, 2.776, 2.571, 2.447, 2.365, 2.306, 2.262, 2.228, 2.201, 2.179, 2.160,
        2.145, 2.131, 2.120, 2.110, 2.101, 2.093, 2.086, 2.080, 2.074, 2.069, 2.064, 2.060, 2.056,
        2.052, 2.048, 2.045, 2.042,
    ];
    let d = df.floor().max(1.0);
    if d <= 30.0 {
        TABLE[d as usize - 1]
    } else if d < 40.0 {
        2.042
    } else if d < 60.0 {
        2.021
    } else if d < 120.0 {
        2.000
    } else if d < 1000.0 {
        1.980
    } else {
        1.960
    }
}

fn mean_var(y: &[f64]) -> (f64, f64) {
    let n = y.len() as f64;
    let m = y.iter().sum::<f64>() / n;
    let v = if y.len() > 1 {
        y.iter().map(|v| (v - m).powi(2)).sum::<f64>() / (n - 1.0)
    } else {
        f64::INFINITY
    };
    (m, v)
}

impl LogInterval {
    /// The interval of `values` (all positive; `None` when one is not, or there are none).
    /// One value gives an infinite interval: one seed says nothing about the spread.
    pub fn of(values: &[f64]) -> Option<LogInterval> {
        if values.is_empty() || values.iter().any(|&v| !(v > 0.0) || !v.is_finite()) {
            return None;
        }
        let y: Vec<f64> = values.iter().map(|v| v.ln()).collect();
        let (m, var) = mean_var(&y);
        let half = if y.len() > 1 {
            t975((y.len() - 1) as f64) * (var / y.len() as f64).sqrt()
        } else {
            f64::INFINITY
        };
        Some(LogInterval {
            mean: m.exp(),
            lo: (m - half).exp(),
            hi: (m + half).exp(),
            n: y.len(),
        })
    }

    /// Whether the interval holds `v`.
    pub fn contains(&self, v: f64) -> bool {
        self.lo <= v && v <= self.hi
    }
}

/// The ratio of geometric means a / b with its 95% Welch interval, from independent
/// per-seed values (e.g. the efficiency 1 / (relMSE x seconds) of two modes). `None` unless
/// both have at least two positive values.
pub fn ratio(a: &[f64], b: &[f64]) -> Option<LogInterval> {
    if a.len() < 2 || b.len() < 2 {
        return None;
    }
    LogInterval::of(a)?;
    LogInterval::of(b)?;
    let ya: Vec<f64> = a.iter().map(|v| v.ln()).collect();
    let yb: Vec<f64> = b.iter().map(|v| v.ln()).collect();
    let ((ma, va), (mb, vb)) = (mean_var(&ya), mean_var(&yb));
    let (na, nb) = (a.len() as f64, b.len() as f64);
    let (qa, qb) = (va / na, vb / nb);
    let se = (qa + qb).sqrt();
    // Welch-Satterthwaite; identical runs (se = 0) give the smaller sample's df.
    let df = if se > 0.0 {
        (qa + qb).powi(2) / (qa * qa / (na - 1.0) + qb * qb / (nb - 1.0))
    } else {
        na.min(nb) - 1.0
    };
    let d = ma - mb;
    let half = t975(df) * se;
    Some(LogInterval {
        mean: d.exp(),
        lo: (d - half).exp(),
        hi: (d + half).exp(),
        n: a.len().min(b.len()),
    })
}

/// What the seeds say about the two most efficient modes at a budget.
#[derive(Clone, Debug, PartialEq)]
pub enum Verdict {
    /// The first is more efficient, by `ratio` (its 95% interval excludes 1).
    Wins {
        winner: String,
        over: String,
        ratio: LogInterval,
    },
    /// The interval of the ratio holds 1 (or there are too few seeds to say).
    Tie {
        modes: Vec<String>,
        ratio: Option<LogInterval>,
    },
    /// Only one mode has at least two seeds.
    Alone(String),
}

/// The verdict among `modes` (label, per-seed efficiencies). Modes with fewer than two
/// positive values take no part (one seed says nothing about the spread); the rest are
/// ranked by geometric mean. The first wins only if its ratio to *every* other mode
/// excludes 1 (`over` is the runner-up, `ratio` the ratio to it); otherwise every mode whose
/// ratio to the first holds 1 ties with it. Each interval is 95% per comparison: over many
/// budgets and scenes an occasional spurious winner is expected (about one in twenty
/// comparisons of equally efficient modes).
pub fn verdict(modes: &[(String, Vec<f64>)]) -> Option<Verdict> {
    let mut ranked: Vec<(&String, &Vec<f64>, f64)> = modes
        .iter()
        .filter(|(_, v)| v.len() >= 2)
        .filter_map(|(l, v)| LogInterval::of(v).map(|i| (l, v, i.mean)))
        .collect();
    ranked.sort_by(|a, b| b.2.total_cmp(&a.2));
    let (best, bv, _) = *ranked.first()?;
    let Some(&(second, sv, _)) = ranked.get(1) else {
        return Some(Verdict::Alone(best.clone()));
    };
    let r = ratio(bv, sv);
    let beats_all = ranked[1..]
        .iter()
        .all(|&(_, v, _)| ratio(bv, v).is_some_and(|q| q.lo > 1.0));
    match r {
        Some(r) if beats_all => Some(Verdict::Wins {
            winner: best.clone(),
            over: second.clone(),
            ratio: r,
        }),
        _ => {
            let mut tied = vec![best.clone()];
            for &(l, v, _) in &ranked[1..] {
                if ratio(bv, v).is_none_or(|q| q.lo <= 1.0) {
                    tied.push(l.clone());
                }
            }
            Some(Verdict::Tie {
                modes: tied,
                ratio: r,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Known values: the logs of these are -1, 0, 0, 1 (computed by hand below), and the
    /// table's entries are Student's.
    #[test]
    fn log_interval_matches_a_hand_computation() {
        // y = ln v = -1, 0, 0, 1: mean 0, s^2 = 2/3, se = sqrt(2/3 / 4) = 0.408248.
        let e = std::f64::consts::E;
        let i = LogInterval::of(&[1.0 / e, 1.0, 1.0, e]).unwrap();
        let half = 3.182 * (2.0f64 / 3.0 / 4.0).sqrt();
        assert!((i.mean - 1.0).abs() < 1e-12);
        assert!((i.lo - (-half).exp()).abs() < 1e-9 && (i.hi - half.exp()).abs() < 1e-9);
        assert!(i.contains(1.0) && i.contains(3.0) && !i.contains(4.0));
        assert_eq!(t975(1.0), 12.706);
        assert_eq!(t975(7.9), 2.365);
        assert_eq!(t975(1000.0), 1.96);
        assert_eq!(t975(500.0), 1.98);
        assert!(LogInterval::of(&[1.0, 0.0]).is_none());
        assert!(LogInterval::of(&[2.0]).unwrap().hi.is_infinite());
    }

    /// Coverage: over many sets of 4 log-normal draws, the 95% interval holds the true
    /// geometric mean about 95% of the time (a wrong quantile, or the normal's 1.96 with
    /// n = 4, gives 86-90%).
    #[test]
    fn log_interval_covers_the_truth_95_percent_of_the_time() {
        use rand::{Rng, SeedableRng};
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(7);
        let mut unit = move || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
        let mut normal = || {
            let (u1, u2) = (1.0 - unit(), unit());
            (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
        };
        let trials = 20_000;
        let mut inside = 0;
        for _ in 0..trials {
            let v: Vec<f64> = (0..4).map(|_| (0.5 * normal() + 1.0).exp()).collect();
            inside += LogInterval::of(&v).unwrap().contains(1f64.exp()) as usize;
        }
        let cover = inside as f64 / trials as f64;
        // Binomial se at 95%: 0.0015; 3 se either way.
        assert!((cover - 0.95).abs() < 0.0046, "coverage {cover}");
    }

    #[test]
    fn a_clear_winner_wins_and_overlapping_modes_tie() {
        let fast = vec![10.0, 11.0, 9.5, 10.5];
        let slow = vec![5.0, 5.5, 4.8, 5.2];
        let noisy = vec![3.0, 20.0, 8.0, 12.0];
        match verdict(&[("a".into(), slow.clone()), ("b".into(), fast.clone())]).unwrap() {
            Verdict::Wins {
                winner,
                over,
                ratio,
            } => {
                assert_eq!((winner.as_str(), over.as_str()), ("b", "a"));
                assert!(ratio.lo > 1.0 && (ratio.mean - 2.0).abs() < 0.1);
            }
            v => panic!("{v:?}"),
        }
        match verdict(&[
            ("a".into(), fast.clone()),
            ("c".into(), noisy),
            ("d".into(), slow),
        ])
        .unwrap()
        {
            Verdict::Tie { modes, ratio } => {
                assert_eq!(modes, vec!["a".to_string(), "c".to_string()]);
                assert!(ratio.unwrap().contains(1.0));
            }
            v => panic!("{v:?}"),
        }
        // a beats the tight runner-up b2 but not the noisy c2 ranked below it: no winner.
        let b2 = vec![8.0, 8.2, 7.9, 8.1];
        let c2 = vec![2.0, 30.0, 4.0, 15.0];
        match verdict(&[
            ("a".into(), fast.clone()),
            ("b2".into(), b2),
            ("c2".into(), c2),
        ])
        .unwrap()
        {
            Verdict::Tie { modes, .. } => {
                assert_eq!(modes, vec!["a".to_string(), "c2".to_string()])
            }
            v => panic!("{v:?}"),
        }
        // A one-seed mode takes no part, whatever its value.
        assert_eq!(
            verdict(&[("a".into(), fast.clone()), ("one".into(), vec![1e9])]).unwrap(),
            Verdict::Alone("a".into())
        );
        assert_eq!(
            verdict(&[("a".into(), fast)]).unwrap(),
            Verdict::Alone("a".into())
        );
    }
}

//! Confidence over seeds: intervals for a mode's relMSE and for the efficiency ratio of two
//! modes, and the verdict (a winner, or a tie) that the report states.
//!
//! relMSE and time are positive and their spread over seeds is multiplicative (an MLT
//! mode's relMSE spans 2x over seeds where BDPT's spans 10%), so both intervals are
//! Student t-intervals on the logarithm: for per-seed values v_i, y_i = ln v_i, the interval
//! exp(mean(y) +- t_{0.975, n-1} s_y / sqrt(n)) holds the geometric mean with 95%
//! confidence when ln v is roughly normal. The geometric mean is the typical run's figure,
//! exp E[ln v]; it sits below the arithmetic mean (for relMSE, the MSE) by about
//! exp(s^2 / 2) for a log-spread s, so the report shows the arithmetic mean beside it.
//!
//! Two modes' runs at one seed are not independent: the veach variants and fused share the
//! seed's bootstrap, pt and bdpt its per-pixel random streams (measured: per-seed
//! log-efficiencies of veach and fused correlate 0.7-0.8). So the efficiency ratio of two
//! modes gets the paired interval, a t-interval (n - 1 degrees of freedom) on the per-seed
//! differences ln a_i - ln b_i: valid whether or not the pairs correlate (the seeds are
//! independent of each other), and narrower where they do, since Var(ln a - ln b) =
//! s_a^2 + s_b^2 - 2 rho s_a s_b. (Welch's interval, used before, drops the covariance:
//! conservative for rho > 0, and it called ties that the pairing resolves.)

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

/// The ratio of geometric means a / b over the seeds both have, with its 95% paired
/// interval: per seed d_i = ln a_i - ln b_i, exp(mean(d) +- t_{0.975, n-1} s_d / sqrt(n)).
/// `a` and `b` are (seed, value) pairs, e.g. the efficiency 1 / (relMSE x seconds) of two
/// modes. `None` unless at least two seeds have positive values in both.
pub fn ratio(a: &[(u64, f64)], b: &[(u64, f64)]) -> Option<LogInterval> {
    let ok = |v: f64| v > 0.0 && v.is_finite();
    let d: Vec<f64> = a
        .iter()
        .filter(|(_, va)| ok(*va))
        .filter_map(|&(seed, va)| {
            b.iter()
                .find(|&&(s, vb)| s == seed && ok(vb))
                .map(|&(_, vb)| va.ln() - vb.ln())
        })
        .collect();
    if d.len() < 2 {
        return None;
    }
    let (m, var) = mean_var(&d);
    let n = d.len() as f64;
    let half = t975(n - 1.0) * (var / n).sqrt();
    Some(LogInterval {
        mean: m.exp(),
        lo: (m - half).exp(),
        hi: (m + half).exp(),
        n: d.len(),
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
    /// The interval of the ratio holds 1 (or there are too few seeds to say): `modes` in
    /// rank order, `ratio` that of the first to the first other one with a ratio (the
    /// second, unless it shares under two seeds with the first).
    Tie {
        modes: Vec<String>,
        ratio: Option<LogInterval>,
    },
    /// Only one mode has at least two seeds.
    Alone(String),
}

/// Per-seed values of a mode: (seed, value).
pub type Seeded = Vec<(u64, f64)>;

/// The verdict among `modes` (label, per-seed efficiencies as (seed, value)). Modes with fewer than two
/// positive values take no part (one seed says nothing about the spread); the rest are
/// ranked by geometric mean. The first wins only if its ratio to *every* other mode
/// excludes 1 (`over` is the runner-up, `ratio` the ratio to it); otherwise every mode whose
/// ratio to the first holds 1 ties with it. Each interval is 95% per comparison: over many
/// budgets and scenes an occasional spurious winner is expected (about one in twenty
/// comparisons of equally efficient modes).
pub fn verdict(modes: &[(String, Seeded)]) -> Option<Verdict> {
    let mut ranked: Vec<(&String, &Seeded, f64)> = modes
        .iter()
        .filter(|(_, v)| v.len() >= 2)
        .filter_map(|(l, v)| {
            let values: Vec<f64> = v.iter().map(|&(_, x)| x).collect();
            LogInterval::of(&values).map(|i| (l, v, i.mean))
        })
        .collect();
    ranked.sort_by(|a, b| b.2.total_cmp(&a.2));
    let (best, bv, _) = *ranked.first()?;
    if ranked.len() < 2 {
        return Some(Verdict::Alone(best.clone()));
    }
    // The first mode's ratio to each other one, in rank order.
    let ratios: Vec<(&String, Option<LogInterval>)> = ranked[1..]
        .iter()
        .map(|&(l, v, _)| (l, ratio(bv, v)))
        .collect();
    match ratios[0] {
        (second, Some(r)) if ratios.iter().all(|(_, q)| q.is_some_and(|q| q.lo > 1.0)) => {
            Some(Verdict::Wins {
                winner: best.clone(),
                over: second.clone(),
                ratio: r,
            })
        }
        _ => {
            // The ratio shown is to the first mode that ties (the runner-up may not: a
            // noisier mode ranked below it can).
            let tied: Vec<&(&String, Option<LogInterval>)> = ratios
                .iter()
                .filter(|(_, q)| q.is_none_or(|q| q.lo <= 1.0))
                .collect();
            Some(Verdict::Tie {
                modes: std::iter::once(best.clone())
                    .chain(tied.iter().map(|(l, _)| (*l).clone()))
                    .collect(),
                ratio: tied.iter().find_map(|(_, q)| *q),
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

    fn seeded(v: &[f64]) -> Vec<(u64, f64)> {
        v.iter().enumerate().map(|(i, &x)| (i as u64, x)).collect()
    }

    /// Runs that share a seed's randomness (the veach variants' bootstrap) move together:
    /// a mode 1.2x as efficient as another at every seed, while both span 30x over seeds,
    /// wins under the paired interval (Welch's, blind to the pairing, called it a tie).
    /// Seeds pair by number, not by position, and a seed one mode lacks is left out.
    #[test]
    fn the_ratio_pairs_the_seeds() {
        let b = seeded(&[1.0, 10.0, 3.0, 30.0]);
        let a = seeded(&[1.25, 11.8, 3.6, 36.6]);
        let r = ratio(&a, &b).unwrap();
        assert!(r.lo > 1.1 && r.hi < 1.3 && r.n == 4, "{r:?}");
        match verdict(&[("b".into(), b.clone()), ("a".into(), a.clone())]).unwrap() {
            Verdict::Wins { winner, .. } => assert_eq!(winner, "a"),
            v => panic!("{v:?}"),
        }
        // Hand computation: d = ln 2 and ln 4, mean 1.5 ln 2, s_d = ln 2 / sqrt 2.
        let a2 = vec![(3, 8.0), (0, 2.0), (9, 5.0)];
        let b2 = vec![(0, 1.0), (3, 2.0), (5, 1.0)];
        let r = ratio(&a2, &b2).unwrap();
        let ln2 = std::f64::consts::LN_2;
        let half = 12.706 * ln2 / 2f64.sqrt() / 2f64.sqrt();
        assert_eq!(r.n, 2);
        assert!((r.mean - (1.5 * ln2).exp()).abs() < 1e-12);
        assert!((r.lo - (1.5 * ln2 - half).exp()).abs() < 1e-9);
        assert!(ratio(&a2[..1], &b2).is_none());
    }

    #[test]
    fn a_clear_winner_wins_and_overlapping_modes_tie() {
        let fast = seeded(&[10.0, 11.0, 9.5, 10.5]);
        let slow = seeded(&[5.0, 5.5, 4.8, 5.2]);
        let noisy = seeded(&[3.0, 20.0, 8.0, 12.0]);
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
        let b2 = seeded(&[8.0, 8.2, 7.9, 8.1]);
        let c2 = seeded(&[2.0, 30.0, 4.0, 15.0]);
        match verdict(&[
            ("a".into(), fast.clone()),
            ("b2".into(), b2),
            ("c2".into(), c2.clone()),
        ])
        .unwrap()
        {
            Verdict::Tie { modes, ratio } => {
                assert_eq!(modes, vec!["a".to_string(), "c2".to_string()]);
                // The ratio shown is a / c2, the pair the text names, not a / b2.
                assert_eq!(ratio, super::ratio(&fast, &c2));
            }
            v => panic!("{v:?}"),
        }
        // A one-seed mode takes no part, whatever its value.
        assert_eq!(
            verdict(&[("a".into(), fast.clone()), ("one".into(), seeded(&[1e9]))]).unwrap(),
            Verdict::Alone("a".into())
        );
        assert_eq!(
            verdict(&[("a".into(), fast)]).unwrap(),
            Verdict::Alone("a".into())
        );
    }
}

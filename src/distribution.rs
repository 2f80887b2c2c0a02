//! Piecewise-constant 1-D distributions (light selection by power, filter tables).

/// A discrete distribution over `n` items with probabilities proportional to `weights`,
/// sampled by inverting its CDF.
#[derive(Clone, Debug)]
pub struct Distribution1D {
    pmf: Vec<f32>,
    cdf: Vec<f32>,
    total: f64,
}

impl Distribution1D {
    /// `None` when no weight is positive (nothing to sample).
    pub fn new(weights: &[f32]) -> Option<Self> {
        let total: f64 = weights.iter().map(|&w| w.max(0.0) as f64).sum();
        if !(total > 0.0) || !total.is_finite() {
            return None;
        }
        let mut cdf = Vec::with_capacity(weights.len() + 1);
        let mut acc = 0.0f64;
        cdf.push(0.0);
        for &w in weights {
            acc += w.max(0.0) as f64;
            cdf.push((acc / total) as f32);
        }
        *cdf.last_mut().unwrap() = 1.0;
        // Each item's probability is the width of its CDF interval as stored, the
        // probability with which `sample` actually picks it, not w_i / total: the two differ
        // by the f32 rounding of the CDF (6e-8 absolute), which for an item of probability
        // 1e-5 (one of a large emissive mesh's triangles) is 0.6%, and an item whose
        // interval rounds to nothing is never picked, so it must have probability zero.
        let pmf = cdf.windows(2).map(|c| c[1] - c[0]).collect();
        Some(Self { pmf, cdf, total })
    }

    pub fn len(&self) -> usize {
        self.pmf.len()
    }
    pub fn is_empty(&self) -> bool {
        self.pmf.is_empty()
    }
    /// Sum of the (clamped) weights.
    pub fn total(&self) -> f64 {
        self.total
    }
    /// Probability of item `i`.
    pub fn pmf(&self, i: usize) -> f32 {
        self.pmf[i]
    }

    /// The numbers u that [`Distribution1D::sample`] maps to item `i`: [cdf_i, cdf_{i+1}),
    /// width pmf_i (empty for an item of probability zero).
    pub fn preimage(&self, i: usize) -> crate::sampling::Interval {
        crate::sampling::Interval::new(self.cdf[i], self.cdf[i + 1])
    }

    /// Returns (index, probability, u remapped to [0,1) within the chosen bin).
    pub fn sample(&self, u: f32) -> (usize, f32, f32) {
        // Largest i with cdf[i] <= u, skipping empty bins.
        let mut i = self.cdf.partition_point(|&c| c <= u).saturating_sub(1);
        i = i.min(self.pmf.len() - 1);
        while self.pmf[i] == 0.0 && i + 1 < self.pmf.len() {
            i += 1;
        }
        while self.pmf[i] == 0.0 && i > 0 {
            i -= 1;
        }
        let du = ((u - self.cdf[i]) / self.pmf[i]).clamp(0.0, 1.0 - f32::EPSILON / 2.0);
        (i, self.pmf[i], du)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each item's probability is exactly the width of the CDF interval `sample` picks it
    /// from, so a density that divides by it matches the sampler: an item whose share rounds
    /// below the CDF's resolution has probability zero and is never picked, and the
    /// probabilities sum to one. (w / total in f32 differs from the widths by the CDF's
    /// rounding, 6e-8 absolute, which a test of this form fails.)
    #[test]
    fn probabilities_are_the_intervals_sample_picks_from() {
        let d = Distribution1D::new(&[1.0, 1e-9, 3e-6, 0.5, 2e-7]).unwrap();
        for i in 0..d.len() {
            assert_eq!(d.pmf(i), d.preimage(i).width(), "item {i}");
        }
        assert_eq!(d.pmf(1), 0.0, "below the CDF's resolution");
        let sum: f32 = (0..d.len()).map(|i| d.pmf(i)).sum();
        assert!((sum - 1.0).abs() < 1e-6);
        for k in 0..100_000u32 {
            let u = k as f32 / 100_000.0;
            let (i, p, _) = d.sample(u);
            assert_ne!(i, 1);
            assert!(d.preimage(i).contains(u) && p == d.pmf(i));
        }
    }
}

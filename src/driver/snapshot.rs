//! Snapshots of a time-bounded render (`--snapshots`): the image as it stood at the first
//! pass boundary (pt, bdpt) or round boundary (MLT modes) after each of a list of wall-clock
//! budgets, normalised as the final image would be had the render stopped there.
//!
//! Taking a snapshot only reads the drivers' films and counters, so the final image is the
//! same with or without snapshots (a time-bounded render's length depends on the clock anyway).

use crate::color::Rgb;
use serde::Serialize;

/// The render as it stood at one budget.
#[derive(Clone, Debug, Serialize, serde::Deserialize)]
pub struct Snapshot {
    /// The budget this snapshot answers, in seconds from the start of rendering.
    pub budget: f64,
    /// Seconds from the start of rendering (scene loaded, BVH built) when it was taken.
    pub seconds: f64,
    /// Camera samples (pt, bdpt) or mutations (MLT modes) made so far.
    pub samples: u64,
    /// Samples (or mutations) per pixel so far.
    pub spp: f64,
    /// Closest-hit rays so far (MLT modes: the bootstrap's included).
    pub rays: u64,
    /// Occlusion rays so far.
    pub shadow_rays: u64,
    /// MLT modes: accepted over proposed mutations so far.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub acceptance: Option<f64>,
    /// The image (linear RGB, row-major).
    #[serde(skip)]
    pub pixels: Vec<Rgb>,
}

/// What a driver reports at a boundary: a snapshot without its budget and time.
pub struct State {
    pub pixels: Vec<Rgb>,
    pub samples: u64,
    pub rays: u64,
    pub shadow_rays: u64,
    pub acceptance: Option<f64>,
}

/// The budgets still to be met and the snapshots taken so far.
#[derive(Default)]
pub struct SnapshotPlan {
    /// Ascending, without duplicates.
    budgets: Vec<f64>,
    taken: Vec<Snapshot>,
}

impl SnapshotPlan {
    /// A plan for `budgets` (seconds, any order; duplicates count once).
    pub fn new(budgets: &[f64]) -> Self {
        let mut b = budgets.to_vec();
        b.sort_by(f64::total_cmp);
        b.dedup();
        Self {
            budgets: b,
            taken: Vec::new(),
        }
    }

    /// Is a budget due at `seconds`? (Drivers call [`Self::at_boundary`] anyway; this lets
    /// them skip preparing anything.)
    pub fn due(&self, seconds: f64) -> bool {
        self.budgets
            .get(self.taken.len())
            .is_some_and(|&b| b <= seconds)
    }

    /// The budget of the next snapshot to take, if any.
    pub fn next_budget(&self) -> Option<f64> {
        self.budgets.get(self.taken.len()).copied()
    }

    /// At a pass or round boundary `seconds` after the start: every budget that has passed
    /// and has no snapshot yet gets `state()` (called at most once).
    pub fn at_boundary(&mut self, seconds: f64, state: impl FnOnce() -> State) {
        if self.due(seconds) {
            self.record(seconds, state(), |b| b <= seconds);
        }
    }

    /// At the end of the render: the budgets not reached (the render stops before a pass or
    /// round would end past `--time`) get the final `state()`.
    pub fn finish(&mut self, seconds: f64, state: impl FnOnce() -> State) {
        if self.taken.len() < self.budgets.len() {
            self.record(seconds, state(), |_| true);
        }
    }

    fn record(&mut self, seconds: f64, s: State, take: impl Fn(f64) -> bool) {
        let spp = s.samples as f64 / s.pixels.len().max(1) as f64;
        while let Some(&budget) = self.budgets.get(self.taken.len()) {
            if !take(budget) {
                break;
            }
            self.taken.push(Snapshot {
                budget,
                seconds,
                samples: s.samples,
                spp,
                rays: s.rays,
                shadow_rays: s.shadow_rays,
                acceptance: s.acceptance,
                pixels: s.pixels.clone(),
            });
        }
    }

    /// The snapshots, in budget order.
    pub fn into_snapshots(self) -> Vec<Snapshot> {
        self.taken
    }
}

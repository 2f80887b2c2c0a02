//! What a path sampler counts as it traces: rays, shadow rays, samples and the samples it
//! had to discard. Every driver keeps these per tile or chain group and sums them in a fixed
//! order.

use serde::Serialize;

/// Event counters kept per tile (or chain group) and summed in tile order.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, serde::Deserialize)]
pub struct Counters {
    /// Closest-hit rays.
    pub rays: u64,
    /// Occlusion (shadow) rays.
    pub shadow_rays: u64,
    /// Camera samples taken.
    pub samples: u64,
    /// Samples discarded because their estimate was NaN, infinite or negative.
    pub nonfinite: u64,
}

impl Counters {
    pub fn add(&mut self, o: &Counters) {
        self.rays += o.rays;
        self.shadow_rays += o.shadow_rays;
        self.samples += o.samples;
        self.nonfinite += o.nonfinite;
    }
}

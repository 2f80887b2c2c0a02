//! The `OUT.stats.json` written beside every render.

use crate::integrator::{Counters, RenderOutput};
use crate::settings::RenderSettings;
use serde::Serialize;

/// Everything a run reports about itself.
#[derive(Serialize)]
pub struct RenderStats<'a> {
    pub mode: &'static str,
    pub scene: &'a str,
    pub command_line: String,
    pub settings: &'a RenderSettings,
    pub width: u32,
    pub height: u32,
    pub threads: usize,
    pub spp_requested: u32,
    pub spp_done: u32,
    pub counters: Counters,
    /// Samples with a NaN, infinite or negative estimate, discarded before the film.
    pub nonfinite_discarded: u64,
    pub load_seconds: f64,
    pub bvh_build_seconds: f64,
    pub render_seconds: f64,
    pub wall_seconds: f64,
    pub rays_per_second: f64,
    pub interrupted: bool,
    /// MLT modes: mutations, acceptance, b and b_k with standard errors, ESS.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub mlt: Option<crate::mlt::MltStats>,
    /// `--snapshots`: budget, seconds, samples or mutations, rays, acceptance of each
    /// `OUT.snapN.exr`.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    pub snapshots: &'a [crate::integrator::snapshot::Snapshot],
}

impl<'a> RenderStats<'a> {
    pub fn new(
        scene: &'a str,
        settings: &'a RenderSettings,
        out: &'a RenderOutput,
        threads: usize,
        load_seconds: f64,
        bvh_build_seconds: f64,
        wall_seconds: f64,
    ) -> Self {
        let rays = (out.counters.rays + out.counters.shadow_rays) as f64;
        Self {
            mode: settings.mode.name(),
            scene,
            command_line: std::env::args().collect::<Vec<_>>().join(" "),
            settings,
            width: out.width,
            height: out.height,
            threads,
            spp_requested: settings.spp,
            spp_done: out.spp_done,
            counters: out.counters,
            nonfinite_discarded: out.counters.nonfinite,
            load_seconds,
            bvh_build_seconds,
            render_seconds: out.render_seconds,
            wall_seconds,
            rays_per_second: if out.render_seconds > 0.0 {
                rays / out.render_seconds
            } else {
                0.0
            },
            interrupted: out.interrupted,
            mlt: out.mlt.clone(),
            snapshots: &out.snapshots,
        }
    }
}

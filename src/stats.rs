//! The `OUT.stats.json` written beside every render.

use crate::driver::snapshot::Snapshot;
use crate::metropolis::MltStats;
use crate::path::Counters;
use crate::render::{RenderOutput, RenderSettings};
use crate::veach::stats::VeachStats;
use serde::Serialize;

/// Everything a run reports about itself.
/// (The settings as raw JSON keep their field order; shards and merges write them alike.)
#[derive(Serialize)]
pub struct RenderStats<'a> {
    pub mode: &'static str,
    pub scene: &'a str,
    pub command_line: String,
    /// The settings as the image header records them (`mlt.settings`).
    pub settings: Box<serde_json::value::RawValue>,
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
    pub mlt: Option<MltJson<'a>>,
    /// `--snapshots`: budget, seconds, samples or mutations, rays, acceptance of each
    /// `OUT.snapN.exr`.
    #[serde(skip_serializing_if = "<[_]>::is_empty")]
    pub snapshots: &'a [Snapshot],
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
        let json = serde_json::value::to_raw_value(settings).expect("settings serialise");
        Self::of(
            scene,
            (settings.mode.name(), settings.spp, json),
            out,
            threads,
            [load_seconds, bvh_build_seconds, wall_seconds],
        )
    }

    /// [`RenderStats::new`] from the mode's name, the requested spp and the settings as
    /// JSON (what `mlt merge` has of them: a shard's header); `seconds`: load, BVH build,
    /// wall.
    pub fn of(
        scene: &'a str,
        (mode, spp_requested, settings): (&'static str, u32, Box<serde_json::value::RawValue>),
        out: &'a RenderOutput,
        threads: usize,
        [load_seconds, bvh_build_seconds, wall_seconds]: [f64; 3],
    ) -> Self {
        let rays = (out.counters.rays + out.counters.shadow_rays) as f64;
        Self {
            mode,
            scene,
            command_line: std::env::args().collect::<Vec<_>>().join(" "),
            settings,
            width: out.width,
            height: out.height,
            threads,
            spp_requested,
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
            mlt: out.mlt.as_ref().map(|stats| MltJson {
                stats,
                veach: out.veach.as_ref(),
            }),
            snapshots: &out.snapshots,
        }
    }
}

/// The `mlt` object of the stats file: the Metropolis figures, with veach's own nested
/// under `veach`.
#[derive(Serialize)]
pub struct MltJson<'a> {
    #[serde(flatten)]
    pub stats: &'a MltStats,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub veach: Option<&'a VeachStats>,
}

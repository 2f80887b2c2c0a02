//! The one place that names every mode: [`Mode`], the merged [`RenderSettings`], and
//! [`render`], which hands a scene to the mode's algorithm and gathers what it returns
//! into a [`RenderOutput`].

pub mod merge;
mod settings;

pub use settings::{MAX_DEPTH, Mode, RenderSettings, UNBOUNDED_SPP};

use crate::color::Rgb;
use crate::driver::snapshot::{Snapshot, SnapshotPlan, State};
use crate::driver::{Progress, Rendered};
use crate::metropolis::{DebugImages, MltStats};
use crate::path::Counters;
use crate::pssmlt::Variant;
use crate::scene::Scene;
use crate::veach::stats::VeachStats;

/// What a finished (or interrupted) render returns.
pub struct RenderOutput {
    pub width: u32,
    pub height: u32,
    pub pixels: Vec<Rgb>,
    /// Extra images (bdpt `--strategy-images`: one per (s, t), see
    /// [`crate::bdpt::layer_of`]; Metropolis modes with `keep_groups`: one per chain group).
    pub layers: Vec<Vec<Rgb>>,
    /// Metropolis modes: the chain statistics.
    pub mlt: Option<MltStats>,
    /// veach: per-mutation and per-depth figures.
    pub veach: Option<VeachStats>,
    /// Metropolis `--debug-images`.
    pub mlt_debug: Option<DebugImages>,
    pub counters: Counters,
    /// Samples (or mutations) per pixel actually taken.
    pub spp_done: u32,
    /// Seconds from the start of rendering (scene already loaded).
    pub render_seconds: f64,
    pub interrupted: bool,
    /// `--snapshots`: the image at each budget (empty without).
    pub snapshots: Vec<Snapshot>,
    /// `--shard`: this shard's part (then `pixels` is empty).
    pub shard: Option<ShardPart>,
    /// The driver's unit films (a shard's; moved into `shard`).
    units: Vec<crate::film::Film>,
    /// The f64 film sums the image was made from: pt, bdpt and pssmlt one; veach the
    /// chains' and (with a direct pass) the direct pass's. Tests compare merges with them.
    pub sums: Vec<crate::film::Film>,
}

/// A shard's part of a render, as its shard file keeps it (`OUT.shardK`, docs/shards.md): the
/// mode's figures every shard computes alike (`common`), those of this shard's units
/// (`tally`), and the units' films in unit order.
pub struct ShardPart {
    /// The render's units: its chain groups (Metropolis modes) or pass blocks.
    pub total_units: usize,
    pub common: serde_json::Value,
    pub tally: serde_json::Value,
    pub films: Vec<crate::film::Film>,
}

/// Render `scene` with `settings` on the current rayon pool; `progress(done, total)` is called
/// after each pass (or Metropolis round). Fails only when a Metropolis bootstrap finds no
/// light.
pub fn render(
    scene: &Scene,
    settings: &RenderSettings,
    progress: Progress,
) -> Result<RenderOutput, String> {
    render_with_snapshots(scene, settings, progress, &[])
}

/// [`render`], also keeping the image as it stood at the first pass (pt, bdpt) or round
/// (Metropolis modes) boundary after each of `budgets` (seconds from the start of rendering)
/// in [`RenderOutput::snapshots`]; a budget the render did not reach gets the final image.
pub fn render_with_snapshots(
    scene: &Scene,
    settings: &RenderSettings,
    progress: Progress,
    budgets: &[f64],
) -> Result<RenderOutput, String> {
    let mut plan = SnapshotPlan::new(budgets);
    let mut out = render_mode(scene, settings, progress, &mut plan)?;
    let mutations = out.mlt.as_ref().map(|m| m.mutations);
    plan.finish(out.render_seconds, || State {
        pixels: out.pixels.clone(),
        samples: mutations.unwrap_or(out.counters.samples),
        rays: out.counters.rays,
        shadow_rays: out.counters.shadow_rays,
        acceptance: out.mlt.as_ref().map(|m| m.acceptance),
    });
    out.snapshots = plan.into_snapshots();
    Ok(out)
}

fn render_mode(
    scene: &Scene,
    settings: &RenderSettings,
    progress: Progress,
    plan: &mut SnapshotPlan,
) -> Result<RenderOutput, String> {
    let run = settings.run();
    let (ms, ps) = (&settings.metropolis, &settings.pssmlt);
    Ok(match settings.mode {
        Mode::Pt | Mode::Bdpt => {
            let r = if settings.mode == Mode::Pt {
                crate::pt::render(scene, &run, progress, plan)
            } else {
                crate::bdpt::render(scene, &run, &settings.bdpt, progress, plan)
            };
            let part = run.shard.map(|_| ShardPart {
                total_units: crate::driver::units::UNITS,
                common: json(&merge::PassCommon { spp: run.spp }),
                tally: json(&merge::PassTally {
                    counters: r.counters,
                    passes: r.spp_done,
                }),
                films: Vec::new(),
            });
            with_part(output(scene, r, None, None, None), part)
        }
        Mode::Pssmlt | Mode::Mmlt => {
            let variant = if settings.mode == Mode::Mmlt {
                Variant::Multiplexed
            } else {
                Variant::Kelemen
            };
            let o = crate::pssmlt::render(scene, &run, ms, ps, variant, progress, plan)?;
            let part = o.shard.map(|(common, groups, total_units)| ShardPart {
                total_units,
                common: json(&common),
                tally: json(&groups),
                films: Vec::new(),
            });
            with_part(
                output(scene, o.rendered, Some(o.stats), None, o.debug),
                part,
            )
        }
        Mode::Veach | Mode::Fused => {
            let vs = &settings.veach;
            let fused;
            let vs = if settings.mode == Mode::Fused {
                fused = crate::veach::VeachSettings {
                    mutations: vs
                        .mutations
                        .fused(vs.fused_mix)
                        .map_err(|e| e.to_string())?,
                    ..*vs
                };
                &fused
            } else {
                vs
            };
            let o = crate::veach::render(scene, &run, ms, vs, progress, plan)?;
            let part = o.shard.map(|p| ShardPart {
                total_units: p.total_units,
                common: json(&p.common),
                tally: json(&merge::VeachTally {
                    groups: p.groups,
                    direct: p.direct,
                    direct_films: p.direct_films,
                }),
                films: Vec::new(),
            });
            with_part(
                output(scene, o.rendered, Some(o.stats), Some(o.veach), o.debug),
                part,
            )
        }
    })
}

/// A shard's output: its films move from the driver's units into the part.
fn with_part(mut out: RenderOutput, part: Option<ShardPart>) -> RenderOutput {
    out.shard = part.map(|mut p| {
        p.films = std::mem::take(&mut out.units);
        p
    });
    out
}

/// Figures as JSON (every figure type serialises).
fn json<T: serde::Serialize>(v: &T) -> serde_json::Value {
    serde_json::to_value(v).expect("figures serialise")
}

fn output(
    scene: &Scene,
    r: Rendered,
    mlt: Option<MltStats>,
    veach: Option<VeachStats>,
    mlt_debug: Option<DebugImages>,
) -> RenderOutput {
    RenderOutput {
        width: scene.camera.width,
        height: scene.camera.height,
        pixels: r.pixels,
        layers: r.layers,
        mlt,
        veach,
        mlt_debug,
        counters: r.counters,
        spp_done: r.spp_done,
        render_seconds: r.render_seconds,
        interrupted: r.interrupted,
        snapshots: Vec::new(),
        units: r.units,
        sums: r.sums,
        shard: None,
    }
}

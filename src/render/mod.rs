//! The one place that names every mode: [`Mode`], the merged [`RenderSettings`], and
//! [`render`], which hands a scene to the mode's algorithm and gathers what it returns
//! into a [`RenderOutput`].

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
    let output = |rendered| output(scene, rendered, None, None, None);
    Ok(match settings.mode {
        Mode::Pt => output(crate::pt::render(scene, &run, progress, plan)),
        Mode::Bdpt => output(crate::bdpt::render(
            scene,
            &run,
            &settings.bdpt,
            progress,
            plan,
        )),
        Mode::Pssmlt | Mode::Mmlt => {
            let variant = if settings.mode == Mode::Mmlt {
                Variant::Multiplexed
            } else {
                Variant::Kelemen
            };
            let o = crate::pssmlt::render(scene, &run, ms, ps, variant, progress, plan)?;
            self::output(scene, o.rendered, Some(o.stats), None, o.debug)
        }
        Mode::Veach => {
            let o = crate::veach::render(scene, &run, ms, &settings.veach, progress, plan)?;
            self::output(scene, o.rendered, Some(o.stats), Some(o.veach), o.debug)
        }
        Mode::Fused => {
            let vs = &settings.veach;
            let fused = crate::veach::VeachSettings {
                mutations: vs
                    .mutations
                    .fused(vs.fused_mix)
                    .map_err(|e| e.to_string())?,
                ..*vs
            };
            let o = crate::veach::render(scene, &run, ms, &fused, progress, plan)?;
            self::output(scene, o.rendered, Some(o.stats), Some(o.veach), o.debug)
        }
    })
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
    }
}

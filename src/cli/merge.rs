//! `mlt merge OUT SHARD...`: the shards of a `--shard K/N` render into the image, stats
//! and header the unsharded render writes (`crate::shard::merge`).

use super::render::{image_attrs, stats_path};
use super::{Failure, input};
use crate::image_io::{self, Image};
use crate::shard::merge::{Merged, merge};
use crate::stats::RenderStats;
use clap::Args;
use std::path::PathBuf;

#[derive(Args)]
pub(super) struct MergeArgs {
    /// The image to write (.exr, .pfm or .png, as `mlt render -o`); its stats go beside it
    /// as OUT.stats.json.
    output: PathBuf,
    /// The shard files (OUT.shardK of `mlt render --shard K/N`), every K of N once, in any
    /// order.
    #[arg(required = true)]
    shards: Vec<PathBuf>,
    /// Also write a tone-mapped sRGB PNG preview.
    #[arg(long)]
    png: Option<PathBuf>,
    /// No summary.
    #[arg(long)]
    quiet: bool,
}

/// Check the shards, merge them, write the image and the stats.
pub(super) fn run(a: MergeArgs) -> Result<i32, Failure> {
    let wall = std::time::Instant::now();
    image_io::Format::of(&a.output).map_err(input)?;
    for p in std::iter::once(&a.output).chain(&a.png) {
        image_io::check_writable(p)
            .map_err(|e| input(format!("{}: cannot write output: {e}", p.display())))?;
    }
    // A shard that does not fit is bad input (exit 2), named in the message.
    let m = merge(&a.shards).map_err(|e| input(format!("{e:#}")))?;
    write(&a, &m, wall.elapsed().as_secs_f64())?;
    Ok(0)
}

fn write(a: &MergeArgs, m: &Merged, merge_seconds: f64) -> Result<(), Failure> {
    let failed = |e: anyhow::Error| Failure::Render(format!("{e:#}"));
    let h = &m.header;
    let settings: serde_json::Value =
        serde_json::from_str(&h.settings).map_err(|e| input(format!("shard settings: {e}")))?;
    let seed = settings["seed"].as_u64().unwrap_or(0);
    let spp = settings["spp"].as_u64().unwrap_or(0) as u32;
    let out = &m.out;
    let mut attrs = image_attrs(&h.mode, seed, out.spp_done, h.settings.clone(), &h.scene);
    attrs.push(("mlt.shards".to_string(), m.shards.to_string()));
    let image = Image::new(out.width as usize, out.height as usize, out.pixels.clone());
    image_io::write_image(&a.output, &image, &attrs).map_err(failed)?;
    if let Some(p) = &a.png {
        image_io::write_png(p, &image_io::to_srgb8(&image)).map_err(failed)?;
    }
    let mode = crate::render::Mode::named(&h.mode).expect("checked by the merge");
    let raw = serde_json::value::RawValue::from_string(h.settings.clone())
        .map_err(|e| input(format!("shard settings: {e}")))?;
    let t = &m.timing;
    let stats = RenderStats::of(
        &h.scene,
        (mode.name(), spp, raw),
        out,
        h.threads,
        [
            t.load_seconds,
            t.bvh_build_seconds,
            t.wall_seconds + merge_seconds,
        ],
    );
    let json = serde_json::to_string_pretty(&stats).expect("stats serialise");
    let sp = stats_path(&a.output);
    image_io::write_atomically(&sp, |tmp| Ok(std::fs::write(tmp, json.as_bytes())?))
        .map_err(|e| Failure::Render(format!("{}: {e:#}", sp.display())))?;
    if !a.quiet {
        eprintln!(
            "merged {} shards of a {} render ({} spp; {:.2} s of rendering in all) -> {}",
            m.shards,
            h.mode,
            out.spp_done,
            t.render_seconds,
            a.output.display()
        );
    }
    Ok(())
}

//! `mlt render`: its arguments and its stages, from checking the outputs to the summary.

use super::{Failure, input};
use crate::app::flags::{self, RenderFlags};
use crate::app::load::{load_with, parse_define};
use crate::driver::INTERRUPTED;
use crate::driver::units::{Shard, UNITS};
use crate::image_io::{self, Image};
use crate::render::RenderSettings;
use crate::render::{self, RenderOutput};
use crate::scene::Scene;
use crate::scene::toml::MAX_RESOLUTION;
use crate::shard::file::{self as shard_file, Header, Timing};
use crate::shard::merge::shard_path;
use crate::stats::RenderStats;
use crate::veach::normaliser::Normaliser;
use clap::Args;
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

#[derive(Args)]
pub(super) struct RenderArgs {
    /// Scene file (.toml native, .xml Mitsuba); omitted: the built-in Cornell box.
    pub(super) scene: Option<PathBuf>,
    #[command(flatten)]
    flags: RenderFlags,
    /// Budgets in seconds: write the image as it stood at the first pass (pt, bdpt) or round
    /// (MLT) boundary after each as OUT.snapN.exr (sets --time to the largest if absent).
    #[arg(long, value_delimiter = ',')]
    snapshots: Vec<f64>,
    /// Image width in pixels (alone: the height keeps the scene's aspect ratio; the
    /// vertical field of view is kept).
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels (alone: the width keeps the scene's aspect ratio).
    #[arg(long)]
    height: Option<u32>,
    /// Output image, its format by extension: .exr (linear f32 RGB with the settings in the
    /// header), .pfm (linear f32 RGB) or .png (tone-mapped 8-bit sRGB).
    #[arg(short, long, default_value = "render.exr")]
    output: PathBuf,
    /// Also write a tone-mapped sRGB PNG preview.
    #[arg(long)]
    png: Option<PathBuf>,
    /// bdpt: also write the MIS-weighted image of every strategy as DIR/s{S}_t{T}.exr.
    #[arg(long, help_heading = flags::BDPT)]
    strategy_images: Option<PathBuf>,
    /// MLT: write DIR/depth{K}.exr (each target's image: one per path depth in mmlt, the
    /// whole image in pssmlt) and DIR/visits.exr (chain visits per pixel relative to the mean).
    #[arg(long, help_heading = flags::MLT)]
    debug_images: Option<PathBuf>,
    /// Mitsuba scenes: override a `<default name=... value=...>` (as Mitsuba's -D).
    #[arg(short = 'D', value_parser = parse_define)]
    define: Vec<(String, String)>,
    /// No progress bar, summary or warnings (errors are still printed).
    #[arg(long)]
    pub(super) quiet: bool,
    /// Render shard K of N (0-based; N at most 16) of fixed work (--spp) and write it to
    /// OUT.shardK (OUT: --output less its extension) for `mlt merge`, which makes the image
    /// of the unsharded render bit for bit (docs/shards.md).
    #[arg(long, value_parser = parse_shard)]
    shard: Option<Shard>,
}

fn parse_shard(s: &str) -> Result<Shard, String> {
    Shard::parse(s).map_err(|e| e.to_string())
}

/// `OUT.snapN.exr` for output `OUT.exr` and a snapshot at `budget` seconds.
pub fn snapshot_path(output: &Path, budget: f64) -> PathBuf {
    output.with_extension(format!("snap{budget}.exr"))
}

/// The `--time` of a render with `--snapshots`: the largest budget unless `--time` is given,
/// which must then be at least that.
fn snapshot_time(snapshots: &[f64], time: Option<f64>) -> Result<Option<f64>, Failure> {
    if snapshots.iter().any(|&b| !(b > 0.0) || !b.is_finite()) {
        return Err(input("--snapshots must be positive numbers of seconds"));
    }
    let Some(max) = snapshots.iter().copied().reduce(f64::max) else {
        return Ok(time);
    };
    match time {
        None => Ok(Some(max)),
        Some(t) if t >= max => Ok(Some(t)),
        Some(t) => Err(input(format!(
            "--time {t} is less than the largest --snapshots budget {max}"
        ))),
    }
}

/// `OUT.stats.json` for output `OUT.exr`.
pub fn stats_path(output: &Path) -> PathBuf {
    output.with_extension("stats.json")
}

/// `mlt render`: check the outputs, load and set up, render, write the images and the
/// stats, print the summary; 130 after Ctrl-C.
pub(super) fn render(a: RenderArgs) -> Result<i32, Failure> {
    let wall = Instant::now();
    check_outputs(&a)?;
    let (scene, settings) = prepare(&a)?;
    let load_seconds = wall.elapsed().as_secs_f64();
    let (w, h) = (scene.camera.width, scene.camera.height);
    let scene_hash = a
        .shard
        .map(|_| shard_file::scene_hash(&scene.inputs, &a.define, w, h));
    let (out, threads) = run(&a, &scene, &settings)?;
    if let Some(shard) = a.shard {
        let timing = Timing {
            load_seconds,
            bvh_build_seconds: scene.bvh.build_time.as_secs_f64(),
            render_seconds: out.render_seconds,
            wall_seconds: wall.elapsed().as_secs_f64(),
        };
        let hash = scene_hash.expect("taken for a shard");
        return write_shard(&a, shard, &scene, &settings, out, threads, (timing, hash));
    }
    write_images(&a, &scene, &settings, &out)?;
    let stats = RenderStats::new(
        &scene.name,
        &settings,
        &out,
        threads,
        load_seconds,
        scene.bvh.build_time.as_secs_f64(),
        wall.elapsed().as_secs_f64(),
    );
    let json = serde_json::to_string_pretty(&stats).expect("stats serialise");
    let sp = stats_path(&a.output);
    image_io::write_atomically(&sp, |tmp| Ok(std::fs::write(tmp, json.as_bytes())?))
        .map_err(|e| Failure::Render(format!("{}: {e:#}", sp.display())))?;
    if !a.quiet {
        print_summary(&a, &settings, &out, &stats);
    }
    if out.interrupted {
        eprintln!(
            "interrupted: wrote the {} spp rendered so far",
            out.spp_done
        );
        return Ok(130);
    }
    Ok(0)
}

/// Bad sizes and unwritable outputs fail before the scene loads.
fn check_outputs(a: &RenderArgs) -> Result<(), Failure> {
    for (v, name) in [(a.width, "--width"), (a.height, "--height")] {
        if let Some(v) = v
            && (v == 0 || v > MAX_RESOLUTION)
        {
            return Err(input(format!(
                "{name} must be 1..={MAX_RESOLUTION}, got {v}"
            )));
        }
    }
    image_io::Format::of(&a.output).map_err(input)?;
    if let Some(shard) = a.shard {
        if a.png.is_some() {
            return Err(input("--shard writes no image: give --png to `mlt merge`"));
        }
        let p = shard_path(&a.output, shard.k);
        return image_io::check_writable(&p)
            .map_err(|e| input(format!("{}: cannot write output: {e}", p.display())));
    }
    for p in std::iter::once(&a.output).chain(&a.png) {
        image_io::check_writable(p)
            .map_err(|e| input(format!("{}: cannot write output: {e}", p.display())))?;
    }
    Ok(())
}

/// The scene at its (possibly overridden) resolution, and the validated settings.
fn prepare(a: &RenderArgs) -> Result<(Scene, RenderSettings), Failure> {
    let mut scene = load_with(a.scene.as_deref(), &a.define)?;
    crate::app::load::fit_size(&mut scene, a.width, a.height, MAX_RESOLUTION).map_err(input)?;
    let mut flags = a.flags.clone();
    flags.time = snapshot_time(&a.snapshots, flags.time)?;
    let mut settings = flags.to_settings(&scene.defaults, scene.integrator);
    settings.bdpt.strategy_images = a.strategy_images.is_some();
    settings.metropolis.debug_images = a.debug_images.is_some();
    settings.shard = a.shard;
    if a.shard.is_some() && !a.snapshots.is_empty() {
        return Err(input(
            "--shard renders fixed work and cannot be combined with --snapshots",
        ));
    }
    settings.validate()?;
    Ok((scene, settings))
}

/// Render on a pool of the asked-for threads with a progress bar (hidden if quiet); the
/// output and the number of threads used.
fn run(
    a: &RenderArgs,
    scene: &Scene,
    settings: &RenderSettings,
) -> Result<(RenderOutput, usize), Failure> {
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.threads)
        .build()
        .map_err(|e| Failure::Render(format!("cannot start threads: {e}")))?;
    let bar = if a.quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let b = indicatif::ProgressBar::new(settings.spp as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(
                "{elapsed_precise} [{bar:40}] {pos}/{len} spp ({eta} left)",
            )
            .expect("valid template")
            .progress_chars("=> "),
        );
        b
    };
    let out = pool
        .install(|| {
            render::render_with_snapshots(
                scene,
                settings,
                // A shard's total is its own share of the passes.
                &|done, total| {
                    bar.set_length(total as u64);
                    bar.set_position(done as u64)
                },
                &a.snapshots,
            )
        })
        .map_err(Failure::Render)?;
    bar.finish_and_clear();
    Ok((out, pool.current_num_threads()))
}

/// A write failure, as the render's failure.
fn failed(e: anyhow::Error) -> Failure {
    Failure::Render(format!("{e:#}"))
}

/// The image (`-o`, `--png`), the snapshots, and the `--strategy-images` and
/// `--debug-images` folders, each EXR with the render's settings in its header.
fn write_images(
    a: &RenderArgs,
    scene: &Scene,
    settings: &RenderSettings,
    out: &RenderOutput,
) -> Result<(), Failure> {
    if let Some(dir) = &a.strategy_images {
        std::fs::create_dir_all(dir)
            .map_err(|e| input(format!("{}: cannot create: {e}", dir.display())))?;
    }
    let (w, h) = (out.width as usize, out.height as usize);
    let image = Image::new(w, h, out.pixels.clone());
    let attrs = image_attrs(
        settings.mode.name(),
        settings.seed,
        out.spp_done,
        serde_json::to_string(settings).unwrap_or_default(),
        &scene.name,
    );
    image_io::write_image(&a.output, &image, &attrs).map_err(failed)?;
    if let Some(p) = &a.png {
        image_io::write_png(p, &image_io::to_srgb8(&image)).map_err(failed)?;
    }
    for snap in &out.snapshots {
        let mut attrs = attrs.clone();
        attrs.push(("mlt.snapshot_seconds".to_string(), snap.seconds.to_string()));
        let img = Image::new(w, h, snap.pixels.clone());
        image_io::write_exr(&snapshot_path(&a.output, snap.budget), &img, &attrs)
            .map_err(failed)?;
    }
    if let Some(dir) = &a.strategy_images {
        for (i, px) in out.layers.iter().enumerate() {
            let (s, t) = crate::bdpt::strategy_of(i as u32 + 1);
            let mut attrs = attrs.clone();
            attrs.push(("mlt.strategy".to_string(), format!("{s},{t}")));
            let path = dir.join(format!("s{s}_t{t}.exr"));
            image_io::write_exr(&path, &Image::new(w, h, px.clone()), &attrs).map_err(failed)?;
        }
    }
    if let (Some(dir), Some(dbg)) = (&a.debug_images, &out.mlt_debug) {
        std::fs::create_dir_all(dir)
            .map_err(|e| input(format!("{}: cannot create: {e}", dir.display())))?;
        let depths: Vec<u32> = out
            .mlt
            .as_ref()
            .map(|m| m.targets.iter().map(|t| t.depth).collect())
            .unwrap_or_default();
        for (img, depth) in dbg.per_target.iter().zip(depths) {
            let path = dir.join(format!("depth{depth}.exr"));
            image_io::write_exr(&path, &Image::new(w, h, img.clone()), &attrs).map_err(failed)?;
        }
        let visits = Image::new(w, h, dbg.visits.clone());
        image_io::write_exr(&dir.join("visits.exr"), &visits, &attrs).map_err(failed)?;
    }
    Ok(())
}

/// The text fields of every image's EXR header: the command line, mode, seed, spp done,
/// the settings as JSON and the scene.
pub(super) fn image_attrs(
    mode: &str,
    seed: u64,
    spp_done: u32,
    settings: String,
    scene: &str,
) -> Vec<(String, String)> {
    vec![
        (
            "mlt.command_line".to_string(),
            std::env::args().collect::<Vec<_>>().join(" "),
        ),
        ("mlt.mode".to_string(), mode.to_string()),
        ("mlt.seed".to_string(), seed.to_string()),
        ("mlt.spp".to_string(), spp_done.to_string()),
        ("mlt.settings".to_string(), settings),
        ("mlt.scene".to_string(), scene.to_string()),
    ]
}

/// `--shard`: write this shard's part to OUT.shardK (nothing after Ctrl-C: a part of a
/// shard is no shard); 0, or 130 when interrupted.
fn write_shard(
    a: &RenderArgs,
    shard: Shard,
    scene: &Scene,
    settings: &RenderSettings,
    out: RenderOutput,
    threads: usize,
    (timing, scene_hash): (Timing, String),
) -> Result<i32, Failure> {
    let path = shard_path(&a.output, shard.k);
    if out.interrupted {
        eprintln!("interrupted: shard {}/{} not written", shard.k, shard.n);
        return Ok(130);
    }
    let part = out
        .shard
        .ok_or_else(|| Failure::Render("the mode returned no shard part".into()))?;
    let total_units = if settings.mode.is_metropolis() {
        part.total_units
    } else {
        UNITS
    };
    let units = shard.units(total_units);
    let (w, h) = (out.width, out.height);
    let header = Header {
        shard: shard.k,
        shards: shard.n,
        first_unit: units.start,
        end_unit: units.end,
        total_units,
        mode: settings.mode.name().to_string(),
        settings: serde_json::to_string(settings).expect("settings serialise"),
        scene: scene.name.clone(),
        scene_hash,
        width: w,
        height: h,
        commit: env!("MLT_COMMIT").to_string(),
        version: env!("CARGO_PKG_VERSION").to_string(),
        command_line: std::env::args().collect::<Vec<_>>().join(" "),
        threads,
        timing,
        common: part.common,
        tally: part.tally,
        films: part.films.len(),
    };
    let films: Vec<&crate::film::Film> = part.films.iter().collect();
    shard_file::write(&path, &header, &films).map_err(failed)?;
    if !a.quiet {
        eprintln!(
            "{}: shard {}/{} (units {}..{} of {total_units}) in {:.2} s -> {}",
            settings.mode.name(),
            shard.k,
            shard.n,
            units.start,
            units.end,
            out.render_seconds,
            path.display()
        );
    }
    Ok(0)
}

/// The lines printed after a render (not under `--quiet`): work, time and speed; for MLT
/// modes the normaliser b, the chains, the acceptance (pssmlt and mmlt: of small and of
/// large steps; veach, which has no large steps: overall) and b_k per depth.
fn print_summary(
    a: &RenderArgs,
    settings: &RenderSettings,
    out: &RenderOutput,
    stats: &RenderStats,
) {
    eprintln!(
        "{}: {} spp in {:.2} s, {:.2} M rays/s, {} non-finite samples discarded -> {}",
        settings.mode.name(),
        out.spp_done,
        out.render_seconds,
        stats.rays_per_second / 1e6,
        out.counters.nonfinite,
        a.output.display()
    );
    let Some(m) = &out.mlt else {
        return;
    };
    let acceptance = match &out.veach {
        Some(v) => format!("acceptance {:.3}", v.acceptance),
        None => format!(
            "acceptance small {:.3} large {:.3}",
            m.acceptance_small, m.acceptance_large
        ),
    };
    eprintln!(
        "mlt: b = {:.6} +- {:.6} ({} samples; bootstrap alone {:.6} +- {:.6}), {} chains, {} mutations ({} per chain), {acceptance}, ESS {:.0}, bootstrap {:.2} s",
        m.b,
        m.b_se,
        m.b_samples,
        m.b_bootstrap,
        m.b_se_bootstrap,
        m.chains,
        m.mutations,
        m.mutations_per_chain,
        m.effective_sample_size,
        m.bootstrap_seconds
    );
    if let Some(n) = out.veach.as_ref().map(|v| &v.normaliser) {
        let bridge = match n.estimator {
            Normaliser::Bridge => format!(
                "; {} chain states; bridge numerator +- {:.2}%, denominator +- {:.2}%",
                n.chain_states,
                100.0 * n.numerator_rel_se,
                100.0 * n.denominator_rel_se
            ),
            _ => String::new(),
        };
        eprintln!(
            "  b by {}: {} BDPT samples ({} interleaved; their plain mean {:.6} +- {:.6}){bridge}",
            n.estimator.name(),
            n.bootstrap_samples + n.interleaved_samples,
            n.interleaved_samples,
            n.b_bdpt,
            n.b_se_bdpt,
        );
    }
    for t in m.targets.iter().filter(|t| t.chains > 0) {
        eprintln!(
            "  depth {:>3}: b_k = {:.6} +- {:.6} (bootstrap alone {:.6} +- {:.6}), {} chains",
            t.depth, t.b, t.b_se, t.b_bootstrap, t.b_se_bootstrap, t.chains
        );
    }
}

//! The command line: `mlt render`, `mlt compare`, `mlt bench`, `mlt info`.
//!
//! Exit status: 0 done; 1 a failure while rendering (or `compare --max-relmse` exceeded);
//! 2 bad input or usage; 130 after Ctrl-C (the image rendered so far is written first).

use crate::app::flags::{self, RenderFlags};
use crate::error::InputError;
use crate::image_io::{self, Image};
use crate::integrator::{self, INTERRUPTED};
use crate::scene::toml::MAX_RESOLUTION;
use crate::stats::RenderStats;
use clap::{Args, Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

// Re-exported for the benches and tests that load scenes as `mlt::cli::load`.
use crate::app::load::parse_define;
pub use crate::app::load::{DEFAULT_SCENE, load, load_with};

#[derive(Parser)]
#[command(
    name = "mlt",
    version,
    about = "A CPU renderer built around Metropolis light transport"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Render a scene (the built-in Cornell box when SCENE is omitted).
    Render(Box<RenderArgs>),
    /// Compare an image with a reference: mean, RMSE, relMSE, max difference.
    Compare(CompareArgs),
    /// Time against error: every scene in every mode, once per seed, snapshotted at each
    /// budget and compared with a reference; writes DIR/results.csv, plots and DIR/report.md.
    Bench(crate::bench::cli::BenchArgs),
    /// Describe a scene: geometry, lights, materials, camera, defaults (max_depth counts
    /// bounces, path edges - 1; a Mitsuba max_depth counts edges and is converted).
    Info(InfoArgs),
}

#[derive(Args)]
struct InfoArgs {
    /// Scene file (.toml or .xml); omitted: the built-in Cornell box.
    scene: Option<PathBuf>,
    /// Mitsuba scenes: override a `<default name=... value=...>`.
    #[arg(short = 'D', value_parser = parse_define)]
    define: Vec<(String, String)>,
}

#[derive(Args)]
struct RenderArgs {
    /// Scene file (.toml); omitted: the built-in Cornell box.
    scene: Option<PathBuf>,
    #[command(flatten)]
    flags: RenderFlags,
    /// Budgets in seconds: write the image as it stood at the first pass (pt, bdpt) or round
    /// (MLT) boundary after each as OUT.snapN.exr (sets --time to the largest if absent).
    #[arg(long, value_delimiter = ',')]
    snapshots: Vec<f64>,
    /// Image width in pixels (the vertical field of view is kept).
    #[arg(long)]
    width: Option<u32>,
    /// Image height in pixels.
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
    quiet: bool,
}

#[derive(Args)]
struct CompareArgs {
    image: PathBuf,
    reference: PathBuf,
    /// Write a false-colour image of the relative squared error.
    #[arg(long)]
    heatmap: Option<PathBuf>,
    /// Exit with status 1 when relMSE exceeds this.
    #[arg(long)]
    max_relmse: Option<f64>,
}

/// Failure classes, mapped to exit statuses by [`main`].
enum Failure {
    Input(String),
    Render(String),
}

impl From<InputError> for Failure {
    fn from(e: InputError) -> Self {
        Failure::Input(e.to_string())
    }
}

fn input(msg: impl Into<String>) -> Failure {
    Failure::Input(msg.into())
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

fn render(a: RenderArgs) -> Result<i32, Failure> {
    let wall = Instant::now();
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
    image_io::check_writable(&a.output)
        .map_err(|e| input(format!("{}: cannot write output: {e}", a.output.display())))?;
    if let Some(p) = &a.png {
        image_io::check_writable(p)
            .map_err(|e| input(format!("{}: cannot write output: {e}", p.display())))?;
    }
    let mut scene = load_with(a.scene.as_deref(), &a.define)?;
    if a.width.is_some() || a.height.is_some() {
        let w = a.width.unwrap_or(scene.camera.width);
        let h = a.height.unwrap_or(scene.camera.height);
        scene.set_resolution(w, h);
    }
    let load_seconds = wall.elapsed().as_secs_f64();
    let mut flags = a.flags.clone();
    flags.time = snapshot_time(&a.snapshots, flags.time)?;
    let mut settings = flags.to_settings(&scene.defaults);
    settings.strategy_images = a.strategy_images.is_some();
    settings.mlt.debug_images = a.debug_images.is_some();
    settings.validate()?;

    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(settings.threads)
        .build()
        .map_err(|e| Failure::Render(format!("cannot start threads: {e}")))?;
    let threads = pool.current_num_threads();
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
            integrator::render_with_snapshots(
                &scene,
                &settings,
                &|done, _| bar.set_position(done as u64),
                &a.snapshots,
            )
        })
        .map_err(Failure::Render)?;
    bar.finish_and_clear();

    if let Some(dir) = &a.strategy_images {
        std::fs::create_dir_all(dir)
            .map_err(|e| input(format!("{}: cannot create: {e}", dir.display())))?;
    }
    let image = Image::new(out.width as usize, out.height as usize, out.pixels.clone());
    let attrs = vec![
        (
            "mlt.command_line".to_string(),
            std::env::args().collect::<Vec<_>>().join(" "),
        ),
        ("mlt.mode".to_string(), settings.mode.name().to_string()),
        ("mlt.seed".to_string(), settings.seed.to_string()),
        ("mlt.spp".to_string(), out.spp_done.to_string()),
        (
            "mlt.settings".to_string(),
            serde_json::to_string(&settings).unwrap_or_default(),
        ),
        ("mlt.scene".to_string(), scene.name.clone()),
    ];
    image_io::write_image(&a.output, &image, &attrs)
        .map_err(|e| Failure::Render(format!("{e:#}")))?;
    if let Some(p) = &a.png {
        image_io::write_png(p, &image_io::to_srgb8(&image))
            .map_err(|e| Failure::Render(format!("{e:#}")))?;
    }
    for snap in &out.snapshots {
        let img = Image::new(out.width as usize, out.height as usize, snap.pixels.clone());
        let mut attrs = attrs.clone();
        attrs.push(("mlt.snapshot_seconds".to_string(), snap.seconds.to_string()));
        image_io::write_exr(&snapshot_path(&a.output, snap.budget), &img, &attrs)
            .map_err(|e| Failure::Render(format!("{e:#}")))?;
    }
    if let Some(dir) = &a.strategy_images {
        for (i, px) in out.layers.iter().enumerate() {
            let (s, t) = crate::integrator::bdpt::strategy_of(i as u32 + 1);
            let img = Image::new(out.width as usize, out.height as usize, px.clone());
            let path = dir.join(format!("s{s}_t{t}.exr"));
            let mut attrs = attrs.clone();
            attrs.push(("mlt.strategy".to_string(), format!("{s},{t}")));
            image_io::write_exr(&path, &img, &attrs)
                .map_err(|e| Failure::Render(format!("{e:#}")))?;
        }
    }
    if let (Some(dir), Some(dbg)) = (&a.debug_images, &out.mlt_debug) {
        std::fs::create_dir_all(dir)
            .map_err(|e| input(format!("{}: cannot create: {e}", dir.display())))?;
        let (w, h) = (out.width as usize, out.height as usize);
        let depths: Vec<u32> = out
            .mlt
            .as_ref()
            .map(|m| m.targets.iter().map(|t| t.depth).collect())
            .unwrap_or_default();
        for (img, depth) in dbg.per_target.iter().zip(depths) {
            let path = dir.join(format!("depth{depth}.exr"));
            image_io::write_exr(&path, &Image::new(w, h, img.clone()), &attrs)
                .map_err(|e| Failure::Render(format!("{e:#}")))?;
        }
        image_io::write_exr(
            &dir.join("visits.exr"),
            &Image::new(w, h, dbg.visits.clone()),
            &attrs,
        )
        .map_err(|e| Failure::Render(format!("{e:#}")))?;
    }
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
        eprintln!(
            "{}: {} spp in {:.2} s, {:.2} M rays/s, {} non-finite samples discarded -> {}",
            settings.mode.name(),
            out.spp_done,
            out.render_seconds,
            stats.rays_per_second / 1e6,
            out.counters.nonfinite,
            a.output.display()
        );
    }
    if let (Some(m), false) = (&out.mlt, a.quiet) {
        let acceptance = match &m.veach {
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
        for t in m.targets.iter().filter(|t| t.chains > 0) {
            eprintln!(
                "  depth {:>3}: b_k = {:.6} +- {:.6} (bootstrap alone {:.6} +- {:.6}), {} chains",
                t.depth, t.b, t.b_se, t.b_bootstrap, t.b_se_bootstrap, t.chains
            );
        }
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

fn bench(a: crate::bench::cli::BenchArgs) -> Result<i32, Failure> {
    let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));
    match crate::bench::cli::run(a) {
        Ok(()) => Ok(0),
        Err(crate::bench::BenchError::Input(m)) => Err(Failure::Input(m)),
        Err(crate::bench::BenchError::Failed(m)) => Err(Failure::Render(m)),
    }
}

fn info(a: InfoArgs) -> Result<i32, Failure> {
    let scene = load_with(a.scene.as_deref(), &a.define)?;
    print!("{}", crate::info::summary(&scene));
    Ok(0)
}

fn compare(a: CompareArgs) -> Result<i32, Failure> {
    let img = image_io::read_exr(&a.image).map_err(|e| input(format!("{e:#}")))?;
    let mut reference = image_io::read_exr(&a.reference).map_err(|e| input(format!("{e:#}")))?;
    // A reference rendered at an integer multiple of our size is box-filtered down to it.
    if img.width > 0 && reference.width != img.width && reference.width % img.width == 0 {
        let f = reference.width / img.width;
        if reference.height == img.height * f {
            eprintln!(
                "reference averaged down {f}x{f} to {}x{}",
                img.width, img.height
            );
            reference = reference.downsample(f);
        }
    }
    let c = image_io::compare(&img, &reference)
        .map_err(|e| input(format!("{}: {e}", a.image.display())))?;
    println!(
        "mean       {:.6} {:.6} {:.6}",
        c.mean[0], c.mean[1], c.mean[2]
    );
    println!(
        "ref mean   {:.6} {:.6} {:.6}",
        c.reference_mean[0], c.reference_mean[1], c.reference_mean[2]
    );
    println!(
        "rmse       {:.6} {:.6} {:.6}",
        c.rmse[0], c.rmse[1], c.rmse[2]
    );
    println!("relmse     {:.6e}", c.relmse);
    println!("max |diff| {:.6}", c.max_abs_diff);
    if let Some(p) = &a.heatmap {
        image_io::write_png(p, &image_io::heatmap(&img, &reference))
            .map_err(|e| Failure::Render(format!("{e:#}")))?;
    }
    if let Some(m) = a.max_relmse
        && c.relmse > m
    {
        eprintln!("relMSE {:.6e} exceeds {m:e}", c.relmse);
        return Ok(1);
    }
    Ok(0)
}

/// Parse the command line, run, and return the process exit status.
pub fn main() -> i32 {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            let code = if e.use_stderr() { 2 } else { 0 };
            let _ = e.print();
            return code;
        }
    };
    crate::app::logger::install(matches!(&cli.command, Command::Render(a) if a.quiet));
    let res = match cli.command {
        Command::Render(a) => render(*a),
        Command::Compare(a) => compare(a),
        Command::Bench(a) => bench(a),
        Command::Info(a) => info(a),
    };
    match res {
        Ok(code) => code,
        Err(Failure::Input(m)) => {
            eprintln!("error: {m}");
            2
        }
        Err(Failure::Render(m)) => {
            eprintln!("error: {m}");
            1
        }
    }
}

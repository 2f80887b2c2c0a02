//! The command line: `mlt render`, `mlt merge`, `mlt compare`, `mlt bench`, `mlt info`.
//!
//! Exit status: 0 done; 1 a failure while rendering (or `compare --max-relmse` exceeded);
//! 2 bad input or usage; 130 after Ctrl-C (the image rendered so far is written first).

use crate::app::load::parse_define;
use crate::driver::INTERRUPTED;
use crate::error::InputError;
use crate::image_io;
use clap::{Args, Parser, Subcommand};
use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;

mod merge;
mod render;
pub use render::{snapshot_path, stats_path};

// Re-exported for the benches and tests that load scenes as `mlt::cli::load`.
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
    Render(Box<render::RenderArgs>),
    /// Compare an image with a reference: mean, RMSE, relMSE, max difference.
    Compare(CompareArgs),
    /// Time against error: every scene in every mode, once per seed, snapshotted at each
    /// budget and compared with a reference; writes DIR/results.csv, plots and DIR/report.md.
    Bench(crate::bench::cli::BenchArgs),
    /// Merge the shard files of `mlt render --shard K/N` into the image (and stats) of the
    /// unsharded render, bit for bit.
    Merge(merge::MergeArgs),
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
struct CompareArgs {
    image: PathBuf,
    reference: PathBuf,
    /// Write a false-colour image of the relative squared error.
    #[arg(long)]
    heatmap: Option<PathBuf>,
    /// Exit with status 1 when relMSE exceeds this.
    #[arg(long)]
    max_relmse: Option<f64>,
    /// REFERENCE is a bench reference's first half (`STEM.a.exr`, as committed in
    /// `benches/references/`): read its second half and provenance beside it, scale and
    /// combine them as `mlt bench` does, and also print relMSE with the reference's noise
    /// taken out (the bench's `relmse`; `--max-relmse` then gates that figure).
    #[arg(long)]
    halves: bool,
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
    crate::app::emit(&crate::info::summary(&scene));
    Ok(0)
}

fn compare(a: CompareArgs) -> Result<i32, Failure> {
    let img = image_io::read_image(&a.image).map_err(|e| input(format!("{e:#}")))?;
    let (reference, committed) = if a.halves {
        let r = committed_reference(&a.reference, &img)?;
        (r.image.clone(), Some(r))
    } else {
        (fitted_reference(&a.reference, &img)?, None)
    };
    let c = image_io::compare(&img, &reference)
        .map_err(|e| input(format!("{}: {e}", a.image.display())))?;
    print_comparison(&c);
    // With a bench reference the gate reads the bench's figure, its noise taken out.
    let gated = match &committed {
        None => c.relmse,
        Some(r) => {
            let (relmse, limited) = r.corrected(c.relmse);
            crate::app::emit(&format!(
                "noise      {:.6e}\nrelmse - noise {relmse:.6e}{}\n",
                r.noise.unwrap_or(0.0),
                if limited { " (reference-limited)" } else { "" }
            ));
            relmse
        }
    };
    if let Some(p) = &a.heatmap {
        image_io::write_png(p, &image_io::heatmap(&img, &reference))
            .map_err(|e| Failure::Render(format!("{e:#}")))?;
    }
    Ok(gate(a.max_relmse, gated))
}

/// The reference file fitted to `img`'s size: a reference rendered at an integer multiple
/// of it is box-filtered down (and says so).
fn fitted_reference(path: &Path, img: &image_io::Image) -> Result<image_io::Image, Failure> {
    let reference = image_io::read_image(path).map_err(|e| input(format!("{e:#}")))?;
    let size = reference.width;
    let reference = image_io::fit_reference(img.width, img.height, reference)
        .map_err(|e| input(format!("{}: {e}", path.display())))?;
    if reference.width != size {
        let f = size / reference.width;
        eprintln!(
            "reference averaged down {f}x{f} to {}x{}",
            img.width, img.height
        );
    }
    Ok(reference)
}

/// `--halves`: the bench reference whose first half is `path`, as the bench uses it.
fn committed_reference(
    path: &Path,
    img: &image_io::Image,
) -> Result<crate::bench::reference::Reference, Failure> {
    use crate::bench::BenchError;
    crate::bench::reference::committed(path, img.width, img.height).map_err(|e| match e {
        BenchError::Input(m) | BenchError::Failed(m) => input(m),
    })
}

/// Exit status 1 when `relmse` exceeds the gate.
fn gate(max: Option<f64>, relmse: f64) -> i32 {
    match max {
        Some(m) if relmse > m => {
            eprintln!("relMSE {relmse:.6e} exceeds {m:e}");
            1
        }
        _ => 0,
    }
}

fn print_comparison(c: &image_io::Comparison) {
    let [m, r, e] = [c.mean, c.reference_mean, c.rmse];
    crate::app::emit(&format!(
        "mean       {:.6} {:.6} {:.6}\n\
         ref mean   {:.6} {:.6} {:.6}\n\
         rmse       {:.6} {:.6} {:.6}\n\
         relmse     {:.6e}\n\
         max |diff| {:.6}\n",
        m[0], m[1], m[2], r[0], r[1], r[2], e[0], e[1], e[2], c.relmse, c.max_abs_diff
    ));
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
        Command::Render(a) => render::render(*a),
        Command::Compare(a) => compare(a),
        Command::Bench(a) => bench(a),
        Command::Info(a) => info(a),
        Command::Merge(a) => merge::run(a),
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

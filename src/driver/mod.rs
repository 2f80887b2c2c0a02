//! What every render driver shares, below the algorithms: the settings every mode reads
//! ([`Run`]), what a driver hands back ([`Rendered`]), the Ctrl-C flag, the pass/tile loop of
//! the sampling integrators ([`passes`]) and `--snapshots` ([`snapshot`]).

pub mod passes;
pub mod snapshot;
pub mod units;

use crate::color::Rgb;
use crate::filter::FilterKind;
use crate::path::Counters;
use std::sync::atomic::{AtomicBool, Ordering};

/// Set by the Ctrl-C handler; renders stop at the next opportunity and keep what they have.
pub static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Has Ctrl-C been pressed? Drivers check between passes, rounds and tiles.
pub fn interrupted() -> bool {
    INTERRUPTED.load(Ordering::Relaxed)
}

/// `progress(done, total)`, called after each pass (pt, bdpt) or round (Metropolis modes)
/// in units of samples or mutations per pixel.
pub type Progress<'a> = &'a (dyn Fn(u32, u32) + Sync);

/// The settings every mode reads (the rest is each algorithm's own).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Run {
    /// Samples per pixel (pt, bdpt) or mutations per pixel (Metropolis modes).
    pub spp: u32,
    /// Wall-clock budget in seconds; the render also stops at `spp`.
    pub time: Option<f64>,
    pub seed: u64,
    /// Maximum number of bounces (path edges - 1).
    pub max_depth: u32,
    pub filter: FilterKind,
    /// `--shard K/N`: render only this shard's units (`driver::units`).
    pub shard: Option<units::Shard>,
}

/// What a driver produced; the top-level `render` adds the image size, the statistics and the
/// snapshots.
pub struct Rendered {
    pub pixels: Vec<Rgb>,
    /// Extra images (bdpt `--strategy-images`, Metropolis `keep_groups` batches).
    pub layers: Vec<Vec<Rgb>>,
    pub counters: Counters,
    /// Samples (or mutations) per pixel actually taken.
    pub spp_done: u32,
    /// Seconds from the start of rendering (scene already loaded).
    pub render_seconds: f64,
    pub interrupted: bool,
    /// A shard's unit films (pass blocks), in unit order; empty unless sharded (then
    /// `pixels` is empty too).
    pub units: Vec<crate::film::Film>,
    /// The f64 film sums the image was made from (unsharded; what `mlt merge` must
    /// reproduce bit for bit, which the tests check below the f32 image).
    pub sums: Vec<crate::film::Film>,
}

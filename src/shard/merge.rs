//! `mlt merge`: check that shard files belong together, then add their units in order.
//!
//! The headers are read first (every shard once, each K of N exactly once, the same scene,
//! settings, commit and shared figures), then the films are streamed one unit at a time,
//! each file's hash checked when its last film has been read: the memory is the render's
//! own (two films for pt and bdpt; the figures of at most [`crate::driver::units::UNITS`]
//! groups), whatever the number of shards.

use super::file::{Header, Reader, Timing};
use crate::driver::units::Shard;
use crate::film::Film;
use crate::render::merge::Part;
use crate::render::{Mode, RenderOutput};
use anyhow::{Result, anyhow, bail};
use std::path::{Path, PathBuf};

/// A merged render: its output, the header of shard 0 (provenance, settings) and the
/// shards' seconds summed.
pub struct Merged {
    pub out: RenderOutput,
    pub header: Header,
    pub timing: Timing,
    pub shards: u32,
}

/// The settings less the thread count, which does not change the image (each machine
/// chooses its own).
fn image_settings(h: &Header) -> Option<serde_json::Value> {
    let mut v: serde_json::Value = serde_json::from_str(&h.settings).ok()?;
    v.as_object_mut()?.remove("threads");
    Some(v)
}

/// What differs between two shard headers that must agree, if anything.
fn disagreement(a: &Header, b: &Header) -> Option<&'static str> {
    let settings = image_settings(a);
    let checks: [(bool, &'static str); 9] = [
        (a.shards != b.shards, "the number of shards N"),
        (a.mode != b.mode, "the mode"),
        (
            settings.is_none() || settings != image_settings(b),
            "the settings (seed, spp, mode parameters)",
        ),
        (a.scene_hash != b.scene_hash, "the scene (its files' hash)"),
        ((a.width, a.height) != (b.width, b.height), "the resolution"),
        (a.commit != b.commit, "the renderer's commit"),
        (a.version != b.version, "the renderer's version"),
        (a.total_units != b.total_units, "the number of units"),
        (
            a.common != b.common,
            "the shared figures (bootstrap, chains)",
        ),
    ];
    checks.iter().find(|c| c.0).map(|c| c.1)
}

/// Read and check the headers of `paths`: the shards of one render, each once, none
/// missing. Returns them in shard order.
pub fn check(paths: &[PathBuf]) -> Result<Vec<(PathBuf, Header)>> {
    let Some(first) = paths.first() else {
        bail!("mlt merge needs at least one shard file");
    };
    let mut all: Vec<(PathBuf, Header)> = Vec::new();
    for p in paths {
        let h = Reader::open(p)?.header;
        if let Some((q, h0)) = all.first()
            && let Some(what) = disagreement(h0, &h)
        {
            bail!(
                "{}: not a shard of the same render as {}: they differ in {what}",
                p.display(),
                q.display()
            );
        }
        let want = Shard {
            k: h.shard,
            n: h.shards,
        };
        if h.shard >= h.shards || (h.first_unit..h.end_unit) != want.units(h.total_units) {
            bail!(
                "{}: shard {}/{} holds units {}..{}, not its share",
                p.display(),
                h.shard,
                h.shards,
                h.first_unit,
                h.end_unit
            );
        }
        if let Some((q, _)) = all.iter().find(|(_, o)| o.shard == h.shard) {
            bail!(
                "shard {} of {} given twice: {} and {} (a shard written twice?)",
                h.shard,
                h.shards,
                q.display(),
                p.display()
            );
        }
        all.push((p.clone(), h));
    }
    let n = all[0].1.shards;
    let missing: Vec<String> = (0..n)
        .filter(|k| !all.iter().any(|(_, h)| h.shard == *k))
        .map(|k| k.to_string())
        .collect();
    if !missing.is_empty() {
        bail!(
            "shard{} {} of {n} missing (given: {}, ...): each shard K of N must be given once",
            if missing.len() > 1 { "s" } else { "" },
            missing.join(", "),
            first.display()
        );
    }
    all.sort_by_key(|(_, h)| h.shard);
    Ok(all)
}

/// The films of the shards in order, one file open at a time.
struct Films<'a> {
    shards: &'a [(PathBuf, Header)],
    next: usize,
    open: Option<Reader>,
}

impl Films<'_> {
    fn read(&mut self, film: &mut Film) -> Result<()> {
        loop {
            if let Some(r) = &mut self.open {
                if r.next_film(film)? {
                    return Ok(());
                }
                self.open.take().expect("open").finish()?;
            }
            let (p, _) = self
                .shards
                .get(self.next)
                .ok_or_else(|| anyhow!("the shards hold fewer films than their figures say"))?;
            self.open = Some(Reader::open(p)?);
            self.next += 1;
        }
    }

    /// Check every file's hash, also of shards past the last film read.
    fn finish(mut self) -> Result<()> {
        if let Some(r) = self.open.take() {
            r.finish()?;
        }
        while let Some((p, _)) = self.shards.get(self.next) {
            Reader::open(p)?.finish()?;
            self.next += 1;
        }
        Ok(())
    }
}

/// Merge the shard files `paths` into the render they are shards of.
pub fn merge(paths: &[PathBuf]) -> Result<Merged> {
    let shards = check(paths)?;
    let h0 = shards[0].1.clone();
    let mode = Mode::named(&h0.mode).ok_or_else(|| anyhow!("unknown mode '{}'", h0.mode))?;
    let parts: Vec<Part> = shards
        .iter()
        .map(|(_, h)| Part {
            tally: h.tally.clone(),
            films: h.films,
        })
        .collect();
    let mut films = Films {
        shards: &shards,
        next: 0,
        open: None,
    };
    let mut out =
        crate::render::merge::merge(mode, (h0.width, h0.height), &h0.common, &parts, &mut |f| {
            films.read(f)
        })?;
    films.finish()?;
    let mut timing = Timing::default();
    for (_, h) in &shards {
        timing.load_seconds += h.timing.load_seconds;
        timing.bvh_build_seconds += h.timing.bvh_build_seconds;
        timing.render_seconds += h.timing.render_seconds;
        timing.wall_seconds += h.timing.wall_seconds;
    }
    out.render_seconds = timing.render_seconds;
    Ok(Merged {
        out,
        shards: h0.shards,
        header: h0,
        timing,
    })
}

/// `OUT.shardK` for output `OUT.exr` and shard K (the image's extension replaced).
pub fn shard_path(output: &Path, k: u32) -> PathBuf {
    output.with_extension(format!("shard{k}"))
}

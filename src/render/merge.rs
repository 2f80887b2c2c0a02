//! The end of a sharded render: every mode's shard figures, and [`merge`], which turns the
//! shards' figures and films (read in unit order) into the [`RenderOutput`] the unsharded
//! render makes, through the same end-of-render code (`pssmlt::finish`, `veach::finish`,
//! the pass blocks' fold).

use super::{Mode, RenderOutput};
use crate::color::Rgb;
use crate::film::Film;
use crate::filter::{Filter, FilterKind};
use crate::metropolis::mutation_scale;
use crate::path::Counters;
use anyhow::{Context, Result};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// pt and bdpt: what every shard shares, the render's passes.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PassCommon {
    pub spp: u32,
}

/// pt and bdpt: a shard's counters and passes.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct PassTally {
    pub counters: Counters,
    pub passes: u32,
}

/// veach and fused: a shard's groups, its part of the direct pass (counters, passes) and
/// how many of its films are the direct pass's blocks (they come first).
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct VeachTally {
    pub groups: Vec<crate::veach::finish::GroupTally>,
    pub direct: Option<(Counters, u32)>,
    pub direct_films: usize,
}

/// One shard as the merge sees it: its tally and the number of films that follow.
pub struct Part {
    pub tally: Value,
    pub films: usize,
}

fn parse<T: for<'de> Deserialize<'de>>(v: &Value, what: &str) -> Result<T> {
    serde_json::from_value(v.clone()).with_context(|| format!("bad {what} figures"))
}

/// The output of the render that `parts` (in shard order, sharing `common`) are shards of,
/// at `width` x `height`; `next_film` reads the next film of the shards in order (each
/// shard's films in unit order, the shards one after another). Render time is left at 0
/// for the caller to fill in.
pub fn merge(
    mode: Mode,
    (w, h): (u32, u32),
    common: &Value,
    parts: &[Part],
    next_film: &mut dyn FnMut(&mut Film) -> Result<()>,
) -> Result<RenderOutput> {
    let filter = Filter::new(FilterKind::Box);
    let mut film = Film::new(w, h, filter.clone());
    let mut out = RenderOutput {
        width: w,
        height: h,
        pixels: Vec::new(),
        layers: Vec::new(),
        mlt: None,
        veach: None,
        mlt_debug: None,
        counters: Counters::default(),
        spp_done: 0,
        render_seconds: 0.0,
        interrupted: false,
        snapshots: Vec::new(),
        shard: None,
        units: Vec::new(),
        sums: Vec::new(),
    };
    match mode {
        Mode::Pt | Mode::Bdpt => {
            // The pass blocks added in order from a zero film, as `driver::passes` does.
            let mut sum = Film::new(w, h, filter.clone());
            let mut passes = 0u32;
            for p in parts {
                let t: PassTally = parse(&p.tally, "pass")?;
                out.counters.add(&t.counters);
                passes += t.passes;
                for _ in 0..p.films {
                    next_film(&mut film)?;
                    sum.add_film(&film);
                }
            }
            let c: PassCommon = parse(common, "pass")?;
            anyhow::ensure!(
                passes == c.spp,
                "the shards hold {passes} passes of the render's {}",
                c.spp
            );
            let scale = if passes > 0 { 1.0 / passes as f32 } else { 0.0 };
            out.pixels = sum.image(scale);
            out.sums = vec![sum];
            out.spp_done = passes;
        }
        Mode::Pssmlt | Mode::Mmlt => {
            let c: crate::pssmlt::finish::Common = parse(common, "pssmlt")?;
            let mut groups = Vec::new();
            for p in parts {
                let g: Vec<crate::pssmlt::finish::GroupTally> = parse(&p.tally, "pssmlt")?;
                anyhow::ensure!(g.len() == p.films, "a shard's groups and films disagree");
                groups.extend(g);
            }
            let (refined, stats, counters) = crate::pssmlt::finish::finish(&c, &groups);
            let sum = crate::pssmlt::merge_sum(&groups, &refined.units, (w, h), next_film)?;
            out.pixels = sum.image_f64(mutation_scale(w, h, c.done) as f64);
            out.sums = vec![sum];
            out.counters = counters;
            out.spp_done = (stats.mutations / (w as u64 * h as u64)) as u32;
            out.mlt = Some(stats);
        }
        Mode::Veach | Mode::Fused => {
            let c: crate::veach::finish::Common = parse(common, "veach")?;
            let mut groups = Vec::new();
            let mut direct: Option<(Counters, u32)> = None;
            let mut chain_sum = Film::new(w, h, filter.clone());
            let mut direct_sum = Film::new(w, h, filter.clone());
            for p in parts {
                let t: VeachTally = parse(&p.tally, "veach")?;
                anyhow::ensure!(
                    t.direct_films + t.groups.len() == p.films,
                    "a shard's groups and films disagree"
                );
                if let Some((dc, dp)) = t.direct {
                    let d = direct.get_or_insert((Counters::default(), 0));
                    d.0.add(&dc);
                    d.1 += dp;
                }
                for i in 0..p.films {
                    next_film(&mut film)?;
                    let sum = if i < t.direct_films {
                        &mut direct_sum
                    } else {
                        &mut chain_sum
                    };
                    sum.add_film(&film);
                }
                groups.extend(t.groups);
            }
            anyhow::ensure!(
                direct.map(|d| d.1) == c.direct_spp,
                "the shards hold {:?} direct-pass samples per pixel of the render's {:?}",
                direct.map(|d| d.1),
                c.direct_spp
            );
            let (stats, vstats, counters) = crate::veach::finish::finish(&c, &groups, direct);
            let mut pixels = chain_sum.image(mutation_scale(w, h, c.done) * stats.b as f32);
            out.sums = vec![chain_sum];
            if let Some((_, spp)) = direct {
                let scale = if spp > 0 { 1.0 / spp as f32 } else { 0.0 };
                add_images(&mut pixels, &direct_sum.image(scale));
                out.sums.push(direct_sum);
            }
            out.pixels = pixels;
            out.counters = counters;
            out.spp_done = (stats.mutations / (w as u64 * h as u64)) as u32;
            out.mlt = Some(stats);
            out.veach = Some(vstats);
        }
    }
    Ok(out)
}

/// `a += b`, pixel by pixel (veach's chains plus its direct pass).
pub fn add_images(a: &mut [Rgb], b: &[Rgb]) {
    for (p, q) in a.iter_mut().zip(b) {
        *p += *q;
    }
}

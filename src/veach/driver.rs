//! The `veach` mode: the Metropolis machinery of [`crate::metropolis`] (bootstrap, chains
//! in a fixed number of groups, rounds, expected-value splatting, normalisation by b) with a
//! chain whose state is an explicit path, mutated in path space.
//!
//! Each iteration picks one mutation from the fixed mixture (`--mutations`); one that does
//! not apply to the current path is a rejection. The proposal y is splatted with weight a,
//! the current path with 1 - a (Veach 11.3.2), each as 1 / chains times its colour (f scaled
//! to luminance one, so that c / f is the colour); the image is scaled by b when it is
//! read, b estimated by [`normaliser`] from BDPT samples and the chains' states together.
//! With `--direct separate`, paths of fewer than two bounces are left to a `pt` pass at
//! depth <= 1 (light and BSDF sampling with MIS) and the two images are added (Veach 11.5).

use super::check;
use super::finish::{Common, GroupTally};
use super::lens_subpath::LensCursor;
use super::local::{ChainRng, MutationContext};
use super::normaliser;
use super::params::{Mutation, MutationMix, MutatorOptions};
use super::seed::{BootstrapSpec, INTERLEAVED_TASK, PathBootstrap, PickScratch, bdpt_sample};
use super::select::MutationSelect;
use super::state::VeachPath;
use super::stats::VeachStats;
use super::{DirectKind, Outcome, VeachSettings};
use crate::bdpt::BdptScratch;
use crate::color::Rgb;
use crate::driver::snapshot::{SnapshotPlan, State};
use crate::driver::units::unit_range;
use crate::driver::{Progress, Rendered, Run};
use crate::film::Film;
use crate::filter::Filter;
use crate::metropolis::{
    ChainGroup, DebugImages, GROUPS, MetropolisSettings, MltStats, RasterWindow, RegionSums,
    SampleSums, group_layers, mutation_scale, mutations_per_chain, rendered, round_state,
    run_rounds, shard_rendered,
};
use crate::path::mis::{PathPdfs, RR_START};
use crate::path::{Counters, Vertex};
use crate::sampler::hash_u64;
use crate::scene::Scene;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use std::time::Instant;

/// What a veach render hands back.
pub struct Output {
    pub rendered: Rendered,
    pub stats: MltStats,
    /// Per-mutation and per-depth figures.
    pub veach: VeachStats,
    pub debug: Option<DebugImages>,
    /// `--shard`: the figures every shard shares, this shard's groups' tallies and its part
    /// of the direct pass (counters, passes). Its films, in `rendered.units`, are the direct
    /// pass's blocks then the groups'.
    pub shard: Option<ShardPart>,
}

/// A veach shard's figures.
pub struct ShardPart {
    pub common: Common,
    pub groups: Vec<GroupTally>,
    pub direct: Option<(Counters, u32)>,
    /// How many of the films are the direct pass's blocks.
    pub direct_films: usize,
    /// The render's number of chain groups.
    pub total_units: usize,
}

struct PathChain {
    id: u64,
    /// Rays (closest-hit and shadow) the chain's iterations traced, and the BDPT samples
    /// interleaved so far: the schedule's clock ([`Chains::b_share`]).
    rays: u64,
    samples: u64,
    rng: ChainRng,
    current: VeachPath,
    proposal: VeachPath,
    lens: LensCursor,
    /// The primary-sample step's auxiliaries of `current` (fused).
    aux: super::pss::Held,
}

struct Group {
    chains: Vec<PathChain>,
    film: Film,
    counters: Counters,
    stats: VeachStats,
    /// `--debug-images`: the chains' visits per pixel (the current state after each
    /// iteration).
    visits: Option<Vec<f32>>,
    /// The whole-path bidirectional regenerations' estimates of b.
    b_samples: SampleSums,
    /// The group's part of the normaliser ([`normaliser::Tally`]).
    norm: normaliser::Tally,
    /// Per image region, the iterations' splatted luminance (the ESS's batches).
    regions: RegionSums,
}

impl ChainGroup for Group {
    fn counters(&self) -> &Counters {
        &self.counters
    }
    fn accepted(&self) -> u64 {
        self.stats.accepted()
    }
    fn chains(&self) -> usize {
        self.chains.len()
    }
}

/// Fixed per-run parameters of the chains.
struct Chains<'a> {
    scene: &'a Scene,
    window: RasterWindow,
    mix: MutationMix,
    opts: MutatorOptions,
    select: MutationSelect,
    min_edges: usize,
    max_edges: usize,
    /// 1 / chains: each splat's weight per unit acceptance (the image is scaled by b at the
    /// end, when b is known).
    splat: f64,
    check: bool,
    /// The normaliser's fixed part and the bootstrap's sampling.
    norm: normaliser::Base,
    spec: BootstrapSpec,
    /// The interleaved BDPT samples' schedule: a chain makes its k-th once its own rays
    /// times `b_share` reach k times `sample_rays`, the bootstrap's mean rays per sample
    /// (at most one per iteration). The number never depends on the interleaved samples'
    /// values, only on the chains' rays and the bootstrap's (so the weight of the
    /// bootstrap's mean in b varies with the bootstrap, a second-order effect: see
    /// `papers/normaliser.md`); rays, not seconds, so that it is the same for any
    /// `--threads` or shard split. `b_share` 0: none.
    b_share: f64,
    sample_rays: f64,
    /// The primary-sample step's parameters and the deepest path (its buffers' size).
    primary: super::pss::PssStep,
    max_depth: u32,
}

impl Chains<'_> {
    fn wh(&self) -> (f32, f32) {
        (
            self.scene.camera.width as f32,
            self.scene.camera.height as f32,
        )
    }
}

impl Group {
    fn run(&mut self, run: &Chains, iterations: u64) {
        let mut pdfs = PathPdfs::default();
        let mut eye = Vec::new();
        let mut pss = super::pss::PssScratch::new(run.primary, run.max_depth);
        let mut manifold = super::manifold::ManifoldScratch::new(run.opts);
        let mut bdpt = (run.b_share > 0.0).then(|| Interleaved::new(run.max_depth));
        let mut chains = std::mem::take(&mut self.chains);
        for ch in chains.iter_mut() {
            pss.hold(&mut ch.aux);
            for _ in 0..iterations {
                let rays = self.counters.rays + self.counters.shadow_rays;
                let u = ch.rng.uniform();
                match run.select.choose(&run.mix, run.opts, &ch.current, u) {
                    Some((m, w_x)) => {
                        let scratch = (&mut pss, &mut manifold);
                        self.step(run, ch, m, w_x, &mut pdfs, &mut eye, scratch)
                    }
                    None => {
                        self.stats.none_applicable += 1;
                        let r = ch.current.raster;
                        let v = splat(&mut self.film, &ch.current, run.splat);
                        self.regions.add_iteration([(r, v), (r, 0.0)], run.wh());
                    }
                }
                if let Some(v) = &mut self.visits {
                    let r = ch.current.raster;
                    let (w, h) = (run.scene.camera.width, run.scene.camera.height);
                    if r.x >= 0.0 && r.y >= 0.0 && r.x < w as f32 && r.y < h as f32 {
                        v[r.y as usize * w as usize + r.x as usize] += 1.0;
                    }
                }
                ch.rays += self.counters.rays + self.counters.shadow_rays - rays;
                self.normaliser_step(run, ch, bdpt.as_mut());
                let d = ch.current.depth();
                if self.stats.depth_counts.len() <= d {
                    self.stats.depth_counts.resize(d + 1, 0);
                }
                self.stats.depth_counts[d] += 1;
            }
            pss.hold(&mut ch.aux);
        }
        self.stats.pss_reused += std::mem::take(&mut pss.reused);
        self.stats.pss_refreshed += std::mem::take(&mut pss.refreshed);
        self.stats.manifold.add(&manifold);
        self.chains = chains;
    }

    /// The normaliser's part of an iteration: the chain state's denominator term (bridge),
    /// and an interleaved BDPT sample when the schedule says so ([`Chains::b_share`]).
    fn normaliser_step(
        &mut self,
        run: &Chains,
        ch: &mut PathChain,
        bdpt: Option<&mut Interleaved>,
    ) {
        if run.norm.needs_states() {
            self.norm.denominator += run.norm.denominator_term(ch.current.c_balance);
            self.norm.states += 1;
        }
        let Some(b) = bdpt else {
            return;
        };
        if (ch.samples + 1) as f64 * run.sample_rays <= run.b_share * ch.rays as f64 {
            ch.samples += 1;
            b.sample(
                run,
                (ch.id << 32) | ch.samples,
                &mut self.counters,
                &mut self.norm,
            );
        }
    }

    /// One proposal of mutation `m` from the chain's current path x: splat the proposal y
    /// with its acceptance probability a and x with 1 - a (expected values, Veach 11.3.2),
    /// then move to y with probability a.
    #[allow(clippy::too_many_arguments)]
    fn step(
        &mut self,
        run: &Chains,
        ch: &mut PathChain,
        m: Mutation,
        w_x: f64,
        pdfs: &mut PathPdfs,
        eye: &mut Vec<Vertex>,
        (pss, manifold): (
            &mut super::pss::PssScratch,
            &mut super::manifold::ManifoldScratch,
        ),
    ) {
        let mi = m.index();
        let mut ctx = MutationContext {
            scene: run.scene,
            window: run.window,
            min_edges: run.min_edges,
            max_edges: run.max_edges,
            rng: &mut ch.rng,
            counters: &mut self.counters,
            pdfs,
            eye,
            lens: &mut ch.lens,
            pss: &mut *pss,
            manifold,
            replaced: Default::default(),
            b_sample: None,
        };
        let (x, y) = (&ch.current, &mut ch.proposal);
        let outcome = m.propose(&mut ctx, x, y);
        let st = &mut self.stats.mutations[mi];
        st.proposed += 1;
        let a = match outcome {
            Outcome::NotApplicable => {
                st.not_applicable += 1;
                0.0
            }
            Outcome::Rejected => {
                st.rejected_early += 1;
                0.0
            }
            Outcome::Proposed { ratio } => {
                let a = (ratio * run.select.ratio(&run.mix, run.opts, (m, w_x), y)).min(1.0);
                let a = if a.is_finite() { a } else { 0.0 };
                self.stats.mutations[mi].a_sum += a;
                if run.check {
                    check::verify(&mut ctx, m, x, y, ratio.min(1.0), &mut self.stats);
                }
                a
            }
        };
        if let Some(v) = ctx.b_sample.filter(|v| v.is_finite()) {
            self.b_samples.add(v);
        }
        let vy = if a > 0.0 {
            splat(&mut self.film, y, a * run.splat)
        } else {
            0.0
        };
        let vx = if a < 1.0 {
            splat(&mut self.film, x, (1.0 - a) * run.splat)
        } else {
            0.0
        };
        self.regions
            .add_iteration([(y.raster, vy), (x.raster, vx)], run.wh());
        if a > 0.0 && ch.rng.uniform_f64() < a {
            self.stats.mutations[mi].accepted += 1;
            std::mem::swap(&mut ch.current, &mut ch.proposal);
            pss.accepted(m);
            if run.norm.needs_states() {
                ch.current.c_balance = normaliser::balance_contribution(&ch.current, RR_START);
            }
        }
    }
}

/// A group's buffers for the BDPT samples interleaved through the run.
struct Interleaved {
    ps: PickScratch,
    cands: Vec<f32>,
    path: Vec<Vertex>,
}

impl Interleaved {
    fn new(max_depth: u32) -> Self {
        Self {
            ps: PickScratch::new(max_depth),
            cands: Vec::new(),
            path: Vec::new(),
        }
    }

    /// BDPT sample `index` of the interleaved task: its plain value and (bridge) numerator
    /// term into `tally`; a sum that overflows counts as 0 and is counted, as in the
    /// bootstrap.
    fn sample(
        &mut self,
        run: &Chains,
        index: u64,
        c: &mut Counters,
        tally: &mut normaliser::Tally,
    ) {
        let (task, ps) = ((INTERLEAVED_TASK, index), &mut self.ps);
        let bridge = run.norm.needs_states();
        let (sc, pick) = (&mut ps.scratch, bridge.then_some(&mut ps.pick));
        bdpt_sample(
            run.scene,
            &run.spec,
            task,
            sc,
            c,
            &mut self.cands,
            pick,
            None,
            &mut self.path,
        );
        // A sum that overflows counts as 0 and is counted, as in the bootstrap.
        let mut f = self.cands.iter().sum::<f32>() as f64;
        if !f.is_finite() {
            c.nonfinite += 1;
            f = 0.0;
        }
        tally.plain.add(f);
        if bridge {
            let cp = if f > 0.0 {
                ps.weight(run.scene, &run.spec)
            } else {
                0.0
            };
            tally.numerator.add(run.norm.numerator_term(f, cp));
        }
    }
}

/// Splat `p`'s colour with `weight`; its luminance (0 when it was not valid and so not
/// splatted).
fn splat(film: &mut Film, p: &VeachPath, weight: f64) -> f64 {
    let c = p.color * weight;
    let v = Rgb::new(c.x as f32, c.y as f32, c.z as f32);
    if v.is_valid() {
        film.splat(p.raster, v);
        v.luminance() as f64
    } else {
        0.0
    }
}

/// Render with `--mode veach`. Fails when the bootstrap finds no light (and no direct pass
/// renders anything) or no bootstrap path can start a chain.
pub fn render(
    scene: &Scene,
    run: &Run,
    ms: &MetropolisSettings,
    vs: &VeachSettings,
    progress: Progress,
    plan: &mut SnapshotPlan,
) -> Result<Output, String> {
    let start = Instant::now();
    let (w, h) = (scene.camera.width, scene.camera.height);
    let filter = Filter::new(run.filter);
    let window = RasterWindow::new(scene, filter.radius);
    let separate = vs.direct == DirectKind::Separate;
    let mut counters = Counters::default();
    let (mix, mut vstats) = mixture(scene, run.max_depth, vs)?;

    // The direct pass first, so that a time budget is shared.
    let direct = separate.then(|| direct_pass(scene, run, vs, &mut vstats));

    let min_depth = if separate { 2 } else { 0 };
    let (seeds, mut stats, n_chains) = bootstrap(
        scene,
        run,
        ms,
        window,
        min_depth,
        (separate, vs.normaliser == normaliser::Normaliser::Bridge),
        start,
        &mut counters,
    )?;
    let norm = normaliser::Base::new(vs.normaliser, &seeds);
    // The bootstrap's cost per sample (`counters` holds the bootstrap's alone here).
    let sample_rays = (counters.rays + counters.shadow_rays) as f64 / ms.bootstrap.max(1) as f64;
    let mut groups = start_chains(scene, run, ms, vs, &seeds, n_chains, &mut counters, mix.p)?;
    stats.chains = n_chains;
    // What every shard spends alike (bootstrap, chains' start); the direct pass's counters
    // are each shard's own part of it, added back by `finish`.
    let base_counters = counters;
    if let Some(d) = &direct {
        counters.add(&d.counters);
    }

    let chains = Chains {
        scene,
        window,
        mix,
        opts: vs.options(),
        select: vs.mutation_select,
        min_edges: min_depth as usize + 1,
        max_edges: run.max_depth as usize + 1,
        splat: 1.0 / n_chains.max(1) as f64,
        check: vs.check,
        norm,
        spec: seeds.spec,
        b_share: match vs.normaliser {
            normaliser::Normaliser::Bootstrap => 0.0,
            _ => vs.b_share as f64,
        },
        sample_rays,
        primary: vs.primary,
        max_depth: run.max_depth,
    };
    let per_chain = mutations_per_chain(run, (w, h), n_chains);
    // A shard runs its own groups; the others keep their start states and no film.
    let mine = unit_range(run.shard, groups.len());
    let (done, was_interrupted) = run_rounds(
        per_chain,
        run,
        start,
        progress,
        &mut groups,
        |groups, its| {
            groups[mine.clone()]
                .par_iter_mut()
                .for_each(|g| g.run(&chains, its))
        },
        |groups, done| {
            plan.at_boundary(start.elapsed().as_secs_f64(), || {
                let b = estimate(&norm, groups).b;
                snapshot_state(
                    groups,
                    &counters,
                    &filter,
                    direct.as_ref(),
                    (w, h),
                    (done, b),
                )
            })
        },
    );

    let bootstrap_seconds = std::mem::take(&mut stats.bootstrap_seconds);
    // The direct pass's presence; its samples per pixel are the shards' passes summed.
    let direct_spp = separate.then_some(vs.direct_spp);
    let direct_part = direct.as_ref().map(|d| (d.counters, d.spp_done));
    let common = Common {
        stats,
        p_bits: mix.p.map(f32::to_bits),
        switched_off: vstats.switched_off.iter().map(|s| s.to_string()).collect(),
        n_chains,
        done,
        counters: base_counters,
        direct_spp,
        norm,
    };
    let tallies: Vec<GroupTally> = groups
        .iter()
        .map(|g| {
            GroupTally::of(
                g.chains.len(),
                g.counters,
                g.b_samples,
                g.norm,
                g.regions.clone(),
                &g.stats,
            )
        })
        .collect();
    if run.shard.is_some() {
        let total_units = groups.len();
        let mut films: Vec<Film> = direct.map(|d| d.units).unwrap_or_default();
        let direct_films = films.len();
        films.extend(groups.drain(mine.clone()).map(|g| g.film));
        let rendered = shard_rendered(films, counters, (w, h), start, was_interrupted);
        let mut stats = common.stats.clone();
        stats.bootstrap_seconds = bootstrap_seconds;
        return Ok(Output {
            rendered,
            stats,
            veach: vstats,
            debug: None,
            shard: Some(ShardPart {
                common,
                groups: tallies[mine].to_vec(),
                direct: direct_part,
                direct_films,
                total_units,
            }),
        });
    }
    let (mut stats, vstats, counters) = super::finish::finish(&common, &tallies, direct_part);
    stats.bootstrap_seconds = bootstrap_seconds;
    let film = merge_films(groups.iter().map(|g| &g.film), &filter, (w, h));
    let b = stats.b;
    let (pixels, layers, debug) = images(&groups, &film, direct.as_ref(), ms, (done, b), (w, h));
    let mut rendered = rendered(
        pixels,
        layers,
        counters,
        stats.mutations,
        (w, h),
        start,
        was_interrupted,
    );
    rendered.sums = std::iter::once(film)
        .chain(direct.into_iter().flat_map(|d| d.sums))
        .collect();
    Ok(Output {
        rendered,
        stats,
        veach: vstats,
        debug,
        shard: None,
    })
}

/// The image (the chains' film plus the direct pass), the chain groups' batches of
/// `keep_groups` and the `--debug-images`, after `done` mutations per chain, normalised by
/// `b`.
fn images(
    groups: &[Group],
    film: &Film,
    direct: Option<&Rendered>,
    ms: &MetropolisSettings,
    (done, b): (u64, f64),
    (w, h): (u32, u32),
) -> (Vec<Rgb>, Vec<Vec<Rgb>>, Option<DebugImages>) {
    let scale = mutation_scale(w, h, done) * b as f32;
    let pixels = with_direct(film.image(scale), direct);
    let layers = group_layers(ms.keep_groups, groups.iter().map(|g| &g.film), scale);
    let chains: usize = groups.iter().map(|g| g.chains.len()).sum();
    let debug = ms
        .debug_images
        .then(|| debug_images(groups, done * chains as u64, (w, h)));
    (pixels, layers, debug)
}

/// The mixture with the mutations that can never apply to `scene` switched off (and
/// said so), and the statistics that record it.
fn mixture(
    scene: &Scene,
    max_depth: u32,
    vs: &VeachSettings,
) -> Result<(MutationMix, VeachStats), String> {
    let (mix, off) = vs
        .mutations
        .restricted(|m| vs.keep_inapplicable || m.applies(scene, max_depth, vs.options()))
        .map_err(|e| format!("--mutations: {e}"))?;
    if !off.is_empty() {
        log::warn!(
            "veach: switched off {} (cannot apply to this scene at --max-depth {max_depth})",
            off.join(", ")
        );
    }
    let mut vstats = VeachStats::new(mix.p);
    vstats.switched_off = off;
    Ok((mix, vstats))
}

/// The bootstrap of paths of `min_depth` bounces or more, its figures (b, its standard
/// error, its samples and time) and the number of chains it can start: `ms.chains`, or none
/// when it found no light (an error unless the direct pass renders something). With
/// `pick`, each sample draws a path for the bridge estimate of b ([`PathBootstrap::run`]).
#[allow(clippy::too_many_arguments)]
fn bootstrap(
    scene: &Scene,
    run: &Run,
    ms: &MetropolisSettings,
    window: RasterWindow,
    min_depth: u32,
    (separate, pick): (bool, bool),
    start: Instant,
    counters: &mut Counters,
) -> Result<(PathBootstrap, MltStats, usize), String> {
    let spec = BootstrapSpec {
        seed: run.seed,
        window,
        min_depth,
        max_depth: run.max_depth,
    };
    let seeds = PathBootstrap::run(scene, spec, ms.bootstrap, pick, counters);
    let chain_part = seeds.b > 0.0 && run.max_depth >= min_depth;
    if !chain_part && !separate {
        return Err(format!(
            "no light-carrying path found in {} bootstrap samples: the image would be black (try more --bootstrap)",
            ms.bootstrap
        ));
    }
    let stats = MltStats {
        chains: 0,
        bootstrap_samples: seeds.f.len(),
        b: seeds.b,
        b_se: seeds.b_se,
        b_bootstrap: seeds.b,
        b_se_bootstrap: seeds.b_se,
        b_samples: seeds.f.len() as u64,
        bootstrap_seconds: start.elapsed().as_secs_f64(),
        bootstrap_top_share: crate::metropolis::top_share(&seeds.f),
        ..Default::default()
    };
    let n_chains = if chain_part { ms.chains } else { 0 };
    if chain_part {
        crate::metropolis::warn_top_share(stats.bootstrap_top_share, n_chains);
    }
    Ok((seeds, stats, n_chains))
}

/// The groups' films added in group order from a zero film: the image's one order of
/// additions (`mlt merge` reads the films of the shards in the same order).
pub fn merge_films<'a>(
    films: impl Iterator<Item = &'a Film>,
    filter: &Filter,
    (w, h): (u32, u32),
) -> Film {
    let mut film = Film::new(w, h, filter.clone());
    for f in films {
        film.add_film(f);
    }
    film
}

/// `--direct separate`: `pt` at depth <= 1 for `direct_spp` samples per pixel, untimed; its
/// samples per pixel recorded (its counters are in the output).
fn direct_pass(scene: &Scene, run: &Run, vs: &VeachSettings, vstats: &mut VeachStats) -> Rendered {
    let direct = Run {
        max_depth: run.max_depth.min(1),
        spp: vs.direct_spp,
        time: None,
        ..*run
    };
    let out = crate::pt::render(scene, &direct, &|_, _| {}, &mut SnapshotPlan::default());
    vstats.direct_spp = Some(out.spp_done);
    out
}

/// `n_chains` chains dealt round-robin into at most [`GROUPS`] groups, each started from a
/// path resampled from the bootstrap (redrawn up to 64 times when a start fails).
#[allow(clippy::too_many_arguments)]
fn start_chains(
    scene: &Scene,
    run: &Run,
    ms: &MetropolisSettings,
    vs: &VeachSettings,
    seeds: &PathBootstrap,
    n_chains: usize,
    counters: &mut Counters,
    p: [f32; Mutation::COUNT],
) -> Result<Vec<Group>, String> {
    let (w, h) = (scene.camera.width, scene.camera.height);
    let filter = Filter::new(run.filter);
    let margin = filter.radius;
    let groups_n = GROUPS.min(n_chains.max(1));
    let mut groups: Vec<Group> = (0..groups_n)
        .map(|_| Group {
            chains: Vec::new(),
            film: Film::new(w, h, filter.clone()),
            counters: Counters::default(),
            stats: VeachStats::new(p),
            visits: ms.debug_images.then(|| vec![0.0; (w * h) as usize]),
            b_samples: SampleSums::default(),
            norm: normaliser::Tally::default(),
            regions: RegionSums::default(),
        })
        .collect();
    let mut scratch = BdptScratch::new(run.max_depth);
    let mut pdfs = PathPdfs::default();
    let mut failed_starts = 0u64;
    for id in 0..n_chains {
        let mut rng = ChainRng(Xoshiro256PlusPlus::seed_from_u64(hash_u64(&[
            run.seed, 0x7EAC, id as u64,
        ])));
        let mut current = VeachPath::default();
        let mut found = false;
        for _ in 0..64 {
            let u = [rng.uniform(), rng.uniform()];
            if seeds.start_state(
                scene,
                u,
                margin,
                &mut scratch,
                counters,
                &mut pdfs,
                &mut current,
            ) {
                found = true;
                break;
            }
            failed_starts += 1;
        }
        if !found {
            return Err("veach: no bootstrap path could start a chain".into());
        }
        if vs.normaliser == normaliser::Normaliser::Bridge {
            current.c_balance = normaliser::balance_contribution(&current, RR_START);
        }
        groups[id % groups_n].chains.push(PathChain {
            id: id as u64,
            rays: 0,
            samples: 0,
            rng,
            proposal: VeachPath::default(),
            current,
            lens: LensCursor {
                points: vs.lens_points,
                seed: run.seed,
                chain: id as u64,
                index: 0,
            },
            aux: Default::default(),
        });
    }
    if failed_starts > 0 {
        log::warn!("veach: {failed_starts} bootstrap paths could not start a chain (redrawn)");
    }
    Ok(groups)
}

/// b so far: the normaliser's estimate from the groups' tallies.
fn estimate(norm: &normaliser::Base, groups: &[Group]) -> normaliser::Estimate {
    let tallies: Vec<normaliser::Tally> = groups.iter().map(|g| g.norm).collect();
    normaliser::estimate(norm, &tallies)
}

/// The chains' image plus the `--direct separate` pass, if any.
fn with_direct(mut pixels: Vec<Rgb>, direct: Option<&Rendered>) -> Vec<Rgb> {
    if let Some(d) = direct {
        for (p, q) in pixels.iter_mut().zip(&d.pixels) {
            *p += *q;
        }
    }
    pixels
}

/// The image and figures after `done` mutations per chain (a `--snapshots` budget passed):
/// the groups' films merged in order, normalised as at the end (by the estimate `b` of b
/// so far), plus the direct pass.
fn snapshot_state(
    groups: &[Group],
    counters: &Counters,
    filter: &Filter,
    direct: Option<&Rendered>,
    (w, h): (u32, u32),
    (done, b): (u64, f64),
) -> State {
    let mut film = Film::new(w, h, filter.clone());
    for g in groups {
        film.add_film(&g.film);
    }
    let pixels = with_direct(film.image(mutation_scale(w, h, done) * b as f32), direct);
    round_state(pixels, counters, groups, done)
}

/// `--debug-images`: the chains' visits per pixel relative to the mean, and per group.
fn debug_images(groups: &[Group], mutations: u64, (w, h): (u32, u32)) -> DebugImages {
    let group_visits: Vec<Vec<f32>> = groups.iter().filter_map(|g| g.visits.clone()).collect();
    let mean = (mutations as f64 / (w as f64 * h as f64)).max(1e-30) as f32;
    let visits = (0..(w * h) as usize)
        .map(|i| Rgb::splat(group_visits.iter().map(|v| v[i]).sum::<f32>() / mean))
        .collect();
    DebugImages {
        per_target: Vec::new(),
        visits,
        group_visits,
    }
}

//! The `veach` mode: the Metropolis driver of [`crate::mlt`] (bootstrap, chains in a fixed
//! number of groups, rounds, expected-value splatting, normalisation by b) with a chain whose
//! state is an explicit path, mutated in path space.
//!
//! Each iteration picks one mutation from the fixed mixture (`--mutations`); one that does
//! not apply to the current path is a rejection. The proposal y is splatted with weight a,
//! the current path with 1 - a (Veach 11.3.2), each as b / chains times its colour (f scaled
//! to luminance one, so that c / f is the colour). With `--direct separate`, paths of fewer
//! than two bounces are left to a `pt` pass at depth <= 1 (light and BSDF sampling with MIS)
//! and the two images are added (Veach 11.5).

use super::check;
use super::lens_subpath::{self, LensPoints, lattice_point};
use super::local::{ChainRng, Ctx};
use super::params::{Mutation, MutationMix};
use super::path::VeachPath;
use super::seed::{SeedSpec, Seeds};
use super::select::MutationSelect;
use super::stats::VeachStats;
use super::{Outcome, bidir, perturb};
use crate::color::Rgb;
use crate::film::Film;
use crate::filter::Filter;
use crate::integrator::bdpt::BdptScratch;
use crate::integrator::snapshot::{SnapshotPlan, State};
use crate::integrator::{Counters, RenderOutput};
use crate::mlt::bootstrap::SampleSums;
use crate::mlt::eval::RasterWindow;
use crate::mlt::{
    DebugImages, DirectKind, GROUPS, MltStats, group_layers, mutation_scale, run_rounds,
};
use crate::path::mis::PathPdfs;
use crate::sampler::hash_u64;
use crate::scene::Scene;
use crate::settings::{Mode, RenderSettings};
use glam::Vec2;
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use rayon::prelude::*;
use std::time::Instant;

/// Can mutation `m` ever apply in `scene` with paths of at most `max_depth` bounces? A lens
/// or caustic perturbation needs a D vertex between the lens and the (D|L) end; a
/// multi-chain perturbation two specular chains, so delta BSDFs and four bounces.
pub fn applies(scene: &Scene, m: Mutation, max_depth: u32) -> bool {
    match m {
        Mutation::Bidirectional | Mutation::LensSubpath => true,
        Mutation::Lens | Mutation::Caustic => max_depth >= 1,
        Mutation::MultiChain => scene.features.specular && max_depth >= 4,
    }
}

struct PathChain {
    /// The chain's number in the run: its place in the lens subpath lattice.
    id: u64,
    rng: ChainRng,
    current: VeachPath,
    proposal: VeachPath,
    /// Lens subpath proposals made so far (the lattice's shift index).
    lens_index: u64,
}

struct Group {
    chains: Vec<PathChain>,
    film: Film,
    counters: Counters,
    stats: VeachStats,
    /// `--debug-images`: the chains' visits per pixel (the current state after each
    /// iteration).
    visits: Option<Vec<f32>>,
    /// The whole-path bidirectional regenerations' estimates of b: sum, sum of squares,
    /// count.
    b_samples: SampleSums,
}

/// Fixed per-run parameters of the chains.
struct Run<'a> {
    scene: &'a Scene,
    window: RasterWindow,
    mix: MutationMix,
    select: MutationSelect,
    lens_points: LensPoints,
    seed: u64,
    min_edges: usize,
    max_edges: usize,
    /// b / chains: each splat's weight per unit acceptance.
    splat: f64,
    check: bool,
}

impl Group {
    fn run(&mut self, run: &Run, iterations: u64) {
        let mut pdfs = PathPdfs::default();
        let mut eye = Vec::new();
        let mut chains = std::mem::take(&mut self.chains);
        for ch in chains.iter_mut() {
            for _ in 0..iterations {
                let u = ch.rng.uniform();
                match run.select.choose(&run.mix, &ch.current, u) {
                    Some((m, w_x)) => self.step(run, ch, m, w_x, &mut pdfs, &mut eye),
                    None => {
                        self.stats.none_applicable += 1;
                        splat(&mut self.film, &ch.current, run.splat);
                    }
                }
                if let Some(v) = &mut self.visits {
                    let r = ch.current.raster;
                    let (w, h) = (run.scene.camera.width, run.scene.camera.height);
                    if r.x >= 0.0 && r.y >= 0.0 && r.x < w as f32 && r.y < h as f32 {
                        v[r.y as usize * w as usize + r.x as usize] += 1.0;
                    }
                }
                let d = ch.current.depth();
                if self.stats.depth_counts.len() <= d {
                    self.stats.depth_counts.resize(d + 1, 0);
                }
                self.stats.depth_counts[d] += 1;
            }
        }
        self.chains = chains;
    }

    /// One proposal of mutation `m` from the chain's current path x: splat the proposal y
    /// with its acceptance probability a and x with 1 - a (expected values, Veach 11.3.2),
    /// then move to y with probability a.
    fn step(
        &mut self,
        run: &Run,
        ch: &mut PathChain,
        m: Mutation,
        w_x: f64,
        pdfs: &mut PathPdfs,
        eye: &mut Vec<crate::path::Vertex>,
    ) {
        let mi = Mutation::ALL.iter().position(|&x| x == m).expect("listed");
        let u_lens = match (m, run.lens_points) {
            (Mutation::LensSubpath, LensPoints::Stratified) => {
                let u = lattice_point(run.seed, ch.id, ch.lens_index);
                ch.lens_index += 1;
                Some(u)
            }
            (Mutation::LensSubpath, LensPoints::Uniform) => {
                Some(Vec2::new(ch.rng.uniform(), ch.rng.uniform()))
            }
            _ => None,
        };
        let mut ctx = Ctx {
            scene: run.scene,
            window: run.window,
            min_edges: run.min_edges,
            max_edges: run.max_edges,
            rng: &mut ch.rng,
            counters: &mut self.counters,
            pdfs,
            eye,
            record: Default::default(),
            b_sample: None,
        };
        let (x, y) = (&ch.current, &mut ch.proposal);
        let outcome = match m {
            Mutation::Bidirectional => bidir::propose(&mut ctx, x, y),
            Mutation::Lens => perturb::lens(&mut ctx, x, y),
            Mutation::Caustic => perturb::caustic(&mut ctx, x, y),
            Mutation::MultiChain => perturb::multi_chain(&mut ctx, x, y),
            Mutation::LensSubpath => {
                lens_subpath::propose(&mut ctx, x, y, u_lens.expect("drawn above"))
            }
        };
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
                let a = (ratio * run.select.ratio(&run.mix, m, w_x, y)).min(1.0);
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
        if a > 0.0 {
            splat(&mut self.film, y, a * run.splat);
        }
        if a < 1.0 {
            splat(&mut self.film, x, (1.0 - a) * run.splat);
        }
        if a > 0.0 && ch.rng.uniform_f64() < a {
            self.stats.mutations[mi].accepted += 1;
            std::mem::swap(&mut ch.current, &mut ch.proposal);
        }
    }
}

fn splat(film: &mut Film, p: &VeachPath, weight: f64) {
    let c = p.color * weight;
    let v = Rgb::new(c.x as f32, c.y as f32, c.z as f32);
    if v.is_valid() {
        film.splat(p.raster, v);
    }
}

/// Render with `--mode veach`.
pub fn render(
    scene: &Scene,
    settings: &RenderSettings,
    progress: &(dyn Fn(u32, u32) + Sync),
    plan: &mut SnapshotPlan,
) -> Result<(RenderOutput, MltStats), String> {
    let start = Instant::now();
    let ms = settings.mlt;
    let (w, h) = (scene.camera.width, scene.camera.height);
    let filter = Filter::new(settings.filter);
    let window = RasterWindow::new(scene, filter.radius);
    let max_depth = settings.max_depth;
    let separate = ms.direct == DirectKind::Separate;
    let mut counters = Counters::default();
    let (mix, off) = ms
        .mutations
        .restricted(|m| ms.keep_inapplicable || applies(scene, m, max_depth))
        .map_err(|e| format!("--mutations: {e}"))?;
    if !off.is_empty() {
        eprintln!(
            "veach: switched off {} (cannot apply to this scene at --max-depth {max_depth})",
            off.join(", ")
        );
    }
    let mut vstats = VeachStats::new(mix.p);
    vstats.switched_off = off;

    // The direct pass first, so that a time budget is shared.
    let mut direct: Option<RenderOutput> = None;
    if separate {
        let mut ds = settings.clone();
        ds.mode = Mode::Pt;
        ds.max_depth = max_depth.min(1);
        ds.spp = ms.direct_spp;
        ds.time = None;
        let out = crate::integrator::render(scene, &ds, &|_, _| {})?;
        counters.add(&out.counters);
        vstats.direct_spp = Some(out.spp_done);
        direct = Some(out);
    }

    let min_depth = if separate { 2 } else { 0 };
    let spec = SeedSpec {
        seed: settings.seed,
        window,
        min_depth,
        max_depth,
    };
    let seeds = Seeds::run(scene, spec, ms.bootstrap, &mut counters);
    let mut stats = MltStats {
        chains: 0,
        bootstrap_samples: seeds.f.len(),
        b: seeds.b,
        b_se: seeds.b_se,
        b_bootstrap: seeds.b,
        b_se_bootstrap: seeds.b_se,
        b_samples: seeds.f.len() as u64,
        bootstrap_seconds: start.elapsed().as_secs_f64(),
        ..Default::default()
    };
    let chain_part = seeds.b > 0.0 && max_depth >= min_depth;
    if !chain_part && !separate {
        return Err(format!(
            "no light-carrying path found in {} bootstrap samples: the image would be black (try more --bootstrap)",
            ms.bootstrap
        ));
    }

    // Start paths, resampled from the bootstrap.
    let n_chains = if chain_part { ms.chains } else { 0 };
    let groups_n = GROUPS.min(n_chains.max(1));
    let mut groups: Vec<Group> = (0..groups_n)
        .map(|_| Group {
            chains: Vec::new(),
            film: Film::new(w, h, filter.clone()),
            counters: Counters::default(),
            stats: VeachStats::new(mix.p),
            visits: ms.debug_images.then(|| vec![0.0; (w * h) as usize]),
            b_samples: SampleSums::default(),
        })
        .collect();
    let mut scratch = BdptScratch::new(max_depth);
    let mut pdfs = PathPdfs::default();
    let mut failed_starts = 0u64;
    for id in 0..n_chains {
        let mut rng = ChainRng(Xoshiro256PlusPlus::seed_from_u64(hash_u64(&[
            settings.seed,
            0x7EAC,
            id as u64,
        ])));
        let mut current = VeachPath::default();
        let mut found = false;
        for _ in 0..64 {
            let u = [rng.uniform(), rng.uniform()];
            if seeds.start_state(
                scene,
                u,
                window.margin,
                &mut scratch,
                &mut counters,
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
        groups[id % groups_n].chains.push(PathChain {
            id: id as u64,
            rng,
            proposal: VeachPath::default(),
            current,
            lens_index: 0,
        });
    }
    if failed_starts > 0 {
        eprintln!(
            "warning: veach: {failed_starts} bootstrap paths could not start a chain (redrawn)"
        );
    }
    stats.chains = n_chains;

    let run = Run {
        scene,
        window,
        mix,
        select: ms.mutation_select,
        lens_points: ms.lens_points,
        seed: settings.seed,
        min_edges: min_depth as usize + 1,
        max_edges: max_depth as usize + 1,
        splat: seeds.b / n_chains.max(1) as f64,
        check: ms.check,
    };
    let total_mutations = settings.spp as u64 * w as u64 * h as u64;
    let per_chain = if n_chains > 0 {
        (total_mutations / n_chains as u64).max(1)
    } else {
        0
    };
    let (done, was_interrupted) = run_rounds(
        per_chain,
        settings,
        start,
        progress,
        &mut groups,
        |groups, its| groups.par_iter_mut().for_each(|g| g.run(&run, its)),
        |groups, done| {
            plan.at_boundary(start.elapsed().as_secs_f64(), || {
                snapshot_state(groups, &counters, &filter, direct.as_ref(), (w, h), done)
            })
        },
    );

    let mut film = Film::new(w, h, filter.clone());
    for g in &groups {
        film.add_film(&g.film);
        counters.add(&g.counters);
        vstats.add(&g.stats);
    }
    vstats.finish();
    stats.mutations = done * n_chains as u64;
    stats.mutations_per_chain = done;
    let accepted: u64 = vstats.mutations.iter().map(|m| m.accepted).sum();
    stats.acceptance_small = accepted as f64 / stats.mutations.max(1) as f64;
    stats.veach = Some(vstats);
    // The whole-path regenerations' own estimate of b, reported beside the bootstrap's (the
    // image stays normalised by the bootstrap's: see `regenerated_b`).
    let (b, b_se, b_n) = regenerated_b(&groups);
    if let Some(v) = stats.veach.as_mut() {
        (v.b_regenerated, v.b_se_regenerated, v.b_regenerated_samples) = (b, b_se, b_n);
    }
    let scale = mutation_scale(w, h, done);
    let pixels = with_direct(film.image(scale), direct.as_ref());
    let layers = group_layers(ms.keep_groups, groups.iter().map(|g| &g.film), scale);
    let debug = ms.debug_images.then(|| {
        let group_visits: Vec<Vec<f32>> = groups.iter().filter_map(|g| g.visits.clone()).collect();
        let mean = (stats.mutations as f64 / (w as f64 * h as f64)).max(1e-30) as f32;
        let visits = (0..(w * h) as usize)
            .map(|i| Rgb::splat(group_visits.iter().map(|v| v[i]).sum::<f32>() / mean))
            .collect();
        DebugImages {
            per_target: Vec::new(),
            visits,
            group_visits,
        }
    });
    let spp_done = (stats.mutations / (w as u64 * h as u64)) as u32;
    Ok((
        RenderOutput {
            width: w,
            height: h,
            pixels,
            layers,
            mlt: None,
            mlt_debug: debug,
            counters,
            spp_done,
            render_seconds: start.elapsed().as_secs_f64(),
            interrupted: was_interrupted,
            snapshots: Vec::new(),
        },
        stats,
    ))
}

/// The chains' image plus the `--direct separate` pass, if any.
fn with_direct(mut pixels: Vec<Rgb>, direct: Option<&RenderOutput>) -> Vec<Rgb> {
    if let Some(d) = direct {
        for (p, q) in pixels.iter_mut().zip(&d.pixels) {
            *p += *q;
        }
    }
    pixels
}

/// The image and figures after `done` mutations per chain (a `--snapshots` budget passed):
/// the groups' films merged in order, normalised as at the end, plus the direct pass.
fn snapshot_state(
    groups: &[Group],
    counters: &Counters,
    filter: &Filter,
    direct: Option<&RenderOutput>,
    (w, h): (u32, u32),
    done: u64,
) -> State {
    let mut film = Film::new(w, h, filter.clone());
    let mut c = *counters;
    let (mut accepted, mut chains) = (0u64, 0u64);
    for g in groups {
        film.add_film(&g.film);
        c.add(&g.counters);
        accepted += g.stats.mutations.iter().map(|m| m.accepted).sum::<u64>();
        chains += g.chains.len() as u64;
    }
    State {
        pixels: with_direct(film.image(mutation_scale(w, h, done)), direct),
        samples: done * chains,
        rays: c.rays,
        shadow_rays: c.shadow_rays,
        acceptance: Some(accepted as f64 / (done * chains).max(1) as f64),
    }
}

/// The mean of the chains' whole-path regenerations ([`Ctx::b_sample`]: each an unbiased
/// estimate of b given the current path, so their mean is one too), its standard error and
/// count. A diagnostic, not the normaliser: its weights 1 / pa1(ka) make it noisier than
/// the BDPT bootstrap (on the Cornell box at the defaults, pooling the two raised b's
/// standard error from 0.11% to 0.36%), and a difference beyond both errors would say that
/// the chain's path space and the bootstrap's differ.
fn regenerated_b(groups: &[Group]) -> (f64, f64, u64) {
    let mut all = SampleSums::default();
    for g in groups {
        all.merge(&g.b_samples);
    }
    let (b, se) = all.mean_se();
    (b, se, all.n)
}

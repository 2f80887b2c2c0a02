//! Per-sample and per-mutation costs (see `benches/README.md` for recorded figures), single
//! thread, on the built-in Cornell box at 128 x 128, max depth 10, unless said:
//!
//! - `bdpt_sample`: one `integrator::bdpt::sample` (all strategies, MIS), fresh pixel each time;
//! - `primary_sample/{pssmlt,mmlt_depth3}`: one primary-sample mutation
//!   (`PrimarySample::start_iteration`) plus its BDPT evaluation (`mlt::eval::evaluate`) and
//!   the Metropolis accept or reject, as a chain makes it;
//! - `veach/{bidir,lens,caustic,lens_subpath}`: one proposal of each Veach mutation from a
//!   fixed start path (the first bootstrap start path of two or more bounces it applies to),
//!   without the acceptance test; `veach/multi_chain` from an E S+ D S+ D path of `scenes/glass-mirror.toml` at depth 8
//!   (as the test `multi_chain_perturbation_keeps_its_form` finds it);
//! - `film_splat`: `Film::splat` of a tent-filtered sample at a random raster position.
//! - `skip/veach_{switched_off,kept}`: a whole `--mode veach` render of the Cornell box
//!   (64 x 64, 16 mutations per pixel, 5000 bootstrap samples, 64 chains, 1 thread) with the
//!   default mixture, multi-chain switched off because the scene has no delta BSDF (what
//!   the renderer does), or kept in the mixture (`keep_inapplicable`, benches only), where
//!   its 10% of iterations are rejections that cannot apply. One element is one proposal of
//!   a mutation that can apply, so the ratio of the two throughputs is the saving.
//!
//! - `derivatives/{value,gradient,hessian}_depthK`: at a fixed light-carrying mmlt state
//!   of depth K (an Explicit primary sample), the f64 replay of its target
//!   (`pssmlt::replay::replay`), its gradient (`Dual1`, the Langevin step's) and its
//!   gradient and Hessian (`Dual2`, H2MC's), as `pssmlt::replay::derivatives` makes them.
//!
//! One element is one sample, mutation, proposal, splat or derivative evaluation.

use criterion::{BenchmarkGroup, Criterion, Throughput, criterion_group, criterion_main};
use glam::Vec2;
use mlt::bdpt::{self, BdptScratch, Strategies};
use mlt::color::Rgb;
use mlt::film::Film;
use mlt::filter::{Filter, FilterKind};
use mlt::metropolis::RasterWindow;
use mlt::path::Counters;
use mlt::pssmlt::eval::{Contributions, Target, evaluate};

use mlt::sampler::{Independent, PrimarySample, Sampler, SmallStep, Stream};
use mlt::scene::Scene;
use mlt::veach::local::{ChainRng, MutationContext};
use mlt::veach::state::VeachPath;

use mlt::veach::{Outcome, bidir, lens_subpath, perturb};
use rand::SeedableRng;
use rand_xoshiro::Xoshiro256PlusPlus;
use std::hint::black_box;
use std::path::Path;
use std::time::Duration;

// Shared with the mutation tests.
#[path = "../tests/common/veach_chain.rs"]
mod veach_chain;
use veach_chain::{Chain, Propose};

const MAX_DEPTH: u32 = 10;

fn configure(g: &mut BenchmarkGroup<'_, criterion::measurement::WallTime>) {
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .throughput(Throughput::Elements(1));
}

fn cornell() -> Scene {
    let mut scene = mlt::cli::load(None).expect("built-in Cornell box");
    scene.set_resolution(128, 128);
    scene
}

fn bdpt_sample(c: &mut Criterion) {
    let scene = cornell();
    let margin = Filter::new(FilterKind::Tent).radius;
    let mut scratch = BdptScratch::new(MAX_DEPTH);
    let mut counters = Counters::default();
    let mut splats = Vec::new();
    let mut i = 0u64;
    let mut g = c.benchmark_group("bdpt_sample");
    configure(&mut g);
    g.bench_function("cornell_depth10", |b| {
        b.iter(|| {
            i += 1;
            let mut s = Independent::new(1, i % (128 * 128), i / (128 * 128));
            s.start_stream(Stream::Camera);
            let p = (i % (128 * 128)) as f32;
            let raster = Vec2::new(p % 128.0 + 0.5, (p / 128.0).floor() + 0.5);
            splats.clear();
            black_box(bdpt::sample(
                &scene,
                raster,
                &mut s,
                MAX_DEPTH,
                Strategies::All,
                margin,
                &mut scratch,
                &mut counters,
                &mut splats,
                false,
            ))
        })
    });
    g.finish();
}

fn primary_sample(c: &mut Criterion) {
    let scene = cornell();
    let window = RasterWindow::new(&scene, Filter::new(FilterKind::Tent).radius);
    let mut g = c.benchmark_group("primary_sample");
    configure(&mut g);
    for (name, target) in [
        (
            "pssmlt",
            Target::Pssmlt {
                max_depth: MAX_DEPTH,
            },
        ),
        ("mmlt_depth3", Target::Mmlt { depth: 3 }),
    ] {
        let mut scratch = BdptScratch::new(MAX_DEPTH);
        let mut counters = Counters::default();
        let mut rng = ChainRng(Xoshiro256PlusPlus::seed_from_u64(3));
        // A start state that carries light.
        let (mut smp, mut cur) = (0u64..)
            .find_map(|seed| {
                let mut smp = PrimarySample::new(seed, 0.3, SmallStep::KELEMEN);
                let mut cur = Contributions::default();
                evaluate(
                    &scene,
                    target,
                    &window,
                    &mut smp,
                    &mut scratch,
                    &mut counters,
                    &mut cur,
                );
                (cur.f > 0.0).then_some((smp, cur))
            })
            .expect("a light-carrying state");
        let mut prop = Contributions::default();
        g.bench_function(name, |b| {
            b.iter(|| {
                smp.start_iteration();
                evaluate(
                    &scene,
                    target,
                    &window,
                    &mut smp,
                    &mut scratch,
                    &mut counters,
                    &mut prop,
                );
                let a = (prop.f / cur.f).min(1.0);
                if rng.uniform() < a {
                    smp.accept();
                    std::mem::swap(&mut cur, &mut prop);
                } else {
                    smp.reject();
                }
                black_box(a)
            })
        });
    }
    g.finish();
}

fn lens_subpath_propose(ctx: &mut MutationContext, x: &VeachPath, y: &mut VeachPath) -> Outcome {
    let u = Vec2::new(ctx.rng.uniform(), ctx.rng.uniform());
    lens_subpath::propose(ctx, x, y, u)
}

fn veach_mutations(c: &mut Criterion) {
    let cases: [(&str, Propose, bool); 5] = [
        ("bidir", bidir::propose, false),
        ("lens", perturb::lens, false),
        ("caustic", perturb::caustic, false),
        ("lens_subpath", lens_subpath_propose, false),
        ("multi_chain", perturb::multi_chain, true),
    ];
    let mut g = c.benchmark_group("veach");
    configure(&mut g);
    for (name, m, on_glass) in cases {
        let mut chain = if on_glass {
            let file = Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/glass-mirror.toml");
            let mut s = mlt::cli::load(Some(&file)).expect("glass-mirror scene");
            s.set_resolution(32, 32);
            Chain::new(s, 8)
        } else {
            Chain::new(cornell(), MAX_DEPTH)
        };
        // Cornell box: paths of two or more bounces (E D D L at least), so that bidir and
        // the lens subpath mutation do not start from the light seen directly.
        let x = chain
            .first_start(if on_glass { 4 } else { 2 }, m)
            .expect("a start path the mutation applies to");
        eprintln!("veach/{name}: start path of {} vertices", x.len());
        let mut y = VeachPath::default();
        g.bench_function(name, |b| {
            b.iter(|| {
                let mut ctx = chain.ctx();
                black_box(m(&mut ctx, &x, &mut y))
            })
        });
    }
    g.finish();
}

fn film_splat(c: &mut Criterion) {
    let mut film = Film::new(128, 128, Filter::new(FilterKind::Tent));
    let mut s = Independent::new(5, 0, 0);
    s.start_stream(Stream::Camera);
    let points: Vec<Vec2> = (0..4096).map(|_| s.next_2d() * 128.0).collect();
    let mut i = 0usize;
    let mut g = c.benchmark_group("film_splat");
    configure(&mut g);
    g.bench_function("tent_128x128", |b| {
        b.iter(|| {
            i = (i + 1) % points.len();
            film.splat(black_box(points[i]), Rgb::splat(1.0));
        })
    });
    g.finish();
}

fn skip_inapplicable(c: &mut Criterion) {
    let mut scene = cornell();
    scene.set_resolution(64, 64);
    let settings = |keep: bool| mlt::render::RenderSettings {
        mode: mlt::render::Mode::Veach,
        spp: 16,
        time: None,
        seed: 1,
        threads: 1,
        max_depth: MAX_DEPTH,
        filter: FilterKind::Box,
        bdpt: Default::default(),
        metropolis: mlt::metropolis::MetropolisSettings {
            bootstrap: 5000,
            chains: 64,
            ..Default::default()
        },
        pssmlt: Default::default(),
        veach: mlt::veach::VeachSettings {
            check: false,
            keep_inapplicable: keep,
            ..Default::default()
        },
        shard: None,
    };
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let mut g = c.benchmark_group("skip");
    configure(&mut g);
    for (name, keep) in [("veach_switched_off", false), ("veach_kept", true)] {
        let s = settings(keep);
        let render = || pool.install(|| mlt::render::render(&scene, &s, &|_, _| {}));
        let out = render().expect("renders");
        let v = out.veach.as_ref().expect("veach stats");
        let useful: u64 = v
            .mutations
            .iter()
            .map(|m| m.proposed - m.not_applicable)
            .sum();
        g.throughput(Throughput::Elements(useful));
        g.bench_function(name, |b| b.iter(|| black_box(render().expect("renders"))));
    }
    g.finish();
}

fn derivatives_per_depth(c: &mut Criterion) {
    use mlt::pssmlt::replay::{Buffers, Context, Derivatives, Fixed, derivatives, replay};
    use mlt::sampler::Explicit;
    let scene = cornell();
    let window = RasterWindow::new(&scene, Filter::new(FilterKind::Tent).radius);
    let mut g = c.benchmark_group("derivatives");
    configure(&mut g);
    for depth in [1u32, 3, 5] {
        let mut scratch = BdptScratch::new(depth);
        let mut counters = Counters::default();
        let mut out = Contributions::default();
        let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
        // A state whose strategy has t >= 2 camera and s >= 2 light vertices where the
        // depth allows (the most variables), carrying light.
        let u = (0..)
            .find_map(|_| {
                let mut u = Explicit::new();
                u.reseed(rand::Rng::next_u64(&mut rng));
                evaluate(
                    &scene,
                    Target::Mmlt { depth },
                    &window,
                    &mut u,
                    &mut scratch,
                    &mut counters,
                    &mut out,
                );
                (out.f > 0.0 && out.strategy >= 1 && out.strategy as u32 <= depth).then_some(u)
            })
            .expect("a light-carrying state");
        let (light, cam) = (scratch.light.clone(), scratch.cam.clone());
        let s = out.strategy as usize;
        let x = Fixed {
            light: &light,
            cam: &cam,
            s,
            t: depth as usize + 2 - s,
            sampled: out.sampled,
        };
        let ctx = Context {
            scene: &scene,
            window: &window,
            depth,
        };
        let mut d = Derivatives::default();
        let (mut slots, mut bufs) = (Vec::new(), Buffers::default());
        g.bench_function(format!("value_depth{depth}"), |b| {
            b.iter(|| black_box(replay::<f64>(&ctx, &u, &x, &mut slots, &mut bufs)))
        });
        for (name, hessian) in [("gradient", false), ("hessian", true)] {
            g.bench_function(format!("{name}_depth{depth}"), |b| {
                b.iter(|| black_box(derivatives(&ctx, &u, &x, None, hessian, &mut d)))
            });
        }
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bdpt_sample, primary_sample, veach_mutations, film_splat, skip_inapplicable,
        derivatives_per_depth
}
criterion_main!(benches);

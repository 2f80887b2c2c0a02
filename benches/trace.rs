//! Ray-query and path-tracing throughput (see `benches/README.md` for recorded figures).
//!
//! - `intersect/*`, `occluded/*`: rays per second of `Scene::intersect` and
//!   `Scene::occluded` on a procedural ~100k-triangle scene, for precomputed batches of
//!   coherent primary rays, incoherent diffuse-bounce rays and shadow rays to light samples;
//!   `1t` runs on the bench thread, `2t` on a 2-thread rayon pool with `par_chunks`.
//! - `obvhs_raw/*`: the same batches through a CwBvh built by obvhs directly, with obvhs's own
//!   Möller-Trumbore test on triangles stored in BVH order: the "raw obvhs" set-up of the
//!   reference figures, measured in the same run so the two can be compared.
//! - `pt/*`: camera samples per second of `integrator::render` in pt mode on the built-in
//!   Cornell box at 128x128, on 1- and 2-thread pools.
//!
//! Criterion reports throughput in elements/s: one element is one ray (ray groups) or one
//! camera sample (pt group).

use criterion::{BenchmarkGroup, Criterion, Throughput, criterion_group, criterion_main};
use glam::{Mat4, Vec2, Vec3, Vec3A};
use mlt::camera::CameraDesc;
use mlt::color::Rgb;
use mlt::geometry::{Frame, Ray, SpawnPoint};
use mlt::light::Emission;
use mlt::material::Material;
use mlt::render::{Mode, RenderSettings};
use mlt::sampler::{Independent, Sampler, Stream};
use mlt::sampling::cosine_hemisphere;
use mlt::scene::Scene;
use mlt::scene::builder::SceneBuilder;
use rayon::prelude::*;
use std::f32::consts::PI;
use std::hint::black_box;
use std::time::{Duration, Instant};

/// Rays per batch side: batches hold up to `RES * RES` rays.
const RES: u32 = 256;
/// Rays per rayon task in the multi-threaded runs.
const CHUNK: usize = 1024;
const THREADS: usize = 2;

type Tri = ([Vec3; 3], Option<[Vec3; 3]>, Option<[Vec2; 3]>, u32);

fn quad(p: [Vec3; 4], mat: u32) -> [Tri; 2] {
    [
        ([p[0], p[1], p[2]], None, None, mat),
        ([p[0], p[2], p[3]], None, None, mat),
    ]
}

/// A UV sphere: `n_lon * (n_lat - 2) * 2 + 2 * n_lon` triangles with vertex normals.
fn sphere(c: Vec3, r: f32, n_lon: u32, n_lat: u32, mat: u32) -> Vec<Tri> {
    let dir = |i: u32, j: u32| {
        let phi = 2.0 * PI * i as f32 / n_lon as f32;
        let theta = PI * j as f32 / n_lat as f32;
        Vec3::new(
            theta.sin() * phi.cos(),
            theta.cos(),
            theta.sin() * phi.sin(),
        )
    };
    let mut out = Vec::new();
    for j in 0..n_lat {
        for i in 0..n_lon {
            let n = [dir(i, j), dir(i + 1, j), dir(i + 1, j + 1), dir(i, j + 1)];
            let p = n.map(|n| c + n * r);
            if j != 0 {
                out.push(([p[0], p[1], p[2]], Some([n[0], n[1], n[2]]), None, mat));
            }
            if j != n_lat - 1 {
                out.push(([p[0], p[2], p[3]], Some([n[0], n[2], n[3]]), None, mat));
            }
        }
    }
    out
}

/// A height field over [-0.95, 0.95]^2 in x, z: `2 * n * n` triangles.
fn displaced_grid(n: u32, mat: u32) -> Vec<Tri> {
    let h = |x: f32, z: f32| {
        -0.9 + 0.06 * (7.0 * x).sin() * (5.0 * z).cos() + 0.02 * (23.0 * x * z).sin()
    };
    let pt = |i: u32, k: u32| {
        let x = -0.95 + 1.9 * i as f32 / n as f32;
        let z = -0.95 + 1.9 * k as f32 / n as f32;
        Vec3::new(x, h(x, z), z)
    };
    let mut out = Vec::new();
    for k in 0..n {
        for i in 0..n {
            out.extend(quad(
                [pt(i, k), pt(i, k + 1), pt(i + 1, k + 1), pt(i + 1, k)],
                mat,
            ));
        }
    }
    out
}

/// ~100k triangles: a closed box [-1, 1]^3 with a ceiling light, a displaced floor grid and
/// twelve tessellated spheres; the camera looks down +z from inside the box.
fn big_scene() -> Scene {
    let mut b = SceneBuilder::default();
    let white = b.add_material(Material::diffuse("white", Rgb::splat(0.7)));
    let red = b.add_material(Material::diffuse("red", Rgb::new(0.6, 0.1, 0.1)));
    let mut light = Material::diffuse("light", Rgb::ZERO);
    light.emission = Rgb::splat(20.0);
    let light = b.add_material(light);

    let v = |x: f32, y: f32, z: f32| Vec3::new(x, y, z);
    let mut tris: Vec<Tri> = Vec::new();
    // Box walls (front sides facing inward), 12 triangles.
    for (p, m) in [
        (
            [
                v(-1., -1., -1.),
                v(-1., -1., 1.),
                v(1., -1., 1.),
                v(1., -1., -1.),
            ],
            white,
        ), // floor
        (
            [
                v(-1., 1., -1.),
                v(1., 1., -1.),
                v(1., 1., 1.),
                v(-1., 1., 1.),
            ],
            white,
        ), // ceiling
        (
            [
                v(-1., -1., 1.),
                v(-1., 1., 1.),
                v(1., 1., 1.),
                v(1., -1., 1.),
            ],
            white,
        ), // back
        (
            [
                v(-1., -1., -1.),
                v(1., -1., -1.),
                v(1., 1., -1.),
                v(-1., 1., -1.),
            ],
            white,
        ), // front
        (
            [
                v(-1., -1., -1.),
                v(-1., 1., -1.),
                v(-1., 1., 1.),
                v(-1., -1., 1.),
            ],
            red,
        ), // left
        (
            [
                v(1., -1., -1.),
                v(1., -1., 1.),
                v(1., 1., 1.),
                v(1., 1., -1.),
            ],
            white,
        ), // right
    ] {
        tris.extend(quad(p, m));
    }
    // Ceiling light facing down (front normal -y).
    let (a, y) = (0.3, 0.98);
    tris.extend(quad(
        [v(-a, y, -a), v(a, y, -a), v(a, y, a), v(-a, y, a)],
        light,
    ));
    tris.extend(displaced_grid(160, white));
    for k in 0..12 {
        let (i, j) = ((k % 4) as f32, (k / 4) as f32);
        let c = v(-0.66 + 0.44 * i, -0.55 + 0.45 * j, -0.1 + 0.35 * j);
        let m = if k % 3 == 0 { red } else { white };
        tris.extend(sphere(c, 0.17 + 0.02 * (k % 3) as f32, 64, 32, m));
    }
    b.add_mesh(&Mat4::IDENTITY, tris);
    b.camera = Some(CameraDesc {
        eye: v(0.0, 0.0, -0.95),
        look_at: v(0.0, -0.1, 0.0),
        up: v(0.0, 1.0, 0.0),
        fov_y: 65.0,
        width: RES,
        height: RES,
        lens_radius: 0.0,
        focus_distance: 1.0,
    });
    b.build("bench-100k").expect("bench scene builds")
}

/// The ray batches: coherent camera rays, one cosine-distributed bounce from each camera
/// hit, and shadow rays from camera hits to light samples that pt would actually trace.
struct Batches {
    primary: Vec<Ray>,
    diffuse: Vec<Ray>,
    shadow: Vec<Ray>,
}

fn batches(scene: &Scene) -> Batches {
    let mut s = Independent::new(7, 0, 0);
    s.start_stream(Stream::Camera);
    let mut primary = Vec::new();
    for y in 0..RES {
        for x in 0..RES {
            let raster = Vec2::new(x as f32, y as f32) + s.next_2d();
            primary.push(scene.camera.generate_ray(raster, s.next_2d()));
        }
    }
    let mut diffuse = Vec::new();
    let mut shadow = Vec::new();
    for r in &primary {
        let Some(hit) = scene.intersect(r) else {
            continue;
        };
        // Normal on the side the ray came from.
        let n = if hit.ng.dot(r.d) < 0.0 {
            hit.ng
        } else {
            -hit.ng
        };
        let here = hit.spawn_point();
        let d = Frame::from_z(n).to_world(cosine_hemisphere(s.next_2d()));
        diffuse.push(here.spawn(d.normalize()));
        let lp = scene.lights.sample(s.next_1d(), s.next_2d());
        let Emission::Surface { p, p_err, n: ln } = lp.at else {
            continue;
        };
        let to = p - hit.p;
        if to.dot(n) > 0.0 && ln.dot(to) < 0.0 {
            let target = SpawnPoint { p, p_err, ng: ln };
            shadow.extend(here.spawn_to(&target));
        }
    }
    assert!(
        shadow.len() > primary.len() / 4,
        "too few shadow rays: {}",
        shadow.len()
    );
    Batches {
        primary,
        diffuse,
        shadow,
    }
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("rayon pool")
}

/// `name/1t` on the bench thread and `name/2t` on `pool`, `f` returning a count to sum.
fn bench_batch<T: Sync, F: Fn(&T) -> u64 + Sync>(
    g: &mut BenchmarkGroup<'_, criterion::measurement::WallTime>,
    name: &str,
    batch: &[T],
    pool: &rayon::ThreadPool,
    f: F,
) {
    g.throughput(Throughput::Elements(batch.len() as u64));
    g.bench_function(format!("{name}/1t"), |b| {
        b.iter(|| black_box(batch.iter().map(&f).sum::<u64>()))
    });
    g.bench_function(format!("{name}/{THREADS}t"), |b| {
        b.iter(|| {
            pool.install(|| {
                black_box(
                    batch
                        .par_chunks(CHUNK)
                        .map(|c| c.iter().map(&f).sum::<u64>())
                        .sum::<u64>(),
                )
            })
        })
    });
}

fn configure(g: &mut BenchmarkGroup<'_, criterion::measurement::WallTime>) {
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
}

fn ray_queries(c: &mut Criterion) {
    let t0 = Instant::now();
    let scene = big_scene();
    let b = batches(&scene);
    let fraction = |rays: &[Ray], f: &dyn Fn(&Ray) -> bool| {
        rays.iter().filter(|r| f(r)).count() as f64 / rays.len() as f64
    };
    eprintln!(
        "bench scene: {} triangles, BVH build {:.0} ms (setup {:.2} s); batches: {} primary \
         ({:.1}% hit), {} diffuse ({:.1}% hit), {} shadow ({:.1}% occluded)",
        scene.triangle_count(),
        scene.bvh.build_time.as_secs_f64() * 1e3,
        t0.elapsed().as_secs_f64(),
        b.primary.len(),
        100.0 * fraction(&b.primary, &|r| scene.intersect(r).is_some()),
        b.diffuse.len(),
        100.0 * fraction(&b.diffuse, &|r| scene.intersect(r).is_some()),
        b.shadow.len(),
        100.0 * fraction(&b.shadow, &|r| scene.occluded(r)),
    );
    let pool = pool(THREADS);
    let hit = |r: &Ray| scene.intersect(r).map_or(0, |h| h.tri as u64);
    let occ = |r: &Ray| scene.occluded(r) as u64;

    let mut g = c.benchmark_group("intersect");
    configure(&mut g);
    bench_batch(&mut g, "primary", &b.primary, &pool, hit);
    bench_batch(&mut g, "diffuse", &b.diffuse, &pool, hit);
    g.finish();

    let mut g = c.benchmark_group("occluded");
    configure(&mut g);
    bench_batch(&mut g, "shadow", &b.shadow, &pool, occ);
    bench_batch(&mut g, "diffuse", &b.diffuse, &pool, occ);
    g.finish();

    // Raw obvhs baseline on the same (canonically scaled) triangles and rays.
    let tris: Vec<obvhs::triangle::Triangle> = scene
        .positions
        .iter()
        .map(|p| obvhs::triangle::Triangle {
            v0: p[0].into(),
            v1: p[1].into(),
            v2: p[2].into(),
        })
        .collect();
    let bvh = obvhs::cwbvh::builder::build_cwbvh_from_tris(
        &tris,
        obvhs::BvhBuildParams::medium_build(),
        &mut Duration::default(),
    );
    let bvh_tris: Vec<_> = bvh
        .primitive_indices
        .iter()
        .map(|&i| tris[i as usize])
        .collect();
    let to_obvhs = |r: &Ray| obvhs::ray::Ray::new(Vec3A::from(r.o), Vec3A::from(r.d), 0.0, r.t_max);
    let raw_primary: Vec<_> = b.primary.iter().map(to_obvhs).collect();
    let raw_diffuse: Vec<_> = b.diffuse.iter().map(to_obvhs).collect();
    let raw_hit = |r: &obvhs::ray::Ray| {
        let mut h = obvhs::ray::RayHit::none();
        bvh.ray_traverse(*r, &mut h, |r, id| bvh_tris[id].intersect(r));
        h.primitive_id as u64
    };
    let mut g = c.benchmark_group("obvhs_raw");
    configure(&mut g);
    bench_batch(&mut g, "primary", &raw_primary, &pool, raw_hit);
    bench_batch(&mut g, "diffuse", &raw_diffuse, &pool, raw_hit);
    g.finish();
}

/// Camera samples per second of `pt` and `bdpt`, and mutations per second of `pssmlt` and
/// `mmlt` (bootstrap of 10,000 included), max depth 10, on the built-in Cornell box, with
/// the rays each sample casts (to split the cost into ray casts and the rest).
fn pt_samples(c: &mut Criterion) {
    let mut scene = mlt::cli::load(None).expect("built-in Cornell box");
    let (w, h, spp) = (128, 128, 2);
    scene.set_resolution(w, h);
    for mode in [Mode::Pt, Mode::Bdpt, Mode::Pssmlt, Mode::Mmlt, Mode::Veach] {
        let mut g = c.benchmark_group(mode.name());
        configure(&mut g);
        g.measurement_time(Duration::from_secs(3));
        g.throughput(Throughput::Elements((w * h * spp) as u64));
        for threads in [1, THREADS] {
            let settings = RenderSettings {
                mode,
                spp,
                time: None,
                seed: 0,
                threads,
                max_depth: 10,
                filter: scene.defaults.filter,
                bdpt: Default::default(),
                // MLT: a small bootstrap so that the mutations dominate the measured time
                // (it is included); throughput is mutations per second there.
                metropolis: mlt::metropolis::MetropolisSettings {
                    bootstrap: 10_000,
                    chains: 256,
                    ..Default::default()
                },
                pssmlt: Default::default(),
                veach: Default::default(),
                shard: None,
            };
            let pool = pool(threads);
            if threads == 1 {
                let out = mlt::render::render(&scene, &settings, &|_, _| {}).expect("renders");
                let c = out.counters;
                // Samples for pt/bdpt; mutations (plus the bootstrap) for the MLT modes.
                let n = match &out.mlt {
                    Some(m) => m.mutations + m.bootstrap_samples as u64,
                    None => c.samples,
                };
                eprintln!(
                    "{} cornell: {} triangles, {} samples or mutations, {:.2} closest-hit + {:.2} \
                     shadow rays per sample",
                    mode.name(),
                    scene.triangle_count(),
                    n,
                    c.rays as f64 / n as f64,
                    c.shadow_rays as f64 / n as f64
                );
            }
            g.bench_function(format!("cornell_{w}x{h}_{spp}spp/{threads}t"), |b| {
                b.iter(|| {
                    let out = pool
                        .install(|| mlt::render::render(&scene, &settings, &|_, _| {}))
                        .expect("renders");
                    black_box(out.counters.rays)
                })
            });
        }
        g.finish();
    }
}

criterion_group! {
    name = benches;
    // No HTML plots: they double the run time and the figures are recorded in README.md.
    config = Criterion::default().without_plots();
    targets = ray_queries, pt_samples
}
criterion_main!(benches);

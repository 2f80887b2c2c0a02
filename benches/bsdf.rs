//! BSDF sampling throughput (see `benches/README.md` for recorded figures): `Bsdf::sample_local`
//! of each kind (diffuse, rough conductor, rough dielectric, smooth dielectric) on a fixed
//! batch of 4096 outgoing directions and random numbers, in radiance mode. One element is
//! one sample.

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::{Vec2, Vec3};
use mlt::bsdf::{Bsdf, ConductorFresnel, Distribution, Microfacet, TransportMode};
use mlt::color::Rgb;
use mlt::sampler::{Independent, Sampler, Stream};
use std::hint::black_box;
use std::time::Duration;

const BATCH: usize = 4096;

/// Outgoing directions over the upper hemisphere (cos theta >= 0.05) and the lobe and
/// direction numbers, from a fixed seed.
fn batch() -> Vec<(Vec3, f32, Vec2)> {
    let mut s = Independent::new(11, 0, 0);
    s.start_stream(Stream::Camera);
    (0..BATCH)
        .map(|_| {
            let u = s.next_2d();
            let z = 0.05 + 0.95 * u.x;
            let r = (1.0 - z * z).sqrt();
            let phi = std::f32::consts::TAU * u.y;
            let wo = Vec3::new(r * phi.cos(), r * phi.sin(), z);
            (wo, s.next_1d(), s.next_2d())
        })
        .collect()
}

fn bsdf_sampling(c: &mut Criterion) {
    let gold = ConductorFresnel::Complex {
        eta: Rgb::new(0.143, 0.374, 1.442),
        k: Rgb::new(3.983, 2.385, 1.603),
    };
    let kinds = [
        ("diffuse", Bsdf::Diffuse { r: Rgb::splat(0.5) }),
        (
            "rough_conductor_ggx_0.2",
            Bsdf::RoughConductor {
                r: Rgb::splat(1.0),
                fresnel: gold,
                mf: Microfacet::isotropic(Distribution::Ggx, 0.2),
            },
        ),
        (
            "rough_dielectric_beckmann_0.2",
            Bsdf::RoughDielectric {
                eta: 1.5,
                mf: Microfacet::isotropic(Distribution::Beckmann, 0.2),
            },
        ),
        ("smooth_dielectric", Bsdf::Dielectric { eta: 1.5 }),
    ];
    let b = batch();
    let mut g = c.benchmark_group("bsdf_sample");
    g.sample_size(20)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2))
        .throughput(Throughput::Elements(BATCH as u64));
    for (name, bsdf) in kinds {
        g.bench_function(name, |bench| {
            bench.iter(|| {
                let mut n = 0u32;
                for &(wo, uc, u) in &b {
                    if let Some(s) = bsdf.sample_local(wo, uc, u, TransportMode::Radiance) {
                        n += (s.pdf > 0.0) as u32;
                        black_box(s.f);
                    }
                }
                black_box(n)
            })
        });
    }
    g.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().without_plots();
    targets = bsdf_sampling
}
criterion_main!(benches);

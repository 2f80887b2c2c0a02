//! Unidirectional path tracing with next-event estimation, MIS and Russian roulette: the
//! baseline every other mode is compared with.
//!
//! Estimator (Veach thesis section 9.2, pbrt-v4 section 13.4): at each non-delta vertex one
//! light sample and one BSDF sample, each weighted by the power heuristic (eq. 9.13) of the
//! two densities in solid angle; emission hit after a delta bounce, or by the camera ray,
//! is counted with weight 1. Lights: area lights (hit and sampled), point lights (sampled
//! only: a delta in position, weight 1), and the environment (sampled uniformly over the
//! sphere, and seen by every escaping ray, MIS-weighted in solid angle). Russian roulette after the second bounce survives with
//! probability min(1, max(beta)), dividing beta by it.

use crate::bsdf::{SurfaceBsdf, TransportMode};
use crate::color::Rgb;
use crate::driver::snapshot::SnapshotPlan;
use crate::driver::{Progress, Rendered, Run, passes};
use crate::geometry::{Ray, SpawnPoint};
use crate::path::Counters;
use crate::sampler::Sampler;
use crate::sampling::power_heuristic;
use crate::scene::{Scene, SurfaceHit};
use glam::Vec3;

/// Render with `--mode pt`: one camera ray per pixel sample, its [`radiance`].
pub fn render(scene: &Scene, run: &Run, progress: Progress, plan: &mut SnapshotPlan) -> Rendered {
    let max_depth = run.max_depth;
    passes::render(
        scene,
        run,
        0,
        progress,
        plan,
        || (),
        |scene, raster, s, _, c, _| {
            let ray = scene.camera.generate_ray(raster, s.next_2d());
            radiance(scene, ray, s, max_depth, c)
        },
    )
}

/// Radiance along `ray` with at most `max_depth` bounces (path edges - 1).
pub fn radiance<S: Sampler>(
    scene: &Scene,
    mut ray: Ray,
    s: &mut S,
    max_depth: u32,
    c: &mut Counters,
) -> Rgb {
    let mut l = Rgb::ZERO;
    let mut beta = Rgb::ONE;
    let mut delta_bounce = true;
    let mut prev_pdf = 0.0f32;
    let mut depth = 0u32;
    loop {
        c.rays += 1;
        let Some(hit) = scene.intersect(&ray) else {
            // An escaping ray sees the environment (one check when there is none).
            if let Some((_, env)) = scene.lights.environment() {
                l += if delta_bounce {
                    beta * env.radiance
                } else {
                    beta * env.radiance * power_heuristic(prev_pdf, scene.lights.pdf_environment())
                };
            }
            break;
        };
        let wo = -ray.d;
        if let Some(li) = hit.light {
            let le = scene.lights.area(li).le(wo);
            if !le.is_black() {
                if delta_bounce {
                    l += beta * le;
                } else {
                    // The light-sampling density of this point, in solid angle at the origin.
                    let cos = hit.ng.dot(wo).abs();
                    let pdf_light = scene.lights.pdf_area(li) * hit.t * hit.t / cos;
                    l += beta * le * power_heuristic(prev_pdf, pdf_light);
                }
            }
        }
        if depth == max_depth {
            break;
        }
        let bsdf = scene.bsdf(&hit);
        let here = hit.spawn_point();
        if !bsdf.is_delta() {
            l += light_sample(scene, &bsdf, &hit, &here, wo, beta, s, c);
        }
        let Some(bs) = bsdf.sample(wo, s.next_1d(), s.next_2d(), TransportMode::Radiance) else {
            break;
        };
        beta *= bs.weight(bs.wi.dot(hit.ns));
        if beta.is_black() {
            break;
        }
        delta_bounce = bs.delta;
        prev_pdf = bs.pdf;
        ray = here.spawn(bs.wi);
        depth += 1;
        if depth > 2 {
            let q = beta.max_component().min(1.0);
            if s.next_1d() >= q {
                break;
            }
            beta /= q;
        }
    }
    l
}

/// Next-event estimation at a non-delta vertex: one light sample, MIS-weighted against
/// BSDF sampling in solid angle (a point light is found by this strategy alone, weight 1),
/// times the throughput `beta`; zero when the sample fails or is occluded.
#[allow(clippy::too_many_arguments)]
#[inline]
fn light_sample<S: Sampler>(
    scene: &Scene,
    bsdf: &SurfaceBsdf,
    hit: &SurfaceHit,
    here: &SpawnPoint,
    wo: Vec3,
    beta: Rgb,
    s: &mut S,
    c: &mut Counters,
) -> Rgb {
    let Some(ls) = scene.lights.sample_li(hit.p, s.next_1d(), s.next_2d()) else {
        return Rgb::ZERO;
    };
    let f = bsdf.f(wo, ls.wi, TransportMode::Radiance) * ls.wi.dot(hit.ns).abs();
    if f.is_black() {
        return Rgb::ZERO;
    }
    c.shadow_rays += 1;
    let visible = match &ls.target {
        Some(target) => scene.visible(here, target),
        None => !scene.occluded(&here.spawn(ls.wi)),
    };
    if !visible {
        return Rgb::ZERO;
    }
    let w = if ls.delta {
        1.0
    } else {
        power_heuristic(ls.pdf, bsdf.pdf(wo, ls.wi))
    };
    beta * f * ls.li * (w / ls.pdf)
}

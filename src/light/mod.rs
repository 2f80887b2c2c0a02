//! Emitters, one closed enum: diffuse area lights (one per emissive triangle), point lights
//! and a constant environment, chosen in proportion to power over all of them.
//!
//! Densities of a sampled emission are in the measure of its kind (see [`Emission`]): area
//! for a point on an area light, the bare selection probability for a point light (a delta
//! in position), solid angle for the environment (a direction at infinity).

mod area;
mod environment;
mod point;

pub use area::AreaLight;
pub use environment::ConstantLight;
pub use point::PointLight;

use crate::color::Rgb;
use crate::distribution::Distribution1D;
use crate::geometry::{Ray, SpawnPoint};
use crate::sampling::{Interval, UNIFORM_SPHERE_PDF, uniform_sphere, uniform_sphere_inverse};
use glam::{Vec2, Vec3};

/// One emitter.
#[derive(Clone, Copy, Debug)]
pub enum Light {
    Area(AreaLight),
    Point(PointLight),
    Constant(ConstantLight),
}

impl Light {
    /// Emitted flux, the weight of light selection (see each kind's `power`), in f64: at
    /// the canonical scale (areas up to ~1e7) a radiance above ~1e30 overflows it in f32.
    pub fn power(&self) -> f64 {
        match self {
            Light::Area(l) => l.power(),
            Light::Point(l) => l.power(),
            Light::Constant(l) => l.power(),
        }
    }
}

/// Where a sampled emission comes from.
#[derive(Clone, Copy, Debug)]
pub enum Emission {
    /// A point on an area light with its front normal `n`; density in area measure.
    Surface { p: Vec3, p_err: Vec3, n: Vec3 },
    /// A point light's position; the density is the selection probability alone.
    Point { p: Vec3 },
    /// The environment in unit direction `w` (from the scene towards it); density in solid
    /// angle.
    Direction { w: Vec3 },
}

/// An emission sampled by [`LightSet::sample`]: light `light`, where, and the density `pdf`
/// of that choice (light selection included) in the measure `at` states.
#[derive(Clone, Copy, Debug)]
pub struct LightPoint {
    pub light: u32,
    pub at: Emission,
    pub pdf: f32,
}

/// A light sample as seen from a reference point, for next-event estimation: the
/// contribution is f * li * |cos| / pdf (times an MIS weight unless `delta`).
#[derive(Clone, Copy, Debug)]
pub struct LightLi {
    /// Unit direction from the reference point towards the light.
    pub wi: Vec3,
    /// Incident radiance; for a point light the irradiance factor I / r^2.
    pub li: Rgb,
    /// Solid-angle density of `wi` at the reference point; for a point light the selection
    /// probability of the delta direction.
    pub pdf: f32,
    /// A point light: no other strategy can find it, so no MIS.
    pub delta: bool,
    /// End of the shadow ray; `None` for the environment (the ray is unbounded).
    pub target: Option<SpawnPoint>,
}

/// All lights of a scene and the power distribution over them. Area lights come first
/// (their indices are stored on their triangles); there is at most one environment.
#[derive(Clone, Debug)]
pub struct LightSet {
    pub lights: Vec<Light>,
    distribution: Distribution1D,
    environment: Option<u32>,
}

impl LightSet {
    /// `None` when no light emits (such a scene is rejected at load time).
    pub fn new(lights: Vec<Light>) -> Option<Self> {
        // Selection needs relative powers only: divided by the largest they fit in f32 even
        // when a power is beyond f32 (a finite radiance near f32::MAX on a large light).
        let powers: Vec<f64> = lights.iter().map(|l| l.power()).collect();
        let max = powers.iter().fold(0.0f64, |m, &p| m.max(p));
        let powers: Vec<f32> = powers
            .iter()
            .map(|&p| if max > 0.0 { (p / max) as f32 } else { 0.0 })
            .collect();
        let distribution = Distribution1D::new(&powers)?;
        let mut envs = lights
            .iter()
            .enumerate()
            .filter(|(_, l)| matches!(l, Light::Constant(_)));
        let environment = envs.next().map(|(i, _)| i as u32);
        assert!(envs.next().is_none(), "at most one environment light");
        Some(Self {
            lights,
            distribution,
            environment,
        })
    }

    /// Probability of choosing light `i`.
    pub fn pmf(&self, i: u32) -> f32 {
        self.distribution.pmf(i as usize)
    }

    /// Area light `i` (the index a triangle stores).
    pub fn area(&self, i: u32) -> &AreaLight {
        match &self.lights[i as usize] {
            Light::Area(l) => l,
            other => panic!("light {i} is not an area light: {other:?}"),
        }
    }

    /// The environment light and its index, if the scene has one.
    pub fn environment(&self) -> Option<(u32, &ConstantLight)> {
        let i = self.environment?;
        match &self.lights[i as usize] {
            Light::Constant(l) => Some((i, l)),
            _ => None,
        }
    }

    /// Solid-angle density with which [`LightSet::sample`] returns any given direction of
    /// the environment: p(env) / (4 pi). Zero without an environment.
    pub fn pdf_environment(&self) -> f32 {
        self.environment
            .map_or(0.0, |i| self.pmf(i) * UNIFORM_SPHERE_PDF)
    }

    /// Choose a light by power, then an emission on it from `u`: a uniform point on an area
    /// light (density p(light) / area, area measure), a point light's position (density
    /// p(light)), or a uniform direction of the environment (density p(light) / (4 pi),
    /// solid angle).
    pub fn sample(&self, u_light: f32, u: Vec2) -> LightPoint {
        let (i, pmf, _) = self.distribution.sample(u_light);
        let (at, pdf) = match &self.lights[i] {
            Light::Area(l) => {
                let (p, p_err) = l.sample_point(u);
                (Emission::Surface { p, p_err, n: l.n }, pmf / l.area)
            }
            Light::Point(l) => (Emission::Point { p: l.p }, pmf),
            Light::Constant(_) => (
                Emission::Direction {
                    w: uniform_sphere(u),
                },
                pmf * UNIFORM_SPHERE_PDF,
            ),
        };
        LightPoint {
            light: i as u32,
            at,
            pdf,
        }
    }

    /// The inverse of [`LightSet::sample`]: the numbers u_light that choose light `light`
    /// (an interval of width p(light): selection is many-to-one) and the 2-D sample that
    /// puts the emission at `at`; `None` for a point light, which reads the numbers but
    /// ignores them. The 2-D map's Jacobian is the light's area (area lights) or 4 pi
    /// (the environment's directions).
    pub fn sample_inverse(&self, light: u32, at: &Emission) -> (Interval, Option<Vec2>) {
        let u = match (&self.lights[light as usize], at) {
            (Light::Area(l), Emission::Surface { p, .. }) => Some(l.sample_point_inverse(*p)),
            (Light::Constant(_), Emission::Direction { w }) => Some(uniform_sphere_inverse(*w)),
            _ => None,
        };
        (self.distribution.preimage(light as usize), u)
    }

    /// The inverse of [`LightSet::sample_le`]: the 2-D sample whose light ray leaves the
    /// emission `lp` towards `next`, the first vertex it hits (a direction from the light's
    /// point for area and point lights; for the environment, whose rays arrive parallel, the
    /// ray's origin on the disk facing its direction, found by projecting `next` onto it).
    /// `None` when no sample reaches `next` (behind a one-sided light).
    pub fn sample_le_inverse(&self, lp: &LightPoint, next: Vec3) -> Option<Vec2> {
        match (&self.lights[lp.light as usize], lp.at) {
            (Light::Area(l), Emission::Surface { p, .. }) => {
                l.sample_le_inverse((next - p).try_normalize()?)
            }
            (Light::Point(l), Emission::Point { .. }) => {
                Some(uniform_sphere_inverse((next - l.p).try_normalize()?))
            }
            (Light::Constant(l), Emission::Direction { w }) => Some(l.sample_le_inverse(w, next)),
            _ => None,
        }
    }

    /// Area density with which [`LightSet::sample`] returns a point on area light `i`.
    pub fn pdf_area(&self, i: u32) -> f32 {
        self.pmf(i) / self.area(i).area
    }

    /// Next-event estimation from `p`: [`LightSet::sample`] turned into a direction, incident
    /// radiance and solid-angle density at `p`. `None` when the sample cannot contribute
    /// (the back of a one-sided area light, or a degenerate distance).
    pub fn sample_li(&self, p: Vec3, u_light: f32, u: Vec2) -> Option<LightLi> {
        let lp = self.sample(u_light, u);
        match lp.at {
            Emission::Surface { p: pl, p_err, n } => {
                let to = pl - p;
                let d2 = to.length_squared();
                let wi = to / d2.sqrt();
                let le = self.area(lp.light).le(-wi);
                let cos_l = n.dot(wi).abs();
                if le.is_black() || !(cos_l > 0.0) {
                    return None;
                }
                Some(LightLi {
                    wi,
                    li: le,
                    pdf: lp.pdf * d2 / cos_l,
                    delta: false,
                    target: Some(SpawnPoint {
                        p: pl,
                        p_err,
                        ng: n,
                    }),
                })
            }
            Emission::Point { p: pl } => {
                let Light::Point(l) = &self.lights[lp.light as usize] else {
                    unreachable!("a point emission comes from a point light")
                };
                let to = pl - p;
                let d2 = to.length_squared();
                if !(d2 > 0.0) {
                    return None;
                }
                Some(LightLi {
                    wi: to / d2.sqrt(),
                    li: l.intensity / d2,
                    pdf: lp.pdf,
                    delta: true,
                    target: Some(SpawnPoint::exact(pl)),
                })
            }
            Emission::Direction { w } => {
                let (_, l) = self.environment()?;
                Some(LightLi {
                    wi: w,
                    li: l.radiance,
                    pdf: lp.pdf,
                    delta: false,
                    target: None,
                })
            }
        }
    }

    /// The first ray of a light subpath leaving the emission `lp` (direction from `u`) and
    /// its throughput beta_1 = Le |cos| / (p_0 p_dir), p_0 the density of `lp` and p_dir
    /// that of the direction (each kind's `sample_le`). `None` for a zero-density direction.
    pub fn sample_le(&self, lp: &LightPoint, u: Vec2) -> Option<(Ray, Rgb)> {
        match (&self.lights[lp.light as usize], lp.at) {
            (Light::Area(l), Emission::Surface { p, p_err, n }) => {
                l.sample_le(SpawnPoint { p, p_err, ng: n }, lp.pdf, u)
            }
            (Light::Point(l), Emission::Point { .. }) => Some(l.sample_le(lp.pdf, u)),
            (Light::Constant(l), Emission::Direction { w }) => Some(l.sample_le(w, lp.pdf, u)),
            _ => unreachable!("an emission comes from a light of its kind"),
        }
    }

    pub fn len(&self) -> usize {
        self.lights.len()
    }
    pub fn is_empty(&self) -> bool {
        self.lights.is_empty()
    }
}

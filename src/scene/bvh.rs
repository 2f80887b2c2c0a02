//! The obvhs CwBvh over all triangles, traversed with our own watertight triangle test.
//!
//! obvhs culls BVH nodes at ray parameter t < 1e-4 regardless of `ray.tmin`; the scene is
//! stored at a canonical scale (largest coordinate in [2048, 4096), see `builder.rs`) and
//! rays are given unit directions, so that threshold is ~3e-8 of the scene size: below the
//! precision of f32 positions and never visible. The triangle test is that of Woop, Benthin
//! and Wald 2013, "Watertight Ray/Triangle Intersection", with pbrt-v4's conservative bound
//! on t so that a ray spawned at a surface does not re-hit it.
//!
//! Layout for speed (measured in `benches/README.md`, "Ray queries"): the traversal tests
//! [`TriRecord`]s in BVH order, one cache line each, indexed by obvhs's primitive slot (no
//! detour through `primitive_indices`, and a leaf's triangles are adjacent in memory). A
//! record also holds what the hit needs besides the barycentrics (material, light, scene
//! index, geometric normal), so building a [`SurfaceHit`](super::SurfaceHit) reads the line
//! the test just loaded; only triangles with vertex normals or uvs read `Scene::attrs` too.
//! The test's axis permutation and shear are set up once per ray (`Sheared`); per
//! triangle, the permutation is only the choice of which record rows to load.

use super::TriangleAttr;
use crate::geometry::{Ray, gamma};
use glam::{Vec3, Vec3A, Vec3Swizzles, Vec4};
use obvhs::aabb::Aabb;
use obvhs::cwbvh::CwBvh;
use obvhs::ray::{Ray as BvhRay, RayHit};
use std::time::{Duration, Instant};

/// A closest-hit result: distance along the ray, triangle index and barycentrics.
#[derive(Clone, Copy, Debug)]
pub struct Hit {
    pub t: f32,
    /// The triangle's index in the scene (`Scene::positions`, `Scene::attrs`).
    pub tri: u32,
    /// The triangle's slot in BVH order ([`Bvh::record`]).
    pub id: u32,
    pub b: [f32; 3],
}

/// One triangle in BVH order, one 64-byte cache line. Row `k` holds coordinate `k` of the
/// three vertices in lanes 0-2, so that the test loads the rows its ray's axis permutation
/// names and works on the three vertices at once; the rows' fourth lanes hold the bits of
/// the material index, the light index and the scene index (with the `SHADED` flag), and
/// the test never reads its lane 3 (see `Sheared::o`).
#[derive(Clone, Copy, Debug)]
#[repr(C, align(64))]
pub struct TriRecord {
    rows: [Vec4; 3],
    /// Geometric normal of the front side, `((p1 - p0) x (p2 - p0)).normalize_or_zero()`
    /// computed once here, with the same operations as at a hit, so the same bits.
    pub ng: Vec3,
}

impl TriRecord {
    fn new(p: &[Vec3; 3], [material, light, tri]: [u32; 3], shaded: bool) -> Self {
        assert!(tri < SHADED, "at most 2^31 triangles");
        let tri = tri | if shaded { SHADED } else { 0 };
        let row = |k: usize, id: u32| Vec4::new(p[0][k], p[1][k], p[2][k], f32::from_bits(id));
        Self {
            rows: [row(0, material), row(1, light), row(2, tri)],
            ng: (p[1] - p[0]).cross(p[2] - p[0]).normalize_or_zero(),
        }
    }

    /// The three vertices (the same values as `Scene::positions[self.tri()]`).
    #[inline]
    pub fn positions(&self) -> [Vec3; 3] {
        let [x, y, z] = self.rows;
        [
            Vec3::new(x.x, y.x, z.x),
            Vec3::new(x.y, y.y, z.y),
            Vec3::new(x.z, y.z, z.z),
        ]
    }

    /// Index into `Scene::materials`.
    #[inline]
    pub fn material(&self) -> u32 {
        self.rows[0].w.to_bits()
    }

    /// Index into the light set, if the triangle emits (stored as `u32::MAX` when not, as
    /// in `TriangleAttr::light`).
    #[inline]
    pub fn light(&self) -> Option<u32> {
        let l = self.rows[1].w.to_bits();
        (l != u32::MAX).then_some(l)
    }

    /// The triangle's index in the scene (`Scene::positions`, `Scene::attrs`).
    #[inline]
    pub fn tri(&self) -> u32 {
        self.rows[2].w.to_bits() & !SHADED
    }

    /// Whether the triangle has vertex normals or uvs (in `Scene::attrs[self.tri()]`):
    /// triangles without read nothing beyond this record.
    #[inline]
    pub fn shaded(&self) -> bool {
        self.rows[2].w.to_bits() & SHADED != 0
    }
}

/// The flag of [`TriRecord::shaded`], in the scene index's top bit.
const SHADED: u32 = 1 << 31;

/// The axis permutation that makes z the dominant axis of `d`, as (kx, ky, kz), with kx and
/// ky swapped when d[kz] < 0 to keep the triangle's winding.
fn permutation(d: Vec3) -> [usize; 3] {
    let a = d.abs();
    let kz = if a.x > a.y {
        if a.x > a.z { 0 } else { 2 }
    } else if a.y > a.z {
        1
    } else {
        2
    };
    let mut kx = (kz + 1) % 3;
    let mut ky = (kx + 1) % 3;
    if d[kz] < 0.0 {
        std::mem::swap(&mut kx, &mut ky);
    }
    [kx, ky, kz]
}

/// Per-ray constants of the watertight test: the axis permutation `k` (which record rows
/// the test loads, see [`permutation`]), the origin's permuted coordinates and the shear
/// that maps the ray onto +z, each broadcast to the three vertex lanes.
struct Sheared {
    k: [usize; 3],
    /// Lane 3 is 1.0: lane 3 of a record row is an index's bits, often a subnormal as f32,
    /// and subtracting 1.0 makes it a normal number, so the multiplications that follow
    /// never take the slow path of subnormal operands (the lane's result is never read).
    o: [Vec3A; 3],
    s: [Vec3A; 3],
}

impl Sheared {
    fn new(ray: &Ray) -> Self {
        let (o, d) = (ray.o, ray.d);
        let k @ [kx, ky, kz] = permutation(d);
        let dz = d[kz];
        Self {
            k,
            o: [o[kx], o[ky], o[kz]].map(|c| Vec3A::from_vec4(Vec4::new(c, c, c, 1.0))),
            s: [-d[kx] / dz, -d[ky] / dz, 1.0 / dz].map(Vec3A::splat),
        }
    }

    /// Watertight ray/triangle test; returns (t, barycentrics) with 0 < t < t_max. Lane i of
    /// each vector is vertex i; every lane computes what the scalar formulation does, in the
    /// same order, so results are those of the scalar test to the bit.
    #[inline(always)]
    fn intersect(&self, r: &TriRecord, t_max: f32) -> Option<(f32, [f32; 3])> {
        let [ox, oy, oz] = self.o;
        let [sx, sy, sz] = self.s;
        let [kx, ky, kz] = self.k;
        let row = |k: usize| Vec3A::from_vec4(r.rows[k]);
        let z = row(kz) - oz;
        let x = (row(kx) - ox) + sx * z;
        let y = (row(ky) - oy) + sy * z;
        // Lane 0: b.x c.y - b.y c.x; lane 1: c.x a.y - c.y a.x; lane 2: a.x b.y - a.y b.x.
        let mut e = x.yzx() * y.zxy() - y.yzx() * x.zxy();
        if e.cmpeq(Vec3A::ZERO).any() {
            // Exactly on an edge in f32: decide in f64 so neighbours agree.
            let (x, y) = (x.as_dvec3(), y.as_dvec3());
            e = Vec3A::new(
                (x.y * y.z - y.y * x.z) as f32,
                (x.z * y.x - y.z * x.x) as f32,
                (x.x * y.y - y.x * x.y) as f32,
            );
        }
        if e.cmplt(Vec3A::ZERO).any() && e.cmpgt(Vec3A::ZERO).any() {
            return None;
        }
        let det = e.x + e.y + e.z;
        if det == 0.0 {
            return None;
        }
        let z = z * sz;
        let ez = e * z;
        let t_scaled = ez.x + ez.y + ez.z;
        if det < 0.0 && (t_scaled >= 0.0 || t_scaled < t_max * det) {
            return None;
        }
        if det > 0.0 && (t_scaled <= 0.0 || t_scaled > t_max * det) {
            return None;
        }
        let inv_det = 1.0 / det;
        let t = t_scaled * inv_det;
        // Conservative bound on the error of t (pbrt-v4 section 6.8.4).
        let max3 = |v: Vec3A| v.x.abs().max(v.y.abs()).max(v.z.abs());
        let max_zt = max3(z);
        let delta_z = gamma(3) * max_zt;
        let max_xt = max3(x);
        let max_yt = max3(y);
        let delta_x = gamma(5) * (max_xt + max_zt);
        let delta_y = gamma(5) * (max_yt + max_zt);
        let delta_e = 2.0 * (gamma(2) * max_xt * max_yt + delta_y * max_xt + delta_x * max_yt);
        let max_e = max3(e);
        let delta_t =
            3.0 * (gamma(3) * max_e * max_zt + delta_e * max_zt + delta_z * max_e) * inv_det.abs();
        if t <= delta_t {
            return None;
        }
        Some((t, [e.x * inv_det, e.y * inv_det, e.z * inv_det]))
    }
}

/// A triangle's bounding box as obvhs builds from it.
struct PaddedBox(Aabb);

impl obvhs::Boundable for PaddedBox {
    fn aabb(&self) -> Aabb {
        self.0
    }
}

/// The acceleration structure and the triangles it indexes, in its order.
pub struct Bvh {
    bvh: CwBvh,
    records: Vec<TriRecord>,
    pub build_time: Duration,
}

impl Bvh {
    /// The BVH over `positions`, with each triangle's material and light from `attrs` (the
    /// same length; at most 2^31 triangles).
    pub fn build(positions: &[[Vec3; 3]], attrs: &[TriangleAttr]) -> Self {
        assert_eq!(
            positions.len(),
            attrs.len(),
            "one attribute record per triangle"
        );
        let start = Instant::now();
        // Boxes padded by a few ulps of their coordinates: obvhs's quantised slab test is not
        // conservative to the last bit, and rays aimed exactly at a vertex or an edge (the
        // boundary of a triangle's box) could otherwise miss every triangle that shares it.
        let boxes: Vec<PaddedBox> = positions
            .iter()
            .map(|p| {
                let p = p.map(Vec3A::from);
                let lo = p[0].min(p[1]).min(p[2]);
                let hi = p[0].max(p[1]).max(p[2]);
                let pad =
                    lo.abs().max(hi.abs()) * (8.0 * f32::EPSILON) + Vec3A::splat(f32::MIN_POSITIVE);
                PaddedBox(Aabb::new(lo - pad, hi + pad))
            })
            .collect();
        let bvh = obvhs::cwbvh::builder::build_cwbvh(
            &boxes,
            obvhs::BvhBuildParams::medium_build(),
            &mut Duration::default(),
        );
        let records = bvh
            .primitive_indices
            .iter()
            .map(|&tri| {
                let (p, a) = (&positions[tri as usize], &attrs[tri as usize]);
                let shaded = a.normals.is_some() || a.uvs.is_some();
                TriRecord::new(p, [a.material, a.light, tri], shaded)
            })
            .collect();
        Self {
            bvh,
            records,
            build_time: start.elapsed(),
        }
    }

    /// The triangle in BVH slot `id` ([`Hit::id`]).
    #[inline]
    pub fn record(&self, id: u32) -> &TriRecord {
        &self.records[id as usize]
    }

    fn bvh_ray(ray: &Ray) -> BvhRay {
        // obvhs takes the octant from `d < 0` but the inverse from `signum(d)`, which
        // disagree for -0.0 and make axis-aligned rays miss; adding +0.0 turns -0.0 into +0.0.
        let d = ray.d + Vec3::ZERO;
        BvhRay::new(ray.o.into(), d.into(), 0.0, ray.t_max)
    }

    /// Closest hit along `ray` with t in (0, ray.t_max).
    pub fn intersect(&self, ray: &Ray) -> Option<Hit> {
        let sh = Sheared::new(ray);
        let mut best: Option<(f32, usize, [f32; 3])> = None;
        let mut rh = RayHit::none();
        self.bvh.ray_traverse(Self::bvh_ray(ray), &mut rh, |r, id| {
            match sh.intersect(&self.records[id], r.tmax) {
                Some((t, b)) => {
                    if best.is_none_or(|h| t < h.0) {
                        best = Some((t, id, b));
                    }
                    t
                }
                None => f32::INFINITY,
            }
        });
        best.map(|(t, id, b)| Hit {
            t,
            tri: self.records[id].tri(),
            id: id as u32,
            b,
        })
    }

    /// Closest hit by testing every triangle (in BVH order; at an exact tie the last wins):
    /// the oracle the BVH traversal is tested against.
    pub fn intersect_brute_force(&self, ray: &Ray) -> Option<Hit> {
        let sh = Sheared::new(ray);
        let mut best: Option<Hit> = None;
        for (id, r) in self.records.iter().enumerate() {
            let t_max = best.map_or(ray.t_max, |h| h.t);
            if let Some((t, b)) = sh.intersect(r, t_max) {
                let (tri, id) = (r.tri(), id as u32);
                best = Some(Hit { t, tri, id, b });
            }
        }
        best
    }

    /// True when something blocks `ray` before `ray.t_max`.
    pub fn occluded(&self, ray: &Ray) -> bool {
        let sh = Sheared::new(ray);
        !self.bvh.ray_traverse_miss(Self::bvh_ray(ray), |r, id| {
            match sh.intersect(&self.records[id], r.tmax) {
                Some((t, _)) => t,
                None => f32::INFINITY,
            }
        })
    }
}

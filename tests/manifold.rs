//! The specular manifold walk (issue 29, `src/path/manifold/`).
//!
//! - The half-vector constraint against Snell's law and the mirror law computed here,
//!   apart from it: chains traced by this file's own reflection and refraction satisfy it.
//! - Its derivative blocks A, B, C against central differences of the constraint, with a
//!   bound from the step (as `tests/differential.rs` derives it); the normal's motion from
//!   the mesh itself, not from the code's dn/ds.
//! - Walks against closed forms: a plane mirror (the image method gives the reflection
//!   point and the generalised geometric term), a glass slab of parallel faces (the ray
//!   leaves parallel to how it entered), and through a glass sphere the tangents and the
//!   generalised geometric term against finite differences of solved chains.
//! - The failure modes: a ray that misses, a surface changed (a wall in the way, an edge
//!   of the glass cube), an interaction changed (a mirror with tilted normals), total
//!   internal reflection (past the cube's back edge); a pinned end on a surface; a target
//!   at the origin.
//! - A glossy vertex's offset (`--manifold-glossy`): the derivative blocks with world
//!   reference axes, and |d omega_o / d o| against differences of the offset itself.
//! - The manifold perturbation's reversibility check, on a corrugated mirror whose caustic
//!   folds: every proposal made walks back to where it came from.

mod common;

use common::{load, scene_from_text};
use glam::{DMat2, DVec2, DVec3, Vec3};
use mlt::color::Rgb;
use mlt::geometry::Ray;
use mlt::path::manifold::{
    Chain, ChainVertex, EPSILON, Role, WalkFailure, blocks, constraint, half_vector_offset,
    solid_angle_per_offset,
};
use mlt::path::{Counters, Vertex, VertexKind};
use mlt::scene::Scene;
use rand::{RngExt, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;

/// The walks the finite differences are taken of converge this far (f32 hit points allow
/// about 1e-6 of the coordinates).
const FINE: f64 = 3e-6;

const MIRROR: &str = r#"
[camera]
eye = [0.0, 0.5, 0.0]
look_at = [1.5, 0.2, 0.0]
fov = 30
width = 32
height = 32

[materials.floor]
type = "diffuse"
reflectance = [0.5, 0.5, 0.5]

[materials.chrome]
type = "mirror"
reflectance = [0.8, 0.8, 0.8]

[materials.wall]
type = "diffuse"
reflectance = [0.5, 0.5, 0.5]

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "floor"
transform = { scale = 3.0, rotate = [1, 0, 0, -90] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "chrome"
transform = { scale = [1.0, 0.45, 1.0], rotate = [0, 1, 0, -90], translate = [1.5, 0.5, 0.0] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "wall"
transform = { scale = [0.1, 0.1, 1.0], rotate = [0, 1, 0, -90], translate = [1.499, 0.5, -0.9] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "wall"
transform = { scale = 0.1, rotate = [1, 0, 0, 90], translate = [0.0, 0.85, -0.3] }

[[light]]
type = "point"
position = [0.0, 2.5, 0.0]
intensity = [1.0, 1.0, 1.0]
"#;

const SLAB: &str = r#"
[camera]
eye = [2.5, 1.6, 0.0]
look_at = [0.0, 0.0, 0.0]
fov = 25
width = 32
height = 32

[materials.floor]
type = "diffuse"
reflectance = [0.5, 0.5, 0.5]

[materials.glass]
type = "dielectric"
ior = 1.5

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "floor"
transform = { scale = 1.5, rotate = [1, 0, 0, -90] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "glass"
transform = { scale = [0.5, 0.25, 1.0], rotate = [0, 1, 0, 90], translate = [2.2, 1.3, 0.0] }

[[shape]]
obj = "../tests/data/rectangle.obj"
material = "glass"
transform = { scale = [0.5, 0.25, 1.0], rotate = [0, 1, 0, -90], translate = [2.15, 1.3, 0.0] }

[[light]]
type = "point"
position = [0.0, 2.5, 0.0]
intensity = [1.0, 1.0, 1.0]
"#;

/// A point endpoint (no surface) at `p`.
fn point(p: DVec3) -> Vertex {
    Vertex::light_endpoint(
        VertexKind::PointLight,
        0,
        p.as_vec3(),
        Vec3::ZERO,
        Vec3::ZERO,
        Rgb::ONE,
        1.0,
    )
}

/// This file's own optics: the mirror direction and Snell's law (eta: the index the ray
/// enters over the one it leaves), for unit `d` travelling towards the surface.
fn reflect(d: DVec3, n: DVec3) -> DVec3 {
    d - n * (2.0 * d.dot(n))
}

fn snell(d: DVec3, n: DVec3, eta: f64) -> Option<DVec3> {
    let n = if d.dot(n) > 0.0 { -n } else { n };
    let cos_i = -d.dot(n);
    let sin_t2 = (1.0 - cos_i * cos_i) / (eta * eta);
    (sin_t2 < 1.0).then(|| (d / eta + n * (cos_i / eta - (1.0 - sin_t2).sqrt())).normalize())
}

/// Trace from `p0` along `d0` through specular surfaces (this file's optics, the glass's
/// index from outside 1.5) until a diffuse hit, and make the chain of it: x_0 pinned at
/// `p0`, the specular hits, the diffuse hit free. Also returns the index each hit entered.
fn traced_chain(scene: &Scene, p0: DVec3, d0: DVec3) -> Chain {
    let mut verts = vec![point(p0)];
    let mut hits = Vec::new();
    let (mut o, mut d) = (p0, d0.normalize());
    loop {
        let hit = scene
            .intersect(&Ray::new(o.as_vec3(), d.as_vec3()))
            .unwrap_or_else(|| {
                panic!(
                    "the chain hits something from {o:?} along {d:?} after {} hits",
                    hits.len()
                )
            });
        let m = scene.material(&hit);
        let bsdf = m.bsdf(hit.uv, &scene.textures);
        let n = scene.differential(hit.tri, hit.p).unwrap().n;
        let p = hit.p.as_dvec3();
        match bsdf {
            mlt::bsdf::Bsdf::Conductor { .. } => d = reflect(d, n),
            mlt::bsdf::Bsdf::Dielectric { eta } => {
                let entering = d.dot(hit.ng.as_dvec3()) < 0.0;
                let ratio = if entering {
                    eta as f64
                } else {
                    1.0 / eta as f64
                };
                d = snell(d, n, ratio).expect("no total internal reflection on the way");
            }
            _ => {
                verts.push(Vertex::surface(scene, &hit, Rgb::ONE, 1.0));
                break;
            }
        }
        hits.push(hit);
        o = p + d * 1e-4 * p.abs().max_element().max(1.0);
        assert!(hits.len() < 8);
    }
    let mut chain = Chain::default();
    let end = verts.last().unwrap().p.as_dvec3();
    let first = hits.first().map(|h| h.p.as_dvec3()).unwrap_or(end);
    chain
        .v
        .push(ChainVertex::endpoint(&verts[0], Role::Pinned, first - p0));
    let mut pts = vec![p0];
    pts.extend(hits.iter().map(|h| h.p.as_dvec3()));
    pts.push(end);
    for (i, h) in hits.iter().enumerate() {
        let v = ChainVertex::specular(scene, h.tri, h.p, h.p_err, pts[i], pts[i + 2])
            .expect("a specular vertex");
        chain.v.push(v);
    }
    let last = pts[pts.len() - 2];
    chain.v.push(ChainVertex::endpoint(
        verts.last().unwrap(),
        Role::Free,
        end - last,
    ));
    chain
}

fn residual(chain: &Chain) -> f64 {
    (1..chain.v.len() - 1)
        .map(|i| constraint(chain.v[i - 1].p, &chain.v[i], chain.v[i + 1].p).length())
        .fold(0.0, f64::max)
}

/// Chains traced by this file's own optics satisfy the constraints (to the f32 rays'
/// precision): the half-vector form is Snell's and the mirror's law.
#[test]
fn traced_chains_satisfy_the_constraints() {
    let mirror = scene_from_text("manifold-mirror.toml", MIRROR);
    let s = mirror.scale as f64;
    let c = traced_chain(
        &mirror,
        DVec3::new(0.0, 0.8, 0.2) * s,
        DVec3::new(1.5, -0.3, -0.1),
    );
    assert_eq!(c.v.len(), 3);
    assert_eq!(c.v[1].role, Role::Reflect);
    assert!(residual(&c) < 1e-5, "{}", residual(&c));
    let slab = scene_from_text("manifold-slab.toml", SLAB);
    let s = slab.scale as f64;
    let c = traced_chain(
        &slab,
        DVec3::new(3.0, 2.6, 0.05) * s,
        DVec3::new(-0.8, -1.3, -0.05),
    );
    assert_eq!(c.v.len(), 4);
    assert!(matches!(c.v[1].role, Role::Refract { .. }));
    assert!(residual(&c) < 1e-5, "{}", residual(&c));
    let sphere = load("caustic.toml");
    let c = sphere_chain(&sphere);
    assert_eq!(c.v.len(), 4, "in and out of the ball");
    assert!(residual(&c) < 1e-4, "{}", residual(&c));
    // A wrong law is far from zero: the mirror's law at a refraction.
    let mut wrong = c.clone();
    wrong.v[1].role = Role::Reflect;
    assert!(residual(&wrong) > 1e-2);
}

fn sphere_chain(scene: &Scene) -> Chain {
    let s = scene.scale as f64;
    let p0 = DVec3::new(0.17, 1.2, 0.14) * s;
    traced_chain(scene, p0, DVec3::new(0.1, 0.3, 0.1) * s - p0)
}

/// Central difference of `f` in `h`, and the bound of its error against a true
/// derivative (truncation estimated from the step 2h, roundoff of values of size `scale`).
fn central(f: &dyn Fn(f64) -> DVec2, h: f64, scale: f64) -> (DVec2, f64) {
    let d = |h: f64| (f(h) - f(-h)) / (2.0 * h);
    let (d1, d2) = (d(h), d(2.0 * h));
    (
        d1,
        2.0 * (d2 - d1).length() / 3.0 + 64.0 * f64::EPSILON * scale / h + 1e-12,
    )
}

/// A point uniform in the cube [-1, 1]^3.
fn in_cube(rng: &mut Xoshiro256PlusPlus) -> DVec3 {
    DVec3::new(
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
        rng.random_range(-1.0..1.0),
    )
}

/// The barycentric motion of triangle `tri` that moves its point by `w` (least squares).
fn uv_of(scene: &Scene, tri: u32, p: DVec3) -> DVec2 {
    let [p0, p1, p2] = scene.positions[tri as usize].map(|p| p.as_dvec3());
    let (e1, e2, r) = (p1 - p0, p2 - p0, p - p0);
    let (g11, g12, g22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
    let det = g11 * g22 - g12 * g12;
    let (r1, r2) = (r.dot(e1), r.dot(e2));
    DVec2::new(g22 * r1 - g12 * r2, g11 * r2 - g12 * r1) / det
}

/// A, B, C against central differences of c_i at random configurations around the caustic
/// scene's glass sphere, reflecting and refracting: the middle vertex's normal moves as the
/// mesh's interpolated normal does (`Scene::differential_at`).
#[test]
fn constraint_derivatives_match_finite_differences() {
    let scene = load("caustic.toml");
    let s = scene.scale as f64;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(7);
    let glass: Vec<u32> = (0..scene.attrs.len() as u32)
        .filter(|&t| scene.attrs[t as usize].normals.is_some())
        .collect();
    let mut unit = || in_cube(&mut rng);
    let mut checked = [0; 3];
    let mut glossy = 0;
    for k in 0..300 {
        let tri = glass[(k * 7919) % glass.len()];
        let d = scene.differential_at(tri, DVec2::new(0.3, 0.3)).unwrap();
        // Reflections in front (k even), refractions arriving from the front (k = 1 mod 4)
        // and from behind (k = 3 mod 4), which weighs w_o by 1 / eta.
        let (before, after) = match k % 4 {
            1 => (1.0, -1.0),
            3 => (-1.0, 1.0),
            _ => (1.0, 1.0),
        };
        let prev_p = d.p + (d.n * before + unit() * 0.5).normalize() * 0.5 * s;
        let next_p = d.p + (d.n * after + unit() * 0.5).normalize() * 0.4 * s;
        let (pn, nn) = (unit().normalize(), unit().normalize());
        let prev = ChainVertex::endpoint(
            &Vertex::camera(prev_p.as_vec3(), pn.as_vec3()),
            Role::Pinned,
            d.p - prev_p,
        );
        let next = ChainVertex::endpoint(
            &Vertex::camera(next_p.as_vec3(), nn.as_vec3()),
            Role::Free,
            next_p - d.p,
        );
        let Some(mut v) =
            ChainVertex::specular(&scene, tri, d.p.as_vec3(), Vec3::ZERO, prev.p, next.p)
        else {
            continue;
        };
        let tan = d.tangent().unwrap();
        (v.p, v.n, v.s, v.t, v.dnds, v.dndt) = (d.p, d.n, tan.s, tan.t, tan.dnds, tan.dndt);
        (v.rs, v.rt) = (tan.s, tan.t);
        // Every third vertex as a glossy one: its offset kept on world reference axes, and
        // its half vector turned to the normal's side (a sign the derivative must follow).
        if k % 3 == 2 {
            v.keep_offset(prev.p, next.p);
            glossy += 1;
        }
        checked[match v.role {
            Role::Refract { .. } if (prev.p - v.p).dot(v.ng) < 0.0 => 2,
            Role::Refract { .. } => 1,
            _ => 0,
        }] += 1;
        let (a, b, c) = blocks(&prev, &v, &next);
        let h = 1e-5 * s;
        for (j, dir) in [(0, 0usize), (1, 1)] {
            let along = |x: &ChainVertex| if dir == 0 { x.s } else { x.t };
            let fa = |e: f64| constraint(prev.p + along(&prev) * e, &v, next.p);
            let fc = |e: f64| constraint(prev.p, &v, next.p + along(&next) * e);
            let fb = |e: f64| {
                let mut w = v;
                w.p = v.p + along(&v) * e;
                w.n = scene
                    .differential_at(tri, uv_of(&scene, tri, w.p))
                    .unwrap()
                    .n;
                constraint(prev.p, &w, next.p)
            };
            for (name, m, f) in [
                ("A", a, &fa as &dyn Fn(f64) -> DVec2),
                ("B", b, &fb),
                ("C", c, &fc),
            ] {
                let (fd, bound) = central(f, h, 1.0);
                let col = m.col(j);
                let err = (col - fd).length();
                assert!(
                    err <= bound,
                    "{name} column {j} at tri {tri} ({:?}): {col:?} against {fd:?} (error {err:.3e}, bound {bound:.3e})",
                    v.role
                );
            }
        }
    }
    assert!(
        checked[0] > 50 && checked[1] > 50 && glossy > 50,
        "reflections and refractions: {checked:?}, glossy {glossy}"
    );
}

/// |d omega_o / d o| of a glossy vertex (`solid_angle_per_offset`, a closed form) against
/// the inverse of the offset's own Jacobian by central differences: o as a function of the
/// outgoing direction, moved on the sphere about w_o, the incoming direction fixed. On the
/// glossy scene's curved rough conductors and its rough dielectric, reflecting and
/// refracting from both sides, with world reference axes (`reference_axes`). And
/// `ChainVertex::bend` (the eye side's retrace) turns either direction of the pair into the
/// other at the kept offset. (Break: the refraction's eta taken for w_o's side fails.)
#[test]
fn offset_jacobian_matches_finite_differences() {
    let scene = load("glossy.toml");
    let s = scene.scale as f64;
    let mut rng = Xoshiro256PlusPlus::seed_from_u64(11);
    let rough: Vec<u32> = (0..scene.attrs.len() as u32)
        .filter(|&t| {
            let a = &scene.attrs[t as usize];
            let b = scene.materials[a.material as usize].bsdf(glam::Vec2::ZERO, &scene.textures);
            a.normals.is_some() && !b.is_delta() && !matches!(b, mlt::bsdf::Bsdf::Diffuse { .. })
        })
        .collect();
    let mut unit = || in_cube(&mut rng);
    let (mut checked, mut bent) = ([0; 2], [0; 2]);
    for k in 0..400 {
        let tri = rough[(k * 7919) % rough.len()];
        let d = scene.differential_at(tri, DVec2::new(0.25, 0.35)).unwrap();
        let side = if k % 4 == 3 { -1.0 } else { 1.0 };
        let after = if k % 2 == 1 { -side } else { side };
        let prev_p = d.p + (d.n * side + unit() * 0.5).normalize() * 0.5 * s;
        let wo0 = (d.n * after + unit() * 0.5).normalize();
        let Some(mut v) = ChainVertex::specular(
            &scene,
            tri,
            d.p.as_vec3(),
            Vec3::ZERO,
            prev_p,
            d.p + wo0 * s,
        ) else {
            continue;
        };
        v.p = d.p;
        v.keep_offset(prev_p, d.p + wo0 * s);
        // The bend that keeps the offset gives each direction back from the other (the
        // light side's retrace from w_i, the eye side's from w_o).
        // (A random pair across a dielectric is a refraction only where w_i and w_o lie on
        // opposite sides of their half vector; elsewhere the BSDF is zero and the bend
        // gives the physical direction.)
        let wi = (prev_p - d.p).normalize();
        let physical = match v.role {
            Role::Refract { eta } => {
                let eta = if wi.dot(v.ng) > 0.0 { eta } else { 1.0 / eta };
                let h = wi + wo0 * eta;
                wi.dot(h) * wo0.dot(h) < 0.0
            }
            _ => true,
        };
        for (from, to) in [(wi, wo0), (wo0, wi)] {
            let back = v.bend(from).filter(|_| physical).unwrap_or(to);
            assert!(
                (back - to).length() < 1e-9,
                "bend {back} against {to} ({:?})",
                v.role
            );
        }
        bent[usize::from(matches!(v.role, Role::Refract { .. }))] += usize::from(physical);
        let (e1, e2) = wo0.any_orthonormal_pair();
        // At the centre, (a, b) -> normalize(w_o + a e1 + b e2) has d omega = da db.
        let o = |a: f64, b: f64| {
            let w = (wo0 + e1 * a + e2 * b).normalize();
            half_vector_offset(prev_p, &v, d.p + w * s)
        };
        let h = 1e-4;
        let (ca, ba) = central(&|t| o(t, 0.0), h, 1.0);
        let (cb, bb) = central(&|t| o(0.0, t), h, 1.0);
        let det = DMat2::from_cols(ca, cb).determinant().abs();
        let fd = 1.0 / det;
        let closed = solid_angle_per_offset(prev_p, &v, d.p + wo0 * s);
        // The determinant's relative error from its columns' (|d det| <= |d a| |b| + |a| |d b|),
        // and the inverse's with it.
        let rel = (ba * cb.length() + ca.length() * bb) / det;
        let err = (closed / fd - 1.0).abs();
        assert!(
            err <= 2.0 * rel + 1e-9,
            "tri {tri} ({:?}): closed {closed:.6e} against {fd:.6e} (error {err:.2e}, bound {:.2e})",
            v.role,
            2.0 * rel
        );
        checked[usize::from(matches!(v.role, Role::Refract { .. }))] += 1;
    }
    assert!(
        checked[0] > 100 && checked[1] > 20 && bent[0] > 100 && bent[1] > 20,
        "reflections and refractions: {checked:?}, bent both ways: {bent:?}"
    );
}

/// A plane mirror: the walk moves the free end on the floor to a target, and the
/// reflection point is where the image method puts it; the generalised geometric term is
/// cos / L^2 with L the unfolded length; x_1's motion per unit motion of the end matches
/// walks to nearby targets.
#[test]
fn mirror_walk_matches_the_image_method() {
    let scene = scene_from_text("manifold-mirror.toml", MIRROR);
    let s = scene.scale as f64;
    let p0 = DVec3::new(0.0, 0.8, 0.2) * s;
    let start = traced_chain(&scene, p0, DVec3::new(1.5, -0.3, -0.1));
    let mut c = Counters::default();
    let image = DVec3::new(2.0 * 1.5 * s - p0.x, p0.y, p0.z);
    for (k, off) in [(0.05, -0.07), (-0.2, 0.1), (0.3, 0.25)].iter().enumerate() {
        let mut chain = start.clone();
        let end = chain.v[2].p;
        let target = end + DVec3::new(off.0, 0.0, off.1) * s;
        chain
            .walk(&scene, target, EPSILON, &mut c)
            .unwrap_or_else(|e| panic!("walk {k}: {e:?}"));
        assert!(
            (chain.v[2].p - target).length() < 1e-5 * s,
            "walk {k} reaches its target"
        );
        let u = (1.5 * s - image.x) / (target.x - image.x);
        let m = image + (target - image) * u;
        assert!(
            (chain.v[1].p - m).length() < 1e-5 * s,
            "walk {k}: {:?} against {m:?}",
            chain.v[1].p
        );
        let l = (target - image).length();
        let g = ((target - image).y.abs() / l) / (l * l);
        let gg = chain.generalized_g().unwrap();
        assert!(
            (gg / g - 1.0).abs() < 1e-5,
            "walk {k}: G {gg:e} against {g:e}"
        );
        assert!(chain.iterations <= 6, "{} iterations", chain.iterations);
    }
    check_tangents(&scene, &start);
}

/// X_1 (x_1's motion per unit motion of the free end) against walks to targets moved by
/// +-h and +-2h along the end's frame. The bound: the central difference's truncation
/// (estimated from the two steps, as in `central`) plus the walks' own convergence, FINE
/// of the coordinates at each end, over the step.
fn check_tangents(scene: &Scene, start: &Chain) {
    let mut chain = start.clone();
    assert!(chain.tangents());
    let n = chain.v.len();
    let end = chain.v[n - 1];
    let h = 1e-2 * (end.p - chain.v[n - 2].p).length();
    let scale = end.p.abs().max_element();
    let mut c = Counters::default();
    for (j, dir) in [(0, end.s), (1, end.t)] {
        let mut at = |e: f64| {
            let mut w = start.clone();
            w.walk(scene, end.p + dir * e, FINE, &mut c)
                .expect("a nearby target");
            w.v[1].p
        };
        let (d1, d2) = (
            (at(h) - at(-h)) / (2.0 * h),
            (at(2.0 * h) - at(-2.0 * h)) / (4.0 * h),
        );
        let x1 = &chain.v[1];
        let col: DMat2 = x1.x;
        let analytic = x1.s * col.col(j).x + x1.t * col.col(j).y;
        let err = (analytic - d1).length();
        let bound = 2.0 * (d2 - d1).length() / 3.0 + 4.0 * FINE * scale * analytic.length() / h;
        assert!(
            err <= bound,
            "dx_1/d{j}: {analytic:?} against {d1:?} (error {err:.2e}, bound {bound:.2e})"
        );
    }
}

/// A slab of parallel faces: the walked chain leaves parallel to how it entered, obeys
/// Snell's law at the first face (this file's, by sines), and reaches its target.
#[test]
fn slab_walk_leaves_parallel() {
    let scene = scene_from_text("manifold-slab.toml", SLAB);
    let s = scene.scale as f64;
    let p0 = DVec3::new(3.0, 2.6, 0.05) * s;
    let start = traced_chain(&scene, p0, DVec3::new(-0.8, -1.3, -0.05));
    let mut c = Counters::default();
    for off in [(0.04, 0.03), (-0.1, -0.08)] {
        let mut chain = start.clone();
        let target = chain.v[3].p + DVec3::new(off.0, 0.0, off.1) * s;
        chain
            .walk(&scene, target, EPSILON, &mut c)
            .expect("the walk converges");
        let v = &chain.v;
        let (w_in, w_mid, w_out) = (
            (v[1].p - v[0].p).normalize(),
            (v[2].p - v[1].p).normalize(),
            (v[3].p - v[2].p).normalize(),
        );
        let n = DVec3::X;
        let (sin_i, sin_t) = (w_in.cross(n).length(), w_mid.cross(n).length());
        // f32 hit points, each good to a few ulps of the coordinates, across the thin slab.
        let tol =
            8.0 * f32::EPSILON as f64 * v[1].p.abs().max_element() / (v[2].p - v[1].p).length();
        assert!(
            (sin_i - 1.5 * sin_t).abs() < tol,
            "{sin_i} {sin_t} (tolerance {tol:.1e})"
        );
        assert!((w_in - w_out).length() < tol, "{w_in:?} {w_out:?}");
        assert!((v[3].p - target).length() < 1e-5 * s);
    }
    check_tangents(&scene, &start);
}

/// Through the glass ball (curved, interpolated normals): walks converge, the tangents
/// match nearby walks, and the generalised geometric term matches the solid angle at x_0
/// per unit area at the end, by central differences of solved chains.
#[test]
fn sphere_walk_tangents_and_generalized_g() {
    let scene = load("caustic.toml");
    let start = sphere_chain(&scene);
    check_tangents(&scene, &start);
    let mut chain = start.clone();
    let g = chain.generalized_g().unwrap();
    let n = chain.v.len();
    let end = chain.v[n - 1];
    let h = 1e-2 * (end.p - chain.v[n - 2].p).length();
    let mut c = Counters::default();
    let mut dir_at = |e: DVec3| {
        let mut w = start.clone();
        w.walk(&scene, end.p + e, FINE, &mut c)
            .expect("a nearby target");
        (w.v[1].p - w.v[0].p).normalize()
    };
    let dws = (dir_at(end.s * h) - dir_at(-end.s * h)) / (2.0 * h);
    let dwt = (dir_at(end.t * h) - dir_at(-end.t * h)) / (2.0 * h);
    let w0 = (chain.v[1].p - chain.v[0].p).normalize();
    let fd = chain.v[0].ng.dot(w0).abs() * dws.cross(dwt).length();
    // Each direction's derivative carries the walks' convergence (FINE of the coordinates)
    // over the step, and a truncation of (h / L)^2.
    let tol = 8.0 * FINE * end.p.abs().max_element() / h + 1e-4;
    assert!(
        (g / fd - 1.0).abs() < tol,
        "G {g:e} against {fd:e} (tolerance {tol:.1e})"
    );
}

/// Failures, counted: a target whose reflection point lies behind the small wall in front
/// of the mirror (the rays hit the wall: the chain would change its surface) and one past
/// the mirror's edge (they miss it) are not reached.
#[test]
fn walks_fail_where_the_chain_cannot_follow() {
    let scene = scene_from_text("manifold-mirror.toml", MIRROR);
    let s = scene.scale as f64;
    let p0 = DVec3::new(0.0, 0.8, 0.2) * s;
    let start = traced_chain(&scene, p0, DVec3::new(1.5, -0.3, -0.1));
    let mut c = Counters::default();
    // The image method: the floor point whose reflection point is (1.5, 0.5, -0.9), behind
    // the wall, and one whose is (1.5, 0.5, -1.3), past the mirror's edge z = -1.
    let image = DVec3::new(3.0, 0.8, 0.2);
    for (m, failure) in [
        (DVec3::new(1.5, 0.5, -0.9), WalkFailure::ChangedSurface),
        (DVec3::new(1.5, 0.5, -1.3), WalkFailure::Missed),
    ] {
        let target = (image + (m - image) * (0.8 / 0.3)) * s;
        assert!(target.y.abs() < 1e-9 * s);
        let mut chain = start.clone();
        let e = chain.walk(&scene, target, EPSILON, &mut c).unwrap_err();
        assert_eq!(e, WalkFailure::NoConvergence);
        let t = chain.tally;
        assert_eq!((t.walks, t.converged), (1, 0));
        assert!(t.failures[failure as usize] > 0, "{failure:?} steps: {t:?}");
    }
}

/// A chain whose pinned end is on a surface (the underside of a small shelf, seen in the
/// mirror from the floor): G takes that end's cosine, and the image method gives
/// cos_0 cos_1 / L^2; a target at the origin (where a tolerance relative to the target's
/// own coordinates would be unreachable) converges.
#[test]
fn mirror_walk_from_a_surface_and_to_the_origin() {
    let scene = scene_from_text("manifold-mirror.toml", MIRROR);
    let s = scene.scale as f64;
    let below = DVec3::new(0.0, 0.5, -0.3) * s;
    let hit = scene
        .intersect(&Ray::new(below.as_vec3(), Vec3::Y))
        .expect("the shelf");
    let shelf = Vertex::surface(&scene, &hit, Rgb::ONE, 1.0);
    let from = hit.p.as_dvec3();
    let m0 = DVec3::new(1.5, 0.5, -0.2) * s;
    let mut chain = traced_chain(&scene, from - DVec3::Y * 1e-4 * s, m0 - from);
    chain.v[0] = ChainVertex::endpoint(&shelf, Role::Pinned, m0 - from);
    let mut c = Counters::default();
    let image = DVec3::new(3.0 * s - from.x, from.y, from.z);
    for target in [chain.v[2].p + DVec3::new(0.1, 0.0, -0.2) * s, DVec3::ZERO] {
        let mut w = chain.clone();
        w.walk(&scene, target, EPSILON, &mut c)
            .expect("the walk converges");
        assert!((w.v[2].p - target).length() < 1e-4 * s);
        let d = target - image;
        let l = d.length();
        let g = (d.y.abs() / l) * (d.y.abs() / l) / (l * l);
        let gg = w.generalized_g().unwrap();
        assert!((gg / g - 1.0).abs() < 1e-4, "G {gg:e} against {g:e}");
        assert!(w.residual() < 1e-4);
    }
}

/// At an edge of the torus-cube's glass cube: walks that keep the entry point on the top
/// face converge in a few iterations with their interactions and constraints; walks whose
/// entry point would have to cross onto the front face (another branch of the manifold:
/// the faceted cube's normal jumps there) fail, counted, and never return a chain with its
/// roles changed or its constraints broken.
#[test]
fn walks_at_a_cube_edge_stay_on_their_face() {
    let scene = load("torus-cube.toml");
    let s = scene.scale as f64;
    let p0 = DVec3::new(0.0, 1.2, 1.4) * s;
    // Down through the top face 3 cm from its front edge (z = 0.4), out through the bottom.
    let start = traced_chain(&scene, p0, DVec3::new(0.0, 0.8, 0.37) * s - p0);
    assert_eq!(
        start.v.len(),
        4,
        "in through the top, out through the bottom"
    );
    let roles: Vec<Role> = start.v.iter().map(|v| v.role).collect();
    let mut c = Counters::default();
    // The faces are parallel, so the entry point moves with the end: dz past 0.03 crosses.
    for (dz, reachable) in [
        (-0.1, true),
        (-0.03, true),
        (0.02, true),
        (0.05, false),
        (0.2, false),
    ] {
        let mut w = start.clone();
        let target = w.v[3].p + DVec3::new(0.0, 0.0, dz) * s;
        let r = w.walk(&scene, target, EPSILON, &mut c);
        assert_eq!(r.is_ok(), reachable, "dz {dz}: {r:?}");
        if r.is_ok() {
            assert!(w.residual() < 1e-5, "dz {dz}: residual {}", w.residual());
            assert_eq!(w.v.iter().map(|v| v.role).collect::<Vec<_>>(), roles);
            assert!(w.v[1].ng.y > 0.99, "dz {dz}: still on the top face");
            assert!(w.iterations <= 4, "dz {dz}: {} iterations", w.iterations);
        } else {
            assert_eq!(w.tally.failures[WalkFailure::NoConvergence as usize], 1);
        }
    }
}

/// Total internal reflection, counted: a chain in through the top face of the glass cube
/// and out through the bottom near its back edge; walking the end further back would need
/// the inner ray to leave through the back face, where it meets the glass at 51 degrees,
/// past the critical angle (42 degrees).
#[test]
fn walks_count_total_internal_reflection() {
    let scene = load("torus-cube.toml");
    let s = scene.scale as f64;
    let p0 = DVec3::new(0.0, 1.2, 1.4) * s;
    let start = traced_chain(&scene, p0, DVec3::new(0.0, 0.801, 0.3) * s - p0);
    assert_eq!(start.v.len(), 4);
    assert!(
        start.v[2].p.z < -0.3 * s && start.v[2].ng.y < -0.99,
        "out near the back edge"
    );
    let mut w = start.clone();
    let target = w.v[3].p + DVec3::new(0.0, 0.0, -0.15) * s;
    let mut c = Counters::default();
    assert_eq!(
        w.walk(&scene, target, EPSILON, &mut c),
        Err(WalkFailure::NoConvergence)
    );
    let tir = w.tally.failures[WalkFailure::TotalInternalReflection as usize];
    assert!(tir > 0, "{:?}", w.tally);
}

/// A mirror whose vertex normals lean 50 degrees off its plane: reflected about them, rays
/// that arrive from one side leave through the mirror. The walk refuses such steps
/// (counted as a changed interaction) and every chain it returns reflects on the side it
/// arrived from.
#[test]
fn walks_refuse_a_reflection_through_the_surface() {
    let dir = common::temp_dir("manifold-tilted-mirror");
    let obj = dir.join("tilted.obj");
    let (c, s50) = (50f64.to_radians().cos(), 50f64.to_radians().sin());
    let mut text = String::new();
    for (y, z) in [(0.05, -1.0), (0.95, -1.0), (0.95, 1.0), (0.05, 1.0)] {
        text += &format!("v 1.5 {y} {z}\n");
    }
    text += &format!("vn {} 0 {}\n", -c, s50);
    // Counter-clockwise seen from -x: the front faces the camera side.
    text += "f 1//1 4//1 3//1 2//1\n";
    std::fs::write(&obj, text).unwrap();
    let scene_text = MIRROR
        .replace(
            "obj = \"../tests/data/rectangle.obj\"\nmaterial = \"chrome\"\ntransform = { scale = [1.0, 0.45, 1.0], rotate = [0, 1, 0, -90], translate = [1.5, 0.5, 0.0] }",
            &format!("obj = {:?}\nmaterial = \"chrome\"", obj.to_str().unwrap()),
        );
    assert!(scene_text.contains("tilted.obj"));
    let scene = scene_from_text("manifold-tilted.toml", &scene_text);
    let s = scene.scale as f64;
    let p0 = DVec3::new(0.0, 0.8, 0.2) * s;
    let start = traced_chain(&scene, p0, DVec3::new(1.5, -0.3, -0.6));
    assert_eq!(start.v.len(), 3);
    let mut c = Counters::default();
    let mut refused = 0;
    let mut reached = 0;
    for k in 0..24 {
        let a = k as f64 / 24.0 * std::f64::consts::TAU;
        let mut w = start.clone();
        let target = w.v[2].p + DVec3::new(a.cos(), 0.0, a.sin()) * 0.6 * s;
        if w.walk(&scene, target, EPSILON, &mut c).is_ok() {
            reached += 1;
            let v = &w.v;
            let side = |p: DVec3| (p - v[1].p).dot(v[1].ng);
            assert!(
                side(v[0].p) * side(v[2].p) > 0.0,
                "walk {k} reflects through the mirror"
            );
        }
        refused += w.tally.failures[WalkFailure::ChangedInteraction as usize];
    }
    assert!(
        reached > 0 && refused > 0,
        "{reached} walks reached, {refused} steps refused"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A mirror corrugated along its height (x = 1.5 + a sin(2 pi y / period), 144 strips with
/// the surface's own normals at their edges) facing a point light and a floor: the light it
/// reflects onto the floor folds over itself, so a floor point is reached by several
/// reflection points and a walk that crosses a fold lands on another branch.
fn corrugated_mirror(dir: &std::path::Path) -> Scene {
    let (a, period, strips) = (0.04f64, 0.1f64, 144);
    let k = std::f64::consts::TAU / period;
    let mut obj = String::new();
    for i in 0..=strips {
        let y = 0.05 + 0.9 * i as f64 / strips as f64;
        let (x, slope) = (1.5 + a * (k * y).sin(), a * k * (k * y).cos());
        let l = (1.0 + slope * slope).sqrt();
        obj += &format!(
            "v {x} {y} -1\nv {x} {y} 1\nvn {} {} 0\n",
            -1.0 / l,
            slope / l
        );
    }
    for i in 0..strips {
        let (v, n) = (2 * i + 1, i + 1);
        obj += &format!("f {v}//{n} {}//{} {}//{}\n", v + 2, n + 1, v + 3, n + 1);
        obj += &format!("f {v}//{n} {}//{} {}//{n}\n", v + 3, n + 1, v + 1);
    }
    let path = dir.join("corrugated.obj");
    std::fs::write(&path, obj).unwrap();
    let text = MIRROR
        .replace(
            "obj = \"../tests/data/rectangle.obj\"\nmaterial = \"chrome\"\ntransform = { scale = [1.0, 0.45, 1.0], rotate = [0, 1, 0, -90], translate = [1.5, 0.5, 0.0] }",
            &format!("obj = {:?}\nmaterial = \"chrome\"", path.to_str().unwrap()),
        )
        .replace("fov = 30\n", "")
        .replace(
            "eye = [0.0, 0.5, 0.0]\nlook_at = [1.5, 0.2, 0.0]",
            "eye = [0.0, 1.6, 0.0]\nlook_at = [1.0, 0.0, 0.0]\nfov = 40",
        );
    assert!(text.contains("corrugated.obj") && text.contains("eye = [0.0, 1.6"));
    scene_from_text("manifold-corrugated.toml", &text)
}

/// y's chain from `pinned` to `free` (the eye start's light chain x_e .. x_d, the light
/// start's eye chain x_k .. x_d; the free end in the plane of the proposal's walk: normal
/// the mean of x_d's and y_d's geometric normals, made orthogonal to y_d - x_d) walked back
/// to x_d by this test: the specular points it ends at in chain order, or `None` where it
/// does not converge.
fn walked_back(
    scene: &Scene,
    x: &[Vertex],
    y: &[Vertex],
    (pinned, free): (usize, usize),
) -> Option<Vec<DVec3>> {
    let at = |i: usize| y[i].p.as_dvec3();
    let step = |i: usize, j: usize| if pinned < free { i + j } else { i - j };
    let back = |i: usize| if pinned < free { i - 1 } else { i + 1 };
    let mut chain = Chain::default();
    chain.v.push(ChainVertex::endpoint(
        &y[pinned],
        Role::Pinned,
        at(step(pinned, 1)) - at(pinned),
    ));
    for j in 1..pinned.abs_diff(free) {
        let i = step(pinned, j);
        let v = &y[i];
        let c = ChainVertex::specular(scene, v.tri, v.p, v.p_err, at(back(i)), at(step(i, 1)))?;
        chain.v.push(c);
    }
    chain.v.push(ChainVertex::endpoint(
        &y[free],
        Role::Free,
        at(free) - at(back(free)),
    ));
    let (mut n1, n2) = (x[free].ng.as_dvec3(), y[free].ng.as_dvec3());
    if n1.dot(n2) < 0.0 {
        n1 = -n1;
    }
    let rel = (at(free) - x[free].p.as_dvec3()).try_normalize()?;
    let plane = ((n1 + n2) - rel * rel.dot(n1 + n2)).try_normalize()?;
    let end = chain.v.len() - 1;
    let v = &mut chain.v[end];
    (v.ng, v.n) = (plane, plane);
    (v.s, v.t) = plane.any_orthonormal_pair();
    let mut c = Counters::default();
    chain
        .walk(scene, x[free].p.as_dvec3(), EPSILON, &mut c)
        .ok()?;
    Some(chain.v[1..chain.v.len() - 1].iter().map(|v| v.p).collect())
}

/// The manifold perturbation's reversibility check (issue 29): on the corrugated mirror,
/// proposals whose walk back from y would not return x are rejected and counted (from the
/// eye a tenth of them at least, from the light a twenty-fifth), and every proposal the mutation does make walks back to x's reflection
/// points by this test's own walk. From the eye (E D S L: the light chain walked to the
/// floor point the raster offset found) and from the light (L D S E: the eye chain walked
/// from the lens to the floor point the turned lamp direction found). (Break: the check
/// removed, the proposals it rejects are made and fail the walk back here.)
#[test]
fn manifold_proposals_walk_back_to_where_they_came_from() {
    use mlt::veach::params::ManifoldStart;
    // Measured: from the eye 908 proposed and 347 irreversible (with the check removed,
    // 1,255 proposed and 908 walked back); from the light 1,448 and 81 (with the check
    // removed, 1,526 and 1,448): the share of irreversible ones each must reach.
    for (start, share) in [(ManifoldStart::Eye, 10), (ManifoldStart::Light, 25)] {
        let (starts, proposed, returned, irreversible) = walk_back_figures(start);
        let figures = format!(
            "{start:?}: {starts} starts, {proposed} proposed, {returned} walked back, {irreversible} irreversible"
        );
        eprintln!("{figures}");
        assert_eq!(starts, 250, "{figures}");
        assert!(
            irreversible * share >= proposed as u64 && proposed >= 500,
            "the folds are crossed: {figures}"
        );
        assert_eq!(
            returned, proposed,
            "every proposal is reversible: {figures}"
        );
    }
}

/// 8 manifold proposals from `start` from each of 250 start paths of the corrugated mirror
/// that allow it: (starts, proposals, proposals this test walks back to x, irreversible).
fn walk_back_figures(start: mlt::veach::params::ManifoldStart) -> (u32, u32, u32, u64) {
    use common::veach_chain;
    use mlt::veach::manifold::{light_form, manifold_form, propose};
    use mlt::veach::params::{ManifoldStart, MutatorOptions};
    use mlt::veach::seed::{BootstrapSpec, PathBootstrap};
    use mlt::veach::{Outcome, state::VeachPath};
    let dir = common::temp_dir(&format!("manifold-corrugated-{start:?}"));
    let mut ch = veach_chain::Chain::new(corrugated_mirror(&dir), 3);
    ch.manifold.opts.manifold_start = start;
    let spec = BootstrapSpec {
        seed: 3,
        window: ch.window,
        min_depth: 2,
        max_depth: 3,
    };
    let seeds = PathBootstrap::run(&ch.scene, spec, 20_000, false, &mut ch.counters);
    let mut scratch = mlt::bdpt::BdptScratch::new(3);
    let (mut x, mut y) = (VeachPath::default(), VeachPath::default());
    let scale = ch.scene.scale as f64;
    let (mut starts, mut proposed, mut returned) = (0, 0, 0);
    for i in 0..4000u32 {
        let u = [
            (i as f32 + 0.5) / 4000.0,
            ((i * 7919) % 4000) as f32 / 4000.0,
        ];
        let found = seeds.start_state(
            &ch.scene,
            u,
            0.5,
            &mut scratch,
            &mut ch.counters,
            &mut ch.pdfs,
            &mut x,
        );
        // (pinned, free): the chain each start walks.
        let chain = match start {
            ManifoldStart::Light => light_form(&x).map(|(d, k)| (k, d)),
            _ => manifold_form(&x, MutatorOptions::default()),
        };
        let Some(chain) = chain.filter(|_| found) else {
            continue;
        };
        starts += 1;
        let lo = chain.0.min(chain.1);
        for _ in 0..8 {
            if let Outcome::Proposed { .. } = propose(&mut ch.ctx(), &x, &mut y) {
                proposed += 1;
                let back = walked_back(&ch.scene, &x.x, &y.x, chain);
                let home = back.is_some_and(|b| {
                    let mut inner: Vec<_> = x.x[lo + 1..chain.0.max(chain.1)].iter().collect();
                    if chain.0 > chain.1 {
                        inner.reverse();
                    }
                    b.iter()
                        .zip(inner)
                        .all(|(p, v)| (*p - v.p.as_dvec3()).length() < 1e-4 * scale)
                });
                returned += home as u32;
            }
        }
        if starts == 250 {
            break;
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
    (starts, proposed, returned, ch.manifold.irreversible)
}

//! The specular manifold walk (Jakob and Marschner 2012, section 4; `papers/manifold.md`).
//!
//! A chain x_0 .. x_{k+1} whose inner vertices are specular (mirror reflection or smooth
//! refraction) is a path only where every inner vertex satisfies its half-vector
//! constraint: with w_i, w_o the unit directions towards x_{i-1} and x_{i+1},
//!
//! ```text
//! h_i = (w_i + eta w_o) / |w_i + eta w_o|    (eta = 1 for a reflection; the index of
//!                                            the side of w_o over that of w_i)
//! c_i = (h_i . S_i, h_i . T_i) = 0,   S_i = s - (s . n) n,  T_i = t - (t . n) n
//! ```
//!
//! n the shading normal and (s, t) an orthonormal frame of the triangle's plane, in which
//! each vertex moves: x = p + a s + b t (`scene::differential`). A glossy vertex treated as
//! specular keeps its half vector's offset instead, c_i = o_i, measured on world reference
//! axes ([`offset`]); the derivative is the same. The constraints define a
//! manifold of dimension two (the position of the free end); its tangent space at a chain
//! comes from the derivative of c, which is block tridiagonal, c_i depending on x_{i-1},
//! x_i and x_{i+1} only:
//!
//! ```text
//! A_i dx_{i-1} + B_i dx_i + C_i dx_{i+1} = 0,   i = 1 .. k,   dx_0 = 0
//! ```
//!
//! ([`blocks`]), solved for dx_i = X_i dx_{k+1} by block elimination ([`Chain::tangents`]).
//! A walk ([`Chain::walk`]) moves the free end x_{k+1} towards a target by Newton steps in
//! that tangent space, each projected back onto the manifold by tracing: a ray from x_0
//! towards the moved x_1, reflected or refracted at every specular hit, intersected with
//! the free end's plane. A step that fails or increases the distance is halved.
//!
//! Failures, each a rejection the caller counts ([`WalkFailure`]): no convergence within
//! [`MAX_ITERATIONS`], a singular derivative (the chain at a caustic), a ray that misses or
//! hits another material (the chain would change its surfaces), a reflection or refraction
//! that would leave on the wrong side (it would change its interactions), total internal
//! reflection, a free end approached at grazing incidence. The arithmetic is f64 but the rays are the
//! renderer's f32 ones, so convergence is to [`EPSILON`] of the scene's coordinates.

use crate::bsdf::Bsdf;
use crate::geometry::SpawnPoint;
use crate::path::{Counters, Vertex};
use crate::scene::Scene;
use glam::{DMat2, DVec2, DVec3, Vec3};

mod offset;
pub use offset::{half_vector_offset, reference_axes, solid_angle_per_offset};

/// Newton iterations before a walk gives up (Mitsuba's default).
pub const MAX_ITERATIONS: u32 = 20;
/// Convergence: the free end within this fraction of the target's largest coordinate
/// (Mitsuba's is 1e-4; f32 hit points limit it to about 1e-6).
pub const EPSILON: f64 = 1e-5;
/// The largest constraint value a converged chain may keep: f32 hit points leave about
/// 1e-5 (`tests/manifold.rs`); a vertex that changed its interaction, about 1.
pub const RESIDUAL: f64 = 1e-3;

/// What a chain vertex does.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Role {
    /// An endpoint that stays where it is (x_0).
    Pinned,
    /// A mirror reflection.
    Reflect,
    /// A smooth refraction; `eta` the index behind the geometric normal over the one in
    /// front (the BSDF's convention).
    Refract { eta: f64 },
    /// The free end x_{k+1}, moving in its plane.
    Free,
}

/// One vertex of a chain, with its local parametrisation (see the module comment).
#[derive(Clone, Copy, Debug)]
pub struct ChainVertex {
    pub role: Role,
    pub p: DVec3,
    /// Where rays leave from: the point's error bound and its surface's geometric normal
    /// (zero without a surface).
    pub p_err: Vec3,
    pub spawn_ng: Vec3,
    /// Geometric normal; at an endpoint without a surface, the chain's edge direction
    /// (so that its cosine counts 1).
    pub ng: DVec3,
    /// Shading normal and its derivatives along s and t (zero at endpoints).
    pub n: DVec3,
    pub dnds: DVec3,
    pub dndt: DVec3,
    /// Orthonormal frame of the plane the vertex moves in.
    pub s: DVec3,
    pub t: DVec3,
    /// The triangle (`u32::MAX` at an endpoint) and material a specular vertex lies on;
    /// the walk keeps it on that material.
    pub tri: u32,
    pub material: u32,
    /// A glossy vertex treated as specular: its constraint keeps the value `offset` (its
    /// half vector's at the path the walk started from), measured on the reference axes
    /// `rs`, `rt` (world axes, [`reference_axes`], kept through the walk). A delta vertex
    /// has offset zero and measures on its triangle's (s, t), whose zero set is the same.
    pub glossy: bool,
    pub offset: DVec2,
    pub rs: DVec3,
    pub rt: DVec3,
    /// X_i: this vertex's motion per unit motion of the free end (after `tangents`).
    pub x: DMat2,
}

/// Why a walk, or one of its projection steps, failed. A failed step only halves the
/// next one; a walk fails with `NoConvergence` or `Singular` ([`WalkTally`] counts both).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WalkFailure {
    NoConvergence,
    Singular,
    Missed,
    ChangedSurface,
    /// A reflection that would leave on the far side of its surface, a refraction on the
    /// near side (a shading normal tilted past the ray), or a converged chain whose
    /// constraints do not hold.
    ChangedInteraction,
    TotalInternalReflection,
    Grazing,
}

impl WalkFailure {
    pub const ALL: [WalkFailure; 7] = [
        WalkFailure::NoConvergence,
        WalkFailure::Singular,
        WalkFailure::Missed,
        WalkFailure::ChangedSurface,
        WalkFailure::ChangedInteraction,
        WalkFailure::TotalInternalReflection,
        WalkFailure::Grazing,
    ];

    pub fn name(self) -> &'static str {
        match self {
            WalkFailure::NoConvergence => "no_convergence",
            WalkFailure::Singular => "singular",
            WalkFailure::Missed => "missed",
            WalkFailure::ChangedSurface => "changed_surface",
            WalkFailure::ChangedInteraction => "changed_interaction",
            WalkFailure::TotalInternalReflection => "total_internal_reflection",
            WalkFailure::Grazing => "grazing",
        }
    }
}

/// What the walks of a chain buffer did: walks, those that converged, Newton iterations,
/// and failures by [`WalkFailure`] (walks for the first two, projection steps for the rest).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct WalkTally {
    pub walks: u64,
    pub converged: u64,
    pub iterations: u64,
    pub failures: [u64; 7],
}

impl WalkTally {
    fn fail(&mut self, f: WalkFailure) {
        self.failures[f as usize] += 1;
    }

    pub fn add(&mut self, o: &WalkTally) {
        self.walks += o.walks;
        self.converged += o.converged;
        self.iterations += o.iterations;
        for (a, b) in self.failures.iter_mut().zip(o.failures) {
            *a += b;
        }
    }
}

impl ChainVertex {
    /// An endpoint at path vertex `v` (pinned or free; not an environment direction): it
    /// moves in its geometric plane (or, without a surface, the plane normal to the chain's
    /// edge `towards`).
    pub fn endpoint(v: &Vertex, role: Role, towards: DVec3) -> Self {
        let ng = v.ng.as_dvec3();
        let plane = if ng.length_squared() > 0.0 {
            ng
        } else {
            towards.normalize()
        };
        let (s, t) = plane.any_orthonormal_pair();
        Self {
            role,
            p: v.p.as_dvec3(),
            p_err: v.p_err,
            spawn_ng: v.ng,
            ng: plane,
            n: plane,
            dnds: DVec3::ZERO,
            dndt: DVec3::ZERO,
            s,
            t,
            tri: u32::MAX,
            material: u32::MAX,
            glossy: false,
            offset: DVec2::ZERO,
            rs: s,
            rt: t,
            x: DMat2::ZERO,
        }
    }

    /// A specular vertex at triangle `tri`, point `p`, of `material` with BSDF `bsdf`,
    /// reflecting or refracting as its neighbours `prev` and `next` lie, with offset zero;
    /// `None` for a BSDF that is neither a delta nor a rough conductor or dielectric (the
    /// ones a walk may treat as specular), an index-matched one, a degenerate triangle or a
    /// vanishing normal.
    pub fn specular(
        scene: &Scene,
        tri: u32,
        p: Vec3,
        p_err: Vec3,
        prev: DVec3,
        next: DVec3,
    ) -> Option<Self> {
        let d = scene.differential(tri, p)?;
        let tan = d.tangent()?;
        let material = scene.attrs[tri as usize].material;
        let p64 = p.as_dvec3();
        let role = match scene.materials[material as usize].bsdf(glam::Vec2::ZERO, &scene.textures)
        {
            Bsdf::Conductor { .. } | Bsdf::RoughConductor { .. } => Role::Reflect,
            // An index-matched interface bends nothing (its half vector vanishes): not a
            // vertex of any chain.
            Bsdf::Dielectric { eta: 1.0 } | Bsdf::RoughDielectric { eta: 1.0, .. } => return None,
            Bsdf::Dielectric { eta } | Bsdf::RoughDielectric { eta, .. } => {
                if (prev - p64).dot(d.ng) * (next - p64).dot(d.ng) < 0.0 {
                    Role::Refract { eta: eta as f64 }
                } else {
                    Role::Reflect
                }
            }
            _ => return None,
        };
        Some(Self {
            role,
            p: p64,
            p_err,
            spawn_ng: d.ng.as_vec3(),
            ng: d.ng,
            n: d.n,
            dnds: tan.dnds,
            dndt: tan.dndt,
            s: tan.s,
            t: tan.t,
            tri,
            material,
            glossy: false,
            offset: DVec2::ZERO,
            rs: tan.s,
            rt: tan.t,
            x: DMat2::ZERO,
        })
    }

    /// The ratio of indices the half vector weighs w_o by, for light arriving along `wi`.
    fn eta(&self, wi: DVec3) -> f64 {
        match self.role {
            Role::Refract { eta } if wi.dot(self.ng) < 0.0 => 1.0 / eta,
            Role::Refract { eta } => eta,
            _ => 1.0,
        }
    }
}

/// c_i of specular vertex `v` between the points `prev` and `next` (module comment): the
/// half vector's value less the vertex's offset.
pub fn constraint(prev: DVec3, v: &ChainVertex, next: DVec3) -> DVec2 {
    half_vector_offset(prev, v, next) - v.offset
}

/// (A_i, B_i, C_i): the derivatives of c_i with respect to the local coordinates of
/// x_{i-1}, x_i and x_{i+1} (columns: along each one's s and t).
pub fn blocks(prev: &ChainVertex, v: &ChainVertex, next: &ChainVertex) -> (DMat2, DMat2, DMat2) {
    let (di, do_) = (prev.p - v.p, next.p - v.p);
    let (li, lo) = (di.length(), do_.length());
    let (wi, wo) = (di / li, do_ / lo);
    let eta = v.eta(wi);
    let hh = wi + wo * eta;
    let lh = hh.length();
    let h = hh / lh;
    let (sn, tn) = v.projected_frame();
    // The constraint reads h turned to the normal's side, so its derivative turns with it.
    let sign = if h.dot(v.n) < 0.0 { -1.0 } else { 1.0 };
    let h = h * sign;
    // A change dh_raw of the unnormalised half vector, and dn of the normal, move c by:
    let dc = |dh_raw: DVec3, dn: DVec3| {
        let dh_raw = dh_raw * sign;
        let dh = (dh_raw - h * h.dot(dh_raw)) / lh;
        let ds = -(dn * v.rs.dot(v.n) + v.n * dn.dot(v.rs));
        let dt = -(dn * v.rt.dot(v.n) + v.n * dn.dot(v.rt));
        DVec2::new(dh.dot(sn) + h.dot(ds), dh.dot(tn) + h.dot(dt))
    };
    // d(unit w)/dx for a displacement e of the far point: (e - w (w . e)) / l.
    let dw = |w: DVec3, l: f64, e: DVec3| (e - w * w.dot(e)) / l;
    let a = DMat2::from_cols(
        dc(dw(wi, li, prev.s), DVec3::ZERO),
        dc(dw(wi, li, prev.t), DVec3::ZERO),
    );
    let own = |e: DVec3, dn: DVec3| dc(-dw(wi, li, e) - dw(wo, lo, e) * eta, dn);
    let b = DMat2::from_cols(own(v.s, v.dnds), own(v.t, v.dndt));
    let c = DMat2::from_cols(
        dc(dw(wo, lo, next.s) * eta, DVec3::ZERO),
        dc(dw(wo, lo, next.t) * eta, DVec3::ZERO),
    );
    (a, b, c)
}

/// Inverse of a 2x2 block, `None` when it is singular relative to its own size.
fn invert(m: DMat2) -> Option<DMat2> {
    let det = m.determinant();
    let scale = m.x_axis.length_squared().max(m.y_axis.length_squared());
    (det.abs() > 1e-12 * scale).then(|| m.inverse())
}

/// A specular chain x_0 (pinned) .. x_{k+1} (free), k >= 1 specular vertices.
#[derive(Clone, Debug, Default)]
pub struct Chain {
    pub v: Vec<ChainVertex>,
    scratch: Vec<ChainVertex>,
    u: Vec<DMat2>,
    /// Newton iterations of the last walk.
    pub iterations: u32,
    pub tally: WalkTally,
}

impl Chain {
    /// X_i for every vertex: dx_i = X_i dx_{k+1} on the manifold (block elimination of the
    /// tridiagonal system of the module comment); false when a block is singular.
    pub fn tangents(&mut self) -> bool {
        let n = self.v.len();
        if n < 3 {
            return false;
        }
        self.u.clear();
        self.u.resize(n, DMat2::ZERO);
        // Forward: X_i = -U_i X_{i+1}, U_i = (B_i - A_i U_{i-1})^{-1} C_i, U_0 = 0.
        for i in 1..n - 1 {
            let (a, b, c) = blocks(&self.v[i - 1], &self.v[i], &self.v[i + 1]);
            let Some(m) = invert(b - a * self.u[i - 1]) else {
                return false;
            };
            self.u[i] = m * c;
        }
        self.v[n - 1].x = DMat2::IDENTITY;
        self.v[0].x = DMat2::ZERO;
        for i in (1..n - 1).rev() {
            self.v[i].x = -self.u[i] * self.v[i + 1].x;
        }
        true
    }

    /// The generalised geometric term G(x_0 <-> x_{k+1}) through the chain (the paper's
    /// eq. 12): |cos theta_0| dw_0 / dA_{k+1}, the solid angle at x_0 per unit area of the
    /// free end's plane, from x_1's motion; cosines with the geometric normals (a vertex
    /// without a surface, a point light, counts 1; a lens its frame's normal), as
    /// [`crate::path::contribution::geometry_ng`] does for one edge, which the `veach`
    /// mode's factors use. `None` at a singular chain.
    pub fn generalized_g(&mut self) -> Option<f64> {
        if !self.tangents() {
            return None;
        }
        let (x0, x1) = (&self.v[0], &self.v[1]);
        let d = x1.p - x0.p;
        let l2 = d.length_squared();
        let w = d / l2.sqrt();
        let moved = |col: DVec2| x1.s * col.x + x1.t * col.y;
        let area = moved(x1.x.x_axis).cross(moved(x1.x.y_axis)).length();
        let cos0 = if x0.spawn_ng == Vec3::ZERO {
            1.0
        } else {
            x0.ng.dot(w).abs()
        };
        Some(cos0 * x1.ng.dot(w).abs() * area / l2)
    }

    /// Move the free end by `delta` in its (s, t) plane along the tangent space and trace
    /// the chain back onto the manifold, into `scratch`.
    fn project(
        &mut self,
        scene: &Scene,
        delta: DVec2,
        c: &mut Counters,
    ) -> Result<(), WalkFailure> {
        let n = self.v.len();
        self.scratch.clear();
        self.scratch.extend_from_slice(&self.v);
        let x1 = &self.v[1];
        let step = x1.x * delta;
        let aim = x1.p + x1.s * step.x + x1.t * step.y;
        let start = &self.v[0];
        let mut o = SpawnPoint {
            p: start.p.as_vec3(),
            p_err: start.p_err,
            ng: start.spawn_ng,
        };
        let mut d = (aim - start.p).normalize();
        for i in 1..n - 1 {
            let ray = o.spawn(d.as_vec3());
            c.rays += 1;
            let hit = scene.intersect(&ray).ok_or(WalkFailure::Missed)?;
            let old = self.v[i];
            if hit.material != old.material {
                return Err(WalkFailure::ChangedSurface);
            }
            let prev = self.scratch[i - 1].p;
            let next_guess = self.v[i + 1].p;
            let mut v = ChainVertex::specular(scene, hit.tri, hit.p, hit.p_err, prev, next_guess)
                .ok_or(WalkFailure::ChangedSurface)?;
            // Which side the ray arrives from, by the new triangle's geometric normal (the one
            // `eta` and `constraint` read), and the shading normal turned to that side.
            let wi = -d;
            v.role = old.role;
            if old.glossy {
                (v.glossy, v.offset, v.rs, v.rt) = (true, old.offset, old.rs, old.rt);
            }
            let front = wi.dot(v.ng) > 0.0;
            // The normal the vertex bends about (the shading normal, or at an offset the
            // microfacet normal that keeps it), turned to the side the ray arrives from.
            let m = v.micro_normal().ok_or(WalkFailure::ChangedInteraction)?;
            let n_s = if (v.n.dot(v.ng) > 0.0) == front {
                m
            } else {
                -m
            };
            let out = match old.role {
                Role::Reflect => n_s * (2.0 * wi.dot(n_s)) - wi,
                Role::Refract { .. } => {
                    refract(wi, n_s, v.eta(wi)).ok_or(WalkFailure::TotalInternalReflection)?
                }
                _ => unreachable!("inner vertices are specular"),
            };
            // The interaction must stay what it was: a reflection leaves on the side it
            // arrived from, a refraction on the other.
            let stays = (out.dot(v.ng) > 0.0) == front;
            if stays != (old.role == Role::Reflect) {
                return Err(WalkFailure::ChangedInteraction);
            }
            v.role = old.role;
            self.scratch[i] = v;
            o = SpawnPoint {
                p: hit.p,
                p_err: hit.p_err,
                ng: hit.ng,
            };
            d = out.normalize();
        }
        // The free end: the ray meets its plane.
        let from = self.scratch[n - 2].p;
        let end = &self.scratch[n - 1];
        let cos = d.dot(end.ng);
        if cos.abs() < 1e-6 {
            return Err(WalkFailure::Grazing);
        }
        let t = (end.p - from).dot(end.ng) / cos;
        if !(t > 0.0) {
            return Err(WalkFailure::Grazing);
        }
        self.scratch[n - 1].p = from + d * t;
        Ok(())
    }

    /// Walk the free end to `target` (a point of its plane) by Newton steps on the manifold
    /// (module comment), until it is within `eps` ([`EPSILON`]) of the chain's largest
    /// coordinate (what f32 hit points resolve, whatever the origin); the chain holds the
    /// result, whose constraints are checked once more. The free end's frame stays its
    /// own. The last edge is not traced (the end is met on its plane): the caller checks
    /// that x_k sees the end, and that the end lies on its surface.
    pub fn walk(
        &mut self,
        scene: &Scene,
        target: DVec3,
        eps: f64,
        c: &mut Counters,
    ) -> Result<(), WalkFailure> {
        self.tally.walks += 1;
        let out = self.newton(scene, target, eps, c);
        self.tally.iterations += self.iterations as u64;
        match out {
            Ok(()) => self.tally.converged += 1,
            Err(f) => self.tally.fail(f),
        }
        out
    }

    fn newton(
        &mut self,
        scene: &Scene,
        target: DVec3,
        eps: f64,
        c: &mut Counters,
    ) -> Result<(), WalkFailure> {
        let n = self.v.len();
        if n < 3 {
            return Err(WalkFailure::Singular);
        }
        let scale = self
            .v
            .iter()
            .map(|v| v.p.abs().max_element())
            .fold(target.abs().max_element(), f64::max)
            .max(1e-30);
        let mut step = 1.0;
        self.iterations = 0;
        loop {
            let rel = target - self.v[n - 1].p;
            let dist = rel.length();
            if dist < eps * scale {
                return match self.residual() < RESIDUAL {
                    true => Ok(()),
                    false => Err(WalkFailure::ChangedInteraction),
                };
            }
            if self.iterations >= MAX_ITERATIONS {
                return Err(WalkFailure::NoConvergence);
            }
            self.iterations += 1;
            if !self.tangents() {
                return Err(WalkFailure::Singular);
            }
            let end = &self.v[n - 1];
            let delta = DVec2::new(rel.dot(end.s), rel.dot(end.t)) * step;
            let moved = self.project(scene, delta, c);
            if let Err(f) = moved {
                self.tally.fail(f);
            }
            if moved.is_ok() && (target - self.scratch[n - 1].p).length() < dist {
                std::mem::swap(&mut self.v, &mut self.scratch);
                step = (step * 2.0).min(1.0);
            } else {
                step *= 0.5;
            }
        }
    }
}

impl Chain {
    /// The largest |c_i| over the chain's specular vertices.
    pub fn residual(&self) -> f64 {
        (1..self.v.len().saturating_sub(1))
            .map(|i| constraint(self.v[i - 1].p, &self.v[i], self.v[i + 1].p).length())
            .fold(0.0, f64::max)
    }
}

/// Refraction of unit `wi` (pointing away from the surface) about unit normal `n` on
/// `wi`'s side, with ratio `eta` (the half vector's: index of the far side over the near
/// side); `None` at total internal reflection (or a shading normal tilted past `wi`).
fn refract(wi: DVec3, n: DVec3, eta: f64) -> Option<DVec3> {
    let cos_i = wi.dot(n);
    if !(cos_i > 0.0) {
        return None;
    }
    let sin2_t = (1.0 - cos_i * cos_i).max(0.0) / (eta * eta);
    if sin2_t >= 1.0 {
        return None;
    }
    let cos_t = (1.0 - sin2_t).sqrt();
    Some(-wi / eta + n * (cos_i / eta - cos_t))
}

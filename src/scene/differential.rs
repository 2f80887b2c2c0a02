//! Differential geometry at a surface point: the position and the shading normal as
//! functions of two surface coordinates, with their first derivatives (pbrt-v3 section
//! 2.10 and 3.6.2; Jakob and Marschner 2012, section 4.1, where the manifold walk needs
//! dp/du, dp/dv, dn/du and dn/dv at every specular vertex of a chain).
//!
//! Every shape here is a triangle mesh, so the coordinates are a triangle's barycentrics
//! (u, v) = (b1, b2):
//!
//! ```text
//! p(u, v) = p0 + u (p1 - p0) + v (p2 - p0)
//! n(u, v) = N / |N|,  N = (1 - u - v) n0 + u n1 + v n2      (interpolated vertex normals)
//! dn/du = (I - n n^T) (n1 - n0) / |N|,  dn/dv = (I - n n^T) (n2 - n0) / |N|
//! ```
//!
//! with n flipped into the geometric normal's hemisphere as [`super::Scene::surface_hit`]
//! flips it (its derivatives flip with it), and n = ng, dn = 0 on a triangle without vertex
//! normals. [`Differential::tangent`] re-expresses the derivatives in an orthonormal frame
//! (s, t) of the triangle's plane, the local parametrisation in which the manifold walk
//! takes its Newton steps. The arithmetic is f64: a Newton solve that converges to 1e-7 of
//! the scene's size needs more than f32's derivatives carry.

use super::Scene;
use glam::{DVec2, DVec3};

/// Position, normals and their derivatives at one point of triangle `tri`, in the
/// triangle's barycentric coordinates (see the module comment).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Differential {
    pub tri: u32,
    /// The barycentrics (u, v) = (b1, b2) of `p`.
    pub uv: DVec2,
    pub p: DVec3,
    /// Geometric normal of the front side (constant over the triangle).
    pub ng: DVec3,
    /// Shading normal, unit length, in the hemisphere of `ng`.
    pub n: DVec3,
    pub dpdu: DVec3,
    pub dpdv: DVec3,
    pub dndu: DVec3,
    pub dndv: DVec3,
}

/// The same derivatives in an orthonormal frame (s, t) of the tangent plane (s along
/// dp/du): p(a, b) = p + a s + b t, so dp/da = s and dp/db = t, and dn/da, dn/db follow by
/// the chain rule through (u, v).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tangent {
    pub s: DVec3,
    pub t: DVec3,
    pub dnds: DVec3,
    pub dndt: DVec3,
}

impl Differential {
    /// The derivatives in the orthonormal tangent frame (see [`Tangent`]); `None` for a
    /// degenerate triangle.
    pub fn tangent(&self) -> Option<Tangent> {
        let s = self.dpdu.try_normalize()?;
        let t = self.ng.cross(s).try_normalize()?;
        // (du, dv) per unit step along s and t: invert the 2x2 map (u, v) -> (s, t)
        // coordinates, [[dpdu.s, dpdv.s], [dpdu.t, dpdv.t]].
        let (a, b) = (self.dpdu.dot(s), self.dpdv.dot(s));
        let (c, d) = (self.dpdu.dot(t), self.dpdv.dot(t));
        let det = a * d - b * c;
        if !(det.abs() > 0.0) {
            return None;
        }
        let (duds, dvds) = (d / det, -c / det);
        let (dudt, dvdt) = (-b / det, a / det);
        Some(Tangent {
            s,
            t,
            dnds: self.dndu * duds + self.dndv * dvds,
            dndt: self.dndu * dudt + self.dndv * dvdt,
        })
    }
}

impl Scene {
    /// The differential geometry of triangle `tri` at barycentrics `uv` (the map itself,
    /// also what finite differences of it are taken of); `None` for a degenerate triangle
    /// or a shading normal that vanishes.
    pub fn differential_at(&self, tri: u32, uv: DVec2) -> Option<Differential> {
        let [p0, p1, p2] = self.positions[tri as usize].map(|p| p.as_dvec3());
        let (dpdu, dpdv) = (p1 - p0, p2 - p0);
        let ng = dpdu.cross(dpdv).try_normalize()?;
        let p = p0 + dpdu * uv.x + dpdv * uv.y;
        let (n, dndu, dndv) = match self.attrs[tri as usize].normals {
            Some(ns) => {
                let [n0, n1, n2] = ns.map(|n| n.as_dvec3());
                let big = n0 * (1.0 - uv.x - uv.y) + n1 * uv.x + n2 * uv.y;
                let len = big.length();
                if !(len > 0.0) {
                    return None;
                }
                let n = big / len;
                let project = |d: DVec3| (d - n * n.dot(d)) / len;
                let sign = if n.dot(ng) < 0.0 { -1.0 } else { 1.0 };
                (n * sign, project(n1 - n0) * sign, project(n2 - n0) * sign)
            }
            None => (ng, DVec3::ZERO, DVec3::ZERO),
        };
        Some(Differential {
            tri,
            uv,
            p,
            ng,
            n,
            dpdu,
            dpdv,
            dndu,
            dndv,
        })
    }

    /// The differential geometry at point `p` of triangle `tri` (a hit point: its
    /// barycentrics recovered by least squares in the triangle's plane).
    pub fn differential(&self, tri: u32, p: glam::Vec3) -> Option<Differential> {
        let [p0, p1, p2] = self.positions[tri as usize].map(|p| p.as_dvec3());
        let (e1, e2, r) = (p1 - p0, p2 - p0, p.as_dvec3() - p0);
        let (d11, d12, d22) = (e1.dot(e1), e1.dot(e2), e2.dot(e2));
        let (r1, r2) = (r.dot(e1), r.dot(e2));
        let det = d11 * d22 - d12 * d12;
        if !(det > 0.0) {
            return None;
        }
        let uv = DVec2::new(d22 * r1 - d12 * r2, d11 * r2 - d12 * r1) / det;
        self.differential_at(tri, uv)
    }
}

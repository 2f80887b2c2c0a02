//! The offset manifold of a glossy vertex treated as specular (Jakob and Marschner 2012,
//! section 5.4; `papers/manifold.md`): the value its constraint keeps, measured on world
//! reference axes, the microfacet normal that keeps it, and the solid angle of outgoing
//! directions per unit offset that the acceptance needs.

use super::{ChainVertex, invert};
use glam::{DMat2, DVec2, DVec3};

impl ChainVertex {
    /// Make this vertex glossy, keeping its half vector's present offset between `prev`
    /// and `next` on the reference axes of its shading normal.
    pub fn keep_offset(&mut self, prev: DVec3, next: DVec3) {
        self.hold_offset(DVec2::ZERO);
        self.offset = half_vector_offset(prev, self, next);
    }

    /// Make this vertex glossy with offset `o` on the reference axes of its shading normal
    /// (a retraced vertex that keeps another's offset).
    pub fn hold_offset(&mut self, o: DVec2) {
        (self.rs, self.rt) = reference_axes(self.n);
        self.glossy = true;
        self.offset = o;
    }

    /// S_i and T_i: the reference axes projected on the shading normal's plane.
    pub(super) fn projected_frame(&self) -> (DVec3, DVec3) {
        let n = self.n;
        (self.rs - n * self.rs.dot(n), self.rt - n * self.rt.dot(n))
    }

    /// The unit vector m on the shading normal's side whose constraint value is the
    /// offset: (m . S, m . T) = o (n itself at offset zero); `None` when no unit vector
    /// has it.
    pub(super) fn micro_normal(&self) -> Option<DVec3> {
        if self.offset == DVec2::ZERO {
            return Some(self.n);
        }
        let (sn, tn) = self.projected_frame();
        // The tangential part a S + b T of m solves the frame's Gram system.
        let gram = DMat2::from_cols(
            DVec2::new(sn.dot(sn), sn.dot(tn)),
            DVec2::new(sn.dot(tn), tn.dot(tn)),
        );
        let ab = invert(gram)? * self.offset;
        let tangential = sn * ab.x + tn * ab.y;
        let z2 = 1.0 - tangential.length_squared();
        (z2 > 0.0).then(|| tangential + self.n * z2.sqrt())
    }

    /// The direction leaving this glossy vertex whose (generalised) half vector with the
    /// direction `wi` towards where the light arrives from keeps the vertex's offset: `wi`
    /// reflected about the microfacet normal m of [`Self::micro_normal`], or refracted
    /// through it (w_o = -w_i / eta + m (cos_i / eta - cos_t), so that w_i + eta w_o is
    /// parallel to m). `None` where no unit normal has the offset, and at total internal
    /// reflection. The half vector is the same from either end of the edge pair, so this
    /// serves a retrace from the eye as well as from the light.
    pub fn bend(&self, wi: DVec3) -> Option<DVec3> {
        let mut m = self.micro_normal()?;
        if !matches!(self.role, super::Role::Refract { .. }) {
            return Some(m * (2.0 * wi.dot(m)) - wi);
        }
        if wi.dot(m) < 0.0 {
            m = -m;
        }
        let eta = self.eta(wi);
        let cos_i = wi.dot(m);
        let sin2_t = (1.0 - cos_i * cos_i) / (eta * eta);
        (sin2_t < 1.0).then(|| -wi / eta + m * (cos_i / eta - (1.0 - sin2_t).sqrt()))
    }
}

/// The reference axes of a glossy vertex's offset: the two world axes other than the one
/// `n` is closest to (in cyclic order), so that the offset's coordinates are continuous
/// across a mesh's triangles and the same for a path and its proposal unless the normal's
/// closest axis changes between them (then the move is rejected: the reverse walk would
/// keep other coordinates). Their projections span the normal's plane with |S x T| =
/// max |n_k| >= 1 / sqrt(3).
pub fn reference_axes(n: DVec3) -> (DVec3, DVec3) {
    let a = n.abs();
    let k = if a.x >= a.y && a.x >= a.z {
        0
    } else if a.y >= a.z {
        1
    } else {
        2
    };
    let axis = |i: usize| DVec3::AXES[i % 3];
    (axis(k + 1), axis(k + 2))
}

/// The half vector's value (h . S_i, h . T_i) at vertex `v` between the points `prev`
/// and `next`, h turned to the shading normal's side (so that an offset has one sign):
/// what a glossy vertex's constraint keeps.
pub fn half_vector_offset(prev: DVec3, v: &ChainVertex, next: DVec3) -> DVec2 {
    let wi = (prev - v.p).normalize();
    let wo = (next - v.p).normalize();
    let h = (wi + wo * v.eta(wi)).normalize();
    let h = if h.dot(v.n) < 0.0 { -h } else { h };
    let (sn, tn) = v.projected_frame();
    DVec2::new(h.dot(sn), h.dot(tn))
}
/// |d omega_o / d o| at vertex `v` between `prev` and `next`: the solid angle of outgoing
/// directions (towards `next`) per unit offset, the incoming direction held fixed; the
/// Jacobian a glossy vertex treated as specular adds to the acceptance
/// (`papers/manifold.md`). With h the unit half vector, q its part in the plane normal to
/// n (d omega_h = dq / |h . n|, and o = (q . S, q . T), so dq = do / |S x T|) and
/// d omega_o / d omega_h = |w_i + eta w_o|^2 / (eta^2 |w_o . h|) (Walter et al. 2007; 4
/// |w_o . h| for a reflection):
///
/// ```text
/// |d omega_o / d o| = |w_i + eta w_o|^2 / (eta^2 |w_o . h| |h . n| |S x T|)
/// ```
pub fn solid_angle_per_offset(prev: DVec3, v: &ChainVertex, next: DVec3) -> f64 {
    let wi = (prev - v.p).normalize();
    let wo = (next - v.p).normalize();
    let eta = v.eta(wi);
    let raw = wi + wo * eta;
    let h = raw.normalize();
    let (sn, tn) = v.projected_frame();
    raw.length_squared() / (eta * eta * wo.dot(h).abs() * h.dot(v.n).abs() * sn.cross(tn).length())
}

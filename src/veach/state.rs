//! A Veach chain's state: an explicit path x_0 .. x_{n-1} (light to camera, as in
//! [`crate::path::contribution`]) with, computed once per path, every factor the mutations'
//! acceptance ratios are built from: f(x)'s factor at each vertex, the geometric G of each
//! edge, the area densities of each vertex under both walk directions, and at delta
//! vertices the throughput and probability of the specular lobe the path follows.
//!
//! A mutation replaces a run of vertices. Its acceptance ratio f(y) T(y->x) / (f(x) T(x->y))
//! is written as Q(y) / Q(x) with Q = [the factors of f the mutation changes] / T, and Q is
//! evaluated as a product of per-vertex factors of order one (a vertex's f factor times G
//! over the density of the vertex generated across that edge, Veach eq. 10.8's C*), never as
//! a ratio of two separately computed products that overflow or underflow on long paths.
//! The factors both paths share cancel exactly and are never multiplied in; only their
//! colour is needed (luminance is not multiplicative over RGB products), which
//! [`VeachPath::kept_chroma`] carries.

use crate::color::Rgb;
use crate::path::contribution::{geometry_ng, path_pdfs, vertex_factor};
use crate::path::mis::{Origin, PathPdfs};
use crate::path::{Vertex, VertexKind, direction};
use crate::scene::Scene;
use glam::{DVec3, Vec2};

use crate::color::luminance_f64;

/// `c` scaled to luminance one; `None` when it is not positive and finite.
pub fn normalized(c: DVec3) -> Option<DVec3> {
    let l = luminance_f64(c);
    (l > 0.0 && l.is_finite() && c.min_element() >= 0.0).then(|| c / l)
}

/// How the density of a regenerated vertex is counted in [`VeachPath::run_contribution`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Regen {
    /// Local sampling: BSDF, emission or lens densities, with the probability of the specular
    /// lobes chosen (bidirectional and lens subpath mutations).
    Sampled,
    /// Perturbation: specular chains retrace the same lobes (no lobe probability), and the
    /// vertices listed in `perturbed` were reached along a perturbed direction whose
    /// density is symmetric in x and y (Veach 11.4.3) and cancels in the ratio, so only the
    /// solid angle to area conversion remains.
    Retraced,
}

/// A path and its cached factors (see the module comment). Indices are path indices.
#[derive(Clone, Debug, Default)]
pub struct VeachPath {
    pub x: Vec<Vertex>,
    /// f(x)'s factor at each vertex ([`vertex_factor`]; zero at delta vertices).
    pub f: Vec<DVec3>,
    /// G(x_i, x_{i+1}) with geometric normals.
    pub g: Vec<f64>,
    /// Area density of x_i generated from x_{i-1} (light walk) and from x_{i+1} (eye walk);
    /// the lens and emitter endpoints by their own sampling (pbrt's, with the raster
    /// uniform over the window).
    pub p_light: Vec<f64>,
    pub p_eye: Vec<f64>,
    pub delta: Vec<bool>,
    /// At a delta vertex: throughput f |cos| of the lobe the path follows, walking from the
    /// light (importance) and from the eye (radiance), and the lobe's probability.
    pub dv_imp: Vec<DVec3>,
    pub dp_imp: Vec<f64>,
    pub dv_rad: Vec<DVec3>,
    pub dp_rad: Vec<f64>,
    pub origin: Origin,
    /// Raster position of the path (from the lens vertex and x_{n-2}).
    pub raster: Vec2,
    /// f(x) scaled to luminance one: what the chain splats.
    pub color: DVec3,
    /// The balance-heuristic contribution C(x) of the bridge estimate of b
    /// ([`super::normaliser::balance_contribution`]), kept for the chain's current state
    /// when the run needs it (else 0).
    pub c_balance: f64,
}

impl VeachPath {
    pub fn len(&self) -> usize {
        self.x.len()
    }
    pub fn is_empty(&self) -> bool {
        self.x.is_empty()
    }
    /// Number of bounces (interior vertices).
    pub fn depth(&self) -> usize {
        self.x.len().saturating_sub(2)
    }

    /// Fill the caches from `self.x`; `false` when the path is not a valid camera path
    /// (no emitter at x_0, no lens at the end, outside the raster window).
    pub fn update(&mut self, scene: &Scene, margin: f32, pdfs: &mut PathPdfs) -> bool {
        let n = self.x.len();
        if n < 2 || !self.x[0].is_light() || self.x[n - 1].kind != VertexKind::Camera {
            return false;
        }
        let x = &self.x;
        for v in [&mut self.f, &mut self.dv_imp, &mut self.dv_rad] {
            v.clear();
            v.resize(n, DVec3::ZERO);
        }
        for v in [
            &mut self.g,
            &mut self.p_light,
            &mut self.p_eye,
            &mut self.dp_imp,
            &mut self.dp_rad,
        ] {
            v.clear();
            v.resize(n, 0.0);
        }
        self.delta.clear();
        self.delta.resize(n, false);
        pdfs.rr = None;
        path_pdfs(scene, x, pdfs);
        self.origin = pdfs.origin;
        // The mutations draw raster positions over the window (the image widened by the
        // filter radius), not the image: the density of the vertex seen from the lens is
        // pbrt's divided by the window / image area ratio.
        let area_ratio = crate::metropolis::RasterWindow::new(scene, margin).area_ratio as f64;
        for i in 0..n {
            self.p_light[i] = pdfs.p_light[i] as f64;
            self.p_eye[i] = pdfs.p_eye[i] as f64 / if i == n - 2 { area_ratio } else { 1.0 };
            if i + 1 < n {
                self.g[i] = geometry_ng(&x[i], &x[i + 1]) as f64;
            }
            let delta = x[i].bsdf.is_some_and(|b| b.is_delta());
            self.delta[i] = delta;
            if !delta {
                self.f[i] = vertex_factor(scene, x, i, margin).to_dvec3();
                continue;
            }
            let b = x[i].bsdf.expect("delta vertex has a BSDF");
            let (to_light, to_eye) = (direction(&x[i], &x[i - 1]), direction(&x[i], &x[i + 1]));
            let reflect = to_light.dot(x[i].ng) * to_eye.dot(x[i].ng) > 0.0;
            // (the same test as `reflects`, before the caches exist)
            use crate::bsdf::TransportMode::{Importance, Radiance};
            for (mode, wo) in [(Importance, to_light), (Radiance, to_eye)] {
                let (v, p) = match b.delta_lobe(wo, reflect, mode) {
                    Some(s) => ((s.f * s.wi.dot(x[i].ns).abs()).to_dvec3(), s.pdf as f64),
                    None => (DVec3::ZERO, 0.0),
                };
                if mode == Importance {
                    (self.dv_imp[i], self.dp_imp[i]) = (v, p);
                } else {
                    (self.dv_rad[i], self.dp_rad[i]) = (v, p);
                }
            }
        }
        let cam = &x[n - 1];
        match scene.camera.raster_of_ray(cam.p, direction(cam, &x[n - 2])) {
            Some(r) if scene.camera.in_window(r, margin) => self.raster = r,
            _ => return false,
        }
        true
    }

    /// Does the path reflect at vertex `i` (both neighbours on one side of the surface)?
    /// Else it is transmitted there.
    pub fn reflects(&self, i: usize) -> bool {
        let (x, ng) = (&self.x, self.x[i].ng);
        direction(&x[i], &x[i - 1]).dot(ng) * direction(&x[i], &x[i + 1]).dot(ng) > 0.0
    }

    /// Number of delta vertices in a row going from vertex `from` towards the light
    /// (`from`, `from - 1`, ...), stopping at x_0.
    pub fn specular_run_down(&self, from: usize) -> usize {
        (0..=from)
            .rev()
            .take_while(|&i| i > 0 && self.delta[i])
            .count()
    }

    /// The factor of f at vertex `i` for colour purposes (a delta vertex's lobe colour).
    fn chroma_factor(&self, i: usize) -> DVec3 {
        let c = if self.delta[i] {
            self.dv_rad[i]
        } else {
            self.f[i]
        };
        let m = c.max_element();
        if m > 0.0 { c / m } else { DVec3::ZERO }
    }

    /// The colour (scaled to a maximum component of one) of the f factors at the vertices
    /// in `range` whose neighbours are unchanged: what the shared part of f(x) and f(y) does
    /// to the luminance of their ratio.
    pub fn kept_chroma(&self, ranges: [std::ops::Range<usize>; 2]) -> DVec3 {
        let mut c = DVec3::ONE;
        for r in ranges {
            for i in r {
                c *= self.chroma_factor(i);
                let m = c.max_element();
                if m > 0.0 {
                    c /= m;
                }
            }
        }
        c
    }

    /// Can a strategy with k light-side vertices (connection edge (x_{k-1}, x_k)) produce
    /// this path? The rule of [`PathPdfs::possible`]: no connection at a delta vertex, no
    /// hitting a point light, no lens hit (k = n), (1, 1) only for an area light.
    pub fn connectible(&self, k: usize) -> bool {
        let n = self.len();
        if k == 0 {
            return !self.delta[0] && self.origin != Origin::DeltaPosition;
        }
        if k >= n {
            return false;
        }
        let lens_to_origin = k == 1 && n == 2;
        !self.delta[k - 1] && !self.delta[k] && (!lens_to_origin || self.origin == Origin::Surface)
    }

    /// Density factor of vertex j generated from its neighbour `from` (j - 1 on the light
    /// walk, j + 1 on the eye walk) by a perturbed direction: the solid angle to area
    /// conversion |cos_j| / r^2 alone.
    pub(super) fn conversion(&self, from: usize, j: usize) -> f64 {
        self.x[from].convert_density(1.0, &self.x[j]) as f64
    }

    /// C* of the run of regenerated vertices a..=b (empty when a > b; a = 0 regenerates the
    /// emitter end, b = n - 1 the lens) with the connection edge (c, c+1), a - 1 <= c <= b:
    /// vertices a..=c from the light side, c+1..=b from the eye side. The product of [f
    /// factor x G / density] over the run's edges and the connection's f f G: f over the
    /// changed factors divided by the run's density (Veach eq. 10.8 on a subpath). `None`
    /// when the split cannot produce the path; an infinite value when it would with density
    /// zero. `perturbed`: vertices reached along a perturbed direction ([`Regen::Retraced`]).
    pub fn run_contribution(
        &self,
        a: usize,
        b: isize,
        c: isize,
        regen: Regen,
        perturbed: &[usize],
    ) -> Option<DVec3> {
        if !self.connectible((c + 1) as usize) {
            return None;
        }
        let probs = regen == Regen::Sampled;
        let mut r = DVec3::ONE;
        let mut factor = |num: DVec3, den: f64| {
            r *= num / den;
        };
        for j in (a as isize..=c).map(|j| j as usize) {
            if j == 0 {
                factor(DVec3::ONE, self.p_light[0]);
            } else if self.delta[j - 1] {
                factor(
                    self.dv_imp[j - 1],
                    if probs { self.dp_imp[j - 1] } else { 1.0 },
                );
            } else {
                let p = if perturbed.contains(&j) {
                    self.conversion(j - 1, j)
                } else {
                    self.p_light[j]
                };
                factor(self.f[j - 1] * self.g[j - 1], p);
            }
        }
        let lo = (c + 1).max(a as isize);
        if lo <= b {
            self.eye_factors(&mut r, lo as usize, b as usize, probs, perturbed);
        }
        if c < 0 {
            r *= self.f[0];
        } else {
            let c = c as usize;
            r *= self.f[c] * self.f[c + 1] * self.g[c];
        }
        Some(r)
    }

    /// Multiply into `r`, in order from `hi` down to `lo`, the factors of the vertices
    /// lo..=hi regenerated from the eye side (f factor x G over the density of the vertex
    /// generated across that edge; at a delta vertex its lobe, over the lobe's probability
    /// when `probs`), as [`VeachPath::run_contribution`] counts them.
    pub fn eye_factors(
        &self,
        r: &mut DVec3,
        lo: usize,
        hi: usize,
        probs: bool,
        perturbed: &[usize],
    ) {
        let n = self.len();
        for j in (lo..=hi).rev() {
            let (num, den) = if j == n - 1 {
                (DVec3::ONE, self.p_eye[n - 1])
            } else if self.delta[j + 1] {
                let p = if probs { self.dp_rad[j + 1] } else { 1.0 };
                (self.dv_rad[j + 1], p)
            } else {
                let p = if perturbed.contains(&j) {
                    self.conversion(j + 1, j)
                } else {
                    self.p_eye[j]
                };
                (self.f[j + 1] * self.g[j], p)
            };
            *r *= num / den;
        }
    }

    /// Q = (changed f factors) / T for a mutation that regenerated a..=b by local sampling
    /// with every split equally likely (bidirectional mutation: 1 / edges each, Veach
    /// 11.4.2.2) and discrete probability `discrete` for the rest of its choices: per
    /// channel, edges / (discrete sum_splits 1 / C*_split), the sum over every split that
    /// can produce the path. `None` when T is zero (no split can produce it).
    pub fn q_sampled(&self, a: usize, b: isize, discrete: f64) -> Option<DVec3> {
        let edges = (b - a as isize + 2) as f64;
        let mut inv = DVec3::ZERO;
        let mut density = false;
        for c in (a as isize - 1)..=b {
            if let Some(cs) = self.run_contribution(a, b, c, Regen::Sampled, &[]) {
                // An infinite C* is a split with density zero; a zero one, a zero f
                // (every split then has it in that channel).
                density |= cs.max_element().is_finite();
                inv += DVec3::ONE / cs;
            }
        }
        if !density || !(discrete > 0.0) {
            return None;
        }
        let q = edges / (discrete * inv);
        Some(DVec3::new(fin(q.x), fin(q.y), fin(q.z)))
    }
}

fn fin(v: f64) -> f64 {
    if v.is_finite() && v > 0.0 { v } else { 0.0 }
}

/// The full path of BDPT strategy (s, t), light to camera, from its subpaths: y_0..y_{s-1}
/// then z_{t-1}..z_0, with the endpoint the connection sampled afresh (s = 1: the light
/// vertex; t = 1: the lens vertex, also when no camera subpath was walked) in place of the
/// walk's, and for s = 0 the emitter the camera walk hit made a light endpoint. `None` when
/// that vertex emits nothing or a subpath is too short.
pub fn join_subpaths(
    light: &[Vertex],
    cam: &[Vertex],
    s: usize,
    t: usize,
    sampled: Option<Vertex>,
    path: &mut Vec<Vertex>,
) -> Option<()> {
    path.clear();
    path.extend_from_slice(light.get(..s)?);
    // mmlt's t = 1 walks no camera subpath at all: its lens vertex is the sampled one.
    path.extend(cam[..t.min(cam.len())].iter().rev());
    if path.len() < s + t {
        match sampled {
            Some(z) if t == 1 && z.kind == VertexKind::Camera => path.push(z),
            _ => return None,
        }
    }
    if let Some(z) = sampled {
        let at = if z.kind == VertexKind::Camera { s } else { 0 };
        path[at] = z;
    }
    if s == 0 {
        path[0] = as_light_endpoint(&path[0])?;
    }
    Some(())
}

/// The emitter endpoint y_0 made from a surface vertex that lies on an area light (an eye
/// walk that ended on an emitter): the canonical form of x_0, whose factor is Le.
pub fn as_light_endpoint(v: &Vertex) -> Option<Vertex> {
    match v.kind {
        VertexKind::Surface if v.is_emitter() => Some(Vertex::light_endpoint(
            VertexKind::AreaLight,
            v.light,
            v.p,
            v.p_err,
            v.ng,
            Rgb::ONE,
            0.0,
        )),
        VertexKind::Environment | VertexKind::AreaLight | VertexKind::PointLight => Some(*v),
        _ => None,
    }
}

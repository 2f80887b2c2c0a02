//! MIS weights of BDPT strategies from flat arrays of area densities (Veach thesis 10.3.4;
//! the array formulation of Tungsten, instead of pbrt-v3's patching of vertices in place).
//!
//! The full path x_0 .. x_{n-1} is written from the light (x_0 on the emitter) to the camera
//! (x_{n-1} on the lens). For each vertex, `p_light[i]` is the area density with which a
//! walk from the light generates x_i (from x_{i-1}), `p_eye[i]` the density with which a
//! walk from the eye generates it (from x_{i+1}), and `delta[i]` says whether x_i scatters
//! by a Dirac delta. Strategy s (light vertices x_0..x_{s-1}, camera vertices x_s..x_{n-1})
//! generates x with density p_s = prod_{i<s} p_light[i] * prod_{i>=s} p_eye[i], so
//! p_{s+1}/p_s = p_light[s] / p_eye[s]. The power heuristic (beta = 2) weight is
//! w_s = p_s^2 / sum_k p_k^2 over the strategies k that can produce x: those whose
//! connection edge (x_{k-1}, x_k) joins two non-delta vertices, with t = n - k >= 1, and
//! that the emitter x_0 allows ([`Origin`]): no s = 0 for a point light (never hit), no
//! (s, t) = (1, 1) for a point light or the environment (pbrt leaves out (1, 1) always).
//! An environment x_0 is a direction: `p_light[0]` and `p_eye[0]` are then solid-angle
//! densities and `p_light[1]` the disk density projected onto x_1, so every ratio still
//! compares densities of one measure.

//! With Russian roulette ([`PathPdfs::rr`], starting at walk index `start`) a walk continues
//! from its vertex of index i (counted from its own endpoint, which has index 0) with
//! probability q = [`rr_survival`](albedo of the vertex, i, start), so the density of the next vertex is the
//! BSDF density times q. Because q depends on the vertex and its index alone, every
//! strategy's density stays a function of the path, and the weights still sum to one.

/// The default first walk index at which Russian roulette may end a walk (`bdpt
/// --rr-depth`, Mitsuba's rrDepth): vertices below it always continue (the first bounces are
/// cheap and carry most of the light).
pub const RR_START: usize = 3;

/// Survival probability of Russian roulette starting at walk index `start`, at a vertex of
/// walk index `index` whose [`crate::path::Vertex::rr_albedo`] is `albedo`.
pub fn rr_survival(albedo: f32, index: usize, start: usize) -> f32 {
    if index < start {
        1.0
    } else {
        albedo.clamp(0.0, 1.0)
    }
}

/// What the emitter x_0 of a path is, as far as the strategies are concerned.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Origin {
    /// A point on an area light.
    #[default]
    Surface,
    /// A point light: a delta in position.
    DeltaPosition,
    /// The environment: a direction at infinity.
    Infinite,
}

/// Flat per-vertex densities of one path, light to camera. Entries `0..n` are the path's;
/// the arrays are at least `n` long and only ever grow ([`PathPdfs::reserve`]), so a
/// per-thread scratch sized once for its deepest path ([`PathPdfs::with_capacity`]) never
/// allocates per sample.
#[derive(Clone, Debug, Default)]
pub struct PathPdfs {
    pub n: usize,
    pub p_light: Vec<f32>,
    pub p_eye: Vec<f32>,
    pub delta: Vec<bool>,
    /// What x_0 is.
    pub origin: Origin,
    /// Russian roulette survival basis of each vertex (used when `rr`).
    pub albedo: Vec<f32>,
    /// The walks used Russian roulette ([`rr_survival`]) from this walk index: densities
    /// include survival. `None`: fixed-length walks.
    pub rr: Option<usize>,
}

/// Vertices of the longest path with `max_depth` bounces: depth + 2 (the emitter, the
/// bounces, the lens).
pub fn vertices_for_depth(max_depth: u32) -> usize {
    max_depth as usize + 2
}

/// pbrt's remap0: a zero density (delta vertex) stands as 1 in the ratios; such strategies
/// are excluded by the delta test anyway.
fn remap0(p: f32) -> f32 {
    if p != 0.0 { p } else { 1.0 }
}

impl PathPdfs {
    /// Arrays for paths of up to `max_vertices` vertices.
    pub fn with_capacity(max_vertices: usize) -> Self {
        let mut p = Self::default();
        p.reserve(max_vertices);
        p
    }

    /// Make the arrays at least `n` long. Never shrinks, so after the first path of a given
    /// length it costs a comparison (amortised: no allocation per sample).
    pub fn reserve(&mut self, n: usize) {
        if self.p_light.len() < n {
            self.p_light.resize(n, 0.0);
            self.p_eye.resize(n, 0.0);
            self.delta.resize(n, false);
            self.albedo.resize(n, 1.0);
        }
    }

    /// Can strategy `k` (k light vertices, connection edge (x_{k-1}, x_k)) produce this path?
    pub fn possible(&self, k: usize) -> bool {
        if k == 0 {
            !self.delta[0] && self.origin != Origin::DeltaPosition
        } else {
            // (1, 1) joins x_0 straight to the lens: only an area light allows it.
            let lens_to_origin = k == 1 && self.n == 2;
            !self.delta[k - 1]
                && !self.delta[k]
                && (!lens_to_origin || self.origin == Origin::Surface)
        }
    }

    /// Density with which the light walk generates x_k, survival at x_{k-1} included.
    pub fn light_density(&self, k: usize) -> f32 {
        match self.rr {
            Some(start) if k >= 1 => {
                self.p_light[k] * rr_survival(self.albedo[k - 1], k - 1, start)
            }
            _ => self.p_light[k],
        }
    }

    /// Density with which the eye walk generates x_k, survival at x_{k+1} included (x_{k+1}
    /// has eye-walk index n - 2 - k).
    pub fn eye_density(&self, k: usize) -> f32 {
        match self.rr {
            Some(start) if k + 2 <= self.n => {
                self.p_eye[k] * rr_survival(self.albedo[k + 1], self.n - 2 - k, start)
            }
            _ => self.p_eye[k],
        }
    }

    /// Power-heuristic weight of strategy `s` (number of light vertices).
    pub fn weight(&self, s: usize) -> f32 {
        let n = self.n;
        let mut sum = 0.0f32;
        // Towards the camera: strategies s+1 .. n-1 (t >= 1).
        let mut r = 1.0f32;
        for k in s..n.saturating_sub(1) {
            r *= remap0(self.light_density(k)) / remap0(self.eye_density(k));
            if self.possible(k + 1) {
                sum += r * r;
            }
        }
        // Towards the light: strategies s-1 .. 0.
        let mut r = 1.0f32;
        for k in (0..s).rev() {
            r *= remap0(self.eye_density(k)) / remap0(self.light_density(k));
            if self.possible(k) {
                sum += r * r;
            }
        }
        let w = 1.0 / (1.0 + sum);
        if w.is_finite() { w } else { 0.0 }
    }

    /// All strategies' weights (for tests: they sum to one).
    pub fn weights(&self, out: &mut Vec<f32>) {
        out.clear();
        for s in 0..self.n {
            out.push(if self.possible(s) {
                self.weight(s)
            } else {
                0.0
            });
        }
    }
}

//! The parameter distributions of Veach's mutations (Veach and Guibas 1997; thesis 11.4):
//! the bidirectional mutation's deletion and addition lengths, the log-uniform
//! perturbation sizes, and the fixed mixture that picks a mutation each iteration.
//! Each distribution gives both a sampler and the probability (or density) that the
//! transition density T of the acceptance ratio needs, from the same table.

use std::fmt;

/// Longest subpath a bidirectional mutation deletes or adds (vertices), and the size of the
/// length tables.
pub const MAX_LENGTH: usize = 132;

/// A probability mass function over 1..=n (index 0 unused), normalised.
#[derive(Clone, Debug)]
pub struct LengthPmf {
    p: [f32; MAX_LENGTH + 1],
    n: usize,
}

impl LengthPmf {
    /// From unnormalised weights w(k) for k in 1..=n; `None` when they sum to zero.
    fn from_weights(n: usize, w: impl Fn(usize) -> f32) -> Option<Self> {
        let n = n.min(MAX_LENGTH);
        let mut p = [0.0; MAX_LENGTH + 1];
        let mut sum = 0.0;
        for (k, pk) in p.iter_mut().enumerate().take(n + 1).skip(1) {
            *pk = w(k).max(0.0);
            sum += *pk;
        }
        if !(sum > 0.0) {
            return None;
        }
        for pk in &mut p[1..=n] {
            *pk /= sum;
        }
        Some(Self { p, n })
    }

    /// Probability of length `k` (0 outside 1..=n).
    pub fn prob(&self, k: usize) -> f32 {
        if (1..=self.n).contains(&k) {
            self.p[k]
        } else {
            0.0
        }
    }

    /// Invert the CDF at `u` in [0, 1).
    pub fn sample(&self, u: f32) -> usize {
        let mut acc = 0.0;
        let mut last = 1;
        for k in 1..=self.n {
            if self.p[k] > 0.0 {
                last = k;
                acc += self.p[k];
                if u < acc {
                    return k;
                }
            }
        }
        last
    }
}

/// pd1: the number of edges kd a bidirectional mutation deletes (thesis 11.4.2.1),
/// pd1[1] = 0.25, pd1[2] = 0.5, pd1[k] = 2^-k for k > 2, over the lengths `1..=k_max` that
/// the current path allows, normalised.
pub fn deletion_lengths(k_max: usize) -> Option<LengthPmf> {
    LengthPmf::from_weights(k_max, |k| match k {
        1 => 0.25,
        2 => 0.5,
        _ => 0.5f32.powi(k as i32),
    })
}

/// pa1: the number of edges ka added, centred on the deleted `kd`: 0.5 at kd, 0.15 at
/// kd +- 1, 0.2 * 2^-j at kd +- j for j >= 2, truncated to `1..=ka_max` and normalised.
pub fn addition_lengths(kd: usize, ka_max: usize) -> Option<LengthPmf> {
    LengthPmf::from_weights(ka_max, |k| match k.abs_diff(kd) {
        0 => 0.5,
        1 => 0.15,
        j => 0.2 * 0.5f32.powi(j as i32),
    })
}

/// pa1 as the bidirectional mutation uses it on a path of `k` edges: [`addition_lengths`]
/// truncated to the added lengths that keep the new path within `min_edges..=max_edges`
/// edges (k' = k - kd + ka), normalised. Adding one edge (no vertex) is left out for
/// kd = 1 (the identity move) and for a deletion that takes an endpoint (`endpoint`): its
/// reverse would delete one edge beyond an endpoint, which makes the old emitter or lens
/// an interior vertex and is not a move the mutation makes.
pub fn addition_lengths_for(
    kd: usize,
    k: usize,
    min_edges: usize,
    max_edges: usize,
    endpoint: bool,
) -> Option<LengthPmf> {
    let lo = (min_edges + kd)
        .saturating_sub(k)
        .max(if endpoint { 2 } else { 1 });
    let hi = (max_edges + kd).saturating_sub(k);
    LengthPmf::from_weights(hi, |ka| {
        if ka < lo || (kd == 1 && ka == 1) {
            return 0.0;
        }
        match ka.abs_diff(kd) {
            0 => 0.5,
            1 => 0.15,
            j => 0.2 * 0.5f32.powi(j as i32),
        }
    })
}

/// A size drawn log-uniformly from [lo, hi]: x = lo (hi / lo)^u, density 1 / (x ln(hi/lo)).
/// Lens perturbations draw a raster distance (pixels), caustic perturbations an angle
/// (radians) (thesis 11.4.3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LogUniform {
    pub lo: f32,
    pub hi: f32,
}

impl LogUniform {
    pub fn sample(&self, u: f32) -> f32 {
        self.lo * (self.hi / self.lo).powf(u)
    }

    /// Density on the line at `x` (zero outside [lo, hi]).
    pub fn pdf(&self, x: f32) -> f32 {
        if x < self.lo || x > self.hi {
            0.0
        } else {
            1.0 / (x * (self.hi / self.lo).ln())
        }
    }

    /// Density of a 2D offset of length `r` in a uniformly random direction: p(r) / (2 pi r)
    /// per unit area, the measure a lens perturbation's raster offset has.
    pub fn pdf_disk(&self, r: f32) -> f32 {
        self.pdf(r) / (2.0 * std::f32::consts::PI * r)
    }
}

/// Lens perturbation radii in pixels: from 0.1 to the radius of a disc covering 5% of an
/// image of `width` x `height` pixels (thesis p. 354).
pub fn lens_radii(width: u32, height: u32) -> LogUniform {
    let r2 = (0.05 * width as f32 * height as f32 / std::f32::consts::PI).sqrt();
    LogUniform {
        lo: 0.1,
        hi: r2.max(0.2),
    }
}

/// Caustic perturbation angles in radians (thesis 11.4.3.2, as Mitsuba 0.6's
/// `CausticPerturbation`): the lens perturbation's range of raster distances turned into
/// angles seen from the camera (`rad_per_pixel`), times `d_eye / d_light`, the ratio of the
/// distance from the D vertex to the lens to the length of the light-side chain from x_e
/// through its specular vertices to that D vertex, so that the image point moves about as
/// far as under a lens perturbation. The ratio lo / hi, and so the log-uniform density's
/// normalisation, does not depend on the path.
pub fn caustic_angles(
    width: u32,
    height: u32,
    rad_per_pixel: f32,
    d_eye: f64,
    d_light: f64,
) -> LogUniform {
    let r = lens_radii(width, height);
    let k = (rad_per_pixel as f64 * d_eye / d_light) as f32;
    LogUniform {
        lo: r.lo * k,
        hi: r.hi * k,
    }
}

/// Multi-chain perturbation turn angles: 1e-4 to 0.1 degrees (Mitsuba 0.6's
/// `MultiChainPerturbation`), in radians, not scaled by the path.
pub const MULTI_CHAIN_ANGLES: LogUniform = LogUniform {
    lo: 1e-4 * std::f32::consts::PI / 180.0,
    hi: 0.1 * std::f32::consts::PI / 180.0,
};

/// The angle between two unit vectors, in f64 by atan2 (acos of an f32 dot product cannot
/// resolve 1e-6 rad).
pub fn angle_between(a: glam::DVec3, b: glam::DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

/// Veach's five mutations, and the fused chain's primary-sample step.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mutation {
    Bidirectional,
    Lens,
    Caustic,
    MultiChain,
    LensSubpath,
    /// A Kelemen step in mmlt's primary sample space, taken from the path through the
    /// inverse mappings (`--mode fused`; see [`super::pss`]).
    PrimarySample,
    /// Jakob and Marschner's manifold perturbation of E S* D S+ (D|L) (see
    /// [`super::manifold`]).
    Manifold,
}

impl Mutation {
    /// How many there are: the length of every per-mutation array.
    pub const COUNT: usize = 7;

    pub const ALL: [Mutation; Mutation::COUNT] = [
        Mutation::Bidirectional,
        Mutation::Lens,
        Mutation::Caustic,
        Mutation::MultiChain,
        Mutation::LensSubpath,
        Mutation::PrimarySample,
        Mutation::Manifold,
    ];

    /// Veach's own mutations (the default mixture has these and the manifold perturbation).
    pub const VEACH: [Mutation; 5] = [
        Mutation::Bidirectional,
        Mutation::Lens,
        Mutation::Caustic,
        Mutation::MultiChain,
        Mutation::LensSubpath,
    ];

    /// The mutation's place in [`Mutation::ALL`] (the declaration order), for per-mutation
    /// arrays: no search on the chain's hot path.
    pub fn index(self) -> usize {
        self as usize
    }

    /// The name used by `--mutations`.
    pub fn name(self) -> &'static str {
        match self {
            Mutation::Bidirectional => "bidir",
            Mutation::Lens => "lens",
            Mutation::Caustic => "caustic",
            Mutation::MultiChain => "multichain",
            Mutation::LensSubpath => "lenssubpath",
            Mutation::PrimarySample => "pss",
            Mutation::Manifold => "manifold",
        }
    }
}

/// What decides, beside the mixture, which paths a mutation applies to: passed to every
/// [`super::mutator::Mutator`]'s `applies` and `suitable`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct MutatorOptions {
    /// The manifold perturbation may treat a rough conductor or dielectric as specular,
    /// with a probability from its roughness (`--manifold-glossy`; see
    /// [`super::manifold`]).
    pub manifold_glossy: bool,
    /// Which ends the manifold perturbation starts from (`--manifold-start`).
    pub manifold_start: ManifoldStart,
}

/// Where the manifold perturbation moves a path from (Mitsuba 0.6 perturbs at either end).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize, clap::ValueEnum)]
#[serde(rename_all = "lowercase")]
pub enum ManifoldStart {
    /// The raster point: E S* D S+ (D|L), the light-side chain walked.
    Eye,
    /// The direction leaving the light: L S* D S+ (D|E), the eye-side chain walked to a
    /// fixed diffuse vertex or to the lens.
    Light,
    /// Either, each of those the path has equally likely: the default, measured best
    /// (papers/manifold.md, "The light end first").
    #[default]
    Both,
}

impl ManifoldStart {
    /// Does it start from the eye (from the light)?
    pub fn eye(self) -> bool {
        self != ManifoldStart::Light
    }
    pub fn light(self) -> bool {
        self != ManifoldStart::Eye
    }
}

/// `--mutations`' default ([`MutationMix::default`]).
pub const DEFAULT_MUTATIONS: &str =
    "bidir=0.4,lens=0.2,caustic=0.2,multichain=0.1,lenssubpath=0.1,manifold=0.05";

/// Fixed selection probabilities, one per mutation; they never depend on the current path
/// (a mutation that does not apply to it is a rejection), which keeps detailed balance.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct MutationMix {
    pub p: [f32; Mutation::COUNT],
}

impl Default for MutationMix {
    /// bidir 0.4, lens 0.2, caustic 0.2, multichain 0.1, lenssubpath 0.1, manifold 0.05
    /// (normalised; no primary-sample steps: `veach` is the path-space chain alone). The
    /// manifold perturbation's 0.05 is measured in `papers/manifold.md`: 60x veach's
    /// efficiency where E S+ D S+ L transport carries the image, a tie elsewhere.
    fn default() -> Self {
        Self::parse(DEFAULT_MUTATIONS).expect("the default mixture parses")
    }
}

/// A `--mutations` value that cannot be used.
#[derive(Clone, Debug, PartialEq)]
pub struct MixError(pub String);

impl fmt::Display for MixError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl MutationMix {
    /// Parse `name=weight,...` (weights need not sum to one; unnamed mutations get 0).
    pub fn parse(s: &str) -> Result<Self, MixError> {
        let mut p = [0.0f32; Mutation::COUNT];
        for item in s.split(',').map(str::trim).filter(|i| !i.is_empty()) {
            let (name, w) = item
                .split_once('=')
                .ok_or_else(|| MixError(format!("'{item}': expected NAME=WEIGHT")))?;
            let i = Mutation::ALL
                .iter()
                .position(|m| m.name() == name.trim())
                .ok_or_else(|| {
                    MixError(format!(
                        "unknown mutation '{}' (bidir, lens, caustic, multichain, lenssubpath, pss, manifold)",
                        name.trim()
                    ))
                })?;
            let w: f32 = w
                .trim()
                .parse()
                .map_err(|_| MixError(format!("'{item}': weight is not a number")))?;
            if !(w >= 0.0) || !w.is_finite() {
                return Err(MixError(format!("'{item}': weight must be >= 0")));
            }
            p[i] = w;
        }
        Self { p }.normalised()
    }

    fn normalised(mut self) -> Result<Self, MixError> {
        let sum: f32 = self.p.iter().sum();
        if !(sum > 0.0) {
            return Err(MixError("every mutation has weight 0".into()));
        }
        for x in &mut self.p {
            *x /= sum;
        }
        Ok(self)
    }

    /// Switch off the mutations `applies` rejects for the whole scene (once, at start) and
    /// renormalise the rest; returns the new mix and the names switched off.
    pub fn restricted(
        &self,
        applies: impl Fn(Mutation) -> bool,
    ) -> Result<(Self, Vec<&'static str>), MixError> {
        let mut out = *self;
        let mut off = Vec::new();
        for (i, m) in Mutation::ALL.iter().enumerate() {
            if out.p[i] > 0.0 && !applies(*m) {
                out.p[i] = 0.0;
                off.push(m.name());
            }
        }
        Ok((out.normalised()?, off))
    }

    pub fn prob(&self, m: Mutation) -> f32 {
        self.p[m.index()]
    }

    /// The fused chain's mixture: a primary-sample step with probability `pss`, this
    /// mixture's other mutations in their proportions with 1 - pss (`--fused-mix`).
    pub fn fused(&self, pss: f32) -> Result<Self, MixError> {
        if !(0.0..=1.0).contains(&pss) {
            return Err(MixError(format!("--fused-mix {pss}: not in [0, 1]")));
        }
        let i = Mutation::PrimarySample.index();
        let rest: f32 = (0..Mutation::COUNT)
            .filter(|&k| k != i)
            .map(|k| self.p[k])
            .sum();
        let mut out = *self;
        for k in 0..Mutation::COUNT {
            out.p[k] = if k == i {
                pss
            } else if rest > 0.0 {
                self.p[k] / rest * (1.0 - pss)
            } else {
                0.0
            };
        }
        out.normalised()
    }

    /// Pick a mutation with `u` in [0, 1).
    pub fn sample(&self, u: f32) -> Mutation {
        let mut acc = 0.0;
        let mut last = Mutation::Bidirectional;
        for (i, m) in Mutation::ALL.iter().enumerate() {
            if self.p[i] > 0.0 {
                last = *m;
                acc += self.p[i];
                if u < acc {
                    return *m;
                }
            }
        }
        last
    }
}

//! Shared machinery of the BSDF test batteries (`tests/bsdf.rs`, `tests/microfacet.rs`):
//! seeded variates, Pearson chi-square goodness of fit on equal-solid-angle sphere grids,
//! Monte Carlo means with standard errors, and surfaces with tilted shading normals.
#![allow(dead_code)]

use glam::{Vec2, Vec3};
use mlt::bsdf::{Bsdf, SurfaceBsdf};
use mlt::color::Rgb;
use mlt::geometry::Frame;
use rand::{Rng, SeedableRng};
use rand_xoshiro::Xoshiro256PlusPlus;
use std::f64::consts::PI;

/// Significance level of each chi-square test: the test fails when p < ALPHA.
pub const ALPHA: f64 = 1e-3;
/// Monte Carlo estimates must lie within this many standard errors of their expected value
/// (two-sided normal tail of ~7e-6 per check).
pub const N_SE: f64 = 4.5;
/// The largest `f32` below 1: as the lobe variable `uc` it selects refraction unless F = 1.
pub const UC_TRANSMIT: f32 = 1.0 - f32::EPSILON / 2.0;
/// Index of refraction used by most dielectric tests (glass).
pub const GLASS: f32 = 1.5;

// ---------------------------------------------------------------------------------------------
// Random numbers and directions
// ---------------------------------------------------------------------------------------------

/// A seeded stream of uniform variates.
pub struct Uniform(pub Xoshiro256PlusPlus);

impl Uniform {
    pub fn new(seed: u64) -> Self {
        Self(Xoshiro256PlusPlus::seed_from_u64(seed))
    }

    /// Uniform in [0, 1) with 24 random bits, so every value is exact in `f32`.
    pub fn f32(&mut self) -> f32 {
        (self.0.next_u64() >> 40) as f32 * (1.0 / (1u32 << 24) as f32)
    }

    /// Uniform in [0, 1) with 53 random bits.
    pub fn f64(&mut self) -> f64 {
        (self.0.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    pub fn vec2(&mut self) -> Vec2 {
        Vec2::new(self.f32(), self.f32())
    }

    /// A uniformly distributed unit vector (density 1 / 4 pi in solid angle).
    pub fn sphere(&mut self) -> Vec3 {
        let z = 1.0 - 2.0 * self.f64();
        dir64(z, 2.0 * PI * self.f64())
    }
}

/// The unit vector with polar cosine `cos_theta` and azimuth `phi` about +z.
pub fn dir64(cos_theta: f64, phi: f64) -> Vec3 {
    let sin_theta = (1.0 - cos_theta * cos_theta).max(0.0).sqrt();
    Vec3::new(
        (sin_theta * phi.cos()) as f32,
        (sin_theta * phi.sin()) as f32,
        cos_theta as f32,
    )
    .normalize()
}

pub fn dir(cos_theta: f32, phi: f32) -> Vec3 {
    dir64(f64::from(cos_theta), f64::from(phi))
}

/// The local frame, z = +z.
pub fn identity_frame() -> Frame {
    Frame {
        s: Vec3::X,
        t: Vec3::Y,
        n: Vec3::Z,
    }
}

/// A surface with geometric normal `ng` whose shading normal is tilted from it by `tilt`
/// radians, towards azimuth `azimuth` in `Frame::from_z(ng)`.
pub fn tilted(bsdf: Bsdf, ng: Vec3, tilt: f32, azimuth: f32) -> SurfaceBsdf {
    let ng = ng.normalize();
    let g = Frame::from_z(ng);
    let ns = g.to_world(Vec3::new(
        tilt.sin() * azimuth.cos(),
        tilt.sin() * azimuth.sin(),
        tilt.cos(),
    ));
    SurfaceBsdf {
        bsdf,
        shading: Frame::from_z(ns.normalize()),
        ng,
        one_sided: false,
    }
}

/// The geometric normal used by the shading-normal tests: deliberately not an axis.
pub fn test_ng() -> Vec3 {
    Vec3::new(0.3, -0.2, 0.9).normalize()
}

pub fn assert_rel_eq(a: f32, b: f32, rel: f32, what: &str) {
    let scale = a.abs().max(b.abs());
    assert!(
        (a - b).abs() <= rel * scale,
        "{what}: {a} != {b} (relative tolerance {rel})"
    );
}

pub fn assert_rgb_rel_eq(a: Rgb, b: Rgb, rel: f32, what: &str) {
    for (x, y) in a.to_array().into_iter().zip(b.to_array()) {
        assert_rel_eq(x, y, rel, what);
    }
}

// ---------------------------------------------------------------------------------------------
// Statistics
// ---------------------------------------------------------------------------------------------

/// ln Gamma(x) for x > 0 (Lanczos approximation, Numerical Recipes `gammln`; |error| < 2e-10).
pub fn ln_gamma(x: f64) -> f64 {
    const COF: [f64; 6] = [
        76.180_091_729_471_46,
        -86.505_320_329_416_77,
        24.014_098_240_830_91,
        -1.231_739_572_450_155,
        0.120_865_097_386_617_9e-2,
        -0.539_523_938_495_3e-5,
    ];
    let tmp = x + 5.5;
    let tmp = tmp - (x + 0.5) * tmp.ln();
    let mut ser = 1.000_000_000_190_015;
    let mut y = x;
    for c in COF {
        y += 1.0;
        ser += c / y;
    }
    -tmp + (2.506_628_274_631_000_5 * ser / x).ln()
}

/// Regularised upper incomplete gamma function Q(a, x) (series for x < a + 1, Lentz's
/// continued fraction otherwise; Numerical Recipes `gammq`).
pub fn gamma_q(a: f64, x: f64) -> f64 {
    assert!(a > 0.0 && x >= 0.0);
    if x == 0.0 {
        return 1.0;
    }
    let prefactor = (-x + a * x.ln() - ln_gamma(a)).exp();
    if x < a + 1.0 {
        let (mut ap, mut del) = (a, 1.0 / a);
        let mut sum = del;
        for _ in 0..10_000 {
            ap += 1.0;
            del *= x / ap;
            sum += del;
            if del.abs() < sum.abs() * 1e-15 {
                break;
            }
        }
        (1.0 - sum * prefactor).max(0.0)
    } else {
        const TINY: f64 = 1e-300;
        let mut b = x + 1.0 - a;
        let mut c = 1.0 / TINY;
        let mut d = 1.0 / b;
        let mut h = d;
        for i in 1..10_000 {
            let an = -f64::from(i) * (f64::from(i) - a);
            b += 2.0;
            d = an * d + b;
            if d.abs() < TINY {
                d = TINY;
            }
            c = b + an / c;
            if c.abs() < TINY {
                c = TINY;
            }
            d = 1.0 / d;
            let del = d * c;
            h *= del;
            if (del - 1.0).abs() < 1e-15 {
                break;
            }
        }
        prefactor * h
    }
}

/// Upper tail probability of the chi-square distribution with `dof` degrees of freedom.
pub fn chi_square_sf(statistic: f64, dof: usize) -> f64 {
    gamma_q(dof as f64 / 2.0, statistic / 2.0)
}

/// Cells whose expected count is below this are pooled (the usual validity rule of Pearson's
/// test).
pub const MIN_EXPECTED: f64 = 5.0;

/// The outcome of a Pearson chi-square goodness-of-fit test.
pub struct ChiSquare {
    pub statistic: f64,
    pub dof: usize,
    pub p_value: f64,
    /// Number of cells that were merged into pooled groups.
    pub pooled_cells: usize,
}

impl std::fmt::Display for ChiSquare {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "chi^2 = {:.1} with {} dof, p = {:.3e} ({} cells pooled)",
            self.statistic, self.dof, self.p_value, self.pooled_cells
        )
    }
}

/// Pearson's test of `observed` counts against `expected` counts. Cells are sorted by
/// expected count and the small ones merged greedily until every group expects at least
/// [`MIN_EXPECTED`]; a cell expecting nothing that nevertheless received samples therefore
/// still contributes (through its group).
pub fn chi_square(observed: &[u64], expected: &[f64]) -> ChiSquare {
    assert_eq!(observed.len(), expected.len());
    let mut order: Vec<usize> = (0..observed.len()).collect();
    order.sort_by(|&a, &b| expected[a].total_cmp(&expected[b]));
    let mut groups: Vec<(f64, f64)> = Vec::new();
    let (mut obs, mut exp, mut cells) = (0.0, 0.0, 0usize);
    let mut pooled_cells = 0;
    for i in order {
        obs += observed[i] as f64;
        exp += expected[i];
        cells += 1;
        if exp >= MIN_EXPECTED {
            groups.push((obs, exp));
            if cells > 1 {
                pooled_cells += cells;
            }
            (obs, exp, cells) = (0.0, 0.0, 0);
        }
    }
    if cells > 0 {
        // Only possible when the total expectation of the tail is below MIN_EXPECTED.
        let last = groups
            .last_mut()
            .expect("at least one group expects 5 samples");
        last.0 += obs;
        last.1 += exp;
        pooled_cells += cells;
    }
    let statistic: f64 = groups.iter().map(|&(o, e)| (o - e) * (o - e) / e).sum();
    let dof = groups.len() - 1;
    ChiSquare {
        statistic,
        dof,
        p_value: chi_square_sf(statistic, dof),
        pooled_cells,
    }
}

/// Mean and standard error of the mean of a stream of samples (Welford's algorithm).
#[derive(Default, Clone, Copy, Debug)]
pub struct MeanVar {
    pub n: u64,
    pub mean: f64,
    pub m2: f64,
}

impl MeanVar {
    pub fn push(&mut self, x: f64) {
        self.n += 1;
        let d = x - self.mean;
        self.mean += d / self.n as f64;
        self.m2 += d * (x - self.mean);
    }

    pub fn std_error(&self) -> f64 {
        (self.m2 / (self.n - 1) as f64 / self.n as f64).sqrt()
    }

    /// Asserts that the mean is within [`N_SE`] standard errors (plus `slack`, for
    /// deterministic rounding) of `expected`.
    pub fn assert_mean(&self, expected: f64, slack: f64, what: &str) {
        let tol = N_SE * self.std_error() + slack;
        assert!(
            (self.mean - expected).abs() <= tol,
            "{what}: mean {} (SE {:.3e}, n {}) differs from {expected} by more than {tol:.3e}",
            self.mean,
            self.std_error(),
            self.n
        );
    }
}

/// Per-channel [`MeanVar`] of colours.
#[derive(Default, Clone, Copy, Debug)]
pub struct RgbMeanVar(pub [MeanVar; 3]);

impl RgbMeanVar {
    pub fn push(&mut self, c: Rgb) {
        for (acc, x) in self.0.iter_mut().zip(c.to_array()) {
            acc.push(f64::from(x));
        }
    }

    pub fn assert_mean(&self, expected: Rgb, slack: f64, what: &str) {
        for (acc, e) in self.0.iter().zip(expected.to_array()) {
            acc.assert_mean(f64::from(e), slack, what);
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Sphere grids: histograms of sampled directions and integrals of densities
// ---------------------------------------------------------------------------------------------

/// A partition of the sphere into `nz x nphi` cells of equal solid angle (equal steps in
/// cos theta over [-1, 1] and in phi over [0, 2 pi)) about the z axis of `frame`.
pub struct SphereGrid {
    pub frame: Frame,
    pub nz: usize,
    pub nphi: usize,
}

impl SphereGrid {
    pub fn new(frame: Frame) -> Self {
        Self {
            frame,
            nz: 20,
            nphi: 20,
        }
    }

    pub fn cells(&self) -> usize {
        self.nz * self.nphi
    }

    pub fn cell_of(&self, w: Vec3) -> usize {
        let l = self.frame.to_local(w);
        let z = f64::from(l.z).clamp(-1.0, 1.0);
        let iz = (((z + 1.0) * 0.5 * self.nz as f64) as usize).min(self.nz - 1);
        let phi = f64::from(l.y).atan2(f64::from(l.x)).rem_euclid(2.0 * PI);
        let ip = ((phi / (2.0 * PI) * self.nphi as f64) as usize).min(self.nphi - 1);
        iz * self.nphi + ip
    }

    /// The integral of `density` (solid-angle measure) over each cell, by the midpoint rule on
    /// a `sub x sub` grid of (cos theta, phi) inside every cell (d omega = d cos theta d phi).
    pub fn integrate(&self, sub: usize, density: impl Fn(Vec3) -> f64) -> Vec<f64> {
        let dz = 2.0 / (self.nz * sub) as f64;
        let dphi = 2.0 * PI / (self.nphi * sub) as f64;
        let mut out = vec![0.0; self.cells()];
        for iz in 0..self.nz * sub {
            let z = -1.0 + (iz as f64 + 0.5) * dz;
            for ip in 0..self.nphi * sub {
                let phi = (ip as f64 + 0.5) * dphi;
                let w = self.frame.to_world(dir64(z, phi)).normalize();
                out[(iz / sub) * self.nphi + ip / sub] += density(w) * dz * dphi;
            }
        }
        out
    }

    /// The integral of `density` over the whole sphere.
    pub fn integrate_sphere(&self, sub: usize, density: impl Fn(Vec3) -> f64) -> f64 {
        self.integrate(sub, density).iter().sum()
    }
}

/// Sub-grid resolution used to integrate densities over chi-square cells.
pub const SUB: usize = 12;

/// Draws `n` directions from `sample` and tests them against `pdf` with Pearson's test on
/// `grid`. Lost samples (`None`) form one more cell, expected to hold the probability mass
/// that `pdf` does not account for.
pub fn sampling_chi_square(
    grid: &SphereGrid,
    n: usize,
    seed: u64,
    sample: impl FnMut(&mut Uniform) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f64,
) -> ChiSquare {
    sampling_chi_square_sub(grid, SUB, n, seed, sample, pdf)
}

/// [`sampling_chi_square`] with `sub x sub` quadrature points per cell, for densities that
/// are peaked or cut by discontinuities (the midpoint rule converges slowly across them).
pub fn sampling_chi_square_sub(
    grid: &SphereGrid,
    sub: usize,
    n: usize,
    seed: u64,
    mut sample: impl FnMut(&mut Uniform) -> Option<Vec3>,
    pdf: impl Fn(Vec3) -> f64,
) -> ChiSquare {
    let mut rng = Uniform::new(seed);
    let mut observed = vec![0u64; grid.cells() + 1];
    for _ in 0..n {
        match sample(&mut rng) {
            Some(w) => {
                assert!(
                    (w.length() - 1.0).abs() < 1e-5 && w.is_finite(),
                    "sampled direction {w} is not a unit vector"
                );
                observed[grid.cell_of(w)] += 1;
            }
            None => observed[grid.cells()] += 1,
        }
    }
    let mut expected: Vec<f64> = grid
        .integrate(sub, pdf)
        .into_iter()
        .map(|p| p * n as f64)
        .collect();
    let covered: f64 = expected.iter().sum();
    expected.push((n as f64 - covered).max(0.0));
    chi_square(&observed, &expected)
}

pub fn assert_fits(result: &ChiSquare, what: &str) {
    assert!(
        result.dof >= 20,
        "{what}: too few cells for a meaningful test: {result}"
    );
    assert!(
        result.p_value >= ALPHA,
        "{what}: sampling does not match pdf: {result} (alpha {ALPHA})"
    );
}

/// [`assert_fits`] for one of `family` tests run together: the significance level is divided
/// among them (Bonferroni), so that the family as a whole fails by chance with probability
/// [`ALPHA`] at most.
pub fn assert_fits_in_family(result: &ChiSquare, family: usize, what: &str) {
    assert!(
        result.dof >= 20,
        "{what}: too few cells for a meaningful test: {result}"
    );
    let alpha = ALPHA / family as f64;
    assert!(
        result.p_value >= alpha,
        "{what}: sampling does not match pdf: {result} (alpha {alpha:.1e} of {family} tests)"
    );
}

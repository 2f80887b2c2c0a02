//! Comparing renders with the shared scenes' references (`tests/shared_scenes.rs`): block
//! grids, the noise of our renders and of the references, and the pixels a test-sized BDPT
//! render cannot be judged on (seen through a delta surface), with the path tracer that
//! judges those instead.

use glam::Vec2;
use mlt::image_io::Image;
use mlt::path::Counters;
use mlt::pt;
use mlt::sampler::{Independent, Sampler, Stream};
use mlt::scene::Scene;
use rayon::prelude::*;
use std::path::PathBuf;

/// A grid of `nx` x `ny` equal blocks tiling a `w`-pixel-wide image, over the pixels `keep`
/// says.
pub struct Grid {
    pub w: usize,
    pub nx: usize,
    pub ny: usize,
    /// Block width and height in pixels.
    pub bw: usize,
    pub bh: usize,
    pub keep: Vec<bool>,
    /// Kept pixels per block.
    pub count: Vec<usize>,
}

impl Grid {
    pub fn new(w: usize, h: usize, (nx, ny): (usize, usize), keep: Vec<bool>) -> Self {
        assert!(
            w.is_multiple_of(nx) && h.is_multiple_of(ny),
            "{nx}x{ny} blocks do not tile {w}x{h}"
        );
        let mut g = Self {
            w,
            nx,
            ny,
            bw: w / nx,
            bh: h / ny,
            keep,
            count: Vec::new(),
        };
        let mut count = vec![0; nx * ny];
        for i in (0..w * h).filter(|&i| g.keep[i]) {
            count[g.block_of(i)] += 1;
        }
        g.count = count;
        g
    }
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }
    pub fn block_of(&self, pixel: usize) -> usize {
        let (px, py) = (pixel % self.w, pixel / self.w);
        (py / self.bh) * self.nx + px / self.bw
    }
    /// Blocks with at least one pixel kept.
    pub fn used(&self) -> impl Iterator<Item = usize> + '_ {
        (0..self.len()).filter(|&i| self.count[i] > 0)
    }
    /// Means over the kept pixels of each block (row by row, top first) of per-pixel values
    /// `v`; 0 for a block with none.
    pub fn means(&self, v: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.len()];
        for (i, x) in v.iter().enumerate() {
            if self.keep[i] {
                out[self.block_of(i)] += x;
            }
        }
        for (m, &n) in out.iter_mut().zip(&self.count) {
            *m /= n.max(1) as f64;
        }
        out
    }
    /// The mean over all kept pixels of per-block values `m` (block means) or, for
    /// `squared`, the variance of that mean from per-block variances `m`.
    pub fn combine(&self, m: &[f64], squared: bool) -> f64 {
        let total: usize = self.count.iter().sum();
        let s: f64 = self
            .used()
            .map(|i| {
                let n = self.count[i] as f64;
                if squared { n * n * m[i] } else { n * m[i] }
            })
            .sum();
        let t = total as f64;
        if squared { s / (t * t) } else { s / t }
    }
    /// Per-channel means over the blocks.
    pub fn rgb_means(&self, img: &Image) -> Vec<[f64; 3]> {
        let ch: Vec<Vec<f64>> = (0..3)
            .map(|c| {
                let v: Vec<f64> = img.pixels.iter().map(|p| p.to_array()[c] as f64).collect();
                self.means(&v)
            })
            .collect();
        (0..self.len())
            .map(|i| [ch[0][i], ch[1][i], ch[2][i]])
            .collect()
    }
}

/// Per-block noise of the average (A + B) / 2 of two independent renders.
///
/// Pixel differences d = A - B have mean zero and variance 2 var(A), and pixels are
/// independent with the box filter (a camera sample lands in one pixel; light-tracing splats
/// of different samples are independent), so the mean of a block of n pixels has
/// var((A + B) / 2) = sum(var A) / (2 n^2), estimated by sum(d^2) / (4 n^2): n degrees of
/// freedom per block, where the difference of the two block means alone gives one. Those
/// block differences then test the estimate: `chi2` is their mean squared ratio to the
/// predicted sigma, about 1 when it is right; if they show more noise than predicted
/// (correlated pixels), every sigma is scaled up by sqrt(chi2), never down.
pub struct Noise {
    /// Variance of each block's mean luminance of the average (absolute).
    pub var: Vec<f64>,
    pub chi2: f64,
}

pub fn noise(a: &[f64], b: &[f64], grid: &Grid) -> Noise {
    let d2: Vec<f64> = a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).collect();
    // Variance of one render's block mean: sum(d^2) / (2 n^2) = mean(d^2) / (2 n).
    let var_one: Vec<f64> = grid
        .means(&d2)
        .iter()
        .zip(&grid.count)
        .map(|(m, &n)| m / (2.0 * n.max(1) as f64))
        .collect();
    let (ma, mb) = (grid.means(a), grid.means(b));
    let tested: Vec<usize> = grid.used().filter(|&i| var_one[i] > 0.0).collect();
    let chi2 = if tested.is_empty() {
        1.0
    } else {
        tested
            .iter()
            .map(|&i| (ma[i] - mb[i]).powi(2) / (2.0 * var_one[i]))
            .sum::<f64>()
            / tested.len() as f64
    };
    let var = var_one.iter().map(|v| v * chi2.max(1.0) / 2.0).collect();
    Noise { var, chi2 }
}

/// Per-block variance of the reference's own block mean (absolute luminance), estimated
/// from its full-resolution pixels in the block's footprint: the reference is a Monte Carlo
/// render too, and where it is unconverged (fireflies from paths its path tracer finds
/// only by chance) its noise belongs in the tolerance. Pixels two apart are independent
/// under its tent filter of radius one pixel, so E[(p(x) - p(x+2))^2] = 2 var(p) where the
/// image is smooth; the tent makes var(p) about 0.44 of a box-filtered pixel's ((2/3)^2 in
/// two dimensions), whose n-pixel block mean has variance var / n. Image gradients only
/// add to the estimate (a weaker test at sharp edges, never a stricter one).
pub fn reference_noise(full: &Image, f: usize, grid: &Grid) -> Vec<f64> {
    let (fw, fh) = (full.width, full.height);
    let mut sum = vec![0.0f64; grid.len()];
    let mut count = vec![0usize; grid.len()];
    for y in 0..fh {
        for x in 0..fw - 2 {
            let ours = (y / f) * grid.w + x / f;
            if !grid.keep[ours] || !grid.keep[(y / f) * grid.w + (x + 2) / f] {
                continue;
            }
            let d = full.at(x, y).luminance() as f64 - full.at(x + 2, y).luminance() as f64;
            let b = grid.block_of(ours);
            sum[b] += d * d;
            count[b] += 1;
        }
    }
    (0..grid.len())
        .map(|b| {
            let var_px = sum[b] / (2.0 * count[b].max(1) as f64);
            // n full-resolution pixels per block; var of a box pixel = var_px / 0.44.
            let n = (grid.count[b] * f * f).max(1) as f64;
            var_px / 0.44 / n
        })
        .collect()
}

pub fn ratios(a: [f64; 3], b: [f64; 3]) -> String {
    format!(
        "R {:.3} G {:.3} B {:.3}",
        a[0] / b[0],
        a[1] / b[1],
        a[2] / b[2]
    )
}

/// `MLT_TEST_DUMP`: the folder to write images to, if set.
pub fn dump_dir() -> Option<PathBuf> {
    let v = std::env::var_os("MLT_TEST_DUMP")?;
    let d = if v.is_empty() || v == "1" {
        std::env::temp_dir().join("mlt-shared-scenes")
    } else {
        PathBuf::from(v)
    };
    std::fs::create_dir_all(&d).expect("MLT_TEST_DUMP folder can be created");
    Some(d)
}

/// Per pixel of `scene`'s film: does any of `k` x `k` stratified camera rays through the
/// pixel's square first hit a delta BSDF (a smooth dielectric or mirror)? Such pixels see a
/// surface through (or in) the delta surface, which is where BDPT has no strategy for
/// E S D S+ L paths but the camera walk happening upon the light (s = 0), and a test-sized
/// render is then short of them almost every time (see `tests/shared_scenes.rs`).
pub fn through_delta(scene: &Scene, k: u32) -> Vec<bool> {
    let (w, h) = (scene.camera.width, scene.camera.height);
    (0..w * h)
        .into_par_iter()
        .map(|i| {
            let (x, y) = ((i % w) as f32, (i / w) as f32);
            (0..k * k).any(|j| {
                let u = Vec2::new((j % k) as f32 + 0.5, (j / k) as f32 + 0.5) / k as f32;
                let ray = scene
                    .camera
                    .generate_ray(Vec2::new(x, y) + u, Vec2::splat(0.5));
                scene
                    .intersect(&ray)
                    .is_some_and(|hit| scene.bsdf(&hit).is_delta())
            })
        })
        .collect()
}

/// Path tracing of single pixels: for each pixel index of `pixels` (row-major on `scene`'s
/// film), `n` samples uniform over its square (the box filter) at most `max_depth` bounces;
/// returns the mean luminance of each pixel and the variance of that mean (the samples'
/// variance over `n`). Samples are seeded by pixel and index, so the result does not depend
/// on the thread count.
pub fn pt_pixels(scene: &Scene, pixels: &[usize], n: u64, max_depth: u32) -> Vec<(f64, f64)> {
    pixels
        .par_iter()
        .map(|&p| {
            let w = scene.camera.width as usize;
            let corner = Vec2::new((p % w) as f32, (p / w) as f32);
            let mut c = Counters::default();
            let (mut s1, mut s2) = (0.0f64, 0.0f64);
            for i in 0..n {
                let mut s = Independent::new(17, p as u64, i);
                s.start_stream(Stream::Camera);
                let ray = scene.camera.generate_ray(corner + s.next_2d(), s.next_2d());
                let l = pt::radiance(scene, ray, &mut s, max_depth, &mut c);
                assert!(l.is_valid(), "non-finite pt sample at pixel {p}");
                let v = f64::from(l.luminance());
                s1 += v;
                s2 += v * v;
            }
            let m = s1 / n as f64;
            let var = (s2 / n as f64 - m * m).max(0.0) / (n as f64 - 1.0);
            (m, var)
        })
        .collect()
}

/// Two renders (different seeds) of a shared scene's own `scene.xml` by Mitsuba 3's path
/// tracer, made by `tests/data/mitsuba3_render.py` at one test size with the box filter:
/// a second reference where the scene's `reference.exr` (rendered by Tungsten from the
/// author's original scene files) is not a render of the XML. Two seeds give its noise the
/// way two of our renders give ours ([`noise`]).
#[derive(Clone, Copy, Debug)]
pub struct Mitsuba3 {
    /// File names in `tests/data`.
    pub files: [&'static str; 2],
    pub spp: u32,
    /// Mitsuba's `max_depth`: path edges, our bounces + 1.
    pub max_depth: u32,
}

impl Mitsuba3 {
    /// The two renders, checked to be `w` x `h`.
    pub fn load(&self, w: usize, h: usize) -> [Image; 2] {
        self.files.map(|name| {
            let p = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
                .join("tests/data")
                .join(name);
            let img = mlt::image_io::read_exr(&p).unwrap_or_else(|e| panic!("{e:#}"));
            assert_eq!(
                (img.width, img.height),
                (w, h),
                "{}: rendered for another size",
                p.display()
            );
            img
        })
    }
}

/// veach-ajar by Mitsuba 3.9.1 (`scalar_rgb`, `path`) at 80 x 45: its glass teapot and the
/// wall around its painting differ from the reference, and agree with us.
pub const VEACH_AJAR_MITSUBA3: Mitsuba3 = Mitsuba3 {
    files: ["veach-ajar-mitsuba3-s1.exr", "veach-ajar-mitsuba3-s2.exr"],
    spp: 32768,
    max_depth: 12,
};

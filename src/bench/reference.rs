//! A scene's reference for the bench: the mean r = (a + b) / 2 of two independent renders
//! (halves), with the noise it adds to every relMSE measured against it.
//!
//! For an image x independent of r, E[(x - r)^2] = E[(x - E r)^2] + Var(r), so relMSE
//! against a noisy reference reads high by mean over pixels and channels of
//! Var(r) / (r^2 + 0.01). Two independent halves with equal expectations give the unbiased
//! per-pixel estimate Var(r) = E[(a - b)^2] / 4 (whatever their variances:
//! E[(a - b)^2] / 4 = (Var a + Var b) / 4); [`Reference::noise`] is that mean, and the
//! bench subtracts it ([`Reference::corrected`]). r also sits in the denominator, which
//! leaves an excess second order in r's relative noise per pixel: small where the
//! reference is good, not in its dark or firefly pixels, which is what the
//! reference-limited mark is for. With one image (`--reference SCENE=R.exr`) the noise is
//! unknown and nothing is subtracted.
//!
//! Where references come from, first match wins: `--reference SCENE=A.exr[,B.exr]`;
//! `--reference-dir DIR` holding `LABEL-WxH.a.exr` and `LABEL-WxH.b.exr` (the bench writes
//! every reference it uses that way into `OUT/references/`, so committing one is a copy);
//! else `--reference-mode` (default bdpt) renders the halves with seeds of their own for
//! `--reference-factor` times the largest budget in all, cached in `OUT/cache/` under
//! [`super::cache::key`]. `--reference-check MODE` renders a second mode the same way and
//! reports how far it is from the reference beyond both noises (a converged, unbiased pair
//! gives an excess near zero).

use super::cache;
use super::{BenchConfig, BenchError, ModeSpec};
use crate::image_io::{self, Image};
use crate::render;
use crate::scene::Scene;
use std::path::{Path, PathBuf};
use std::time::Instant;

/// Seeds of rendered references: apart from the bench seeds (0..), so their noise is
/// independent of every run's; the second half takes the next seed, a check the two after.
pub const REFERENCE_SEED: u64 = 0x5EF_E7E7CE;

/// How a reference was made, written beside it as `LABEL-WxH.json`.
#[derive(Clone, Debug, Default, serde::Serialize, serde::Deserialize)]
pub struct Provenance {
    /// `mlt render` equivalent of each half (mode with parameters, seed, seconds).
    pub mode: String,
    pub seeds: Vec<u64>,
    pub seconds: Vec<f64>,
    pub spp: Vec<u32>,
    pub width: usize,
    pub height: usize,
    pub max_depth: u32,
    /// Mean of Var(r) / (r^2 + 0.01): what the reference adds to every relMSE.
    pub noise: Option<f64>,
    pub check: Option<Check>,
    /// The mean luminance each half is scaled to where it is used (the halves are kept as
    /// rendered): the check's, when the reference is by a Metropolis mode and the check by
    /// pt or bdpt. Such a render's scale is one estimate b of the image's total, its least
    /// precise figure (door-ajar's veach reference came out 4% dark against 720 s of bdpt,
    /// whose mean is good to under 0.1%); [`scale_target`] says when it applies.
    #[serde(default)]
    pub scale_to: Option<f64>,
    /// The bench command that made it, and the renderer's version.
    pub command: String,
    pub version: String,
}

/// A second mode's render against the reference.
#[derive(Clone, Debug, serde::Serialize, serde::Deserialize)]
pub struct Check {
    pub mode: String,
    pub seconds: f64,
    /// relMSE of the check's mean against the reference, raw.
    pub relmse: f64,
    /// The check's own noise, estimated from its two halves like the reference's.
    pub noise: f64,
    /// What the two noises leave of `relmse`: an estimate of the squared difference of the
    /// two modes' expectations (their bias against each other), mean over pixels and
    /// channels of (c_1 - a)(c_2 - b) / (r^2 + 0.01) for check halves c_1, c_2 and
    /// reference halves a, b (four independent images, so the mean of each product is the
    /// squared difference), with its standard error from the spread over pixels (an
    /// underestimate where neighbouring pixels correlate). Near zero, within a few standard
    /// errors, when both converge to the same image.
    pub excess: f64,
    #[serde(default)]
    pub excess_se: f64,
    /// Mean luminance of the check over the reference's as rendered (before any
    /// [`Provenance::scale_to`]: with a Metropolis reference, the error of its b). `relmse`
    /// and `excess` are against the reference as used, so they judge where the energy
    /// lands, not the scale.
    pub mean_ratio: f64,
    /// Mean luminance of each one's second half over its first: the spread of a global scale
    /// (an MLT mode's normaliser b is one number per render), which the pixel-spread
    /// `excess_se` cannot see. A `mean_ratio` off 1 by no more than these spreads is
    /// normalisation noise, not bias.
    #[serde(default)]
    pub halves_ratio: [f64; 2],
}

/// The reference of one scene at the bench's resolution.
pub struct Reference {
    pub image: Image,
    /// Mean over pixels and channels of Var(r) / (r^2 + 0.01); `None` for a single image.
    pub noise: Option<f64>,
    pub provenance: Provenance,
    /// Where it came from, for the report.
    pub note: String,
}

impl Reference {
    /// relMSE with the reference's share taken out: `relmse - noise`, but never below a
    /// twentieth of `relmse` (a run as good as the reference cannot be measured by it), with
    /// whether the reference's share is half the figure or more (the report marks such rows
    /// "reference-limited": what remains is then as much the correction's error as the
    /// image's, the noisy r in the denominator leaving a second-order excess).
    pub fn corrected(&self, relmse: f64) -> (f64, bool) {
        match self.noise {
            None => (relmse, false),
            Some(n) => ((relmse - n).max(relmse / 20.0), n >= 0.5 * relmse),
        }
    }
}

/// The mean of two halves, and the noise estimate of that mean.
pub fn combine(a: &Image, b: &Image) -> Result<(Image, f64), String> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(format!(
            "halves differ in size: {}x{} and {}x{}",
            a.width, a.height, b.width, b.height
        ));
    }
    let mut pixels = Vec::with_capacity(a.pixels.len());
    let mut noise = 0.0f64;
    for (p, q) in a.pixels.iter().zip(&b.pixels) {
        let (pa, qa) = (p.to_array(), q.to_array());
        let mut m = [0.0f32; 3];
        for c in 0..3 {
            let (x, y) = (pa[c] as f64, qa[c] as f64);
            let r = 0.5 * (x + y);
            m[c] = r as f32;
            noise += 0.25 * (x - y) * (x - y) / (r * r + 0.01);
        }
        pixels.push(crate::color::Rgb::new(m[0], m[1], m[2]));
    }
    let n = (3 * a.pixels.len()).max(1) as f64;
    Ok((Image::new(a.width, a.height, pixels), noise / n))
}

/// The squared difference of two modes' expectations from two independent halves of each
/// ([`Check::excess`]): the mean over pixels and channels of (c_1 - a)(c_2 - b) /
/// (r^2 + 0.01), and its standard error over pixels.
/// The noisy r in the denominator adds terms of second order, the largest about
/// 2 D Var(a) / (r^2 + 0.01)^2 per pixel for a difference D (the test derives them).
pub fn cross_bias(reference: [&Image; 2], check: [&Image; 2], r: &Image) -> (f64, f64) {
    let (mut sum, mut sq, mut n) = (0.0f64, 0.0f64, 0usize);
    for i in 0..r.pixels.len() {
        let [a, b] = reference.map(|h| h.pixels[i].to_array());
        let [c1, c2] = check.map(|h| h.pixels[i].to_array());
        let rr = r.pixels[i].to_array();
        for k in 0..3 {
            let v = (c1[k] as f64 - a[k] as f64) * (c2[k] as f64 - b[k] as f64)
                / ((rr[k] as f64).powi(2) + 0.01);
            sum += v;
            sq += v * v;
            n += 1;
        }
    }
    let n = n.max(1) as f64;
    let m = sum / n;
    let var = (sq / n - m * m).max(0.0) * n / (n - 1.0).max(1.0);
    (m, (var / n).sqrt())
}

/// Mean luminance of `b` over `a`'s.
fn halves_ratio(a: &Image, b: &Image) -> f64 {
    luminance(b) / luminance(a).max(1e-300)
}

fn luminance(img: &Image) -> f64 {
    img.mean().luminance() as f64
}

/// The mean luminance a reference's halves are scaled to ([`Provenance::scale_to`]): the
/// recorded one, or, for a reference by a Metropolis mode cross-checked by pt or bdpt whose
/// provenance predates the field, the check's mean as recorded (`mean_ratio` times the
/// halves' mean). `None`: the halves are used as they are.
pub fn scale_target(p: &Provenance, a: &Image, b: &Image) -> Option<f64> {
    if p.scale_to.is_some() {
        return p.scale_to;
    }
    let metropolis = |label: &str| {
        super::modes::parse_modes(label)
            .ok()
            .and_then(|m| m.first().map(|s| s.mode.is_metropolis()))
    };
    let check = p.check.as_ref()?;
    match (metropolis(&p.mode), metropolis(&check.mode)) {
        (Some(true), Some(false)) => Some(check.mean_ratio * 0.5 * (luminance(a) + luminance(b))),
        _ => None,
    }
}

/// The halves as used: each scaled to mean luminance `target` when there is one.
fn scaled(halves: [&Image; 2], target: Option<f64>) -> [Image; 2] {
    halves.map(|h| match target {
        Some(t) if luminance(h) > 0.0 => {
            let k = (t / luminance(h)) as f32;
            Image::new(h.width, h.height, h.pixels.iter().map(|&p| p * k).collect())
        }
        _ => h.clone(),
    })
}

/// The file stem under which a reference of `label` at `w` x `h` is kept.
pub fn stem(label: &str, w: usize, h: usize) -> String {
    format!("{label}-{w}x{h}")
}

fn read(path: &Path, w: usize, h: usize) -> Result<Image, BenchError> {
    let img = image_io::read_exr(path).map_err(|e| BenchError::Input(format!("{e:#}")))?;
    image_io::fit_reference(w, h, img)
        .map_err(|e| BenchError::Input(format!("{}: {e}", path.display())))
}

/// Write the reference's halves and provenance as `DIR/STEM.{a,b}.exr` and `DIR/STEM.json`.
fn save(dir: &Path, stem: &str, a: &Image, b: &Image, p: &Provenance) -> Result<(), BenchError> {
    let fail = |e: anyhow::Error| BenchError::Failed(format!("{e:#}"));
    std::fs::create_dir_all(dir)
        .map_err(|e| BenchError::Failed(format!("{}: cannot create: {e}", dir.display())))?;
    image_io::write_exr(&dir.join(format!("{stem}.a.exr")), a, &[]).map_err(fail)?;
    image_io::write_exr(&dir.join(format!("{stem}.b.exr")), b, &[]).map_err(fail)?;
    let json = serde_json::to_string_pretty(p).expect("provenance serialises");
    image_io::write_atomically(&dir.join(format!("{stem}.json")), |t| {
        Ok(std::fs::write(t, json)?)
    })
    .map_err(fail)
}

/// The reference of halves `a` and `b` (their mean and its noise, after the scaling of
/// [`scale_target`]), also written as they are, with the provenance, to `OUT/references/`
/// under `stem` so that it can be committed as it is.
fn adopt(
    cfg: &BenchConfig,
    stem: &str,
    a: &Image,
    b: &Image,
    mut provenance: Provenance,
    note: impl FnOnce(&Provenance) -> String,
) -> Result<Reference, BenchError> {
    if (a.width, a.height) != (b.width, b.height) {
        return Err(BenchError::Input(format!(
            "reference halves differ in size: {}x{} and {}x{}",
            a.width, a.height, b.width, b.height
        )));
    }
    provenance.scale_to = scale_target(&provenance, a, b);
    let [sa, sb] = scaled([a, b], provenance.scale_to);
    let (image, noise) = combine(&sa, &sb).map_err(BenchError::Input)?;
    provenance.noise = Some(noise);
    save(&cfg.out.join("references"), stem, a, b, &provenance)?;
    Ok(Reference {
        image,
        noise: Some(noise),
        note: note(&provenance),
        provenance,
    })
}

/// Halves found in `dir` under `stem`, with their provenance if it is there.
fn from_dir(
    dir: &Path,
    stem: &str,
    w: usize,
    h: usize,
) -> Result<Option<(Image, Image, Provenance)>, BenchError> {
    let (pa, pb) = (
        dir.join(format!("{stem}.a.exr")),
        dir.join(format!("{stem}.b.exr")),
    );
    if !pa.is_file() || !pb.is_file() {
        return Ok(None);
    }
    let p = std::fs::read_to_string(dir.join(format!("{stem}.json")))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .unwrap_or_default();
    Ok(Some((read(&pa, w, h)?, read(&pb, w, h)?, p)))
}

/// A committed reference from the path of its first half, `DIR/STEM.a.exr` (with
/// `STEM.b.exr` and `STEM.json` beside it): the halves fitted to `w` x `h`, scaled as the
/// bench scales them ([`scale_target`]) and combined, with their noise, so that an image
/// from anywhere (another renderer's, say) is measured as the bench measures its runs.
pub fn committed(first_half: &Path, w: usize, h: usize) -> Result<Reference, BenchError> {
    let name = first_half
        .file_name()
        .map(|n| n.to_string_lossy().into_owned());
    let stem = name
        .as_deref()
        .and_then(|n| n.strip_suffix(".a.exr"))
        .ok_or_else(|| {
            BenchError::Input(format!(
                "{}: not a reference's first half (STEM.a.exr)",
                first_half.display()
            ))
        })?;
    let dir = first_half.parent().unwrap_or(Path::new("."));
    let Some((a, b, p)) = from_dir(dir, stem, w, h)? else {
        return Err(BenchError::Input(format!(
            "{}: no second half {stem}.b.exr beside it",
            first_half.display()
        )));
    };
    let scale_to = scale_target(&p, &a, &b);
    let [sa, sb] = scaled([&a, &b], scale_to);
    let (image, noise) = combine(&sa, &sb).map_err(BenchError::Input)?;
    Ok(Reference {
        image,
        noise: Some(noise),
        note: describe(&p),
        provenance: p,
    })
}

/// The two halves of `spec` rendered for `seconds` in all, from `seed` and `seed + 1`.
fn render_halves(
    scene: &Scene,
    spec: &ModeSpec,
    seed: u64,
    seconds: f64,
    cfg: &BenchConfig,
    pool: &rayon::ThreadPool,
    progress: &dyn Fn(&str),
) -> Result<[(Image, f64, u32); 2], BenchError> {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let half = |k: u64| -> Result<(Image, f64, u32), BenchError> {
        progress(&format!(
            "{} half {} ({:.0} s)",
            spec.label(),
            k + 1,
            seconds / 2.0
        ));
        let s = spec.settings(&scene.defaults, seed + k, seconds / 2.0, cfg.threads)?;
        let t0 = Instant::now();
        let out = pool
            .install(|| render::render(scene, &s, &|_, _| {}))
            .map_err(|e| BenchError::Failed(format!("reference: {e}")))?;
        if out.interrupted {
            return Err(BenchError::Failed("interrupted".into()));
        }
        Ok((
            Image::new(w, h, out.pixels),
            t0.elapsed().as_secs_f64(),
            out.spp_done,
        ))
    };
    Ok([half(0)?, half(1)?])
}

/// The scene's reference at its bench resolution; what it renders is announced through
/// `progress`. Every reference used is also written to `OUT/references/`.
pub fn reference(
    cfg: &BenchConfig,
    label: &str,
    path: &Path,
    scene: &Scene,
    pool: &rayon::ThreadPool,
    progress: &dyn Fn(&str),
) -> Result<Reference, BenchError> {
    let (w, h) = (scene.camera.width as usize, scene.camera.height as usize);
    let stem = stem(label, w, h);
    let given = cfg
        .references
        .iter()
        .find(|(k, _)| k == label || path.to_string_lossy() == k.as_str());
    if let Some((_, files)) = given {
        let images: Vec<Image> = files
            .iter()
            .map(|f| read(f, w, h))
            .collect::<Result<_, _>>()?;
        let names: Vec<String> = files.iter().map(|f| format!("`{}`", f.display())).collect();
        let note = format!("given: {}", names.join(" and "));
        return match images.as_slice() {
            [a, b] => {
                let provenance = Provenance {
                    mode: note.clone(),
                    ..Provenance::default()
                };
                adopt(cfg, &stem, a, b, provenance, |_| note)
            }
            _ => Ok(Reference {
                image: images.into_iter().next().expect("one file at least"),
                noise: None,
                provenance: Provenance::default(),
                note: format!("{note} (one image: its noise is not estimated)"),
            }),
        };
    }
    if let Some(dir) = &cfg.reference_dir
        && let Some((a, b, p)) = from_dir(dir, &stem, w, h)?
    {
        return adopt(cfg, &stem, &a, &b, p, |p| {
            format!("`{}/{stem}.{{a,b}}.exr` ({})", dir.display(), describe(p))
        });
    }
    let seconds = cfg.reference_factor * cfg.times.last().expect("validated");
    let spec = &cfg.reference_mode;
    let s = spec.settings(&scene.defaults, REFERENCE_SEED, seconds, cfg.threads)?;
    let key = cache::key(&scene.inputs, &s, scene.camera.width, scene.camera.height)
        .map_err(|e| BenchError::Input(e.to_string()))?;
    let check_key = cfg
        .reference_check
        .as_ref()
        .map(|c| c.label())
        .unwrap_or_default();
    let cache_dir = cfg.out.join("cache");
    let cached = format!("{label}-{key}");
    if let Some((a, b, p)) = from_dir(&cache_dir, &cached, w, h)?
        && p.check.as_ref().map(|c| c.mode.clone()).unwrap_or_default() == check_key
    {
        return adopt(cfg, &stem, &a, &b, p, |p| {
            format!("{}; cached in `cache/{cached}.*`", describe(p))
        });
    }
    let halves = render_halves(scene, spec, REFERENCE_SEED, seconds, cfg, pool, progress)?;
    let raw = [&halves[0].0, &halves[1].0];
    let checked = match &cfg.reference_check {
        None => None,
        Some(c) => Some((
            c,
            render_halves(scene, c, REFERENCE_SEED + 2, seconds, cfg, pool, progress)?,
        )),
    };
    let scale_to = checked
        .as_ref()
        .filter(|(c, _)| spec.mode.is_metropolis() && !c.mode.is_metropolis())
        .map(|(_, ch)| 0.5 * (luminance(&ch[0].0) + luminance(&ch[1].0)));
    let used = scaled(raw, scale_to);
    let (image, noise) = combine(&used[0], &used[1]).map_err(BenchError::Failed)?;
    let check = match checked {
        None => None,
        Some((c, ch)) => {
            let (mean, cnoise) = combine(&ch[0].0, &ch[1].0).map_err(BenchError::Failed)?;
            let cmp = image_io::compare(&mean, &image)
                .map_err(|e| BenchError::Failed(format!("{e:#}")))?;
            let (excess, excess_se) =
                cross_bias([&used[0], &used[1]], [&ch[0].0, &ch[1].0], &image);
            let rendered_mean = 0.5 * (luminance(raw[0]) + luminance(raw[1]));
            Some(Check {
                mode: c.label(),
                seconds: ch[0].1 + ch[1].1,
                relmse: cmp.relmse,
                noise: cnoise,
                excess,
                excess_se,
                mean_ratio: luminance(&mean) / rendered_mean.max(1e-300),
                halves_ratio: [
                    halves_ratio(&halves[0].0, &halves[1].0),
                    halves_ratio(&ch[0].0, &ch[1].0),
                ],
            })
        }
    };
    let provenance = Provenance {
        mode: spec.label(),
        seeds: vec![REFERENCE_SEED, REFERENCE_SEED + 1],
        seconds: halves.iter().map(|x| x.1).collect(),
        spp: halves.iter().map(|x| x.2).collect(),
        width: w,
        height: h,
        max_depth: scene.defaults.max_depth,
        noise: Some(noise),
        check,
        scale_to,
        command: cfg.command_line.clone(),
        version: env!("CARGO_PKG_VERSION").into(),
    };
    save(&cache_dir, &cached, &halves[0].0, &halves[1].0, &provenance)?;
    adopt(cfg, &stem, &halves[0].0, &halves[1].0, provenance, describe)
}

/// One line on how a reference was made and how good it is.
pub fn describe(p: &Provenance) -> String {
    if p.seeds.is_empty() {
        return format!(
            "{} (noise {})",
            p.mode,
            p.noise.map_or("unknown".into(), |n| format!("{n:.2e}"))
        );
    }
    let mut s = format!(
        "{} at {}x{}, max depth {}, two halves (seeds {:#x}, {:#x}; {:.0} s and {:.0} s; {} and {} spp); its noise adds {} to every relMSE",
        p.mode,
        p.width,
        p.height,
        p.max_depth,
        p.seeds[0],
        p.seeds.get(1).copied().unwrap_or(0),
        p.seconds.first().copied().unwrap_or(0.0),
        p.seconds.get(1).copied().unwrap_or(0.0),
        p.spp.first().copied().unwrap_or(0),
        p.spp.get(1).copied().unwrap_or(0),
        p.noise
            .map_or("an unknown amount".into(), |n| format!("{n:.2e}"))
    );
    if let Some(c) = &p.check {
        // A provenance from before the halves' ratios were recorded has zeros there.
        let halves = if c.halves_ratio[0] > 0.0 {
            format!(
                " (second half over first: reference {:.4}x, check {:.4}x)",
                c.halves_ratio[0], c.halves_ratio[1]
            )
        } else {
            String::new()
        };
        s.push_str(&format!(
            "; cross-checked by {} ({:.0} s): relMSE {:.2e} against it, of which the two modes' difference (beyond both noises) is {:.2e} +- {:.1e} (pixel spread), mean luminance {:.4}x{halves}",
            c.mode, c.seconds, c.relmse, c.excess, c.excess_se, c.mean_ratio
        ));
        if let Some(t) = p.scale_to {
            s.push_str(&format!(
                "; each half scaled to the check's mean luminance {t:.4} (a Metropolis render's scale is its one estimate b)"
            ));
        }
    }
    s
}

/// `A.exr[,B.exr]` as paths (the value of `--reference SCENE=...`).
pub fn parse_files(text: &str) -> Vec<PathBuf> {
    text.split(',')
        .filter(|s| !s.is_empty())
        .map(PathBuf::from)
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::color::Rgb;
    use rand::{Rng, SeedableRng};

    fn image(v: impl Fn(usize) -> f32, n: usize) -> Image {
        Image::new(n, 1, (0..n).map(|i| Rgb::splat(v(i))).collect())
    }

    #[test]
    fn combine_averages_and_estimates_the_noise_of_the_mean() {
        // a = 0.6, b = 0.4 everywhere: r = 0.5, Var(r) estimate (0.2)^2 / 4 = 0.01,
        // over r^2 + 0.01 = 0.26.
        let (r, noise) = combine(&image(|_| 0.6, 4), &image(|_| 0.4, 4)).unwrap();
        assert!(r.pixels.iter().all(|p| (p.g - 0.5).abs() < 1e-7));
        assert!((noise - 0.01 / 0.26).abs() < 1e-7, "{noise}");
        assert!(combine(&image(|_| 0.6, 4), &image(|_| 0.4, 3)).is_err());
    }

    /// The correction takes out what the reference's noise adds, and only that: an image
    /// with noise sd 0.05 against a reference made of two halves with sd 0.05 each (so the
    /// reference's own sd is 0.035) reads raw about (0.05^2 + 0.035^2) / (r^2 + 0.01), 1.5x
    /// the truth, and corrected 0.05^2 / (r^2 + 0.01). What remains is second order in the
    /// reference's relative noise (the noisy r in the denominator: about 3 sigma_r^2 / r^2,
    /// under 0.5% here). Gaussian noise from a fixed seed; with 200,000 pixels the sampling
    /// error of either figure is under 1%, so 2% fails a correction off by a tenth (or one
    /// that forgets the 1/4 in (a - b)^2 / 4, which doubles it). A reference four times as
    /// noisy is flagged as limiting the figure.
    #[test]
    fn corrected_relmse_is_the_image_error_alone() {
        let mut rng = rand_xoshiro::Xoshiro256PlusPlus::seed_from_u64(11);
        let mut normal = move || {
            let mut unit = || (rng.next_u64() >> 11) as f64 / (1u64 << 53) as f64;
            let (u1, u2) = (1.0 - unit(), unit());
            ((-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()) as f32
        };
        let n = 200_000;
        let truth = 1.0f32;
        let mut draw = |sd: f32| -> Image {
            Image::new(
                n,
                1,
                (0..n).map(|_| Rgb::splat(truth + sd * normal())).collect(),
            )
        };
        let reference = |a: &Image, b: &Image| {
            let (image, noise) = combine(a, b).unwrap();
            Reference {
                image,
                noise: Some(noise),
                provenance: Provenance::default(),
                note: String::new(),
            }
        };
        let (a, b, x) = (draw(0.05), draw(0.05), draw(0.05));
        let (a4, b4) = (draw(0.2), draw(0.2));
        let want = 0.05f64.powi(2) / ((truth * truth) as f64 + 0.01);
        let reference4 = reference(&a4, &b4);
        let reference = reference(&a, &b);
        let raw = image_io::compare(&x, &reference.image).unwrap().relmse;
        let (corrected, limited) = reference.corrected(raw);
        assert!(
            raw > 1.4 * want,
            "the reference's noise adds half: {raw} vs {want}"
        );
        assert!(
            (corrected / want - 1.0).abs() < 0.02,
            "{corrected} vs {want}"
        );
        assert!(!limited);
        let raw4 = image_io::compare(&x, &reference4.image).unwrap().relmse;
        let (corrected4, limited4) = reference4.corrected(raw4);
        assert!(
            limited4,
            "a reference with 8x the image's variance limits the figure"
        );
        assert!(
            corrected4 < raw4 / 3.0,
            "and most of it is taken out: {corrected4}"
        );
        // The cross-check: halves of a mode converging to 1.1 against the reference's
        // (converging to 1) estimate the squared difference D^2 = 0.01 over r^2 + 0.01, plus
        // what the noisy r in the denominator adds: to second order, with reference halves
        // of variance s^2 = 0.05^2 each, E = (D^2 (1 + 3 s^2 / 2) + 2 D s^2 / 1.01) / 1.01
        // = 1.0428e-2 (the D s^2 term is the denominator's correlation with a and b). It
        // must come out within 1.5% of that (the pixels' sampling error is 0.3%); reusing
        // one half in both factors, (c1 - a)(c1 - b), adds Var(c1) / 1.01 = 2.5e-3 and
        // fails. Halves of a mode converging to 1 give zero within 4 standard errors.
        let (c1, c2) = (draw(0.05), draw(0.05));
        let shift = |img: &Image, d: f32| {
            Image::new(
                n,
                1,
                img.pixels.iter().map(|p| Rgb::splat(p.g + d)).collect(),
            )
        };
        let refs = [&a, &b];
        let (biased, _) = cross_bias(refs, [&shift(&c1, 0.1), &shift(&c2, 0.1)], &reference.image);
        let (same, se) = cross_bias(refs, [&c1, &c2], &reference.image);
        let (d, s2) = (0.1f64, 0.05f64 * 0.05);
        let want_bias = (d * d * (1.0 + 1.5 * s2) + 2.0 * d * s2 / 1.01) / 1.01;
        assert!(
            (biased / want_bias - 1.0).abs() < 0.015,
            "{biased} vs {want_bias}"
        );
        // The channels here are copies, so the pixel-spread se is sqrt(3) too small.
        let se = se * 3f64.sqrt();
        assert!(
            same.abs() < 4.0 * se && se < 0.05 * want_bias,
            "{same} +- {se}"
        );
        let (one, _) = Reference {
            noise: None,
            ..reference
        }
        .corrected(raw);
        assert_eq!(one, raw, "no halves, nothing taken out");
    }

    /// A Metropolis reference checked by pt or bdpt takes the check's scale, each half on
    /// its own: halves 0.5 and 0.52 (two renders' b off by 4%) whose check read 1.04x their
    /// mean both become 1.04 x 0.51, so their difference, and the noise estimate, is what
    /// the shapes differ by (here nothing). One factor for both halves would keep the 4% in
    /// the noise; no scaling would keep the reference 4% dark. A recorded target wins; a
    /// bdpt reference, or one checked by another Metropolis mode, is used as it is.
    #[test]
    fn metropolis_references_take_the_check_scale() {
        let check = |mode: &str| Check {
            mode: mode.into(),
            seconds: 1.0,
            relmse: 0.0,
            noise: 0.0,
            excess: 0.0,
            excess_se: 0.0,
            mean_ratio: 1.04,
            halves_ratio: [1.04, 1.0],
        };
        let p = |mode: &str, by: &str| Provenance {
            mode: mode.into(),
            check: Some(check(by)),
            ..Provenance::default()
        };
        let (a, b) = (image(|_| 0.5, 4), image(|_| 0.52, 4));
        let t = scale_target(&p("veach", "bdpt"), &a, &b).expect("veach checked by bdpt");
        assert!((t - 1.04 * 0.51).abs() < 1e-6, "{t}");
        let [sa, sb] = scaled([&a, &b], Some(t));
        let (r, noise) = combine(&sa, &sb).unwrap();
        assert!(noise < 1e-12, "{noise}");
        assert!((luminance(&r) - t).abs() < 1e-6);
        let t2 = scale_target(&p("pssmlt:large-step=0.1", "pt"), &a, &b);
        assert!(t2.is_some_and(|t2| (t2 - t).abs() < 1e-12));
        for (mode, by) in [("bdpt", "pt"), ("veach", "pssmlt"), ("given: `x`", "pt")] {
            assert_eq!(scale_target(&p(mode, by), &a, &b), None, "{mode} by {by}");
        }
        let recorded = Provenance {
            scale_to: Some(0.7),
            ..p("veach", "bdpt")
        };
        assert_eq!(scale_target(&recorded, &a, &b), Some(0.7));
        assert_eq!(scaled([&a, &b], None)[1].pixels, b.pixels);
        // A provenance written before the field reads as unscaled until derived.
        let old: Provenance = serde_json::from_str(r#"{"mode": "veach", "seeds": [], "seconds": [], "spp": [], "width": 4, "height": 1, "max_depth": 5, "noise": null, "check": null, "command": "", "version": ""}"#).unwrap();
        assert_eq!(old.scale_to, None);
    }
}

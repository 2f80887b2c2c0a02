//! Image files: EXR (linear, f32), PFM and PNG previews written atomically, EXR and PFM
//! read, and the error metrics of `mlt compare`.

use crate::color::{Rgb, linear_to_srgb};
use anyhow::{Context, Result, bail};
use std::path::Path;

/// A linear RGB image, row-major, top row first.
#[derive(Clone, Debug)]
pub struct Image {
    pub width: usize,
    pub height: usize,
    pub pixels: Vec<Rgb>,
}

impl Image {
    pub fn new(width: usize, height: usize, pixels: Vec<Rgb>) -> Self {
        assert_eq!(width * height, pixels.len());
        Self {
            width,
            height,
            pixels,
        }
    }

    pub fn at(&self, x: usize, y: usize) -> Rgb {
        self.pixels[y * self.width + x]
    }

    /// Average over `f` x `f` blocks (sizes must divide evenly).
    pub fn downsample(&self, f: usize) -> Image {
        let (w, h) = (self.width / f, self.height / f);
        let mut out = vec![Rgb::ZERO; w * h];
        for y in 0..h {
            for x in 0..w {
                let mut s = Rgb::ZERO;
                for dy in 0..f {
                    for dx in 0..f {
                        s += self.at(x * f + dx, y * f + dy);
                    }
                }
                out[y * w + x] = s / (f * f) as f32;
            }
        }
        Image::new(w, h, out)
    }

    pub fn mean(&self) -> Rgb {
        let mut s = [0.0f64; 3];
        for p in &self.pixels {
            s[0] += p.r as f64;
            s[1] += p.g as f64;
            s[2] += p.b as f64;
        }
        let n = self.pixels.len() as f64;
        Rgb::new((s[0] / n) as f32, (s[1] / n) as f32, (s[2] / n) as f32)
    }
}

/// A new, empty temporary file beside `path` (same folder, so that persisting it is a
/// rename), named `.NAME.XXXXXX.tmp`. Its mode is 0666 less the umask, as `File::create`
/// would give: tempfile's default, 0600, would carry over to the output when persisted.
fn temp_beside(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let dir = match path.parent() {
        Some(d) if !d.as_os_str().is_empty() => d,
        _ => Path::new("."),
    };
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_default();
    let prefix = format!(".{name}.");
    let mut b = tempfile::Builder::new();
    b.prefix(&prefix).suffix(".tmp");
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        b.permissions(std::fs::Permissions::from_mode(0o666));
    }
    b.tempfile_in(dir)
}

/// Write `path` whole or not at all: `write` fills a temporary file beside it, which is
/// then renamed over it (and removed if `write` fails). Every file the renderer and the
/// bench write goes through here.
pub fn write_atomically(path: &Path, write: impl FnOnce(&Path) -> Result<()>) -> Result<()> {
    let tmp = temp_beside(path).with_context(|| format!("{}: cannot write", path.display()))?;
    write(tmp.path())?;
    tmp.persist(path)
        .map_err(|e| e.error)
        .with_context(|| format!("{}: cannot write", path.display()))?;
    Ok(())
}

/// Check now that `path` can be written (so a bad `-o` fails before a long render).
pub fn check_writable(path: &Path) -> std::io::Result<()> {
    // Dropping the temporary file removes it.
    temp_beside(path).map(drop)
}

/// Write linear f32 RGB EXR with `attributes` as text header fields.
pub fn write_exr(path: &Path, img: &Image, attributes: &[(String, String)]) -> Result<()> {
    use exr::meta::attribute::{AttributeValue, Text};
    use exr::prelude::*;
    let pixels = &img.pixels;
    let w = img.width;
    let channels = SpecificChannels::rgb(|p: Vec2<usize>| {
        let c = pixels[p.y() * w + p.x()];
        (c.r, c.g, c.b)
    });
    let mut la = LayerAttributes {
        software_name: Some(Text::from("mlt")),
        ..Default::default()
    };
    for (k, v) in attributes {
        la.other.insert(
            Text::from(k.as_str()),
            AttributeValue::Text(Text::from(v.as_str())),
        );
    }
    let layer = Layer::new(
        (img.width, img.height),
        la,
        Encoding::SMALL_LOSSLESS,
        channels,
    );
    let image = exr::image::Image::from_layer(layer);
    write_atomically(path, |tmp| {
        image
            .write()
            .to_file(tmp)
            .with_context(|| format!("{}: cannot write EXR", path.display()))
    })
}

/// Tone-map for preview: clamp to [0, 1], sRGB-encode, 8 bits.
pub fn to_srgb8(img: &Image) -> image::RgbImage {
    let mut out = image::RgbImage::new(img.width as u32, img.height as u32);
    for (i, px) in out.pixels_mut().enumerate() {
        let c = img.pixels[i];
        let enc = |v: f32| (linear_to_srgb(v.clamp(0.0, 1.0)) * 255.0 + 0.5) as u8;
        *px = image::Rgb([enc(c.r), enc(c.g), enc(c.b)]);
    }
    out
}

pub fn write_png(path: &Path, img: &image::RgbImage) -> Result<()> {
    write_atomically(path, |tmp| {
        img.save_with_format(tmp, image::ImageFormat::Png)
            .with_context(|| format!("{}: cannot write PNG", path.display()))
    })
}

/// The formats `mlt render -o` writes, chosen by the file's extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// Linear f32 RGB with the render's settings as header attributes.
    Exr,
    /// Portable float map: linear f32 RGB, little-endian, bottom row first.
    Pfm,
    /// Tone-mapped 8-bit sRGB ([`to_srgb8`]).
    Png,
}

impl Format {
    /// From `path`'s extension (case-insensitive); the message names the path.
    pub fn of(path: &Path) -> std::result::Result<Format, String> {
        let ext = path
            .extension()
            .map(|e| e.to_string_lossy().to_ascii_lowercase());
        match ext.as_deref() {
            Some("exr") => Ok(Format::Exr),
            Some("pfm") => Ok(Format::Pfm),
            Some("png") => Ok(Format::Png),
            _ => Err(format!(
                "{}: unknown output format (use .exr, .pfm or .png)",
                path.display()
            )),
        }
    }
}

/// Write `img` to `path` in the format its extension names, whole or not at all.
pub fn write_image(path: &Path, img: &Image, attributes: &[(String, String)]) -> Result<()> {
    match Format::of(path).map_err(anyhow::Error::msg)? {
        Format::Exr => write_exr(path, img, attributes),
        Format::Png => write_png(path, &to_srgb8(img)),
        Format::Pfm => write_pfm(path, img),
    }
}

/// Write a portable float map (PF, three channels, scale -1: little-endian).
pub fn write_pfm(path: &Path, img: &Image) -> Result<()> {
    let mut bytes = format!("PF\n{} {}\n-1.0\n", img.width, img.height).into_bytes();
    for y in (0..img.height).rev() {
        for x in 0..img.width {
            let c = img.at(x, y);
            for v in [c.r, c.g, c.b] {
                bytes.extend_from_slice(&v.to_le_bytes());
            }
        }
    }
    write_atomically(path, |tmp| {
        std::fs::write(tmp, &bytes).with_context(|| format!("{}: cannot write PFM", path.display()))
    })
}

/// Read an image in the format its extension names: EXR ([`read_exr`]) or PFM
/// ([`read_pfm`]), the formats other renderers write linear radiance in.
pub fn read_image(path: &Path) -> Result<Image> {
    match Format::of(path) {
        Ok(Format::Pfm) => read_pfm(path),
        _ => read_exr(path),
    }
}

/// Read a portable float map: `PF` (RGB) or `Pf` (grey, into all three channels), the
/// scale's sign giving the byte order (negative: little-endian), rows bottom to top.
pub fn read_pfm(path: &Path) -> Result<Image> {
    let bytes = std::fs::read(path).with_context(|| format!("{}: cannot read", path.display()))?;
    parse_pfm(&bytes).map_err(|e| anyhow::anyhow!("{}: not a PFM image: {e}", path.display()))
}

fn parse_pfm(bytes: &[u8]) -> std::result::Result<Image, String> {
    // Four whitespace-separated header tokens, then exactly one whitespace byte.
    let mut tokens = Vec::with_capacity(4);
    let mut i = 0;
    while tokens.len() < 4 {
        while i < bytes.len() && bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        let start = i;
        while i < bytes.len() && !bytes[i].is_ascii_whitespace() {
            i += 1;
        }
        if start == i {
            return Err("header ends early".into());
        }
        tokens.push(String::from_utf8_lossy(&bytes[start..i]).into_owned());
    }
    let channels = match tokens[0].as_str() {
        "PF" => 3,
        "Pf" => 1,
        m => return Err(format!("magic {m:?}, not PF or Pf")),
    };
    let dim = |t: &str| t.parse::<usize>().map_err(|_| format!("bad size {t:?}"));
    let (w, h) = (dim(&tokens[1])?, dim(&tokens[2])?);
    let scale: f32 = tokens[3]
        .parse()
        .map_err(|_| format!("bad scale {:?}", tokens[3]))?;
    let data = bytes.get(i + 1..).unwrap_or(&[]);
    let need = w.checked_mul(h).and_then(|n| n.checked_mul(4 * channels));
    if need != Some(data.len()) {
        return Err(format!(
            "{w}x{h}x{channels} floats expected, {} bytes found",
            data.len()
        ));
    }
    let value = |k: usize| {
        let b: [u8; 4] = data[4 * k..4 * k + 4].try_into().expect("four bytes");
        if scale < 0.0 {
            f32::from_le_bytes(b)
        } else {
            f32::from_be_bytes(b)
        }
    };
    let mut px = vec![Rgb::ZERO; w * h];
    for y in 0..h {
        for x in 0..w {
            let k = ((h - 1 - y) * w + x) * channels;
            let c = if channels == 3 {
                [value(k), value(k + 1), value(k + 2)]
            } else {
                [value(k); 3]
            };
            px[y * w + x] = Rgb::new(c[0], c[1], c[2]);
        }
    }
    Ok(Image::new(w, h, px))
}

/// Read the first RGB(A) layer of an EXR file as linear RGB.
pub fn read_exr(path: &Path) -> Result<Image> {
    let img = exr::prelude::read_first_rgba_layer_from_file(
        path,
        |res, _| (res.width(), vec![Rgb::ZERO; res.width() * res.height()]),
        |(w, px): &mut (usize, Vec<Rgb>), pos, (r, g, b, _a): (f32, f32, f32, f32)| {
            px[pos.y() * *w + pos.x()] = Rgb::new(r, g, b);
        },
    )
    .with_context(|| format!("{}: cannot read EXR", path.display()))?;
    let size = img.layer_data.size;
    let (_, px) = img.layer_data.channel_data.pixels;
    Ok(Image::new(size.width(), size.height(), px))
}

/// A reference for a `width` x `height` image: itself, or box-filtered down when its size
/// is an integer multiple of that (the same factor on both sides); an error otherwise.
pub fn fit_reference(width: usize, height: usize, reference: Image) -> Result<Image> {
    if reference.width == width && reference.height == height {
        return Ok(reference);
    }
    if width > 0 && reference.width.is_multiple_of(width) {
        let f = reference.width / width;
        if reference.height == height * f {
            return Ok(reference.downsample(f));
        }
    }
    bail!(
        "reference is {}x{}, not {width}x{height} or an integer multiple of it",
        reference.width,
        reference.height
    )
}

/// The relative squared error of value `x` against reference value `r`,
/// (x - r)^2 / (r^2 + 0.01): relMSE is its mean, the heatmap shows it per pixel. The 0.01
/// keeps black reference pixels from dominating.
pub fn rel_sq_err(x: f64, r: f64) -> f64 {
    (x - r) * (x - r) / (r * r + 0.01)
}

/// Error metrics of an image against a reference (`mlt compare`).
#[derive(Clone, Debug, serde::Serialize)]
pub struct Comparison {
    pub mean: [f64; 3],
    pub reference_mean: [f64; 3],
    pub rmse: [f64; 3],
    /// mean over pixels and channels of (x - r)^2 / (r^2 + 0.01).
    pub relmse: f64,
    pub max_abs_diff: f64,
}

pub fn compare(img: &Image, reference: &Image) -> Result<Comparison> {
    if img.width != reference.width || img.height != reference.height {
        bail!(
            "image is {}x{} but the reference is {}x{}",
            img.width,
            img.height,
            reference.width,
            reference.height
        );
    }
    let n = img.pixels.len() as f64;
    let (mut mean, mut rmean, mut se) = ([0.0f64; 3], [0.0f64; 3], [0.0f64; 3]);
    let (mut rel, mut max_abs) = (0.0f64, 0.0f64);
    for (a, r) in img.pixels.iter().zip(&reference.pixels) {
        for (c, (x, y)) in a.to_array().into_iter().zip(r.to_array()).enumerate() {
            let (x, y) = (x as f64, y as f64);
            mean[c] += x;
            rmean[c] += y;
            se[c] += (x - y) * (x - y);
            rel += rel_sq_err(x, y);
            max_abs = max_abs.max((x - y).abs());
        }
    }
    Ok(Comparison {
        mean: mean.map(|v| v / n),
        reference_mean: rmean.map(|v| v / n),
        rmse: se.map(|v| (v / n).sqrt()),
        relmse: rel / (3.0 * n),
        max_abs_diff: max_abs,
    })
}

/// False-colour image of per-pixel relative squared error, log-scaled over 1e-4..1.
pub fn heatmap(img: &Image, reference: &Image) -> image::RgbImage {
    let mut out = image::RgbImage::new(img.width as u32, img.height as u32);
    for (i, px) in out.pixels_mut().enumerate() {
        let (a, r) = (img.pixels[i], reference.pixels[i]);
        let e = (a
            .to_array()
            .iter()
            .zip(r.to_array())
            .map(|(&x, y)| rel_sq_err(x as f64, y as f64))
            .sum::<f64>()
            / 3.0) as f32;
        let t = ((e.max(1e-4).log10() + 4.0) / 4.0).clamp(0.0, 1.0);
        // Black -> blue -> red -> yellow -> white.
        let ramp = [
            [0.0, 0.0, 0.0],
            [0.0, 0.0, 1.0],
            [1.0, 0.0, 0.0],
            [1.0, 1.0, 0.0],
            [1.0, 1.0, 1.0],
        ];
        let s = t * 4.0;
        let k = (s.floor() as usize).min(3);
        let f = s - k as f32;
        let c: Vec<u8> = (0..3)
            .map(|j| ((ramp[k][j] * (1.0 - f) + ramp[k + 1][j] * f) * 255.0) as u8)
            .collect();
        *px = image::Rgb([c[0], c[1], c[2]]);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A successful write replaces the file with the mode a plain create gives; a failed one
    /// leaves the old file and no temporary behind.
    #[test]
    fn writes_are_atomic_and_keep_the_usual_mode() {
        let dir = std::env::temp_dir().join(format!("mlt-atomic-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("out.txt");
        write_atomically(&path, |t| Ok(std::fs::write(t, "one")?)).unwrap();
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "one");
        let failed = write_atomically(&path, |t| {
            std::fs::write(t, "half")?;
            bail!("stopped")
        });
        assert!(failed.is_err());
        assert_eq!(std::fs::read_to_string(&path).unwrap(), "one");
        let names: Vec<String> = std::fs::read_dir(&dir)
            .unwrap()
            .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
            .collect();
        assert_eq!(names, ["out.txt"], "no temporary left");
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let plain = dir.join("plain.txt");
            std::fs::write(&plain, "x").unwrap();
            let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
            assert_eq!(mode(&path), mode(&plain), "the umask's mode, not 0600");
        }
        std::fs::remove_dir_all(&dir).unwrap();
    }

    /// What `write_pfm` writes reads back exactly, top row first; a big-endian grey map
    /// (positive scale, `Pf`) reads with its rows flipped and its value in every channel;
    /// truncated or mislabelled data is an error, not a partial image.
    #[test]
    fn pfm_round_trips_and_reads_both_byte_orders() {
        let dir = std::env::temp_dir().join(format!("mlt-pfm-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let px: Vec<Rgb> = (0..6)
            .map(|i| Rgb::new(i as f32, 0.5 + i as f32, -1.0 / (1.0 + i as f32)))
            .collect();
        let img = Image::new(3, 2, px.clone());
        let path = dir.join("a.pfm");
        write_pfm(&path, &img).unwrap();
        let back = read_image(&path).unwrap();
        assert_eq!((back.width, back.height), (3, 2));
        assert_eq!(back.pixels, px);

        let mut grey = b"Pf\n2 2\n1.0\n".to_vec();
        for v in [1.0f32, 2.0, 3.0, 4.0] {
            grey.extend_from_slice(&v.to_be_bytes());
        }
        let g = parse_pfm(&grey).unwrap();
        // Stored bottom row first: 1 2 is the bottom row.
        assert_eq!(g.at(0, 0), Rgb::new(3.0, 3.0, 3.0));
        assert_eq!(g.at(1, 1), Rgb::new(2.0, 2.0, 2.0));

        assert!(
            parse_pfm(&grey[..grey.len() - 1])
                .unwrap_err()
                .contains("expected")
        );
        assert!(
            parse_pfm(b"P6\n1 1\n255\nabc")
                .unwrap_err()
                .contains("magic")
        );
        assert!(parse_pfm(b"PF\n1").unwrap_err().contains("early"));
        let err = read_pfm(&dir.join("missing.pfm")).unwrap_err().to_string();
        assert!(err.contains("missing.pfm"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

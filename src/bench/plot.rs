//! The bench's pictures: a labelled log-log plot of relMSE against time per scene (SVG,
//! [`svg`]) and a sheet of image crops with their error heatmaps (PNG).

use super::SceneResult;
use crate::image_io;
use anyhow::Result;
use std::fmt::Write as _;
use std::path::Path;

/// Line colours, one per mode in `--modes` order (matplotlib's tab10), with their names.
pub const PALETTE: [(&str, (u8, u8, u8)); 10] = [
    ("blue", (31, 119, 180)),
    ("orange", (255, 127, 14)),
    ("green", (44, 160, 44)),
    ("red", (214, 39, 40)),
    ("purple", (148, 103, 189)),
    ("brown", (140, 86, 75)),
    ("pink", (227, 119, 194)),
    ("grey", (127, 127, 127)),
    ("olive", (188, 189, 34)),
    ("cyan", (23, 190, 207)),
];

/// One mode's curve: its label, and (seconds, centre, low, high relMSE) per budget.
pub struct Curve {
    pub label: String,
    pub points: Vec<(f64, f64, f64, f64)>,
}

/// The plot's axes (time, relMSE).
pub struct Axes {
    pub x: (f64, f64),
    pub y: (f64, f64),
}

impl Axes {
    /// A box around every point of `curves`: time from 0.8x the first to 1.25x the last,
    /// relMSE over whole decades.
    pub fn around(curves: &[Curve]) -> Axes {
        let pts = curves.iter().flat_map(|c| &c.points);
        let (mut x0, mut x1, mut y0, mut y1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
        for &(t, _, lo, hi) in pts {
            x0 = x0.min(t);
            x1 = x1.max(t);
            y0 = y0.min(lo);
            y1 = y1.max(hi);
        }
        let down = |v: f64| 10f64.powf(v.max(1e-30).log10().floor());
        let up = |v: f64| 10f64.powf(v.max(1e-30).log10().ceil());
        if x0 > x1 {
            return Axes {
                x: (0.1, 10.0),
                y: (1e-3, 1.0),
            };
        }
        let y1 = up(y1 * 1.0001);
        Axes {
            x: (x0 / 1.25, x1 * 1.25),
            y: (down(y0), y1.max(down(y0) * 10.0)),
        }
    }
}

/// The frame's size in pixels, and its margins: left (tick labels and the y label), right
/// (the legend, at least: wider for long labels), top (the title), bottom (tick labels and
/// the x label).
const FRAME: (f64, f64) = (520.0, 352.0);
const MARGIN: (f64, f64, f64, f64) = (72.0, 180.0, 36.0, 52.0);

/// Where values land in the frame (both axes logarithmic).
struct Frame<'a> {
    axes: &'a Axes,
    left: f64,
    right: f64,
    top: f64,
    bottom: f64,
}

impl Frame<'_> {
    fn x(&self, t: f64) -> f64 {
        let (a, b) = (self.axes.x.0.ln(), self.axes.x.1.ln());
        self.left + (t.max(1e-300).ln() - a) / (b - a) * (self.right - self.left)
    }
    fn y(&self, v: f64) -> f64 {
        let (a, b) = (self.axes.y.0.ln(), self.axes.y.1.ln());
        self.bottom - (v.max(1e-300).ln() - a) / (b - a) * (self.bottom - self.top)
    }
}

/// The gridlines within `lo..=hi`: every decade (major) and 2x and 5x it (minor).
fn gridlines(lo: f64, hi: f64) -> Vec<(f64, bool)> {
    let mut out = Vec::new();
    let mut d = 10f64.powf(lo.log10().floor());
    while d <= hi * 1.0001 {
        for (m, major) in [(1.0, true), (2.0, false), (5.0, false)] {
            let v = d * m;
            if v >= lo * 0.9999 && v <= hi * 1.0001 {
                out.push((v, major));
            }
        }
        d *= 10.0;
    }
    out
}

/// A tick label: plain decimals from 0.001 to 99999 for time, `2e-5` style for relMSE and
/// beyond that range.
fn tick(v: f64, decimal: bool) -> String {
    let e = (v.log10() + 1e-9).floor() as i32;
    if decimal && (-3..5).contains(&e) {
        let decimals = (-e).max(0) as usize;
        format!("{v:.decimals$}")
    } else {
        let m = (v / 10f64.powi(e)).round();
        format!("{m}e{e}")
    }
}

/// `text` with XML's special characters escaped.
pub fn xml(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The plot as SVG text: `title` above, time (s) against relMSE, both logarithmic, with
/// gridlines at every decade (darker, labelled) and at 2x and 5x (lighter; labelled on the
/// time axis), a line through each curve's centres with a bar from its low to its high value
/// at each budget (the bench gives geometric means and 95% intervals over seeds),
/// and a legend of the curves' labels in their colours ([`PALETTE`], in order). Hand-written
/// rather than drawn by plotters, whose text needs system fonts: this has `<text>` elements
/// that any viewer draws with its own fonts.
pub fn svg(title: &str, curves: &[Curve], axes: &Axes) -> String {
    // About 7 px a character at 12 px sans-serif.
    let longest = curves.iter().map(|c| c.label.chars().count()).max();
    let legend = MARGIN.1.max(48.0 + 7.0 * longest.unwrap_or(0) as f64);
    let (w, h) = (MARGIN.0 + FRAME.0 + legend, MARGIN.2 + FRAME.1 + MARGIN.3);
    let f = Frame {
        axes,
        left: MARGIN.0,
        right: MARGIN.0 + FRAME.0,
        top: MARGIN.2,
        bottom: MARGIN.2 + FRAME.1,
    };
    let mut o = String::new();
    let _ = writeln!(
        o,
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="sans-serif" font-size="12">"#
    );
    let _ = writeln!(o, r#"<rect width="{w}" height="{h}" fill="white"/>"#);
    let _ = writeln!(
        o,
        r#"<text x="{:.1}" y="22" text-anchor="middle" font-size="15">{}</text>"#,
        (f.left + f.right) / 2.0,
        xml(title)
    );
    grid(&mut o, &f);
    for (i, c) in curves.iter().enumerate() {
        curve(&mut o, &f, c, i);
    }
    let _ = writeln!(
        o,
        r#"<rect x="{:.1}" y="{:.1}" width="{:.1}" height="{:.1}" fill="none" stroke="black"/>"#,
        f.left,
        f.top,
        f.right - f.left,
        f.bottom - f.top
    );
    let _ = writeln!(
        o,
        r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">time (s)</text>"#,
        (f.left + f.right) / 2.0,
        h - 12.0
    );
    let my = (f.top + f.bottom) / 2.0;
    let _ = writeln!(
        o,
        r#"<text x="16" y="{my:.1}" text-anchor="middle" transform="rotate(-90 16 {my:.1})">relMSE</text>"#
    );
    for (i, c) in curves.iter().enumerate() {
        let (r, g, b) = PALETTE[i % PALETTE.len()].1;
        let y = f.top + 8.0 + 20.0 * i as f64;
        let x = f.right + 16.0;
        let _ = writeln!(
            o,
            r#"<line x1="{x:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="rgb({r},{g},{b})" stroke-width="2"/><text x="{:.1}" y="{:.1}">{}</text>"#,
            x + 22.0,
            x + 28.0,
            y + 4.0,
            xml(&c.label)
        );
    }
    o.push_str("</svg>\n");
    o
}

/// The gridlines and their tick labels.
fn grid(o: &mut String, f: &Frame) {
    let colour = |major: bool| if major { "#b4b4b4" } else { "#e1e1e1" };
    let xs = gridlines(f.axes.x.0, f.axes.x.1);
    for &(v, major) in &xs {
        let x = f.x(v);
        let _ = writeln!(
            o,
            r#"<line x1="{x:.1}" y1="{:.1}" x2="{x:.1}" y2="{:.1}" stroke="{}"/>"#,
            f.top,
            f.bottom,
            colour(major)
        );
    }
    // Time is labelled at 1x, 2x and 5x; a range narrower than those at its two ends.
    let mut labels: Vec<f64> = xs.iter().map(|&(v, _)| v).collect();
    if labels.is_empty() {
        labels = vec![f.axes.x.0, f.axes.x.1];
    }
    for v in labels {
        let _ = writeln!(
            o,
            r#"<text x="{:.1}" y="{:.1}" text-anchor="middle">{}</text>"#,
            f.x(v),
            f.bottom + 16.0,
            tick(v, true)
        );
    }
    for (v, major) in gridlines(f.axes.y.0, f.axes.y.1) {
        let y = f.y(v);
        let _ = writeln!(
            o,
            r#"<line x1="{:.1}" y1="{y:.1}" x2="{:.1}" y2="{y:.1}" stroke="{}"/>"#,
            f.left,
            f.right,
            colour(major)
        );
        if major {
            let _ = writeln!(
                o,
                r#"<text x="{:.1}" y="{:.1}" text-anchor="end">{}</text>"#,
                f.left - 6.0,
                y + 4.0,
                tick(v, false)
            );
        }
    }
}

/// One curve: the line through the centres, a dot at each, a capped bar from low to high.
fn curve(o: &mut String, f: &Frame, c: &Curve, i: usize) {
    let (r, g, b) = PALETTE[i % PALETTE.len()].1;
    let stroke = format!(r#"stroke="rgb({r},{g},{b})" stroke-width="2""#);
    let points: Vec<String> = c
        .points
        .iter()
        .map(|&(t, m, _, _)| format!("{:.1},{:.1}", f.x(t), f.y(m)))
        .collect();
    let _ = writeln!(
        o,
        r#"<polyline points="{}" fill="none" {stroke}/>"#,
        points.join(" ")
    );
    for &(t, m, lo, hi) in &c.points {
        let (x, ylo, yhi) = (f.x(t), f.y(lo), f.y(hi));
        let _ = writeln!(
            o,
            r#"<path d="M{x:.1},{ylo:.1}V{yhi:.1}M{:.1},{ylo:.1}h8M{:.1},{yhi:.1}h8" fill="none" {stroke}/><circle cx="{x:.1}" cy="{:.1}" r="3" fill="rgb({r},{g},{b})"/>"#,
            x - 4.0,
            x - 4.0,
            f.y(m)
        );
    }
}

/// Write [`svg`] to `path`, atomically.
pub fn plot(path: &Path, title: &str, curves: &[Curve], axes: &Axes) -> Result<()> {
    let text = svg(title, curves, axes);
    image_io::write_atomically(path, |t| Ok(std::fs::write(t, text)?))
}

/// The size of the crops (central; the whole image when smaller): small, so that the sheets
/// stay small files.
pub const CROP: (u32, u32) = (80, 60);

/// The central `cw` x `ch` crop of `img` (all of it when smaller).
fn crop(img: &image::RgbImage, cw: u32, ch: u32) -> image::RgbImage {
    let (cw, ch) = (cw.min(img.width()), ch.min(img.height()));
    let (x0, y0) = ((img.width() - cw) / 2, (img.height() - ch) / 2);
    image::imageops::crop_imm(img, x0, y0, cw, ch).to_image()
}

/// A sheet of crops: columns the reference then each mode (seed 0); rows its image and its
/// error heatmap against the reference at the smallest budget, then the same at the largest.
pub fn crops(path: &Path, res: &SceneResult) -> Result<()> {
    let (cw, ch) = (CROP.0, CROP.1);
    let tiles_x = 1 + res.images.len() as u32;
    let first = crop(&image_io::to_srgb8(&res.reference.image), cw, ch);
    let (tw, th) = (first.width(), first.height());
    let gap = 4;
    let mut sheet = image::RgbImage::from_pixel(
        tiles_x * (tw + gap) - gap,
        4 * (th + gap) - gap,
        image::Rgb([255, 255, 255]),
    );
    let mut put = |tile: &image::RgbImage, col: u32, row: u32| {
        image::imageops::replace(
            &mut sheet,
            tile,
            (col * (tw + gap)) as i64,
            (row * (th + gap)) as i64,
        );
    };
    put(&first, 0, 0);
    put(&first, 0, 2);
    for (i, (_, a, b)) in res.images.iter().enumerate() {
        let col = i as u32 + 1;
        for (row, img) in [(0, a), (2, b)] {
            put(&crop(&image_io::to_srgb8(img), cw, ch), col, row);
            let heat = image_io::heatmap(img, &res.reference.image);
            put(&crop(&heat, cw, ch), col, row + 1);
        }
    }
    write_png_small(path, &sheet)
}

/// A PNG at the best compression (noisy crops compress poorly), written atomically.
fn write_png_small(path: &Path, img: &image::RgbImage) -> Result<()> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    image_io::write_atomically(path, |tmp| {
        let file = std::io::BufWriter::new(std::fs::File::create(tmp)?);
        PngEncoder::new_with_quality(file, CompressionType::Best, FilterType::Adaptive)
            .write_image(
                img,
                img.width(),
                img.height(),
                image::ExtendedColorType::Rgb8,
            )?;
        Ok(())
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ticks_read_as_numbers() {
        let t = |v: f64| (tick(v, true), tick(v, false));
        assert_eq!(t(0.5), ("0.5".into(), "5e-1".into()));
        assert_eq!(t(20.0), ("20".into(), "2e1".into()));
        assert_eq!(t(1e-3), ("0.001".into(), "1e-3".into()));
        assert_eq!(t(1e-5), ("1e-5".into(), "1e-5".into()));
        assert_eq!(xml("a<b & \"c\">"), "a&lt;b &amp; &quot;c&quot;&gt;");
    }
}

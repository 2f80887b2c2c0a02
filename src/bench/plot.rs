//! The bench's pictures: a log-log plot of relMSE against time per scene (plotters, bitmap
//! backend) and a sheet of image crops with their error heatmaps.
//!
//! The plot carries no text: plotters' text needs system fonts (or a bundled font file), so
//! the axes' ranges, the gridlines and the colour of each mode are stated in the report.

use super::SceneResult;
use crate::image_io;
use anyhow::{Result, anyhow};
use plotters::prelude::*;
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

/// One mode's curve: (seconds, mean, min, max relMSE) per budget.
pub struct Curve {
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

/// Draw `curves` (log-log, relMSE against seconds) as a 640 x 440 PNG at `path`: a line
/// through the means with a vertical bar from min to max at each budget, light grey lines
/// at every decade and at 2x and 5x.
pub fn plot(path: &Path, curves: &[Curve], axes: &Axes) -> Result<()> {
    let (w, h) = (640u32, 440u32);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        let e = |e: DrawingAreaErrorKind<_>| anyhow!("plot: {e:?}");
        root.fill(&WHITE).map_err(e)?;
        let mut chart = ChartBuilder::on(&root)
            .margin(16)
            .build_cartesian_2d(
                (axes.x.0..axes.x.1).log_scale(),
                (axes.y.0..axes.y.1).log_scale(),
            )
            .map_err(e)?;
        let grid = RGBColor(225, 225, 225);
        let major = RGBColor(180, 180, 180);
        for (lo, hi, vertical) in [(axes.x.0, axes.x.1, true), (axes.y.0, axes.y.1, false)] {
            let mut d = 10f64.powf(lo.log10().floor());
            while d <= hi * 1.0001 {
                for (m, colour) in [(1.0, major), (2.0, grid), (5.0, grid)] {
                    let v = d * m;
                    if v < lo * 0.9999 || v > hi * 1.0001 {
                        continue;
                    }
                    let line = if vertical {
                        vec![(v, axes.y.0), (v, axes.y.1)]
                    } else {
                        vec![(axes.x.0, v), (axes.x.1, v)]
                    };
                    chart
                        .draw_series(std::iter::once(PathElement::new(line, colour)))
                        .map_err(e)?;
                }
                d *= 10.0;
            }
        }
        for (i, c) in curves.iter().enumerate() {
            let (r, g, b) = PALETTE[i % PALETTE.len()].1;
            let colour = RGBColor(r, g, b);
            let style = ShapeStyle::from(&colour).stroke_width(2);
            chart
                .draw_series(LineSeries::new(
                    c.points.iter().map(|&(t, m, _, _)| (t, m)),
                    style,
                ))
                .map_err(e)?;
            for &(t, m, lo, hi) in &c.points {
                chart
                    .draw_series([
                        PathElement::new(vec![(t, lo), (t, hi)], style),
                        PathElement::new(vec![(t * 0.97, lo), (t * 1.03, lo)], style),
                        PathElement::new(vec![(t * 0.97, hi), (t * 1.03, hi)], style),
                    ])
                    .map_err(e)?;
                chart
                    .draw_series(std::iter::once(Circle::new((t, m), 3, colour.filled())))
                    .map_err(e)?;
            }
        }
        let frame = [
            (axes.x.0, axes.y.0),
            (axes.x.1, axes.y.0),
            (axes.x.1, axes.y.1),
            (axes.x.0, axes.y.1),
            (axes.x.0, axes.y.0),
        ];
        chart
            .draw_series(std::iter::once(PathElement::new(frame.to_vec(), BLACK)))
            .map_err(e)?;
        root.present().map_err(e)?;
    }
    let img = image::RgbImage::from_raw(w, h, buf).ok_or_else(|| anyhow!("plot buffer"))?;
    write_png_small(path, &img)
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
    let first = crop(&image_io::to_srgb8(&res.reference), cw, ch);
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
            let heat = image_io::heatmap(img, &res.reference);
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

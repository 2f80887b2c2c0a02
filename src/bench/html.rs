//! `report.html`: the bench's results as one page to open from disk. The plots are inline
//! SVG (axes, tick labels, legend, 95% interval bars), the tables carry the intervals and
//! the verdicts, and an image viewer compares the reference, each mode's image and their
//! error heatmaps (seed 0, largest budget), with flip (A/B toggle, key `f`) and zoom. The
//! images are PNG files beside the page in `images/`, so the page stays small; the script
//! is inline and needs no network.
//!
//! Every part a reader looks for is marked so that [`check`] (the tests, and the browser
//! check `scripts/browser-check`) can find it: `section.scene[data-scene]`,
//! `svg.plot[data-scene]`, `tr[data-mode]` per mode and budget, the viewer
//! `div.viewer[data-scene]`, and `body[data-ready]` set by the script once it has run.

use super::report;
use super::summary::{self, Summary};
use super::{BenchConfig, Row, SceneResult};
use crate::image_io::{self, write_atomically};
use anyhow::Result;
use std::fmt::Write as _;

// HTML escapes the same characters as SVG.
use super::plot::xml as esc;

/// `text` with every character but ASCII letters, digits, `-` and `.` as `_` (a mode label
/// may hold `:;=,`, a scene label anything).
fn clean(text: &str) -> String {
    text.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '-' || c == '.' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// A file name for image `what` of scene number `scene` (labels that clean to the same
/// text, `a:b` and `a;b`, still get files of their own through the numbers).
fn image_name(scene: usize, label: &str, what: &str) -> String {
    format!("images/{scene}-{}.{}.png", clean(label), clean(what))
}

const STYLE: &str = r#"
body { font: 14px/1.45 system-ui, sans-serif; margin: 2em auto; max-width: 1100px; padding: 0 1em; color: #222; }
table { border-collapse: collapse; margin: 0.5em 0 1em; }
th, td { border: 1px solid #ccc; padding: 2px 8px; text-align: right; }
th:first-child, td:first-child { text-align: left; }
tr.best td { background: #eef6ee; }
code { background: #f4f4f4; padding: 0 3px; }
section.scene { border-top: 2px solid #999; margin-top: 2em; }
.viewer .stage { overflow: auto; max-height: 640px; border: 1px solid #aaa; background: #333; }
.viewer img { image-rendering: pixelated; display: block; }
.viewer .label { font-weight: bold; margin-left: 1em; }
.verdict { font-weight: bold; }
"#;

/// The viewer's script: each viewer keeps sides A and B (images chosen in its selects), shows
/// one, flips on the button or the `f` key (the viewer under the pointer; not with a
/// modifier or in a select), zooms by powers of two (starting where the image is 320 px wide
/// or more). Written to throw on nothing the page lacks.
const SCRIPT: &str = r#"
(function () {
  var active = null;
  document.querySelectorAll('div.viewer').forEach(function (v) {
    var img = v.querySelector('img'), label = v.querySelector('.label');
    var a = v.querySelector('select.a'), b = v.querySelector('select.b');
    var side = 'a', zoom = 1;
    while (zoom < 8 && zoom * Number(v.dataset.width) < 320) { zoom *= 2; }
    function show() {
      var s = side === 'a' ? a : b;
      img.src = s.value;
      img.style.width = (zoom * Number(v.dataset.width)) + 'px';
      label.textContent = side.toUpperCase() + ': ' + s.options[s.selectedIndex].text + ' (' + zoom + 'x)';
    }
    v.querySelector('button.flip').addEventListener('click', function () { side = side === 'a' ? 'b' : 'a'; show(); });
    v.querySelectorAll('button.zoom').forEach(function (z) {
      z.addEventListener('click', function () { zoom = Number(z.dataset.zoom); show(); });
    });
    a.addEventListener('change', function () { side = 'a'; show(); });
    b.addEventListener('change', function () { side = 'b'; show(); });
    v.addEventListener('mouseenter', function () { active = v; });
    v.addEventListener('mouseleave', function () { if (active === v) { active = null; } });
    v.flip = function () { side = side === 'a' ? 'b' : 'a'; show(); };
    show();
  });
  document.addEventListener('keydown', function (e) {
    var t = e.target && e.target.tagName;
    if (e.key === 'f' && active && !e.ctrlKey && !e.metaKey && !e.altKey && t !== 'SELECT' && t !== 'INPUT') { active.flip(); }
  });
  document.body.dataset.ready = '1';
})();
"#;

/// Write `report.html` and its images into the bench's folder.
pub fn write(cfg: &BenchConfig, rows: &[Row], scenes: &[SceneResult]) -> Result<()> {
    std::fs::create_dir_all(cfg.out.join("images"))?;
    let all: Vec<_> = scenes
        .iter()
        .map(|s| (s, summary::summarise(cfg, rows, &s.label)))
        .collect();
    let mut h = String::new();
    let _ = writeln!(
        h,
        "<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n<title>mlt bench: time against error</title>\n<style>{STYLE}</style>\n</head>\n<body>"
    );
    let _ = writeln!(h, "<h1>Time against error</h1>");
    let _ = writeln!(
        h,
        "<p>Command: <code>{}</code><br>Renderer: mlt {} (commit {})</p>",
        esc(&cfg.command_line),
        env!("CARGO_PKG_VERSION"),
        esc(env!("MLT_COMMIT"))
    );
    let _ = writeln!(h, "<p>{}</p>", esc(&report::method(cfg).replace('`', "")));
    let last = *cfg.times.last().unwrap_or(&0.0);
    let _ = writeln!(
        h,
        "<h2>Headline: the verdict at {last} s</h2>\n<table class=\"headline\">\n<tr><th>scene</th><th>verdict</th><th>most efficient, in order</th></tr>"
    );
    for (s, sum) in &all {
        let v = summary::verdict_line(sum, last).unwrap_or_default();
        let order: Vec<String> = summary::ranking(sum, last)
            .iter()
            .map(|x| x.mode.clone())
            .collect();
        let _ = writeln!(
            h,
            "<tr><td><a href=\"#scene-{3}\">{0}</a></td><td>{1}</td><td>{2}</td></tr>",
            esc(&s.label),
            bold(&esc(&v)),
            esc(&order.join(" > ")),
            clean(&s.label)
        );
    }
    let _ = writeln!(h, "</table>");
    for (i, (s, sum)) in all.iter().enumerate() {
        scene(&mut h, cfg, i, s, sum)?;
    }
    let _ = writeln!(h, "<script>{SCRIPT}</script>\n</body>\n</html>");
    write_atomically(&cfg.out.join("report.html"), |t| Ok(std::fs::write(t, &h)?))
}

/// `**x**` (the markdown verdict's emphasis) as `<b>x</b>`, on escaped text.
fn bold(text: &str) -> String {
    let mut out = String::new();
    for (i, part) in text.split("**").enumerate() {
        if i % 2 == 1 {
            let _ = write!(out, "<b>{part}</b>");
        } else {
            out.push_str(part);
        }
    }
    out
}

fn scene(
    h: &mut String,
    cfg: &BenchConfig,
    index: usize,
    s: &SceneResult,
    sum: &[Vec<Summary>],
) -> Result<()> {
    let label = esc(&s.label);
    let _ = writeln!(
        h,
        "<section class=\"scene\" id=\"scene-{}\" data-scene=\"{label}\">\n<h2>{label}</h2>",
        clean(&s.label)
    );
    let _ = writeln!(
        h,
        "<p><code>{}</code> at {}x{}, max depth {}. Reference: {}.</p>",
        esc(&s.path.display().to_string()),
        s.width,
        s.height,
        s.max_depth,
        esc(&s.reference.note)
    );
    let curves = summary::curves(cfg, sum);
    let axes = super::plot::Axes::around(&curves);
    let svg = super::plot::svg(&format!("{}: relMSE against time", s.label), &curves, &axes);
    let svg = svg.replacen(
        "<svg ",
        &format!("<svg class=\"plot\" data-scene=\"{label}\" "),
        1,
    );
    let _ = writeln!(
        h,
        "<figure>{svg}<figcaption>Lines join the geometric means over seeds; bars are 95% intervals.</figcaption></figure>"
    );
    let head: Vec<String> = summary::TABLE_HEADER
        .iter()
        .map(|c| format!("<th>{c}</th>"))
        .collect();
    let _ = writeln!(h, "<table class=\"modes\">\n<tr>{}</tr>", head.concat());
    for (x, cells) in summary::table(sum) {
        let best = summary::winner_at(sum, x.budget, &x.mode);
        let tds: Vec<String> = cells
            .iter()
            .map(|c| format!("<td>{}</td>", esc(c)))
            .collect();
        let _ = writeln!(
            h,
            "<tr data-mode=\"{}\" data-budget=\"{}\"{}>{}</tr>",
            esc(&x.mode),
            x.budget,
            if best { " class=\"best\"" } else { "" },
            tds.concat()
        );
    }
    let _ = writeln!(h, "</table>\n<ul class=\"verdicts\">");
    for (b, v) in summary::verdicts(cfg, sum) {
        let _ = writeln!(
            h,
            "<li>{b} s: <span class=\"verdict\">{}</span></li>",
            bold(&esc(&v))
        );
    }
    let _ = writeln!(h, "</ul>");
    let f = summary::figures(cfg, sum);
    if !f.is_empty() {
        let last = *cfg.times.last().unwrap_or(&0.0);
        let _ = writeln!(
            h,
            "<p>Run figures at {last} s (means over seeds):</p>\n<ul class=\"diagnostics\">"
        );
        for (mode, text) in f {
            let _ = writeln!(h, "<li><b>{}</b>: {}</li>", esc(&mode), esc(&text));
        }
        let _ = writeln!(h, "</ul>");
    }
    viewer(h, cfg, index, s)?;
    for (m, seed, e) in &s.failures {
        let _ = writeln!(h, "<p>failed: {} seed {seed}: {}</p>", esc(m), esc(e));
    }
    let _ = writeln!(h, "</section>");
    Ok(())
}

/// The image viewer of one scene: the reference, each mode's seed-0 image at the largest
/// budget and its heatmap, written as PNGs; A starts on the reference, B on the first mode.
fn viewer(h: &mut String, cfg: &BenchConfig, index: usize, s: &SceneResult) -> Result<()> {
    let mut options: Vec<(String, String)> = Vec::new();
    let reference = image_name(index, &s.label, "reference");
    image_io::write_png(
        &cfg.out.join(&reference),
        &image_io::to_srgb8(&s.reference.image),
    )?;
    options.push(("reference".into(), reference));
    for (m, (spec, _, img)) in s.images.iter().enumerate() {
        let l = spec.label();
        let name = image_name(index, &s.label, &format!("{m}-{l}"));
        image_io::write_png(&cfg.out.join(&name), &image_io::to_srgb8(img))?;
        options.push((l.clone(), name));
        let heat = image_name(index, &s.label, &format!("{m}-{l}.heatmap"));
        image_io::write_png(
            &cfg.out.join(&heat),
            &image_io::heatmap(img, &s.reference.image),
        )?;
        options.push((format!("{l}: error heatmap"), heat));
    }
    let select = |class: &str, selected: usize| {
        let mut o = format!("<select class=\"{class}\">");
        for (i, (text, file)) in options.iter().enumerate() {
            let _ = write!(
                o,
                "<option value=\"{}\"{}>{}</option>",
                esc(file),
                if i == selected { " selected" } else { "" },
                esc(text)
            );
        }
        o.push_str("</select>");
        o
    };
    let last = *cfg.times.last().unwrap_or(&0.0);
    let _ = writeln!(
        h,
        "<h3>Images (seed 0, {last} s)</h3>\n<div class=\"viewer\" data-scene=\"{}\" data-width=\"{}\">\nA {} B {} <button class=\"flip\">flip A/B (f)</button> zoom <button class=\"zoom\" data-zoom=\"1\">1x</button><button class=\"zoom\" data-zoom=\"2\">2x</button><button class=\"zoom\" data-zoom=\"4\">4x</button><button class=\"zoom\" data-zoom=\"8\">8x</button><span class=\"label\"></span>\n<div class=\"stage\"><img alt=\"{} image\" src=\"{}\"></div>\n</div>",
        esc(&s.label),
        s.width,
        select("a", 0),
        select("b", 1.min(options.len() - 1)),
        esc(&s.label),
        esc(&options[0].1)
    );
    Ok(())
}

/// What a report must hold: a section, a plot and a viewer per scene, a table row per mode
/// in each section, and the script's ready mark (set in the browser). Returns every part
/// that is missing, so a test (or a script) can say what broke.
pub fn check(html: &str, scenes: &[&str], modes: &[&str]) -> Result<(), String> {
    let mut missing = Vec::new();
    if !html.contains("document.body.dataset.ready") {
        missing.push("the script".to_string());
    }
    for s in scenes {
        let s = esc(s);
        let open = format!(
            "<section class=\"scene\" id=\"scene-{}\" data-scene=\"{s}\">",
            clean(&s)
        );
        let Some(start) = html.find(&open) else {
            missing.push(format!("scene {s}"));
            continue;
        };
        let end = html[start..]
            .find("</section>")
            .map_or(html.len(), |e| start + e);
        let sec = &html[start..end];
        if !sec.contains(&format!("<svg class=\"plot\" data-scene=\"{s}\"")) {
            missing.push(format!("plot of {s}"));
        }
        if !sec.contains(&format!("<div class=\"viewer\" data-scene=\"{s}\"")) {
            missing.push(format!("image viewer of {s}"));
        }
        for m in modes {
            let m = esc(m);
            if !sec.contains(&format!("<tr data-mode=\"{m}\"")) {
                missing.push(format!("{m} in the table of {s}"));
            }
            if !sec.contains(&format!(">{m}</text>")) {
                missing.push(format!("{m} in the legend of {s}"));
            }
        }
    }
    if missing.is_empty() {
        Ok(())
    } else {
        Err(format!("report.html lacks: {}", missing.join("; ")))
    }
}

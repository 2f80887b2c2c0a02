//! The time-vs-error harness as a user runs it: `mlt render --snapshots` (files, stats,
//! normalisation in the furnace, whose radiance is known: 1 - 0.5^(D+1)), and `mlt bench`
//! (results.csv rows and columns, report.md, the plot, bad input).

mod common;

use common::{mlt, scenes_dir, stderr, temp_dir};
use mlt::bench::html;
use mlt::bench::report::CSV_HEADER;
use mlt::color::Rgb;
use mlt::image_io::{Image, read_exr, write_exr};
use std::path::Path;

/// The furnace's radiance at its default max depth 5.
const FURNACE: f64 = 1.0 - 0.015625;

fn furnace() -> String {
    scenes_dir()
        .join("furnace.toml")
        .to_string_lossy()
        .into_owned()
}

/// Mean luminance of an image and its standard error from the pixel spread.
fn mean_se(img: &Image) -> (f64, f64) {
    let v: Vec<f64> = img.pixels.iter().map(|p| p.luminance() as f64).collect();
    common::mean_se(&v)
}

fn stats(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// Each snapshot file exists, its stats entry is in budget order with growing work, and
/// its mean agrees with the furnace's radiance (pt: within 4.5 standard errors and 1%;
/// MLT modes, whose error the pixel spread does not measure: within 3%). A snapshot
/// normalised by the final work, or a veach one without its direct pass, would be off by
/// a factor of 1.3 or more.
#[test]
fn snapshots_are_written_and_normalised() {
    let d = temp_dir("snapshots");
    let f = furnace();
    let cases: [(&str, &[&str]); 3] = [
        ("pt", &[]),
        ("pssmlt", &["--bootstrap", "5000", "--chains", "64"]),
        (
            "veach",
            &[
                "--bootstrap",
                "5000",
                "--chains",
                "64",
                "--direct",
                "separate",
                "--direct-spp",
                "4",
            ],
        ),
    ];
    for (mode, extra) in cases {
        let out = d.join(format!("{mode}.exr"));
        let mut a = vec![
            "render",
            &f,
            "--quiet",
            "--mode",
            mode,
            "--spp",
            "1000000",
            "--snapshots",
            "0.6,0.3",
            "--width",
            "32",
            "--height",
            "32",
            "-o",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        let o = mlt(&a, &d);
        assert_eq!(o.status.code(), Some(0), "{mode}: {}", stderr(&o));
        let s = stats(&d.join(format!("{mode}.stats.json")));
        assert_eq!(s["settings"]["time"].as_f64(), Some(0.6), "--time set");
        let snaps = s["snapshots"].as_array().expect("snapshots in the stats");
        assert_eq!(snaps.len(), 2, "{mode}");
        assert_eq!(snaps[0]["budget"].as_f64(), Some(0.3));
        assert_eq!(snaps[1]["budget"].as_f64(), Some(0.6));
        let (n0, n1) = (
            snaps[0]["samples"].as_u64().unwrap(),
            snaps[1]["samples"].as_u64().unwrap(),
        );
        assert!(0 < n0 && n0 < n1, "{mode}: work grows: {n0} {n1}");
        assert!(snaps[0]["seconds"].as_f64().unwrap() >= 0.3, "{mode}");
        assert!(snaps[0]["rays"].as_u64().unwrap() > 0);
        assert_eq!(snaps[0]["acceptance"].is_null(), mode == "pt", "{mode}");
        let fin = read_exr(&out).unwrap();
        let (fm, _) = mean_se(&fin);
        for b in ["0.3", "0.6"] {
            let img = read_exr(&d.join(format!("{mode}.snap{b}.exr"))).unwrap();
            let (m, se) = mean_se(&img);
            eprintln!("{mode} snapshot {b} s: mean {m:.5} +- {se:.5}, final {fm:.5}");
            if mode == "pt" {
                assert!(
                    (m - FURNACE).abs() < 4.5 * se + 0.01 * FURNACE,
                    "{mode} {b}: {m}"
                );
            } else {
                assert!((m - FURNACE).abs() < 0.03 * FURNACE, "{mode} {b}: {m}");
            }
            assert!(
                (m - fm).abs() < 0.03 * fm,
                "{mode} {b}: {m} against final {fm}"
            );
        }
    }
}

/// A render whose work runs out before a budget gives that snapshot the final image, and
/// asking for snapshots does not change the final image (fixed work: bit-identical).
#[test]
fn snapshots_leave_the_final_image_unchanged() {
    let d = temp_dir("snapshots-same");
    let f = furnace();
    for (mode, extra) in [
        ("pt", vec![]),
        ("pssmlt", vec!["--bootstrap", "2000", "--chains", "32"]),
    ] {
        let mut images = Vec::new();
        for snap in [false, true] {
            let out = d.join(format!("{mode}-{snap}.exr"));
            let mut a = vec![
                "render",
                &f,
                "--quiet",
                "--mode",
                mode,
                "--spp",
                "4",
                "--time",
                "100",
                "--width",
                "16",
                "--height",
                "16",
                "-o",
                out.to_str().unwrap(),
            ];
            a.extend_from_slice(&extra);
            if snap {
                a.extend_from_slice(&["--snapshots", "50"]);
            }
            let o = mlt(&a, &d);
            assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
            images.push(read_exr(&out).unwrap().pixels);
        }
        assert!(
            images[0] == images[1],
            "{mode}: snapshots changed the image"
        );
        let snap = read_exr(&d.join(format!("{mode}-true.snap50.exr"))).unwrap();
        assert!(snap.pixels == images[1], "{mode}: unreached budget = final");
    }
    let o = mlt(
        &["render", &f, "--quiet", "--time", "1", "--snapshots", "2"],
        &d,
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--time"), "{}", stderr(&o));
}

/// A tiny bench: the furnace twice (labels furnace and furnace-2), two modes (one with
/// parameters), budgets 0.4 and 0.8 s, two seeds, 16x16; furnace has a given 32x32
/// reference (averaged down), furnace-2 renders its own as two halves. The CSV has a row
/// per scene, mode, seed and budget with every column; report.md names the modes and the
/// plot; the plot is labelled; the crops, diagnostics.csv, report.html and its images
/// exist, and the page passes [`html::check`], which fails on a page without a scene's
/// section, its plot, its viewer or a mode.
#[test]
fn bench_writes_results_report_and_plot() {
    let d = temp_dir("bench");
    let reference = d.join("ref.exr");
    let flat = vec![Rgb::splat(FURNACE as f32); 32 * 32];
    write_exr(&reference, &Image::new(32, 32, flat), &[]).unwrap();
    let f = furnace();
    let r = format!("furnace={}", reference.display());
    let o = mlt(
        &[
            "bench",
            &f,
            &f,
            "--modes",
            "pt,pssmlt:bootstrap=2000;chains=32",
            "--times",
            "0.8,0.4",
            "--seeds",
            "2",
            "--width",
            "16",
            "--height",
            "16",
            "--reference",
            &r,
            "--reference-factor",
            "1",
            "--out",
            "out",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = d.join("out");
    let csv = std::fs::read_to_string(out.join("results.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], CSV_HEADER);
    let cols = CSV_HEADER.split(',').count();
    let all: Vec<Vec<&str>> = lines[1..].iter().map(|l| l.split(',').collect()).collect();
    assert_eq!(
        all.len(),
        16,
        "2 scenes x 2 modes x 2 seeds x 2 budgets:\n{csv}"
    );
    let col = |name: &str| CSV_HEADER.split(',').position(|c| c == name).unwrap();
    let rows: Vec<&Vec<&str>> = all
        .iter()
        .filter(|r| r[col("scene")] == "furnace" && r[col("seed")] == "0")
        .collect();
    assert_eq!(rows.len(), 4);
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.len(), cols, "{r:?}");
        let (mode, budget) = (["pt", "pt", "pssmlt", "pssmlt"][i], ["0.4", "0.8"][i % 2]);
        assert_eq!(r[col("mode")], mode);
        assert_eq!(r[col("budget")], budget);
        let relmse: f64 = r[col("relmse")].parse().unwrap();
        // One given image: its noise is unknown, so nothing is taken out.
        assert_eq!(r[col("relmse_raw")], r[col("relmse")]);
        // The budgets are wall time, so only what holds for any amount of work is asserted:
        // pt's furnace pixels are nearly exact from the first sample; an MLT chain's error
        // depends on how many mutations the machine made in time, so it is only finite
        // (its normalisation is judged by the image mean below, which is b: the bootstrap's
        // fixed 2000 samples and the large steps made, unbiased for any count).
        if mode == "pt" {
            assert!(relmse < 0.01, "{r:?}: a flat furnace is near its reference");
        } else {
            assert!(relmse.is_finite() && relmse >= 0.0, "{r:?}");
        }
        assert!(r[col("samples")].parse::<u64>().unwrap() > 0);
        assert_eq!(r[col("acceptance")].is_empty(), mode == "pt", "{r:?}");
        let mean: f64 = r[col("mean_g")].parse().unwrap();
        assert!((mean - FURNACE).abs() < 0.03, "{r:?}");
    }
    assert_eq!(rows[2][col("parameters")], "bootstrap=2000;chains=32");
    // furnace-2's reference has halves: its noise comes out of every relMSE.
    for r in all.iter().filter(|r| r[col("scene")] == "furnace-2") {
        let (raw, c): (f64, f64) = (
            r[col("relmse_raw")].parse().unwrap(),
            r[col("relmse")].parse().unwrap(),
        );
        assert!(c < raw, "{r:?}");
    }
    let report = std::fs::read_to_string(out.join("report.md")).unwrap();
    for needle in [
        "furnace.relmse.svg",
        "furnace.crops.png",
        "furnace-2.relmse.svg",
        "| pt |",
        "pssmlt:bootstrap",
        "two halves",
        "Verdict by budget",
    ] {
        assert!(report.contains(needle), "{needle} in:\n{report}");
    }
    // The plot is SVG with its words as text: title, axis names, tick labels, legend.
    let plot = std::fs::read_to_string(out.join("furnace.relmse.svg")).unwrap();
    assert!(plot.starts_with("<svg ") && plot.trim_end().ends_with("</svg>"));
    for needle in [
        ">furnace: relMSE against time</text>",
        ">time (s)</text>",
        ">relMSE</text>",
        ">0.5</text>",
        ">pt</text>",
        ">pssmlt:bootstrap=2000;chains=32</text>",
    ] {
        assert!(plot.contains(needle), "{needle} in:\n{plot}");
    }
    assert_eq!(plot.matches("<polyline").count(), 2, "a curve per mode");
    assert!(image::open(out.join("furnace.crops.png")).is_ok());
    let diag = std::fs::read_to_string(out.join("diagnostics.csv")).unwrap();
    assert!(diag.starts_with("scene,mode,parameters,seed,name,value"));
    assert!(
        diag.contains(",pssmlt,") && diag.contains(",b,") && diag.contains(",acceptance_large,")
    );
    assert!(!diag.contains(",pt,"), "pt has no chain figures:\n{diag}");
    for f in [
        "furnace-2-16x16.a.exr",
        "furnace-2-16x16.b.exr",
        "furnace-2-16x16.json",
    ] {
        assert!(out.join("references").join(f).is_file(), "{f}");
    }

    let page = std::fs::read_to_string(out.join("report.html")).unwrap();
    let (scenes, modes) = (
        ["furnace", "furnace-2"],
        ["pt", "pssmlt:bootstrap=2000;chains=32"],
    );
    html::check(&page, &scenes, &modes).unwrap();
    for img in [
        "0-furnace.reference",
        "0-furnace.0-pt",
        "0-furnace.0-pt.heatmap",
        "1-furnace-2.1-pssmlt_bootstrap_2000_chains_32",
    ] {
        let p = out.join("images").join(format!("{img}.png"));
        assert!(image::open(&p).is_ok(), "{}", p.display());
        assert!(
            page.contains(&format!("\"images/{img}.png\"")),
            "{img} in the page"
        );
    }
    // A page that lost a scene, a plot, a viewer or a mode's rows fails the check, naming it.
    let section = page
        .find("<section class=\"scene\" id=\"scene-furnace-2\"")
        .unwrap();
    let end = section + page[section..].find("</section>").unwrap() + "</section>".len();
    let no_scene = format!("{}{}", &page[..section], &page[end..]);
    let no_plot = page.replacen("<svg class=\"plot\" data-scene=\"furnace\"", "<svg", 1);
    let no_viewer = page.replacen("<div class=\"viewer\" data-scene=\"furnace-2\"", "<div", 1);
    let no_mode = page.replace("<tr data-mode=\"pt\"", "<tr");
    for (broken, what) in [
        (no_scene, "scene furnace-2"),
        (no_plot, "plot of furnace"),
        (no_viewer, "image viewer of furnace-2"),
        (no_mode, "pt in the table of furnace"),
    ] {
        let e = html::check(&broken, &scenes, &modes).unwrap_err();
        assert!(e.contains(what), "{what} in {e}");
    }
}

/// Bad input to `mlt bench`: one line, exit status 2, no panic.
#[test]
fn bench_bad_input_exits_2() {
    let d = temp_dir("bench-bad");
    let f = furnace();
    for (args, needle) in [
        (vec![f.as_str(), "--modes", "pt,nope"], "veach, fused)"),
        (
            vec![f.as_str(), "--modes", "pt:large-step=0.1"],
            "large-step",
        ),
        (
            vec![f.as_str(), "--modes", "pssmlt:large-step=2"],
            "large-step",
        ),
        (
            vec![f.as_str(), "--modes", "pssmlt:chains=many"],
            "--chains",
        ),
        (vec![f.as_str(), "--modes", "pssmlt:nope=1"], "nope"),
        (vec!["missing.toml", "--modes", "pt"], "missing.toml"),
        (vec![f.as_str(), "--times", "0,1"], "--times"),
        (vec![f.as_str(), "--reference", "other=x.exr"], "other"),
        (
            vec![f.as_str(), "--reference", "furnace=a.exr,b.exr,c.exr"],
            "two halves",
        ),
        (vec![f.as_str(), "--reference-dir", "nowhere"], "nowhere"),
        (vec![f.as_str(), "--reference-mode", "nope"], "nope"),
        (vec![f.as_str(), "--reference-check", "pt,bdpt"], "one mode"),
    ] {
        let mut a = vec!["bench", "--out", "out", "--seeds", "1"];
        a.extend_from_slice(&args);
        let o = mlt(&a, &d);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(needle), "{args:?}: '{needle}' in {e}");
        assert!(!e.contains("panicked"), "{e}");
        assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    }
}

/// Without `--reference` the bench renders one with bdpt and caches it under a key of its
/// inputs and settings: a second run reads it back, a different budget renders a new one.
#[test]
fn bench_caches_rendered_references() {
    let d = temp_dir("bench-cache");
    let f = furnace();
    let run = |times: &str| {
        let o = mlt(
            &[
                "bench",
                &f,
                "--modes",
                "pt",
                "--times",
                times,
                "--seeds",
                "1",
                "--width",
                "8",
                "--height",
                "8",
                "--reference-factor",
                "1",
                "--out",
                "out",
            ],
            &d,
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        std::fs::read_to_string(d.join("out/report.md")).unwrap()
    };
    let cached = |report: &str| report.contains("; cached in `cache/furnace-");
    let cache_files = || std::fs::read_dir(d.join("out/cache")).unwrap().count();
    // A reference is its two halves and its provenance: three files.
    assert!(!cached(&run("0.2")), "first run renders");
    assert_eq!(cache_files(), 3);
    assert!(cached(&run("0.2")), "second run reads the cache");
    assert_eq!(cache_files(), 3);
    assert!(!cached(&run("0.3")), "another budget, another reference");
    assert_eq!(cache_files(), 6);
}

/// A reference rendered by a Metropolis mode and cross-checked by pt takes the check's
/// scale: the provenance records the check's mean luminance (the furnace's radiance, which
/// pt's pixels hold to a fraction of a percent), and that it is the check's over the halves
/// as rendered times their mean. A bdpt reference keeps its own scale.
#[test]
fn metropolis_references_are_scaled_to_the_check() {
    let d = temp_dir("bench-scale");
    let f = furnace();
    let run = |reference: &str| {
        let o = mlt(
            &[
                "bench",
                &f,
                "--modes",
                "pt",
                "--times",
                "0.3",
                "--seeds",
                "1",
                "--width",
                "8",
                "--height",
                "8",
                "--reference-mode",
                reference,
                "--reference-check",
                "pt",
                "--reference-factor",
                "1",
                "--out",
                "out",
            ],
            &d,
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let refs = d.join("out/references");
        let halves =
            ["a", "b"].map(|h| read_exr(&refs.join(format!("furnace-8x8.{h}.exr"))).unwrap());
        (stats(&refs.join("furnace-8x8.json")), halves)
    };
    let (p, [a, b]) = run("pssmlt:bootstrap=200;chains=8");
    let t = p["scale_to"].as_f64().expect("scaled to the check");
    assert!((t - FURNACE).abs() < 0.01 * FURNACE, "{t}");
    let rendered = 0.5 * (mean_se(&a).0 + mean_se(&b).0);
    let ratio = p["check"]["mean_ratio"].as_f64().unwrap();
    assert!(
        (ratio * rendered / t - 1.0).abs() < 1e-4,
        "{ratio} {rendered} {t}"
    );
    let report = std::fs::read_to_string(d.join("out/report.md")).unwrap();
    assert!(report.contains("each half scaled to the check's mean luminance"));
    let (p, _) = run("bdpt");
    assert!(p["scale_to"].is_null(), "{p}");
}

/// A bench split into cells (`--count-cells`, `--cell I`, `--from-cells`, as the Slurm
/// scripts run it): every cell writes its run, the report from the cells has every row an
/// unsplit bench would have, and a missing cell or one of another bench is named (exit 2).
#[test]
fn bench_cells_run_apart_and_report_together() {
    let d = temp_dir("bench-cells");
    let reference = d.join("ref.exr");
    let flat = vec![Rgb::splat(FURNACE as f32); 16 * 16];
    write_exr(&reference, &Image::new(16, 16, flat), &[]).unwrap();
    let f = furnace();
    let r = format!("furnace={}", reference.display());
    let args = |extra: &[&str]| -> Vec<String> {
        let mut a: Vec<String> = [
            "bench",
            &f,
            "--modes",
            "pt,bdpt",
            "--times",
            "0.2,0.4",
            "--seeds",
            "2",
            "--height",
            "16",
            "--reference",
            &r,
            "--out",
            "out",
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let run = |extra: &[&str]| {
        let a = args(extra);
        let a: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
        mlt(&a, &d)
    };
    let o = run(&["--count-cells"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(
        String::from_utf8_lossy(&o.stdout).trim(),
        "4",
        "1 scene x 2 seeds x 2 modes"
    );
    for i in 0..3 {
        let o = run(&["--cell", &i.to_string()]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let o = run(&["--from-cells"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("cell 3 is missing"), "{}", stderr(&o));
    let o = run(&["--cell", "4"]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(run(&["--cell", "3"]).status.success());
    let o = run(&["--from-cells"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let csv = std::fs::read_to_string(d.join("out/results.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 8, "4 cells x 2 budgets:\n{csv}");
    let page = std::fs::read_to_string(d.join("out/report.html")).unwrap();
    assert!(page.contains("furnace") && page.contains("bdpt"));
    // Cells of another bench (other budgets) are not taken for this one's.
    let mut other = args(&["--from-cells"]);
    let t = other.iter().position(|a| a == "0.2,0.4").unwrap();
    other[t] = "0.3,0.4".into();
    let other: Vec<&str> = other.iter().map(|s| s.as_str()).collect();
    let o = mlt(&other, &d);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("belongs to another bench"),
        "{}",
        stderr(&o)
    );
}

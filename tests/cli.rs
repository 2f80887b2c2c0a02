//! The command line as a user meets it: bad input, exit statuses, atomic outputs,
//! determinism across thread counts, Ctrl-C, and `mlt compare`.

mod common;

use common::{mlt, scenes_dir, stderr, temp_dir};
use mlt::image_io::read_exr;
use std::path::{Path, PathBuf};
use std::process::Command;

/// Run a render expected to fail on bad input: exit 2, one line naming `needle`, no panic,
/// and no output file left behind.
fn expect_bad_input(dir: &Path, args: &[&str], needle: &str) {
    let out = dir.join("out.exr");
    let mut a: Vec<&str> = vec!["render", "--quiet", "-o", out.to_str().unwrap()];
    a.extend_from_slice(args);
    let o = mlt(&a, dir);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{args:?}: stderr {e}");
    assert!(e.contains(needle), "{args:?}: expected '{needle}' in: {e}");
    assert!(!e.contains("panicked"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    assert!(!out.exists(), "no output on bad input");
    assert!(
        std::fs::read_dir(dir).unwrap().all(|f| !f
            .unwrap()
            .file_name()
            .to_string_lossy()
            .contains(".tmp"))
    );
}

const CAMERA: &str =
    "[camera]\neye = [0, 0, 0.5]\nlook_at = [0, 0, -1]\nfov = 60\nwidth = 8\nheight = 8\n";

fn write(dir: &Path, name: &str, text: &str) -> PathBuf {
    let p = dir.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

#[test]
fn bad_scene_files_name_file_and_line() {
    let d = temp_dir("bad-input");
    let furnace_obj = scenes_dir().join("furnace.obj");
    let obj = furnace_obj.to_str().unwrap();
    let shape = format!("\n[[shape]]\nobj = \"{obj}\"\nmaterial = \"m\"\n");
    let mat = "\n[materials.m]\ntype = \"diffuse\"\nemission = [1, 1, 1]\n";

    expect_bad_input(&d, &["missing.toml"], "missing.toml");

    let p = write(&d, "syntax.toml", &format!("{CAMERA}fov_oops = = 3\n"));
    expect_bad_input(&d, &[p.to_str().unwrap()], "syntax.toml:7:");

    let p = write(
        &d,
        "unknown.toml",
        &format!("{CAMERA}\n[materials.m]\ntype = \"velvet\"\n{shape}"),
    );
    expect_bad_input(
        &d,
        &[p.to_str().unwrap()],
        "unknown.toml:9: material 'm': unknown type 'velvet'",
    );

    let p = write(
        &d,
        "nolight.toml",
        &format!("{CAMERA}\n[materials.m]\ntype = \"diffuse\"\n{shape}"),
    );
    expect_bad_input(&d, &[p.to_str().unwrap()], "no light");

    let zero = CAMERA.replace("width = 8", "width = 0");
    let p = write(&d, "zero.toml", &format!("{zero}{mat}{shape}"));
    expect_bad_input(
        &d,
        &[p.to_str().unwrap()],
        "zero.toml:5: camera width must be",
    );

    let p = write(&d, "ok.toml", &format!("{CAMERA}{mat}{shape}"));
    expect_bad_input(
        &d,
        &[p.to_str().unwrap(), "--width", "20000"],
        "--width must be",
    );
    expect_bad_input(
        &d,
        &[p.to_str().unwrap(), "--height", "0"],
        "--height must be",
    );

    let p = write(
        &d,
        "noobj.toml",
        &format!("{CAMERA}{mat}\n[[shape]]\nobj = \"nothere.obj\"\n"),
    );
    expect_bad_input(&d, &[p.to_str().unwrap()], "noobj.toml:13: ");

    let p = write(
        &d,
        "badmat.toml",
        &format!("{CAMERA}\n[[shape]]\nobj = \"{obj}\"\nmaterial = \"nope\"\n"),
    );
    expect_bad_input(
        &d,
        &[p.to_str().unwrap()],
        "badmat.toml:10: unknown material 'nope'",
    );

    // Malformed OBJ: a vertex line with a bad number on line 3.
    write(
        &d,
        "bad.obj",
        "# comment\nv 0 0 0\nv 1 x 0\nv 0 1 0\nf 1 2 3\n",
    );
    let p = write(
        &d,
        "badobj.toml",
        &format!("{CAMERA}{mat}\n[[shape]]\nobj = \"bad.obj\"\nmaterial = \"m\"\n"),
    );
    expect_bad_input(&d, &[p.to_str().unwrap()], "bad.obj:3:");

    // Face index past the vertices, on line 5 (tobj only notices at the end of the mesh).
    write(
        &d,
        "range.obj",
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\nf 1 2 9\n",
    );
    let p = write(
        &d,
        "range.toml",
        &format!("{CAMERA}{mat}\n[[shape]]\nobj = \"range.obj\"\nmaterial = \"m\"\n"),
    );
    expect_bad_input(
        &d,
        &[p.to_str().unwrap()],
        "range.obj:5: face refers to vertex 9",
    );

    // Malformed MTL: a colour with two components on line 3.
    write(&d, "bad.mtl", "newmtl a\nKe 1 1 1\nKd 0.5 0.5\n");
    write(
        &d,
        "usesmtl.obj",
        "mtllib bad.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nusemtl a\nf 1 2 3\n",
    );
    let p = write(
        &d,
        "mtl.toml",
        &format!("{CAMERA}\n[[shape]]\nobj = \"usesmtl.obj\"\n"),
    );
    expect_bad_input(&d, &[p.to_str().unwrap()], "bad.mtl:3:");

    // Missing MTL.
    write(
        &d,
        "nomtl.obj",
        "mtllib gone.mtl\nv 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n",
    );
    let p = write(
        &d,
        "nomtl.toml",
        &format!("{CAMERA}\n[[shape]]\nobj = \"nomtl.obj\"\n"),
    );
    expect_bad_input(&d, &[p.to_str().unwrap()], "gone.mtl");

    // Unknown key (a typo) is an error, not silently ignored.
    let p = write(
        &d,
        "typo.toml",
        &format!("{CAMERA}lens_radus = 0.1\n{mat}{shape}"),
    );
    expect_bad_input(&d, &[p.to_str().unwrap()], "typo.toml:7:");
}

/// `-o` chooses the format by extension: .png is a PNG, .pfm a float map whose pixels are
/// the EXR's, anything else a one-line error with exit status 2 before rendering.
#[test]
fn output_format_follows_the_extension() {
    let d = temp_dir("formats");
    let args = [
        "render", "--quiet", "--spp", "1", "--width", "8", "--height", "4",
    ];
    for name in ["o.exr", "o.png", "o.pfm"] {
        let o = mlt(&[&args[..], &["-o", name]].concat(), &d);
        assert_eq!(o.status.code(), Some(0), "{name}: {}", stderr(&o));
    }
    let png = std::fs::read(d.join("o.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "a PNG file");
    let pfm = std::fs::read(d.join("o.pfm")).unwrap();
    let header = b"PF\n8 4\n-1.0\n";
    assert_eq!(&pfm[..header.len()], header);
    assert_eq!(pfm.len(), header.len() + 8 * 4 * 3 * 4);
    // Same seed, same pixels: the PFM's bottom-left pixel is the EXR's (x 0, y 3).
    let exr = read_exr(&d.join("o.exr")).unwrap();
    let f = |k: usize| f32::from_le_bytes(pfm[header.len() + 4 * k..][..4].try_into().unwrap());
    let c = exr.at(0, 3);
    assert_eq!([f(0), f(1), f(2)], [c.r, c.g, c.b]);
    let o = mlt(&[&args[..], &["-o", "o.jpg"]].concat(), &d);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("o.jpg: unknown output format"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "one line: {e}");
    assert!(!d.join("o.jpg").exists());
}

#[test]
fn unwritable_output_fails_before_rendering() {
    let d = temp_dir("unwritable");
    let o = mlt(
        &["render", "--quiet", "-o", "/nonexistent-dir/x/out.exr"],
        &d,
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("/nonexistent-dir/x/out.exr"));
    let o = mlt(&["render", "--bogus-flag"], &d);
    assert_eq!(o.status.code(), Some(2));
}

fn render_pixels(dir: &Path, name: &str, extra: &[&str]) -> Vec<[u32; 3]> {
    let out = dir.join(name);
    let mut a = vec![
        "render", "--quiet", "--width", "40", "--height", "40", "--spp", "3",
    ];
    if !extra.contains(&"--seed") {
        a.extend_from_slice(&["--seed", "11"]);
    }
    a.extend_from_slice(extra);
    a.extend_from_slice(&["-o", out.to_str().unwrap()]);
    let o = mlt(&a, dir);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    read_exr(&out)
        .unwrap()
        .pixels
        .iter()
        .map(|p| p.to_array().map(f32::to_bits))
        .collect()
}

#[test]
fn same_seed_is_bit_identical_for_any_thread_count() {
    let d = temp_dir("determinism");
    let one = render_pixels(&d, "t1.exr", &["--threads", "1"]);
    let two = render_pixels(&d, "t2.exr", &["--threads", "2"]);
    assert!(one == two, "--threads 1 and 2 differ");
    let other_seed = render_pixels(&d, "s.exr", &["--threads", "2", "--seed", "12"]);
    assert!(
        one != other_seed,
        "a different seed must give a different image"
    );
    // BDPT splats light tracing across tiles, MLT chains run in parallel groups: still
    // bit-identical.
    for extra in [
        &["--mode", "bdpt"][..],
        &["--mode", "pssmlt", "--bootstrap", "2000", "--chains", "64"][..],
        &["--mode", "mmlt", "--bootstrap", "2000", "--chains", "64"][..],
        &["--mode", "fused", "--bootstrap", "2000", "--chains", "64"][..],
    ] {
        let a = render_pixels(&d, "m1.exr", &[extra, &["--threads", "1"][..]].concat());
        let b = render_pixels(&d, "m2.exr", &[extra, &["--threads", "2"][..]].concat());
        assert!(a == b, "{extra:?}: --threads 1 and 2 differ");
        assert!(a.iter().any(|p| p[1] != 0), "{extra:?}: image is black");
    }
}

/// A scene where no bootstrap sample carries light: exit 1 with a clear message, no image.
#[test]
fn mlt_without_light_carrying_paths_fails_cleanly() {
    let d = temp_dir("nolightpath");
    let obj = scenes_dir().join("furnace.obj");
    let text = format!(
        "[camera]\neye = [0, 0, 5]\nlook_at = [0, 0, 10]\nfov = 30\nwidth = 8\nheight = 8\n\n\
         [materials.m]\ntype = \"diffuse\"\nemission = [1, 1, 1]\n\n\
         [[shape]]\nobj = \"{}\"\nmaterial = \"m\"\n",
        obj.display()
    );
    let p = write(&d, "away.toml", &text);
    for mode in ["pssmlt", "mmlt"] {
        let args = [
            "render",
            "--quiet",
            "--mode",
            mode,
            "--bootstrap",
            "1000",
            p.to_str().unwrap(),
            "-o",
            "x.exr",
        ];
        let o = mlt(&args, &d);
        assert_eq!(o.status.code(), Some(1), "{mode}: {}", stderr(&o));
        assert!(
            stderr(&o).contains("no light-carrying path"),
            "{}",
            stderr(&o)
        );
        assert!(!stderr(&o).contains("panicked"));
        assert!(!d.join("x.exr").exists());
    }
}

#[test]
fn default_render_writes_exr_png_and_stats() {
    let d = temp_dir("default");
    let o = mlt(
        &[
            "render", "--quiet", "--spp", "1", "--width", "32", "--height", "32", "--png", "p.png",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let img = read_exr(&d.join("render.exr")).unwrap();
    assert_eq!((img.width, img.height), (32, 32));
    assert!(img.mean().luminance() > 0.01);
    assert!(d.join("p.png").exists());
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("render.stats.json")).unwrap()).unwrap();
    assert_eq!(stats["mode"], "pt");
    assert_eq!(stats["spp_done"], 1);
    assert_eq!(stats["nonfinite_discarded"], 0);
    assert!(stats["counters"]["rays"].as_u64().unwrap() >= 32 * 32);
}

#[test]
fn time_budget_stops_at_whole_passes() {
    let d = temp_dir("budget");
    let o = mlt(
        &[
            "render", "--quiet", "--spp", "100000", "--time", "1", "--width", "64", "--height",
            "64",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("render.stats.json")).unwrap()).unwrap();
    let done = stats["spp_done"].as_u64().unwrap();
    assert!((1..100000).contains(&done), "{done}");
    assert_eq!(
        stats["counters"]["samples"].as_u64().unwrap(),
        done * 64 * 64
    );
}

/// `--time` without `--spp` means "render for that long": the scene's own spp (16 for the
/// built-in scene) does not cap it, for pt and for the Metropolis modes (as `--snapshots`
/// alone, which sets the time). What is asserted holds for any machine speed: the requested
/// spp is the unbounded one, and the render stopped on time, not at the scene's spp.
#[test]
fn time_alone_is_not_capped_by_the_scenes_spp() {
    let d = temp_dir("time-alone");
    for (mode, extra) in [("pt", "--time"), ("veach", "--time"), ("pt", "--snapshots")] {
        let o = mlt(
            &[
                "render", "--quiet", "--mode", mode, extra, "0.5", "--width", "16", "--height",
                "16",
            ],
            &d,
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let stats: serde_json::Value =
            serde_json::from_slice(&std::fs::read(d.join("render.stats.json")).unwrap()).unwrap();
        assert_eq!(
            stats["spp_requested"].as_u64(),
            Some(u64::from(mlt::render::UNBOUNDED_SPP)),
            "{mode} {extra}: {stats}"
        );
        let done = stats["spp_done"].as_u64().unwrap();
        assert!(done < u64::from(mlt::render::UNBOUNDED_SPP), "{done}");
    }
}

#[test]
fn mlt_time_budget_normalises_by_mutations_made() {
    let d = temp_dir("mlt-budget");
    let o = mlt(
        &[
            "render",
            "--quiet",
            "--mode",
            "pssmlt",
            "--spp",
            "100000",
            "--time",
            "2",
            "--width",
            "32",
            "--height",
            "32",
            "--bootstrap",
            "5000",
            "--chains",
            "64",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let stats: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("render.stats.json")).unwrap()).unwrap();
    let m = stats["mlt"]["mutations"].as_u64().unwrap();
    assert!(m > 0 && m < 100000 * 32 * 32, "{m}");
    assert_eq!(m % 64, 0, "every chain makes the same number of mutations");
    let img = read_exr(&d.join("render.exr")).unwrap();
    // Normalised by the mutations made: the image mean is near b / area ratio whatever the
    // budget allowed.
    let b = stats["mlt"]["b"].as_f64().unwrap();
    let mean = img.mean().luminance() as f64;
    assert!(mean > 0.8 * b && mean < 1.05 * b, "mean {mean} vs b {b}");
}

#[test]
fn ctrl_c_writes_what_was_rendered() {
    let d = temp_dir("ctrlc");
    let child = Command::new(env!("CARGO_BIN_EXE_mlt"))
        .args([
            "render", "--quiet", "--spp", "100000", "--width", "64", "--height", "64", "-o",
            "c.exr",
        ])
        .current_dir(&d)
        .spawn()
        .unwrap();
    std::thread::sleep(std::time::Duration::from_millis(1500));
    let k = Command::new("kill")
        .args(["-INT", &child.id().to_string()])
        .status()
        .unwrap();
    assert!(k.success());
    let o = child.wait_with_output().unwrap();
    assert_eq!(o.status.code(), Some(130));
    let img = read_exr(&d.join("c.exr")).unwrap();
    assert!(
        img.mean().luminance() > 0.01,
        "the partial image has content"
    );
}

#[test]
fn compare_reports_and_gates() {
    let d = temp_dir("compare");
    render_pixels(&d, "a.exr", &[]);
    render_pixels(&d, "b.exr", &["--seed", "99"]);
    let o = mlt(&["compare", "a.exr", "a.exr", "--max-relmse", "0"], &d);
    assert_eq!(o.status.code(), Some(0));
    assert!(String::from_utf8_lossy(&o.stdout).contains("relmse     0.000000e0"));
    let o = mlt(
        &[
            "compare",
            "a.exr",
            "b.exr",
            "--max-relmse",
            "1e-9",
            "--heatmap",
            "h.png",
        ],
        &d,
    );
    assert_eq!(o.status.code(), Some(1));
    assert!(d.join("h.png").exists());
    let o = mlt(&["compare", "a.exr", "missing.exr"], &d);
    assert_eq!(o.status.code(), Some(2));
}

/// The library's warnings reach stderr through the log, and `--quiet` silences them: a
/// Mitsuba scene with an unsupported emitter warns (file, line, "warning") unless quiet.
#[test]
fn quiet_silences_scene_warnings() {
    let d = temp_dir("quiet-warnings");
    write(
        &d,
        "m.xml",
        r#"<scene version="3.0.0">
  <sensor type="perspective"><float name="fov" value="40"/>
    <transform name="to_world"><lookat origin="0,0,3" target="0,0,0" up="0,1,0"/></transform>
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
  </sensor>
  <emitter type="envmap"><string name="filename" value="sky.exr"/></emitter>
  <shape type="rectangle"><emitter type="area"><rgb name="radiance" value="1"/></emitter></shape>
</scene>
"#,
    );
    let loud = mlt(&["render", "m.xml", "--spp", "1"], &d);
    assert_eq!(loud.status.code(), Some(0), "{}", stderr(&loud));
    let e = stderr(&loud);
    assert!(
        e.lines()
            .any(|l| l.starts_with("m.xml:6: warning: emitter")),
        "the warning, worded once: {e}"
    );
    let quiet = mlt(&["render", "m.xml", "--spp", "1", "--quiet"], &d);
    assert_eq!(quiet.status.code(), Some(0), "{}", stderr(&quiet));
    assert_eq!(stderr(&quiet), "", "--quiet prints nothing");
}

/// `mlt render` of the furnace in MLT `mode` at 8x8 with a small bootstrap and few chains.
fn tiny_mlt_render(mode: &str) -> Vec<String> {
    let f = scenes_dir().join("furnace.toml");
    let mut args = vec!["render".to_string(), f.to_string_lossy().into_owned()];
    let rest = format!("--mode {mode} --spp 1 --width 8 --height 8 --bootstrap 1000 --chains 8");
    args.extend(rest.split(' ').map(String::from));
    args
}

/// veach switching off a mutation that cannot apply to the scene (the furnace: multichain)
/// says so, but not under `--quiet`. Passes once src/veach
/// reports it through `log::warn!` instead of `eprintln!`.
#[test]
fn quiet_silences_veach_warnings() {
    let d = temp_dir("quiet-veach");
    let args = tiny_mlt_render("veach");
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let loud = mlt(&args, &d);
    assert_eq!(loud.status.code(), Some(0), "{}", stderr(&loud));
    assert!(stderr(&loud).contains("switched off"), "{}", stderr(&loud));
    let mut quiet = args.to_vec();
    quiet.push("--quiet");
    let o = mlt(&quiet, &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert_eq!(stderr(&o), "", "--quiet prints nothing");
}

/// The summary after an MLT render names its acceptance as the mode has it: pssmlt small and
/// large steps; veach, which has no large steps, one overall acceptance and no "large".
#[test]
fn mlt_summary_names_the_acceptance_the_mode_has() {
    let d = temp_dir("summary");
    for (mode, want, unwanted) in [
        ("pssmlt", "acceptance small ", None),
        ("veach", "acceptance ", Some("large")),
    ] {
        let args = tiny_mlt_render(mode);
        let o = mlt(&args.iter().map(String::as_str).collect::<Vec<_>>(), &d);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(0), "{e}");
        let line = e.lines().find(|l| l.starts_with("mlt: b = ")).expect(&e);
        assert!(line.contains(want), "{mode}: '{want}' in {line}");
        if let Some(u) = unwanted {
            assert!(!line.contains(u), "{mode}: no '{u}' in {line}");
        }
    }
}

/// `mlt compare` averages a reference of an integer multiple of the image's size down to it
/// (and says so); another size is bad input, one line naming the reference.
#[test]
fn compare_fits_the_reference() {
    let d = temp_dir("compare-fit");
    for (name, size) in [("a.exr", "8"), ("b.exr", "16"), ("c.exr", "12")] {
        let o = mlt(
            &[
                "render", "--quiet", "--spp", "1", "--width", size, "--height", size, "-o", name,
            ],
            &d,
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    }
    let o = mlt(&["compare", "a.exr", "b.exr"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("averaged down 2x2 to 8x8"),
        "{}",
        stderr(&o)
    );
    let o = mlt(&["compare", "a.exr", "c.exr"], &d);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("c.exr") && e.contains("12x12"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
}

/// One of `--width` and `--height` alone keeps the scene's aspect ratio (door-ajar is
/// 320x240), as in `mlt bench`; a derived side over the limit is bad input naming it.
#[test]
fn one_side_keeps_the_aspect_ratio() {
    let d = temp_dir("one-side");
    let scene = scenes_dir().join("door-ajar.toml");
    let scene = scene.to_str().unwrap();
    for (flag, v, size) in [("--height", "30", (40, 30)), ("--width", "20", (20, 15))] {
        let o = mlt(
            &[
                "render", scene, "--quiet", "--mode", "pt", "--spp", "1", flag, v, "-o", "a.exr",
            ],
            &d,
        );
        assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
        let img = read_exr(&d.join("a.exr")).unwrap();
        assert_eq!((img.width, img.height), size, "{flag} {v}");
    }
    let o = mlt(&["render", scene, "--height", "16000", "-o", "a.exr"], &d);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(e.contains("21333x16000") && e.contains("--width"), "{e}");
    assert_eq!(e.trim().lines().count(), 1, "{e}");
}

/// A reader that has gone (`mlt info | head -1`) ends the output quietly: exit status 0
/// and no panic, as any Unix filter. The pipe's read end is closed before the scene has
/// loaded, so the first write meets it closed.
#[test]
fn a_closed_stdout_is_no_panic() {
    let d = temp_dir("closed-stdout");
    let mut child = Command::new(env!("CARGO_BIN_EXE_mlt"))
        .arg("info")
        .current_dir(&d)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let o = child.wait_with_output().unwrap();
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(0), "{e}");
    assert!(!e.contains("panicked"), "{e}");
}

/// `mlt compare --halves` measures any image (a PFM from another renderer here) as the
/// bench does: the halves scaled to the provenance's `scale_to`, combined, and their noise
/// taken out. Constant images give the figures in closed form: halves 1 and 3 make r = 2
/// and noise 1 / 4.01; with scale_to 2 both halves become 2 and the noise 0.
#[test]
fn compare_halves_measures_as_the_bench_does() {
    use mlt::color::Rgb;
    use mlt::image_io::{Image, write_exr, write_pfm};
    let d = temp_dir("compare-halves");
    let flat = |v: f32| Image::new(4, 2, vec![Rgb::new(v, v, v); 8]);
    write_exr(&d.join("s-4x2.a.exr"), &flat(1.0), &[]).unwrap();
    write_exr(&d.join("s-4x2.b.exr"), &flat(3.0), &[]).unwrap();
    write_pfm(&d.join("x.pfm"), &flat(2.5)).unwrap();
    let figures = |o: &std::process::Output| -> (f64, f64, f64) {
        let out = String::from_utf8_lossy(&o.stdout).into_owned();
        let get = |key: &str| -> f64 {
            let line = out.lines().find(|l| l.starts_with(key)).expect(key);
            line[key.len()..]
                .split_whitespace()
                .next()
                .unwrap()
                .parse()
                .unwrap()
        };
        (get("relmse "), get("noise "), get("relmse - noise "))
    };
    let o = mlt(&["compare", "x.pfm", "s-4x2.a.exr", "--halves"], &d);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let (raw, noise, corrected) = figures(&o);
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-6 * b.abs().max(1e-12);
    assert!(
        close(raw, 0.25 / 4.01) && close(noise, 1.0 / 4.01),
        "{raw} {noise}"
    );
    // Noise above the figure: the bench's floor of a twentieth, marked.
    assert!(close(corrected, raw / 20.0), "{corrected}");
    assert!(String::from_utf8_lossy(&o.stdout).contains("reference-limited"));

    write(
        &d,
        "s-4x2.json",
        r#"{"mode": "veach", "seeds": [], "seconds": [], "spp": [],
        "width": 4, "height": 2, "max_depth": 5, "noise": null, "check": null,
        "scale_to": 2.0, "command": "", "version": ""}"#,
    );
    let o = mlt(
        &[
            "compare",
            "x.pfm",
            "s-4x2.a.exr",
            "--halves",
            "--max-relmse",
            "0.06",
        ],
        &d,
    );
    let (raw, noise, corrected) = figures(&o);
    assert!(
        close(raw, 0.25 / 4.01) && noise == 0.0 && close(corrected, raw),
        "{raw} {noise}"
    );
    assert_eq!(
        o.status.code(),
        Some(1),
        "the gate reads the corrected figure"
    );

    std::fs::remove_file(d.join("s-4x2.b.exr")).unwrap();
    let o = mlt(&["compare", "x.pfm", "s-4x2.a.exr", "--halves"], &d);
    let e = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{e}");
    assert!(
        e.contains("s-4x2.a.exr") && e.contains("second half"),
        "{e}"
    );
}

/// Without `--mode` a scene's requested integrator chooses the mode (Mitsuba's `bdpt` here,
/// a native scene's `integrator` key); `--mode` overrides it; a scene without one gets pt.
#[test]
fn the_scenes_integrator_chooses_the_mode() {
    let dir = temp_dir("scene-mode");
    let xml = write(
        &dir,
        "bdpt.xml",
        r#"<scene version="3.0.0">
  <integrator type="bdpt"><integer name="max_depth" value="3"/></integrator>
  <sensor type="perspective">
    <transform name="to_world"><lookat origin="0, 0, 3" target="0, 0, 0" up="0, 1, 0"/></transform>
    <film type="hdrfilm"><integer name="width" value="8"/><integer name="height" value="8"/></film>
  </sensor>
  <shape type="rectangle">
    <emitter type="area"><rgb name="radiance" value="1"/></emitter>
  </shape>
</scene>"#,
    );
    let toml = std::fs::read_to_string(scenes_dir().join("furnace.toml"))
        .unwrap()
        .replace("[render]", "[render]\nintegrator = \"mmlt\"");
    assert!(
        toml.contains("integrator = \"mmlt\""),
        "furnace.toml has a [render] table"
    );
    std::fs::copy(scenes_dir().join("furnace.obj"), dir.join("furnace.obj")).unwrap();
    let native = write(&dir, "furnace.toml", &toml);
    let mode_of = |scene: &Path, extra: &[&str]| {
        let out = dir.join("m.exr");
        let mut a = vec![
            "render",
            scene.to_str().unwrap(),
            "--quiet",
            "--spp",
            "1",
            "--bootstrap",
            "1000",
            "--chains",
            "16",
            "-o",
            out.to_str().unwrap(),
        ];
        a.extend_from_slice(extra);
        let o = mlt(&a, &dir);
        assert!(o.status.success(), "{}", stderr(&o));
        let stats = std::fs::read_to_string(dir.join("m.stats.json")).unwrap();
        let v: serde_json::Value = serde_json::from_str(&stats).unwrap();
        v["mode"].as_str().unwrap().to_string()
    };
    assert_eq!(mode_of(&xml, &[]), "bdpt");
    assert_eq!(mode_of(&xml, &["--mode", "pt"]), "pt");
    assert_eq!(mode_of(&native, &[]), "mmlt");
    assert_eq!(mode_of(&scenes_dir().join("glossy.toml"), &[]), "pt");
}

/// A scene's own default depth over a mode's cap is capped with a warning (mmlt keeps
/// state per depth, up to 64 bounces); an explicit `--max-depth` over it stays an error.
#[test]
fn a_scene_depth_over_the_modes_cap_is_capped_with_a_warning() {
    let dir = temp_dir("depth-cap");
    let toml = std::fs::read_to_string(scenes_dir().join("furnace.toml"))
        .unwrap()
        .replace("max_depth = 5", "max_depth = 100");
    assert!(toml.contains("max_depth = 100"));
    std::fs::copy(scenes_dir().join("furnace.obj"), dir.join("furnace.obj")).unwrap();
    let scene = write(&dir, "deep.toml", &toml);
    let out = dir.join("d.exr");
    let args = |extra: &[&'static str]| {
        let mut a: Vec<String> = [
            "render",
            scene.to_str().unwrap(),
            "--mode",
            "mmlt",
            "--spp",
            "1",
            "--bootstrap",
            "2000",
            "--chains",
            "16",
            "-o",
            out.to_str().unwrap(),
        ]
        .iter()
        .map(|s| s.to_string())
        .collect();
        a.extend(extra.iter().map(|s| s.to_string()));
        a
    };
    let run = |a: Vec<String>| {
        let refs: Vec<&str> = a.iter().map(|s| s.as_str()).collect();
        mlt(&refs, &dir)
    };
    let o = run(args(&[]));
    let e = stderr(&o);
    assert!(o.status.success(), "{e}");
    assert!(
        e.contains("warning: the scene's max depth 100 exceeds mmlt's cap of 64"),
        "{e}"
    );
    let stats = std::fs::read_to_string(dir.join("d.stats.json")).unwrap();
    let v: serde_json::Value = serde_json::from_str(&stats).unwrap();
    assert_eq!(v["settings"]["max_depth"], 64);
    // pt has no cap: the scene's depth stands, without a warning.
    let mut a = args(&[]);
    a[3] = "pt".into();
    let o = run(a);
    assert!(!stderr(&o).contains("exceeds"), "{}", stderr(&o));
    let o = run(args(&["--max-depth", "100"]));
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("--max-depth must be at most 64"),
        "{}",
        stderr(&o)
    );
}

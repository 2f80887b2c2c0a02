//! Sharded renders (`--shard K/N`, `mlt merge`): for fixed work the merged image is the
//! unsharded render's bit for bit, with the same statistics, in every mode and for any N;
//! the merge refuses shards that do not belong together, naming the file.

mod common;

use common::{load, mlt, render, settings, stderr};
use mlt::driver::units::Shard;
use mlt::film::Film;
use mlt::filter::FilterKind;
use mlt::render::merge::{Part, merge};
use mlt::render::{Mode, RenderOutput, RenderSettings};
use mlt::scene::Scene;
use mlt::veach::DirectKind;

/// The caustic scene, small: a glass sphere's fireflies beside dim diffuse light give its
/// pixels addends of very different sizes, so that f64 sums depend on their order.
fn scene() -> Scene {
    let mut s = load("caustic.toml");
    s.set_resolution(24, 18);
    s
}

fn small(mode: Mode, spp: u32) -> RenderSettings {
    let mut s = settings(mode, spp, 5, FilterKind::Gaussian, 7);
    s.metropolis.bootstrap = 4_000;
    s.metropolis.chains = 64;
    s
}

/// Render the `n` shards of `s` and merge them in memory as `mlt merge` does.
fn merged(scene: &Scene, s: &RenderSettings, n: u32) -> RenderOutput {
    let mut commons = Vec::new();
    let mut parts = Vec::new();
    let mut films: Vec<Film> = Vec::new();
    for k in 0..n {
        let mut sk = s.clone();
        sk.shard = Some(Shard { k, n });
        let out = render(scene, &sk);
        assert!(out.pixels.is_empty(), "a shard makes no image");
        let part = out.shard.expect("a shard part");
        commons.push(part.common);
        parts.push(Part {
            tally: part.tally,
            films: part.films.len(),
        });
        films.extend(part.films);
    }
    for c in &commons[1..] {
        assert_eq!(
            c, &commons[0],
            "every shard computes the same shared figures"
        );
    }
    let mut next = films.into_iter();
    merge(
        s.mode,
        (scene.camera.width, scene.camera.height),
        &commons[0],
        &parts,
        &mut |f| {
            *f = next.next().expect("enough films");
            Ok(())
        },
    )
    .expect("merges")
}

fn bits(px: &[mlt::color::Rgb]) -> Vec<[u32; 3]> {
    px.iter()
        .map(|p| [p.r.to_bits(), p.g.to_bits(), p.b.to_bits()])
        .collect()
}

/// The merge of `n` shards equals the unsharded render: pixels bit for bit, counters,
/// samples per pixel and the Metropolis statistics (less the bootstrap's seconds).
fn assert_identical(s: &RenderSettings, ns: &[u32]) {
    let scene = scene();
    let one = render(&scene, s);
    assert!(
        one.pixels.iter().any(|p| p.r > 0.0),
        "the image is not black"
    );
    for &n in ns {
        let m = merged(&scene, s, n);
        let what = format!("{} with {n} shards", s.mode.name());
        assert!(
            bits(&m.pixels) == bits(&one.pixels),
            "{what}: pixels differ"
        );
        // Below the f32 image, the f64 sums it was rounded from: a change in the order of
        // additions shows here first (an f32 pixel hides most of them).
        assert_eq!(m.sums.len(), one.sums.len(), "{what}: films");
        for (a, b) in m.sums.iter().zip(&one.sums) {
            let same = a
                .sums()
                .iter()
                .zip(b.sums())
                .all(|(x, y)| x.to_array().map(f64::to_bits) == y.to_array().map(f64::to_bits));
            assert!(same, "{what}: film sums differ");
        }
        assert_eq!(m.counters, one.counters, "{what}: counters");
        assert_eq!(m.spp_done, one.spp_done, "{what}: spp");
        let clean = |o: &RenderOutput| {
            o.mlt.clone().map(|mut st| {
                st.bootstrap_seconds = 0.0;
                st
            })
        };
        assert_eq!(clean(&m), clean(&one), "{what}: statistics");
        if let (Some(a), Some(b)) = (&m.veach, &one.veach) {
            let ja = serde_json::to_string(a).unwrap();
            let jb = serde_json::to_string(b).unwrap();
            assert_eq!(ja, jb, "{what}: veach statistics");
        }
    }
}

#[test]
fn pt_shards_merge_to_the_same_image() {
    // 20 passes: blocks of one and two passes, shards of uneven size.
    assert_identical(&small(Mode::Pt, 20), &[2, 3, 16]);
}

#[test]
fn pt_with_fewer_passes_than_blocks() {
    assert_identical(&small(Mode::Pt, 5), &[4]);
}

#[test]
fn bdpt_shards_merge_to_the_same_image() {
    assert_identical(&small(Mode::Bdpt, 8), &[3]);
}

#[test]
fn pssmlt_shards_merge_to_the_same_image() {
    assert_identical(&small(Mode::Pssmlt, 8), &[2, 5]);
}

#[test]
fn mmlt_shards_merge_to_the_same_image() {
    assert_identical(&small(Mode::Mmlt, 8), &[4]);
}

#[test]
fn veach_shards_merge_to_the_same_image() {
    assert_identical(&small(Mode::Veach, 8), &[3]);
}

#[test]
fn veach_with_a_direct_pass_shards_both() {
    let mut s = small(Mode::Veach, 8);
    s.veach.direct = DirectKind::Separate;
    s.veach.direct_spp = 6;
    assert_identical(&s, &[4]);
}

#[test]
fn fused_shards_merge_to_the_same_image() {
    assert_identical(&small(Mode::Fused, 8), &[2]);
}

/// The command line: shard files written, merged by `mlt merge` into the image `mlt render`
/// writes (pixels bit for bit); shards that do not belong together refused with exit 2
/// and the file named.
#[test]
fn merge_command_checks_its_shards() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let base = [
        "render",
        "--mode",
        "pssmlt",
        "--spp",
        "4",
        "--height",
        "16",
        "--bootstrap",
        "2000",
        "--chains",
        "32",
        "--seed",
        "3",
        "--quiet",
    ];
    let run = |extra: &[&str]| {
        let mut a: Vec<&str> = base.to_vec();
        a.extend_from_slice(extra);
        let o = mlt(&a, d);
        assert!(o.status.success(), "{a:?}: {}", stderr(&o));
    };
    run(&["-o", "full.exr"]);
    for k in 0..3 {
        run(&["-o", "part.exr", "--shard", &format!("{k}/3")]);
    }
    let o = mlt(
        &[
            "merge",
            "merged.exr",
            "part.shard2",
            "part.shard0",
            "part.shard1",
        ],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let a = mlt::image_io::read_exr(&d.join("merged.exr")).unwrap();
    let b = mlt::image_io::read_exr(&d.join("full.exr")).unwrap();
    assert!(bits(&a.pixels) == bits(&b.pixels), "merged image differs");
    assert!(d.join("merged.stats.json").exists());
    // Each machine its own thread count: the same shard.
    run(&["-o", "thr.exr", "--shard", "1/3", "--threads", "1"]);
    let o = mlt(
        &[
            "merge",
            "m2.exr",
            "part.shard0",
            "thr.shard1",
            "part.shard2",
        ],
        d,
    );
    assert!(o.status.success(), "{}", stderr(&o));
    let c = mlt::image_io::read_exr(&d.join("m2.exr")).unwrap();
    assert!(bits(&c.pixels) == bits(&b.pixels), "merged image differs");

    let refused = |args: &[&str], needle: &str| {
        let o = mlt(args, d);
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {e}");
        assert!(e.contains(needle), "{args:?}: '{e}' lacks '{needle}'");
        assert!(!e.contains("panicked"), "{e}");
    };
    refused(
        &["merge", "m.exr", "part.shard0", "part.shard1"],
        "shard 2 of 3 missing",
    );
    refused(
        &[
            "merge",
            "m.exr",
            "part.shard0",
            "part.shard1",
            "part.shard1",
            "part.shard2",
        ],
        "given twice",
    );
    // Another seed: the same shard numbers, another render.
    let mut a: Vec<&str> = base.to_vec();
    a[12] = "4";
    a.extend_from_slice(&["-o", "other.exr", "--shard", "1/3"]);
    assert!(mlt(&a, d).status.success());
    refused(
        &[
            "merge",
            "m.exr",
            "part.shard0",
            "other.shard1",
            "part.shard2",
        ],
        "other.shard1: not a shard of the same render",
    );
    // A damaged file: one byte of a film changed; a truncated one.
    let mut bytes = std::fs::read(d.join("part.shard1")).unwrap();
    let at = bytes.len() - 100;
    bytes[at] ^= 1;
    std::fs::write(d.join("bad.shard1"), &bytes).unwrap();
    refused(
        &["merge", "m.exr", "part.shard0", "bad.shard1", "part.shard2"],
        "bad.shard1: checksum mismatch",
    );
    std::fs::write(d.join("cut.shard1"), &bytes[..bytes.len() - 1]).unwrap();
    refused(
        &["merge", "m.exr", "part.shard0", "cut.shard1", "part.shard2"],
        "cut.shard1",
    );
    assert!(!d.join("m.exr").exists(), "a refused merge writes no image");
    // A time budget has no fixed share to split.
    let o = mlt(
        &["render", "--shard", "0/2", "--time", "1", "-o", "t.exr"],
        d,
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--shard renders fixed work"));
    let o = mlt(
        &["render", "--shard", "0/2", "--spp", "1", "--png", "p.png"],
        d,
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    // A Mitsuba -D override is part of the scene (here one the fixed size makes moot): shards
    // made with other values do not merge.
    let xml = common::scenes_dir().join("classic/cornell-box/scene.xml");
    let xml = xml.to_string_lossy();
    for (k, v) in [(0, "64"), (1, "32")] {
        let shard = format!("{k}/2");
        let define = format!("resx={v}");
        let a = [
            "render", &xml, "-D", &define, "--width", "12", "--height", "12", "--spp", "2",
            "--quiet", "-o", "mx.exr", "--shard", &shard,
        ];
        let o = mlt(&a, d);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    refused(
        &["merge", "m.exr", "mx.shard0", "mx.shard1"],
        "they differ in the scene",
    );
}

//! The shard file (`OUT.shardK`): what a `--shard K/N` render hands to `mlt merge`.
//!
//! Layout (little-endian; `docs/shards.md`):
//! - 8 bytes `MLTSHARD`, a u32 format version ([`VERSION`]), a u64 header length H;
//! - H bytes of JSON: the [`Header`] (provenance, settings, the shard's units, the mode's
//!   figures);
//! - the unit films in unit order, each width x height pixels of three f64 sums (RGB), row by
//!   row: the un-normalised film sums, before any scale;
//! - 32 bytes: the BLAKE3 hash of everything before them, so that a truncated or damaged
//!   file is refused.
//!
//! The file is written whole (a temporary file renamed into place) or not at all, so a
//! shard that crashed leaves no file and the merge names it as missing. Floats in the JSON
//! are printed in their shortest round-trip form and parsed exactly (serde_json's
//! `float_roundtrip`), so every figure comes back with its bits.

use crate::film::Film;
use crate::image_io::write_atomically;
use anyhow::{Context, Result, bail};
use glam::DVec3;
use serde::{Deserialize, Serialize};
use std::fs::File;
use std::io::{BufReader, BufWriter, Read, Write};
use std::path::{Path, PathBuf};

pub const MAGIC: &[u8; 8] = b"MLTSHARD";
/// The format version; a merge refuses any other.
pub const VERSION: u32 = 1;

/// Seconds a shard spent, reported (summed over shards) by the merge.
#[derive(Clone, Copy, Debug, Default, Serialize, Deserialize, PartialEq)]
pub struct Timing {
    pub load_seconds: f64,
    pub bvh_build_seconds: f64,
    pub render_seconds: f64,
    pub wall_seconds: f64,
}

/// What a shard file says of itself.
#[derive(Clone, Debug, Serialize, Deserialize, PartialEq)]
pub struct Header {
    /// Shard k of n (0-based).
    pub shard: u32,
    pub shards: u32,
    /// The units this file holds, [first_unit, end_unit) of total_units.
    pub first_unit: usize,
    pub end_unit: usize,
    pub total_units: usize,
    pub mode: String,
    /// The render settings as the image header records them, less the thread count
    /// (which does not change the image): equal in every shard of one render.
    pub settings: String,
    pub scene: String,
    /// BLAKE3 of every file the scene read, the Mitsuba `-D` overrides and the resolution,
    /// taken when the scene was loaded ([`scene_hash`]).
    pub scene_hash: String,
    pub width: u32,
    pub height: u32,
    /// The renderer's commit (`-dirty` with uncommitted changes) and version.
    pub commit: String,
    pub version: String,
    pub command_line: String,
    pub threads: usize,
    pub timing: Timing,
    /// The mode's figures every shard computes alike (the bootstrap's, the chains'
    /// allocation): equal in every shard of one render.
    pub common: serde_json::Value,
    /// The mode's figures of this shard's units.
    pub tally: serde_json::Value,
    /// Unit films that follow the header (end_unit - first_unit, or none for a mode whose
    /// shard holds no film of that unit).
    pub films: usize,
}

/// BLAKE3 (16 hex digits) of the scene's inputs in order (a built-in file, which is not on
/// disk, by its name), the `-D name=value` overrides and the resolution: what the image
/// depends on besides the settings. Taken right after loading, so that a file edited while
/// the shard renders does not pass for the one it rendered.
pub fn scene_hash(
    inputs: &[PathBuf],
    defines: &[(String, String)],
    width: u32,
    height: u32,
) -> String {
    let mut h = blake3::Hasher::new();
    let mut part = |bytes: &[u8]| {
        h.update(&(bytes.len() as u64).to_le_bytes());
        h.update(bytes);
    };
    for p in inputs {
        match std::fs::read(p) {
            Ok(bytes) => part(&bytes),
            Err(_) => part(p.to_string_lossy().as_bytes()),
        }
    }
    for (k, v) in defines {
        part(k.as_bytes());
        part(v.as_bytes());
    }
    part(&width.to_le_bytes());
    part(&height.to_le_bytes());
    h.finalize().to_hex()[..16].to_string()
}

/// A writer that hashes what it writes.
struct Hashing<W: Write> {
    inner: W,
    hash: blake3::Hasher,
}

impl<W: Write> Write for Hashing<W> {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        let n = self.inner.write(buf)?;
        self.hash.update(&buf[..n]);
        Ok(n)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        self.inner.flush()
    }
}

/// Write `header` and `films` to `path` whole or not at all.
pub fn write(path: &Path, header: &Header, films: &[&Film]) -> Result<()> {
    let json = serde_json::to_vec(header).context("shard header")?;
    write_atomically(path, |tmp| {
        let f = File::create(tmp).with_context(|| format!("{}: cannot write", tmp.display()))?;
        let mut w = Hashing {
            inner: BufWriter::new(f),
            hash: blake3::Hasher::new(),
        };
        w.write_all(MAGIC)?;
        w.write_all(&VERSION.to_le_bytes())?;
        w.write_all(&(json.len() as u64).to_le_bytes())?;
        w.write_all(&json)?;
        for film in films {
            for v in film.sums() {
                for c in [v.x, v.y, v.z] {
                    w.write_all(&c.to_le_bytes())?;
                }
            }
        }
        let digest = w.hash.finalize();
        let mut inner = w.inner;
        inner.write_all(digest.as_bytes())?;
        inner.flush()?;
        inner.into_inner().map_err(|e| e.into_error())?.sync_all()?;
        Ok(())
    })
    .with_context(|| format!("{}: cannot write the shard", path.display()))
}

/// A shard file open for reading: its header, then its films one at a time (the merge
/// streams them), then [`Reader::finish`] checks the hash.
pub struct Reader {
    path: PathBuf,
    file: BufReader<File>,
    hash: blake3::Hasher,
    pub header: Header,
    films_left: usize,
    buf: Vec<u8>,
}

impl Reader {
    /// Open `path` and read its header; its length must be what the header says.
    pub fn open(path: &Path) -> Result<Reader> {
        let at = || format!("{}", path.display());
        let file = File::open(path).with_context(|| format!("{}: cannot read", at()))?;
        let len = file.metadata().with_context(at)?.len();
        let mut file = BufReader::new(file);
        let mut hash = blake3::Hasher::new();
        let mut fixed = [0u8; 20];
        file.read_exact(&mut fixed)
            .map_err(|_| anyhow::anyhow!("{}: not a shard file (too short)", at()))?;
        hash.update(&fixed);
        if &fixed[..8] != MAGIC {
            bail!("{}: not a shard file (no MLTSHARD signature)", at());
        }
        let version = u32::from_le_bytes(fixed[8..12].try_into().expect("4 bytes"));
        if version != VERSION {
            bail!(
                "{}: shard format version {version}, this mlt reads {VERSION}",
                at()
            );
        }
        let hlen = u64::from_le_bytes(fixed[12..20].try_into().expect("8 bytes"));
        if hlen > len {
            bail!("{}: truncated shard file (header)", at());
        }
        let mut json = vec![0u8; hlen as usize];
        file.read_exact(&mut json)
            .map_err(|_| anyhow::anyhow!("{}: truncated shard file (header)", at()))?;
        hash.update(&json);
        let header: Header = serde_json::from_slice(&json)
            .map_err(|e| anyhow::anyhow!("{}: bad shard header: {e}", at()))?;
        let max = crate::scene::toml::MAX_RESOLUTION;
        if header.width == 0 || header.height == 0 || header.width > max || header.height > max {
            bail!(
                "{}: bad shard header: {}x{} pixels",
                at(),
                header.width,
                header.height
            );
        }
        let film_bytes = header.width as u64 * header.height as u64 * 24;
        let expect = 20 + hlen + header.films as u64 * film_bytes + 32;
        if len != expect {
            bail!(
                "{}: {} bytes where the header promises {expect}: the shard is truncated or damaged",
                at(),
                len
            );
        }
        Ok(Reader {
            path: path.to_path_buf(),
            file,
            hash,
            films_left: header.films,
            buf: vec![
                0u8;
                if header.films > 0 {
                    film_bytes as usize
                } else {
                    0
                }
            ],
            header,
        })
    }

    /// The next unit film into `film` (its size must be the header's); false when none is
    /// left.
    pub fn next_film(&mut self, film: &mut Film) -> Result<bool> {
        if self.films_left == 0 {
            return Ok(false);
        }
        self.file
            .read_exact(&mut self.buf)
            .with_context(|| format!("{}: truncated shard file", self.path.display()))?;
        self.hash.update(&self.buf);
        for (v, c) in film.sums_mut().iter_mut().zip(self.buf.chunks_exact(24)) {
            let f = |i: usize| f64::from_le_bytes(c[i..i + 8].try_into().expect("8 bytes"));
            *v = DVec3::new(f(0), f(8), f(16));
        }
        self.films_left -= 1;
        Ok(true)
    }

    /// Check the hash over the whole file (after every film was read).
    pub fn finish(mut self) -> Result<()> {
        let mut skip = Film::new(self.header.width, self.header.height, dummy_filter());
        while self.next_film(&mut skip)? {}
        let mut digest = [0u8; 32];
        self.file
            .read_exact(&mut digest)
            .with_context(|| format!("{}: truncated shard file", self.path.display()))?;
        if self.hash.finalize().as_bytes() != &digest {
            bail!(
                "{}: checksum mismatch: the shard file is damaged",
                self.path.display()
            );
        }
        Ok(())
    }
}

/// A filter for films that are only added, never splatted into.
pub fn dummy_filter() -> crate::filter::Filter {
    crate::filter::Filter::new(crate::filter::FilterKind::Box)
}

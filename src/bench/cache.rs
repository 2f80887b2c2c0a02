//! The cache of rendered references, `DIR/cache/LABEL-KEY.exr`: the key names everything
//! the reference image depends on, so a stale one is never read back.

use crate::render::RenderSettings;
use std::path::PathBuf;

/// The cache key of a reference rendered with `settings` at `width` x `height` from a scene
/// that read the files `inputs` (the scene file, its meshes, textures, included files): 16
/// hex digits of a BLAKE3 hash over the renderer's version, the settings (less the thread
/// count, which does not change the image) and the contents of every input in order.
/// BLAKE3, not std's `DefaultHasher`, whose output may change between Rust releases.
pub fn key(
    inputs: &[PathBuf],
    settings: &RenderSettings,
    width: u32,
    height: u32,
) -> std::io::Result<String> {
    let mut h = blake3::Hasher::new();
    // Each part is preceded by its length, so that no two lists of parts hash alike.
    let mut part = |bytes: &[u8]| {
        h.update(&(bytes.len() as u64).to_le_bytes());
        h.update(bytes);
    };
    part(env!("CARGO_PKG_VERSION").as_bytes());
    let settings = RenderSettings {
        threads: 0,
        ..settings.clone()
    };
    let json = serde_json::to_string(&settings).expect("settings serialise");
    part(json.as_bytes());
    part(&width.to_le_bytes());
    part(&height.to_le_bytes());
    for p in inputs {
        let bytes = std::fs::read(p).map_err(|e| {
            std::io::Error::new(e.kind(), format!("{}: cannot read: {e}", p.display()))
        })?;
        part(&bytes);
    }
    Ok(h.finalize().to_hex()[..16].to_string())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bench::ModeSpec;
    use crate::render::Mode;
    use crate::scene::RenderDefaults;

    /// The key follows every input's content and the settings, not the thread count.
    #[test]
    fn the_key_follows_inputs_and_settings() {
        let dir = std::env::temp_dir().join(format!("mlt-cache-key-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let (scene, mesh) = (dir.join("s.toml"), dir.join("m.obj"));
        std::fs::write(&scene, "scene").unwrap();
        std::fs::write(&mesh, "mesh 1").unwrap();
        let inputs = [scene.clone(), mesh.clone()];
        let bdpt = |time: f64, threads: usize| {
            ModeSpec::plain(Mode::Bdpt)
                .settings(&RenderDefaults::default(), 1, time, threads)
                .unwrap()
        };
        let k = key(&inputs, &bdpt(10.0, 0), 64, 48).unwrap();
        assert_eq!(k.len(), 16);
        assert_eq!(k, key(&inputs, &bdpt(10.0, 0), 64, 48).unwrap(), "stable");
        assert_eq!(k, key(&inputs, &bdpt(10.0, 7), 64, 48).unwrap(), "threads");
        assert_ne!(k, key(&inputs, &bdpt(20.0, 0), 64, 48).unwrap(), "time");
        assert_ne!(k, key(&inputs, &bdpt(10.0, 0), 64, 64).unwrap(), "size");
        assert_ne!(
            k,
            key(&inputs[..1], &bdpt(10.0, 0), 64, 48).unwrap(),
            "inputs"
        );
        std::fs::write(&mesh, "mesh 2").unwrap();
        assert_ne!(
            k,
            key(&inputs, &bdpt(10.0, 0), 64, 48).unwrap(),
            "a mesh changed"
        );
        let e = key(&[dir.join("gone.obj")], &bdpt(10.0, 0), 64, 48).unwrap_err();
        assert!(e.to_string().contains("gone.obj"), "{e}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}

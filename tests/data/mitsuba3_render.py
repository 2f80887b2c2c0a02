"""Render a shared scene with Mitsuba 3 itself, as a second reference for tests/shared_scenes.rs.

The scenes' reference.exr files were rendered by Tungsten from the author's original scene
files, not from the Mitsuba 3 XML that ships beside them. Where the two disagree, Mitsuba 3
rendering that XML says which side the XML is on. This script renders SCENE_DIR/scene.xml
with Mitsuba 3's own path tracer, box filter (as the tests render), at W x H, SPP samples
per pixel and MAX_DEPTH path edges (Mitsuba's count: bounces + 1), and writes OUT (EXR).

    pip install mitsuba==3.9.1
    python3 tests/data/mitsuba3_render.py scenes/classic/veach-ajar 80 45 8192 12 1 \
        tests/data/veach-ajar-mitsuba3-s1.exr

The scene folder is read, never written: the XML is loaded from a string with the folder
on Mitsuba's file resolver, its tent filter replaced by a box.
"""

import pathlib
import sys
import time

import mitsuba as mi


def main():
    scene_dir, w, h, spp, depth, seed, out = sys.argv[1:8]
    mi.set_variant("scalar_rgb")
    scene_dir = pathlib.Path(scene_dir).resolve()
    xml = (scene_dir / "scene.xml").read_text()
    if '<rfilter type="tent" />' not in xml:
        sys.exit(f"{scene_dir}/scene.xml: no tent filter to replace")
    xml = xml.replace('<rfilter type="tent" />', '<rfilter type="box" />')
    mi.file_resolver().prepend(str(scene_dir))
    start = time.time()
    scene = mi.load_string(
        xml, integrator="path", resx=int(w), resy=int(h), spp=int(spp), max_depth=int(depth)
    )
    img = mi.render(scene, spp=int(spp), seed=int(seed))
    mi.Bitmap(img).write(out)
    print(f"{out}: {w}x{h}, {spp} spp, max_depth {depth}, seed {seed}, {time.time() - start:.1f} s")


if __name__ == "__main__":
    main()

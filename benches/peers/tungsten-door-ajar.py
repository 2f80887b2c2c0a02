#!/usr/bin/env python3
"""Write scenes/door-ajar.toml as a Tungsten scene (JSON and meshes) into OUT_DIR.

    benches/peers/tungsten-door-ajar.py OUT_DIR [--width 160 --height 120]

A one-scene translation, by hand, of what door-ajar.toml says (see benches/peers/README.md
for how it is used and how well it matches): the same OBJ meshes, materials and lamp, the
camera's vertical field of view turned into Tungsten's horizontal one, the floor's
checkerboard uv scale (1.25, Mitsuba's 2 x 2 cells per unit) baked into the floor's vt
since Tungsten's checker takes whole cells per uv unit, and the conductors' eta and k
copied from src/bsdf/conductor.rs so that both renderers use the same numbers. Tungsten's
multiplexed MLT keeps its own defaults (3,000,000 initial samples, large steps of 0.1).
"""
import argparse
import json
import math
import os
import shutil

ROOT = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..")
SCENES = os.path.join(ROOT, "scenes")
AL = dict(eta=[1.65746, 0.880369, 0.521229], k=[9.22387, 6.26952, 4.837])
AU = dict(eta=[0.143119, 0.374957, 1.44248], k=[3.98316, 2.38572, 1.60322])
UV_SCALE = 1.25
FOV_VERTICAL = 55.0


def mesh(name, bsdf, **extra):
    d = dict(type="mesh", file=name + ".obj", bsdf=bsdf, smooth=False,
             backface_culling=False, recompute_normals=False, transform={})
    d.update(extra)
    return d


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--width", type=int, default=160)
    ap.add_argument("--height", type=int, default=120)
    a = ap.parse_args()
    os.makedirs(a.out, exist_ok=True)
    for f in ["walls", "door", "handle", "table", "crate", "lamp"]:
        shutil.copy(os.path.join(SCENES, "door-ajar", f + ".obj"), a.out)
    shutil.copy(os.path.join(SCENES, "sphere.obj"), a.out)
    with open(os.path.join(SCENES, "door-ajar", "floor.obj")) as src:
        lines = []
        for line in src.read().splitlines():
            if line.startswith("vt "):
                line = "vt " + " ".join("%g" % (float(x) * UV_SCALE) for x in line.split()[1:])
            lines.append(line)
    with open(os.path.join(a.out, "floor.obj"), "w") as dst:
        dst.write("\n".join(lines) + "\n")
    # Ours: colour0 where floor(2 u) and floor(2 v) have the same parity; Tungsten's
    # checker is "on" where they differ.
    checker = dict(type="checker", on_color=[0.2, 0.2, 0.22], off_color=[0.7, 0.7, 0.68],
                   res_u=2, res_v=2)
    bsdfs = [
        dict(name="wall", type="lambert", albedo=[0.7, 0.7, 0.7]),
        dict(name="floor", type="lambert", albedo=checker),
        dict(name="door", type="lambert", albedo=[0.6, 0.42, 0.26]),
        dict(name="handle", type="rough_conductor", distribution="ggx", roughness=0.15, **AL),
        dict(name="table", type="lambert", albedo=[0.42, 0.27, 0.16]),
        dict(name="crate", type="lambert", albedo=[0.35, 0.45, 0.6]),
        dict(name="gold", type="rough_conductor", distribution="ggx", roughness=0.08, **AU),
        dict(name="glass", type="dielectric", ior=1.5),
        dict(name="lamp", type="lambert", albedo=0.0),
    ]
    prims = [mesh(f, m) for f, m in [("walls", "wall"), ("floor", "floor"), ("door", "door"),
                                     ("handle", "handle"), ("table", "table"),
                                     ("crate", "crate")]]
    prims.append(mesh("lamp", "lamp", emission=[3000.0, 2700.0, 2200.0]))
    prims.append(mesh("sphere", "gold", smooth=True,
                      transform=dict(position=[0.95, 0.93, 2.35], scale=0.17)))
    prims.append(mesh("sphere", "glass", smooth=True,
                      transform=dict(position=[1.5, 0.91, 2.15], scale=0.15)))
    aspect = a.width / a.height
    fov_h = math.degrees(2 * math.atan(math.tan(math.radians(FOV_VERTICAL / 2)) * aspect))
    scene = dict(
        media=[], bsdfs=bsdfs, primitives=prims,
        camera=dict(type="pinhole", fov=fov_h, resolution=[a.width, a.height],
                    reconstruction_filter="tent", tonemap="linear",
                    transform=dict(position=[3.7, 1.5, 0.3], look_at=[1.7, 0.8, 3.4],
                                   up=[0, 1, 0])),
        # max_bounces counts scattering vertices, as our max_depth (16) does.
        integrator=dict(type="multiplexed_mlt", min_bounces=0, max_bounces=16,
                        enable_consistency_checks=False, enable_two_sided_shading=True,
                        initial_sample_pool=3000000, large_step_probability=0.1,
                        image_pyramid=False),
        renderer=dict(output_file="render.png", hdr_output_file="render.pfm",
                      overwrite_output_files=True, adaptive_sampling=False,
                      enable_resume_render=False, stratified_sampler=True, scene_bvh=True,
                      spp=1000000, spp_step=4, checkpoint_interval="0", timeout="0"))
    with open(os.path.join(a.out, "scene.json"), "w") as f:
        json.dump(scene, f, indent=1)


if __name__ == "__main__":
    main()

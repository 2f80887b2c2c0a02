#!/usr/bin/env python3
"""Regenerate the OBJ geometry of our own benchmark scenes.

    python3 scenes/tools/gen_scenes.py        (from anywhere; writes next to scenes/*.toml)

Writes scenes/door-ajar/*.obj, scenes/caustic/*.obj, scenes/glossy/*.obj and
scenes/torus-cube/*.obj. One OBJ per
material: the materials themselves (rough conductors and dielectrics, which MTL cannot
express) live in the scene's TOML and are assigned per [[shape]]. Spheres are not generated
here: the scenes reuse scenes/sphere.obj (a unit UV sphere with smooth vertex normals)
through a transform.

Conventions: y is up, lengths in metres. The front of every face (its counter-clockwise
side) is given explicitly: room shells face inwards, solids outwards, lights towards what
they light. Texture coordinates (vt) are world-space metres of the surface, so a TOML
uv_scale of s gives checkerboard cells of 0.5 / s metres.
"""

import math
import os

HERE = os.path.dirname(os.path.abspath(__file__))
SCENES = os.path.dirname(HERE)


def sub(a, b):
    return (a[0] - b[0], a[1] - b[1], a[2] - b[2])


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    return a[0] * b[0] + a[1] * b[1] + a[2] * b[2]


def normalize(a):
    n = math.sqrt(dot(a, a))
    return (a[0] / n, a[1] / n, a[2] / n)


class Mesh:
    """Vertices, optional texture coordinates and normals, faces grouped in objects."""

    def __init__(self, comment):
        self.comment = comment
        self.v, self.vt, self.vn = [], [], []
        self.objects = []  # (name, [faces]); a face is [(vi, ti | None, ni | None), ...]

    def object(self, name):
        self.objects.append((name, []))

    def vertex(self, p, uv=None, n=None):
        self.v.append(p)
        vi = len(self.v)
        ti = ni = None
        if uv is not None:
            self.vt.append(uv)
            ti = len(self.vt)
        if n is not None:
            self.vn.append(n)
            ni = len(self.vn)
        return (vi, ti, ni)

    def face(self, corners):
        self.objects[-1][1].append(corners)

    def polygon(self, pts, normal, uvs=None):
        """A planar convex polygon whose front faces `normal` (winding fixed to match)."""
        e = cross(sub(pts[1], pts[0]), sub(pts[2], pts[0]))
        order = list(range(len(pts)))
        if dot(e, normal) < 0:
            order.reverse()
        self.face([self.vertex(pts[i], uvs[i] if uvs else None) for i in order])

    def quad_xz(self, x0, x1, z0, z1, y, up, uv=False):
        """Horizontal rectangle at height y, front up (up=True) or down."""
        pts = [(x0, y, z0), (x1, y, z0), (x1, y, z1), (x0, y, z1)]
        uvs = [(p[0], p[2]) for p in pts] if uv else None
        self.polygon(pts, (0, 1 if up else -1, 0), uvs)

    def box(self, lo, hi, inward=False, xform=None, uv=False, skip=()):
        """Axis-aligned box (optionally mapped through xform(point)); faces outward unless
        inward. With uv, each face gets planar metre coordinates. skip: faces to leave out,
        of "-x", "+x", "-y", "+y", "-z", "+z"."""
        (x0, y0, z0), (x1, y1, z1) = lo, hi
        s = -1 if inward else 1
        faces = [
            ([(x0, y0, z0), (x0, y1, z0), (x0, y1, z1), (x0, y0, z1)], (-s, 0, 0), (2, 1)),
            ([(x1, y0, z0), (x1, y1, z0), (x1, y1, z1), (x1, y0, z1)], (s, 0, 0), (2, 1)),
            ([(x0, y0, z0), (x1, y0, z0), (x1, y0, z1), (x0, y0, z1)], (0, -s, 0), (0, 2)),
            ([(x0, y1, z0), (x1, y1, z0), (x1, y1, z1), (x0, y1, z1)], (0, s, 0), (0, 2)),
            ([(x0, y0, z0), (x1, y0, z0), (x1, y1, z0), (x0, y1, z0)], (0, 0, -s), (0, 1)),
            ([(x0, y0, z1), (x1, y0, z1), (x1, y1, z1), (x0, y1, z1)], (0, 0, s), (0, 1)),
        ]
        names = ["-x", "+x", "-y", "+y", "-z", "+z"]
        for name, (pts, n, (a, b)) in zip(names, faces):
            if name in skip:
                continue
            uvs = [(p[a], p[b]) for p in pts] if uv else None
            if xform:
                c = xform((0, 0, 0))
                n = sub(xform(n), c)
                pts = [xform(p) for p in pts]
            self.polygon(pts, n, uvs)

    def surface(self, f, nu, nv, closed_u=True, closed_v=False):
        """Smooth parametric surface f(u, v) -> (point, normal), u, v in [0, 1]; faces
        front towards the normals."""
        rows = []
        for j in range(nv + 1):
            if closed_v and j == nv:
                rows.append(rows[0])
                continue
            row = []
            for i in range(nu + 1):
                if closed_u and i == nu:
                    row.append(row[0])
                    continue
                p, n = f(i / nu, j / nv)
                row.append(self.vertex(p, None, normalize(n)))
            rows.append(row)
        for j in range(nv):
            for i in range(nu):
                a, b, c, d = rows[j][i], rows[j][i + 1], rows[j + 1][i + 1], rows[j + 1][i]
                pa, pb, pc, pd = (self.v[k[0] - 1] for k in (a, b, c, d))
                na = self.vn[a[2] - 1]
                for tri, (p, q, r) in (((a, b, c), (pa, pb, pc)), ((a, c, d), (pa, pc, pd))):
                    e = cross(sub(q, p), sub(r, p))
                    if dot(e, e) < 1e-20:
                        continue  # degenerate (at a pole)
                    nn = self.vn[tri[0][2] - 1]
                    if dot(e, nn if dot(nn, nn) > 0 else na) < 0:
                        tri = (tri[0], tri[2], tri[1])
                    self.face(list(tri))

    def triangles(self):
        return sum(len(f) - 2 for _, fs in self.objects for f in fs)

    def write(self, path):
        os.makedirs(os.path.dirname(path), exist_ok=True)
        def fmt(x):
            t = f"{x:.6f}".rstrip("0").rstrip(".")
            return "0" if t == "-0" else t

        with open(path, "w") as out:
            for line in self.comment.strip().splitlines():
                out.write(f"# {line}\n".replace("# \n", "#\n"))
            out.write("# Generated by scenes/tools/gen_scenes.py; edit that, not this.\n")
            for p in self.v:
                out.write("v " + " ".join(fmt(c) for c in p) + "\n")
            for t in self.vt:
                out.write("vt " + " ".join(fmt(c) for c in t) + "\n")
            for n in self.vn:
                out.write("vn " + " ".join(fmt(c) for c in n) + "\n")
            for name, faces in self.objects:
                out.write(f"o {name}\n")
                for f in faces:
                    out.write("f " + " ".join(corner(c) for c in f) + "\n")
        print(f"{os.path.relpath(path, SCENES)}: {self.triangles()} triangles")


def corner(c):
    vi, ti, ni = c
    if ti is None and ni is None:
        return f"{vi}"
    if ni is None:
        return f"{vi}/{ti}"
    return f"{vi}/{'' if ti is None else ti}/{ni}"


def rot_y(deg, pivot):
    """Rotation about the vertical axis through pivot (x, z); positive turns +x towards -z."""
    c, s = math.cos(math.radians(deg)), math.sin(math.radians(deg))

    def f(p):
        dx, dz = p[0] - pivot[0], p[2] - pivot[1]
        return (pivot[0] + c * dx + s * dz, p[1], pivot[1] - s * dx + c * dz)

    return f


# --------------------------------------------------------------------------------------
# door-ajar: room A (camera) x in [0, 4], z in [0, 4]; wall z in [4, 4.12] with a doorway
# x in [2.3, 3.2], y < 2.05; room B (light) z in [4.12, 6]. Ceiling at 2.5.
# --------------------------------------------------------------------------------------
ROOM_W, ROOM_H, ROOM_D = 4.0, 2.5, 6.0
WALL_Z0, WALL_Z1 = 4.0, 4.12
DOOR_X0, DOOR_X1, DOOR_H = 2.3, 3.2, 2.05
DOOR_ANGLE = 6.0  # degrees open, into room A


def door_ajar():
    walls = Mesh(
        "door-ajar: the two rooms' walls and ceiling (faces inwards) and the wall between\n"
        "them (a solid with a doorway; its boxes overlap each other and reach into the\n"
        "shell so that no crack lets light through)."
    )
    walls.object("shell")
    W, H, D = ROOM_W, ROOM_H, ROOM_D
    walls.quad_xz(0, W, 0, D, H, up=False)  # ceiling
    walls.polygon([(0, 0, 0), (0, H, 0), (0, H, D), (0, 0, D)], (1, 0, 0))  # left x = 0
    walls.polygon([(W, 0, 0), (W, H, 0), (W, H, D), (W, 0, D)], (-1, 0, 0))  # right
    walls.polygon([(0, 0, 0), (W, 0, 0), (W, H, 0), (0, H, 0)], (0, 0, 1))  # front z = 0
    walls.polygon([(0, 0, D), (W, 0, D), (W, H, D), (0, H, D)], (0, 0, -1))  # back
    walls.object("partition")
    e = 0.05  # overlap into the shell
    walls.box((-e, -e, WALL_Z0), (DOOR_X0, H + e, WALL_Z1))
    walls.box((DOOR_X1, -e, WALL_Z0), (W + e, H + e, WALL_Z1))
    walls.box((DOOR_X0 - e, DOOR_H, WALL_Z0), (DOOR_X1 + e, H + e, WALL_Z1))
    walls.write(f"{SCENES}/door-ajar/walls.obj")

    floor = Mesh("door-ajar: the floor of both rooms, vt = (x, z) in metres.")
    floor.object("floor")
    floor.quad_xz(0, W, 0, D, 0.0, up=True, uv=True)
    floor.write(f"{SCENES}/door-ajar/floor.obj")

    # The door: 4 cm thick, hinged at the doorway's right edge on room A's side, turned
    # DOOR_ANGLE degrees into room A. Its free edge leaves a slit of a few cm at the left
    # jamb, which continues as a wedge over the top of the door (between the door and the
    # wall above the doorway). The door reaches 1 cm into the floor, the lintel and the
    # jamb by the hinge, so nothing else lets light through.
    hinge = (DOOR_X1, WALL_Z0)
    xf = rot_y(-DOOR_ANGLE, hinge)  # free edge (-x of the hinge) swings towards -z
    door = Mesh(f"door-ajar: the door, open {DOOR_ANGLE} degrees into the camera's room.")
    door.object("door")
    door.box((DOOR_X0 + 0.005, -0.01, WALL_Z0), (DOOR_X1 + 0.03, DOOR_H + 0.01, WALL_Z0 + 0.04),
             xform=xf)
    door.write(f"{SCENES}/door-ajar/door.obj")
    handle = Mesh("door-ajar: the door handle (both sides of the door).")
    handle.object("handle")
    hx = hinge[0] - 0.80  # near the free edge
    handle.box((hx - 0.015, 0.98, WALL_Z0 - 0.06), (hx + 0.015, 1.02, WALL_Z0 + 0.10), xform=xf)
    handle.box((hx - 0.015, 0.98, WALL_Z0 - 0.07), (hx + 0.11, 1.01, WALL_Z0 - 0.045),
               xform=xf)
    handle.write(f"{SCENES}/door-ajar/handle.obj")

    # The light: a panel on room B's side of the wall, facing away from the doorway (+z),
    # so no point of room A sees its emitting side.
    light = Mesh("door-ajar: the lamp, on room B's side of the wall, emitting towards +z\n"
                 "(away from the door).")
    light.object("lamp")
    z = WALL_Z1 + 0.005
    light.polygon([(0.4, 0.7, z), (1.6, 0.7, z), (1.6, 1.7, z), (0.4, 1.7, z)], (0, 0, 1))
    light.write(f"{SCENES}/door-ajar/lamp.obj")

    # A table in room A: top 1.2 x 0.7 at height 0.75, four legs.
    table = Mesh("door-ajar: a table (top 1.2 x 0.7 m at 0.75 m, four legs).")
    table.object("table")
    tx, tz = 1.25, 2.3
    table.box((tx - 0.6, 0.72, tz - 0.35), (tx + 0.6, 0.76, tz + 0.35))
    for sx in (-1, 1):
        for sz in (-1, 1):
            cx, cz = tx + sx * 0.52, tz + sz * 0.27
            table.box((cx - 0.03, 0.0, cz - 0.03), (cx + 0.03, 0.72, cz + 0.03))
    table.write(f"{SCENES}/door-ajar/table.obj")

    # A crate on the floor by the left wall.
    crate = Mesh("door-ajar: a crate on the floor, turned 20 degrees.")
    crate.object("crate")
    crate.box((-0.25, 0.0, -0.25), (0.25, 0.5, 0.25),
              xform=lambda p: rot_y(20, (0, 0))((p[0] + 0.45, p[1], p[2] + 3.2)))
    crate.write(f"{SCENES}/door-ajar/crate.obj")


# --------------------------------------------------------------------------------------
# caustic: a closed room 3 x 2.4 x 3 (x in [-1.5, 1.5], z in [-1.5, 1.5]) with a glass
# sphere on the floor and a small lamp up and to the side.
# --------------------------------------------------------------------------------------
def caustic():
    room = Mesh("caustic: walls and ceiling of a closed room x, z in [-1.5, 1.5], y in\n"
                "[0, 2.4]; faces inwards.")
    room.object("walls")
    W, H = 1.5, 2.4
    room.box((-W, 0, -W), (W, H, W), inward=True, skip=("-y",))
    room.write(f"{SCENES}/caustic/room.obj")
    floor = Mesh("caustic: the floor, vt = (x, z) in metres.")
    floor.object("floor")
    floor.quad_xz(-W, W, -W, W, 0.0, up=True, uv=True)
    floor.write(f"{SCENES}/caustic/floor.obj")
    # Separate coloured side walls, just in front of the room's own (so they are what is
    # seen), for some colour bleeding into the glass.
    side = Mesh("caustic: coloured panels over the left (x = -1.5) wall.")
    side.object("left")
    side.polygon([(-W + 0.001, 0, -W), (-W + 0.001, H, -W), (-W + 0.001, H, W),
                  (-W + 0.001, 0, W)], (1, 0, 0))
    side.write(f"{SCENES}/caustic/left.obj")

    # The lamp: a 6 cm square, 1.3 m from the sphere's centre along a direction 42 degrees
    # from the vertical, facing the sphere. A sphere of index 1.5 focuses (paraxially) 1.5 r
    # from its centre, and the floor is r / cos(42) = 1.35 r away from it along that
    # direction: the caustic on the floor is nearly focused.
    R, cx, cz = 0.3, 0.1, 0.1
    ang = math.radians(42.0)
    dist = 1.3
    dir_ = (math.sin(ang), math.cos(ang), 0.0)  # from the sphere towards the lamp (+x, up)
    c = (cx + dist * dir_[0], R + dist * dir_[1], cz)
    n = (-dir_[0], -dir_[1], 0.0)
    t1 = (0.0, 0.0, 1.0)
    t2 = cross(n, t1)
    s = 0.03
    pts = [tuple(c[i] + a * t1[i] * s + b * t2[i] * s for i in range(3))
           for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    lamp = Mesh("caustic: a 6 x 6 cm lamp facing the glass sphere from 42 degrees off the\n"
                "vertical.")
    lamp.object("lamp")
    lamp.polygon(pts, n)
    lamp.write(f"{SCENES}/caustic/lamp.obj")

    # A diffuse block for scale behind the sphere.
    block = Mesh("caustic: a diffuse block behind the sphere.")
    block.object("block")
    block.box((-0.2, 0.0, -0.2), (0.2, 0.5, 0.2),
              xform=lambda p: rot_y(30, (0, 0))((p[0] - 0.75, p[1], p[2] - 0.7)))
    block.write(f"{SCENES}/caustic/block.obj")


# --------------------------------------------------------------------------------------
# glossy: a room 5 x 3 x 5 with a metal floor panel, a brushed metal back panel, a torus.
# --------------------------------------------------------------------------------------
def glossy():
    room = Mesh("glossy: a closed room x, z in [-2.5, 2.5], y in [0, 3]; faces inwards.")
    room.object("walls")
    room.box((-2.5, 0, -2.5), (2.5, 3.0, 2.5), inward=True)
    room.write(f"{SCENES}/glossy/room.obj")

    floor = Mesh("glossy: a floor panel 3.6 x 3 m, 1 cm above the room's floor; vt in metres.")
    floor.object("floor")
    floor.quad_xz(-1.8, 1.8, -1.6, 1.4, 0.01, up=True, uv=True)
    floor.write(f"{SCENES}/glossy/floor.obj")

    back = Mesh("glossy: a brushed metal panel 3.6 x 1.6 m, 1 cm in front of the back wall.")
    back.object("back")
    z = -2.49
    back.polygon([(-1.8, 0.3, z), (1.8, 0.3, z), (1.8, 1.9, z), (-1.8, 1.9, z)], (0, 0, 1),
                 uvs=[(0, 0), (3.6, 0), (3.6, 1.6), (0, 1.6)])
    back.write(f"{SCENES}/glossy/back.obj")

    light = Mesh("glossy: a 1 x 0.6 m ceiling lamp facing down.")
    light.object("lamp")
    light.quad_xz(-0.5, 0.5, -0.1, 0.5, 2.99, up=False)
    light.write(f"{SCENES}/glossy/lamp.obj")

    # A torus (major radius 0.32, minor 0.1) standing on its rim, smooth normals.
    torus = Mesh("glossy: a torus, major radius 0.32, minor 0.1, standing upright,\n"
                 "smooth vertex normals.")
    torus.object("torus")
    Rm, r = 0.32, 0.1

    def tor(u, v):
        a, b = 2 * math.pi * u, 2 * math.pi * v
        ring = (math.cos(a), math.sin(a), 0.0)  # in the xy plane: upright
        n = (ring[0] * math.cos(b), ring[1] * math.cos(b), math.sin(b))
        p = tuple(Rm * ring[i] + r * n[i] for i in range(3))
        return (p[0], p[1] + Rm + r, p[2]), n

    torus.surface(tor, 48, 20, closed_v=True)
    torus.write(f"{SCENES}/glossy/torus.obj")

    # A low plinth for the dielectric sphere.
    plinth = Mesh("glossy: a plinth 0.5 x 0.25 x 0.5 m.")
    plinth.object("plinth")
    plinth.box((-0.25, 0.0, -0.25), (0.25, 0.25, 0.25))
    plinth.write(f"{SCENES}/glossy/plinth.obj")


# --------------------------------------------------------------------------------------
# torus-cube: a diffuse torus inside a closed glass cube, lit by a small lamp outside it
# (the scene of Jakob and Marschner 2012 and Li et al. 2015).
# --------------------------------------------------------------------------------------
def torus_cube():
    W, H = 2.0, 3.0
    room = Mesh("torus-cube: walls and ceiling of a closed room x, z in [-2, 2], y in [0, 3];\n"
                "faces inwards.")
    room.object("walls")
    room.box((-W, 0, -W), (W, H, W), inward=True, skip=("-y",))
    room.write(f"{SCENES}/torus-cube/room.obj")
    floor = Mesh("torus-cube: the floor, vt = (x, z) in metres.")
    floor.object("floor")
    floor.quad_xz(-W, W, -W, W, 0.0, up=True, uv=True)
    floor.write(f"{SCENES}/torus-cube/floor.obj")

    # The cube: side 0.8 m, 1 mm above the floor (so that its bottom face and the floor do
    # not coincide), flat faces outwards: the glass is behind them.
    C, S = 0.401, 0.4
    cube = Mesh("torus-cube: a closed glass cube of side 0.8 m centred at (0, 0.401, 0),\n"
                "faces outwards (the glass is behind them), flat normals.")
    cube.object("cube")
    cube.box((-S, C - S, -S), (S, C + S, S))
    cube.write(f"{SCENES}/torus-cube/cube.obj")

    # The torus floats at the cube's centre, tilted 30 degrees about x so that both its
    # hole and its rim face the camera; smooth vertex normals.
    torus = Mesh("torus-cube: a torus, major radius 0.2, minor 0.075, at the cube's centre,\n"
                 "tilted 30 degrees about x, smooth vertex normals.")
    torus.object("torus")
    Rm, r = 0.2, 0.075
    tilt = math.radians(30.0)

    def rot_x(v):
        return (v[0], v[1] * math.cos(tilt) - v[2] * math.sin(tilt),
                v[1] * math.sin(tilt) + v[2] * math.cos(tilt))

    def tor(u, v):
        a, b = 2 * math.pi * u, 2 * math.pi * v
        ring = (math.cos(a), 0.0, math.sin(a))  # lying in the xz plane, then tilted
        n = (ring[0] * math.cos(b), math.sin(b), ring[2] * math.cos(b))
        p = rot_x(tuple(Rm * ring[i] + r * n[i] for i in range(3)))
        return (p[0], p[1] + C, p[2]), rot_x(n)

    torus.surface(tor, 64, 24, closed_v=True)
    torus.write(f"{SCENES}/torus-cube/torus.obj")

    # The lamp: a 5 cm square 1.2 m from the cube's centre, up and to the right of it,
    # facing the cube: everything it lights on the torus it lights through the glass.
    d = normalize((0.6, 0.9, 0.35))
    c = tuple(d[i] * 1.2 + (0, C, 0)[i] for i in range(3))
    n = tuple(-x for x in d)
    t1 = normalize(cross(n, (0, 1, 0)))
    t2 = cross(n, t1)
    s = 0.025
    pts = [tuple(c[i] + a * t1[i] * s + b * t2[i] * s for i in range(3))
           for a, b in ((-1, -1), (1, -1), (1, 1), (-1, 1))]
    lamp = Mesh("torus-cube: a 5 x 5 cm lamp 1.2 m from the cube's centre, facing it.")
    lamp.object("lamp")
    lamp.polygon(pts, n)
    lamp.write(f"{SCENES}/torus-cube/lamp.obj")


if __name__ == "__main__":
    door_ajar()
    caustic()
    glossy()
    torus_cube()

#!/usr/bin/env python3
"""Writes mesh_arm.urdf: the UR5e + vacuum tool of datasets/robots/ur5e_vacuum.urdf with every collision
primitive replaced by a triangle mesh of the same shape, in the forms vendors' URDFs use: binary and ASCII
STL (one in millimetres with a scale attribute), OBJ and DAE, referenced by relative paths and by
package://hcm_mesh_arm/... (this folder is the package; the test puts its parent on the package path).
Two wrist links share one file. Run from anywhere: python3 make_mesh_arm.py"""
import math
import os
import re
import shutil
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
SOURCE = os.path.join(HERE, "..", "..", "..", "..", "datasets", "robots", "ur5e_vacuum.urdf")
SEGMENTS = 24


def cylinder(r, length):
    """Closed cylinder along z, centred; outward counter-clockwise faces."""
    h = length / 2
    v = [(0.0, 0.0, -h), (0.0, 0.0, h)]
    for z in (-h, h):
        for i in range(SEGMENTS):
            a = 2 * math.pi * i / SEGMENTS
            v.append((r * math.cos(a), r * math.sin(a), z))
    f = []
    for i in range(SEGMENTS):
        j = (i + 1) % SEGMENTS
        b0, b1, t0, t1 = 2 + i, 2 + j, 2 + SEGMENTS + i, 2 + SEGMENTS + j
        f += [(0, b1, b0), (1, t0, t1), (b0, b1, t1), (b0, t1, t0)]
    return v, f


def capsule(r, length, rings=6):
    """Capsule along z (length between the cap centres), centred; outward counter-clockwise faces."""
    h = length / 2
    v = [(0.0, 0.0, -h - r), (0.0, 0.0, h + r)]
    levels = []  # (z, radius) from bottom to top
    for k in range(1, rings + 1):
        phi = -math.pi / 2 + (math.pi / 2) * k / rings
        levels.append((-h + r * math.sin(phi), r * math.cos(phi)))
    for k in range(rings):
        phi = (math.pi / 2) * k / rings
        levels.append((h + r * math.sin(phi), r * math.cos(phi)))
    for z, rr in levels:
        for i in range(SEGMENTS):
            a = 2 * math.pi * i / SEGMENTS
            v.append((rr * math.cos(a), rr * math.sin(a), z))
    f = []
    ring = lambda k, i: 2 + k * SEGMENTS + (i % SEGMENTS)
    for i in range(SEGMENTS):
        f.append((0, ring(0, i + 1), ring(0, i)))
        f.append((1, ring(len(levels) - 1, i), ring(len(levels) - 1, i + 1)))
    for k in range(len(levels) - 1):
        for i in range(SEGMENTS):
            a, b, c, d = ring(k, i), ring(k, i + 1), ring(k + 1, i + 1), ring(k + 1, i)
            f += [(a, b, c), (a, c, d)]
    return v, f


def normal(v, t):
    a, b, c = (v[i] for i in t)
    u = [b[k] - a[k] for k in range(3)]
    w = [c[k] - a[k] for k in range(3)]
    n = (u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0])
    length = math.sqrt(sum(x * x for x in n)) or 1.0
    return tuple(x / length for x in n)


def write_stl_binary(path, v, f):
    with open(path, "wb") as out:
        out.write(b"hcm_mesh_arm binary STL".ljust(80, b" "))
        out.write(struct.pack("<I", len(f)))
        for t in f:
            out.write(struct.pack("<3f", *normal(v, t)))
            for i in t:
                out.write(struct.pack("<3f", *v[i]))
            out.write(struct.pack("<H", 0))


def write_stl_ascii(path, v, f, unit=1.0):
    with open(path, "w") as out:
        out.write("solid hcm_mesh_arm\n")
        for t in f:
            out.write("  facet normal %.6g %.6g %.6g\n    outer loop\n" % normal(v, t))
            for i in t:
                out.write("      vertex %.9g %.9g %.9g\n" % tuple(x / unit for x in v[i]))
            out.write("    endloop\n  endfacet\n")
        out.write("endsolid hcm_mesh_arm\n")


def write_obj(path, v, f):
    with open(path, "w") as out:
        out.write("# hcm_mesh_arm collision mesh, metres\n")
        for p in v:
            out.write("v %.9g %.9g %.9g\n" % p)
        for t in f:
            out.write("f %d %d %d\n" % tuple(i + 1 for i in t))


def write_dae(path, v, f):
    positions = " ".join("%.9g" % x for p in v for x in p)
    indices = " ".join(str(i) for t in f for i in t)
    with open(path, "w") as out:
        out.write(f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="mesh" name="mesh"><mesh>
      <source id="mesh-positions">
        <float_array id="mesh-positions-array" count="{3 * len(v)}">{positions}</float_array>
        <technique_common><accessor source="#mesh-positions-array" count="{len(v)}" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common>
      </source>
      <vertices id="mesh-vertices"><input semantic="POSITION" source="#mesh-positions"/></vertices>
      <triangles count="{len(f)}"><input semantic="VERTEX" source="#mesh-vertices" offset="0"/><p>{indices}</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes><visual_scene id="scene"><node id="node"><instance_geometry url="#mesh"/></node></visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#scene"/></scene>
</COLLADA>
""")


# link -> list of (file name, writer, reference form) in the order of its <collision> elements
PLAN = {
    "base_link": [("base.stl", "stl", "relative")],
    "shoulder_link": [("shoulder.obj", "obj", "package")],
    "upper_arm_link": [("upper_arm_mm.stl", "stl_mm", "relative")],
    "forearm_link": [("forearm.dae", "dae", "package")],
    "wrist_1_link": [("wrist.stl", "stl", "package")],
    "wrist_2_link": [("wrist.stl", "stl", "package")],
    "wrist_3_link": [("wrist_3.obj", "obj", "relative")],
    "vacuum_gripper": [("vacuum_body.stl", "stl_ascii", "relative"), ("vacuum_cup.stl", "stl", "relative")],
}


def main():
    text = open(SOURCE).read()
    out = []
    link = None
    index = {}
    pattern = re.compile(r'<geometry><(cylinder|capsule) radius="([0-9.e-]+)" length="([0-9.e-]+)"/></geometry>')
    for line in text.splitlines():
        m = re.search(r'<link name="([^"]+)"', line)
        if m:
            link = m.group(1)
        g = pattern.search(line)
        if g:
            kind, r, length = g.group(1), float(g.group(2)), float(g.group(3))
            k = index.get(link, 0)
            index[link] = k + 1
            name, writer, form = PLAN[link][k]
            v, f = (cylinder if kind == "cylinder" else capsule)(r, length)
            path = os.path.join(HERE, "meshes", name)
            scale = ""
            if writer == "stl":
                write_stl_binary(path, v, f)
            elif writer == "stl_ascii":
                write_stl_ascii(path, v, f)
            elif writer == "stl_mm":
                write_stl_ascii(path, v, f, unit=0.001)
                scale = ' scale="0.001 0.001 0.001"'
            elif writer == "obj":
                write_obj(path, v, f)
            else:
                write_dae(path, v, f)
            ref = ("package://hcm_mesh_arm/meshes/" if form == "package" else "meshes/") + name
            line = line[: g.start()] + f'<geometry><mesh filename="{ref}"{scale}/></geometry>' + line[g.end():]
        line = line.replace('<robot name="ur5e_vacuum">', '<robot name="hcm_mesh_arm">')
        line = line.replace("GENERATED by datasets/robots/make_robots.py; edit that script.",
                            "GENERATED by tests/data/robot/hcm_mesh_arm/make_mesh_arm.py from "
                            "datasets/robots/ur5e_vacuum.urdf: collision primitives replaced by meshes.")
        out.append(line)
    assert all(index.get(l, 0) == len(p) for l, p in PLAN.items()), index
    open(os.path.join(HERE, "mesh_arm.urdf"), "w").write("\n".join(out) + "\n")
    shutil.copy(os.path.join(os.path.dirname(SOURCE), "ur5e_vacuum.limits.yaml"),
                os.path.join(HERE, "mesh_arm.limits.yaml"))


if __name__ == "__main__":
    main()

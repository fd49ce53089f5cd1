#!/usr/bin/env python3
"""Writes the arm6 description: box-shaped collision meshes in four formats and the URDF.

    python3 robots/arm6/make_arm6.py

Every link is a box housing; its inertial is that of a solid box of the link's mass, about the
box centre. The meshes are written in the formats robot descriptions ship (binary and ASCII STL,
Wavefront OBJ, COLLADA), the tool in millimetres so that the URDF's `scale` is exercised.
"""
import os
import struct

HERE = os.path.dirname(os.path.abspath(__file__))
PKG = os.path.join(HERE, "arm6_description")

# name, joint axis, joint origin z in the parent (m), mass (kg), box size (m), mesh file
LINKS = [
    ("link1", "0 0 1", 0.10, 3.0, (0.12, 0.12, 0.20), "link1.stl"),
    ("link2", "0 1 0", 0.20, 3.0, (0.10, 0.10, 0.40), "link2.stl"),
    ("link3", "0 1 0", 0.40, 2.0, (0.08, 0.08, 0.35), "link3_ascii.stl"),
    ("link4", "0 0 1", 0.35, 0.8, (0.07, 0.07, 0.10), "link4.obj"),
    ("link5", "0 1 0", 0.10, 0.6, (0.06, 0.06, 0.08), "link5.dae"),
    ("link6", "0 0 1", 0.08, 0.3, (0.04, 0.04, 0.06), "tool_mm.dae"),
]
LIMITS = [(-2.9, 2.9, 150.0), (-2.0, 2.0, 150.0), (-2.6, 2.6, 80.0),
          (-2.9, 2.9, 30.0), (-2.0, 2.0, 20.0), (-2.9, 2.9, 10.0)]


def box(h):
    """Corners and outward triangles of a box of half-extents h centred at the origin."""
    v = [((-1) ** (1 + (k & 1)) * h[0], (-1) ** (1 + (k >> 1 & 1)) * h[1],
          (-1) ** (1 + (k >> 2 & 1)) * h[2]) for k in range(8)]
    f = [(0, 2, 1), (1, 2, 3), (4, 5, 6), (5, 7, 6), (0, 1, 4), (1, 5, 4),
         (2, 6, 3), (3, 6, 7), (0, 4, 2), (2, 4, 6), (1, 3, 5), (3, 7, 5)]
    return v, f


def normal(v, t):
    a, b, c = (v[i] for i in t)
    u = [b[k] - a[k] for k in range(3)]
    w = [c[k] - a[k] for k in range(3)]
    n = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]]
    l = sum(x * x for x in n) ** 0.5
    return [x / l for x in n]


def write_stl_binary(path, v, f):
    with open(path, "wb") as out:
        out.write(b"arm6 box".ljust(80, b" "))
        out.write(struct.pack("<I", len(f)))
        for t in f:
            out.write(struct.pack("<3f", *normal(v, t)))
            for i in t:
                out.write(struct.pack("<3f", *v[i]))
            out.write(b"\0\0")


def write_stl_ascii(path, v, f):
    with open(path, "w") as out:
        out.write("solid arm6\n")
        for t in f:
            out.write("facet normal %r %r %r\n outer loop\n" % tuple(normal(v, t)))
            for i in t:
                out.write("  vertex %r %r %r\n" % v[i])
            out.write(" endloop\nendfacet\n")
        out.write("endsolid arm6\n")


def write_obj(path, v, f):
    with open(path, "w") as out:
        out.write("# arm6 box\no box\n")
        for p in v:
            out.write("v %r %r %r\n" % p)
        for t in f:
            out.write("f %d %d %d\n" % tuple(i + 1 for i in t))


def write_dae(path, v, f):
    pos = " ".join(repr(x) for p in v for x in p)
    idx = " ".join(str(i) for t in f for i in t)
    with open(path, "w") as out:
        out.write(f"""<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="meter" meter="1"/><up_axis>Z_UP</up_axis></asset>
  <library_geometries>
    <geometry id="box-mesh" name="box">
      <mesh>
        <source id="box-positions">
          <float_array id="box-positions-array" count="{3 * len(v)}">{pos}</float_array>
          <technique_common>
            <accessor source="#box-positions-array" count="{len(v)}" stride="3">
              <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
            </accessor>
          </technique_common>
        </source>
        <vertices id="box-vertices"><input semantic="POSITION" source="#box-positions"/></vertices>
        <triangles count="{len(f)}">
          <input semantic="VERTEX" source="#box-vertices" offset="0"/>
          <p>{idx}</p>
        </triangles>
      </mesh>
    </geometry>
  </library_geometries>
  <library_visual_scenes>
    <visual_scene id="Scene" name="Scene">
      <node id="box" name="box"><instance_geometry url="#box-mesh"/></node>
    </visual_scene>
  </library_visual_scenes>
  <scene><instance_visual_scene url="#Scene"/></scene>
</COLLADA>
""")


def main():
    meshes = os.path.join(PKG, "meshes")
    os.makedirs(meshes, exist_ok=True)
    os.makedirs(os.path.join(PKG, "urdf"), exist_ok=True)
    base_v, base_f = box((0.08, 0.08, 0.05))
    write_stl_binary(os.path.join(meshes, "base.stl"), base_v, base_f)
    parts = ['<robot name="arm6">',
             '  <!-- written by robots/arm6/make_arm6.py -->',
             '  <link name="base_link">',
             '    <visual><origin xyz="0 0 0.05"/><geometry><mesh filename="package://arm6_description/meshes/base.stl"/></geometry></visual>',
             '    <collision><origin xyz="0 0 0.05"/><geometry><mesh filename="package://arm6_description/meshes/base.stl"/></geometry></collision>',
             '  </link>']
    parent = "base_link"
    for k, (name, axis, z, m, size, mesh) in enumerate(LINKS):
        a, b, c = size
        scale = 1000.0 if mesh.endswith("_mm.dae") else 1.0
        v, f = box((a / 2 * scale, b / 2 * scale, c / 2 * scale))
        path = os.path.join(meshes, mesh)
        if mesh.endswith("_ascii.stl"):
            write_stl_ascii(path, v, f)
        elif mesh.endswith(".stl"):
            write_stl_binary(path, v, f)
        elif mesh.endswith(".obj"):
            write_obj(path, v, f)
        else:
            write_dae(path, v, f)
        ixx = m / 12 * (b * b + c * c)
        iyy = m / 12 * (a * a + c * c)
        izz = m / 12 * (a * a + b * b)
        s = " scale=\"0.001 0.001 0.001\"" if scale != 1.0 else ""
        uri = f"package://arm6_description/meshes/{mesh}"
        parts += [
            f'  <link name="{name}">',
            f'    <inertial><origin xyz="0 0 {c / 2!r}"/><mass value="{m!r}"/>'
            f'<inertia ixx="{ixx:.6e}" ixy="0" ixz="0" iyy="{iyy:.6e}" iyz="0" izz="{izz:.6e}"/></inertial>',
            f'    <visual><origin xyz="0 0 {c / 2!r}"/><geometry><mesh filename="{uri}"{s}/></geometry></visual>',
            f'    <collision name="{name}_shell"><origin xyz="0 0 {c / 2!r}"/><geometry><mesh filename="{uri}"{s}/></geometry></collision>',
            '  </link>',
        ]
        lo, hi, effort = LIMITS[k]
        parts += [
            f'  <joint name="j{k + 1}" type="revolute">',
            f'    <parent link="{parent}"/><child link="{name}"/><origin xyz="0 0 {z!r}"/><axis xyz="{axis}"/>',
            f'    <limit lower="{lo}" upper="{hi}" effort="{effort}" velocity="3.0"/>',
            '  </joint>',
        ]
        parent = name
    # the tool-centre point: a massless frame on a fixed joint at the tool's end
    parts += ['  <link name="tcp"/>',
              '  <joint name="tcp_fixed" type="fixed"><parent link="link6"/><child link="tcp"/><origin xyz="0 0 0.06"/></joint>',
              '</robot>']
    with open(os.path.join(PKG, "urdf", "arm6.urdf"), "w") as out:
        out.write("\n".join(parts) + "\n")


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Generates the bar_lab cell: bar_lab.urdf and its collision meshes (OBJ, metres).

The kinematics are the facts of ../../../../shared/design/ROBOT.md (the seed paper's dual-gantry
cell with two ABB IRB 6620 arms); the collision geometry is ours: boxes and cylinders
dimensioned from ROBOT.md's assumptions, written in each link's frame.

Usage: generate.py [OUT_DIR]   (default: the folder of this script)
The output is deterministic; tests/robot regenerate it and compare with the committed files.
"""

import math
import os
import sys

PI = math.pi
CYLINDER_SEGMENTS = 32

# ---------------------------------------------------------------------------------------------
# Geometry: convex parts as triangle lists, oriented outward.


def box(size, center):
    sx, sy, sz = (s / 2.0 for s in size)
    cx, cy, cz = center
    verts = [(cx + dx * sx, cy + dy * sy, cz + dz * sz)
             for dx in (-1, 1) for dy in (-1, 1) for dz in (-1, 1)]
    quads = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]
    tris = []
    for a, b, c, d in quads:
        tris += [(a, b, c), (a, c, d)]
    return orient(verts, tris, center)


def cylinder(radius, start, end):
    d = normalize(sub(end, start))
    helper = (1.0, 0.0, 0.0) if abs(d[0]) < 0.9 else (0.0, 1.0, 0.0)
    u = normalize(cross(d, helper))
    v = cross(d, u)
    verts = []
    for base in (start, end):
        for i in range(CYLINDER_SEGMENTS):
            angle = 2.0 * PI * i / CYLINDER_SEGMENTS
            c, s = math.cos(angle), math.sin(angle)
            verts.append(tuple(base[k] + radius * (c * u[k] + s * v[k]) for k in range(3)))
    verts.append(tuple(start))
    verts.append(tuple(end))
    n = CYLINDER_SEGMENTS
    bottom_center, top_center = 2 * n, 2 * n + 1
    tris = []
    for i in range(n):
        j = (i + 1) % n
        tris += [(i, j, n + j), (i, n + j, n + i)]
        tris += [(bottom_center, j, i), (top_center, n + i, n + j)]
    center = tuple((start[k] + end[k]) / 2.0 for k in range(3))
    return orient(verts, tris, center)


def revolve(profile, start, direction):
    """Surface of revolution about the axis through `start` along unit `direction`.

    profile: (rho, s) points from one pole (rho = 0) to the other, s measured along the axis.
    """
    d = normalize(direction)
    helper = (1.0, 0.0, 0.0) if abs(d[0]) < 0.9 else (0.0, 1.0, 0.0)
    u = normalize(cross(d, helper))
    v = cross(d, u)
    n = CYLINDER_SEGMENTS
    verts, rings = [], []
    for rho, t in profile:
        base = tuple(start[k] + t * d[k] for k in range(3))
        if rho == 0.0:
            rings.append([len(verts)])
            verts.append(base)
            continue
        ring = []
        for i in range(n):
            angle = 2.0 * PI * i / n
            c, sn = math.cos(angle), math.sin(angle)
            ring.append(len(verts))
            verts.append(tuple(base[k] + rho * (c * u[k] + sn * v[k]) for k in range(3)))
        rings.append(ring)
    tris = []
    for lower, upper in zip(rings, rings[1:]):
        if len(lower) == 1:
            tris += [(lower[0], upper[i], upper[(i + 1) % n]) for i in range(n)]
        elif len(upper) == 1:
            tris += [(lower[i], lower[(i + 1) % n], upper[0]) for i in range(n)]
        else:
            for i in range(n):
                j = (i + 1) % n
                tris += [(lower[i], lower[j], upper[j]), (lower[i], upper[j], upper[i])]
    s_mid = (profile[0][1] + profile[-1][1]) / 2.0
    center = tuple(start[k] + s_mid * d[k] for k in range(3))
    return orient(verts, tris, center)


ARC_STEPS = 8


def capsule(radius, start, end):
    """A cylinder of `radius` from start to end with hemispherical caps beyond both ends."""
    length = math.sqrt(dot(sub(end, start), sub(end, start)))
    profile = [(0.0, -radius)]
    for i in range(1, ARC_STEPS + 1):  # bottom cap, pole to equator
        t = -PI / 2.0 + (PI / 2.0) * i / ARC_STEPS
        profile.append((radius * math.cos(t), radius * math.sin(t)))
    for i in range(0, ARC_STEPS):  # top cap, equator to pole
        t = (PI / 2.0) * i / ARC_STEPS
        profile.append((radius * math.cos(t), length + radius * math.sin(t)))
    profile.append((0.0, length + radius))
    return revolve(profile, start, sub(end, start))


def rounded_cylinder(radius, height, center, axis):
    """A disc of outer `radius` and `height` whose rim is a half torus (edges fully rounded)."""
    b = height / 2.0
    a = radius - b
    profile = [(0.0, -b)]
    for i in range(0, 2 * ARC_STEPS + 1):
        t = -PI / 2.0 + PI * i / (2 * ARC_STEPS)
        profile.append((a + b * math.cos(t), b * math.sin(t)))
    profile.append((0.0, b))
    return revolve(profile, center, axis)


def orient(verts, tris, center):
    """Flips triangles whose normal points into the (convex) part."""
    out = []
    for a, b, c in tris:
        normal = cross(sub(verts[b], verts[a]), sub(verts[c], verts[a]))
        centroid = tuple((verts[a][k] + verts[b][k] + verts[c][k]) / 3.0 for k in range(3))
        out.append((a, b, c) if dot(normal, sub(centroid, center)) > 0.0 else (a, c, b))
    return verts, out


def sub(a, b):
    return tuple(a[k] - b[k] for k in range(3))


def dot(a, b):
    return sum(a[k] * b[k] for k in range(3))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def normalize(a):
    n = math.sqrt(dot(a, a))
    return tuple(x / n for x in a)


def fmt(x):
    text = "%.6f" % x
    return "0.000000" if text == "-0.000000" else text


def write_obj(path, name, parts):
    lines = ["# bar_lab collision mesh '%s', generated by generate.py; do not edit" % name,
             "o %s" % name]
    offset = 1
    faces = []
    for verts, tris in parts:
        lines += ["v %s %s %s" % tuple(fmt(c) for c in v) for v in verts]
        faces += ["f %d %d %d" % (a + offset, b + offset, c + offset) for a, b, c in tris]
        offset += len(verts)
    with open(path, "w", newline="\n") as f:
        f.write("\n".join(lines + faces) + "\n")


# ---------------------------------------------------------------------------------------------
# The cell (ROBOT.md). Rail extents: both bridges (0.6 wide) must travel x in [0, 14.4].

RAIL_X_MIN, RAIL_X_MAX = -0.8, 15.2
RAIL_Y = (-0.3, 7.6)
CORNER_X = (-0.6, 15.0)


def fixed_geometry():
    columns = [box((0.4, 0.4, 5.2), (x, y, 2.6)) for x in CORNER_X for y in RAIL_Y]
    rail_length = RAIL_X_MAX - RAIL_X_MIN
    rail_x = (RAIL_X_MIN + RAIL_X_MAX) / 2.0
    rails = [box((rail_length, 0.3, 0.5), (rail_x, y, 5.45)) for y in RAIL_Y]
    return {"columns": columns, "x_rail": rails}


def robot_geometry(k):
    r = "robot%d" % k
    return {
        "bridge%d" % k: [box((0.6, 7.9, 0.5), (0.0, 3.65, 5.45))],
        # Cast and welded parts are rounded: capsules and discs with rounded rims, sized by
        # ROBOT.md's boxes and cylinders (sphere models fit them far more tightly than boxes).
        r + "_xy_cart": [rounded_cylinder(0.4, 0.3, (0.0, 0.0, 5.05), (0.0, 0.0, 1.0))],
        r + "_base": [capsule(0.175, (0.0, 0.0, 0.175), (0.0, 0.0, 2.025))],
        r + "_base_link": [rounded_cylinder(0.35, 0.45, (0.0, 0.0, 0.225), (0.0, 0.0, 1.0))],
        r + "_link_1": [capsule(0.3, (0.1, 0.0, 0.2125), (0.22, 0.0, 0.4675))],
        r + "_link_2": [capsule(0.175, (0.0, 0.0, 0.0), (0.0, 0.0, 0.975))],
        r + "_link_3": [rounded_cylinder(0.225, 0.40, (0.091, 0.0, 0.1), (0.0, 1.0, 0.0))],
        r + "_link_4": [capsule(0.12, (0.12, 0.0, 0.0), (0.705, 0.0, 0.0))],
        r + "_link_5": [capsule(0.10, (0.0, 0.0, 0.0), (0.06, 0.0, 0.0))],
        r + "_link_6": [cylinder(0.08, (-0.023, 0.0, 0.0), (0.037, 0.0, 0.0))],
    }


def tool_geometry():
    gripper = [box((0.20, 0.20, 0.15), (0.0, 0.0, 0.075)),
               box((0.04, 0.20, 0.18), (-0.08, 0.0, 0.24)),
               box((0.04, 0.20, 0.18), (0.08, 0.0, 0.24))]
    nailgun = [box((0.12, 0.40, 0.30), (0.0, 0.0, 0.15)),
               cylinder(0.025, (0.0, 0.0, 0.28), (0.0, 0.0, 0.38))]
    return {"robot1_gripper": gripper, "robot2_nailgun": nailgun}


GANTRY_VELOCITY = 1.0
GANTRY_ACCELERATION = 1.0
# Cable housings (ROBOT.md, "Cable housings"): the dress pack of each arm. The forearm run is
# learned, the wrist-to-tool loop enveloped. 1.5 kg/m and EI 3 N m^2 are ROBOT.md's figures for a
# 50-70 mm process hose.
CABLE_RADIUS = 0.04
CABLE_MASS_PER_M = 1.5
CABLE_BENDING_STIFFNESS = 3.0
FOREARM_BRACKET = "0.2 0.35 0"   # on link_4
WRIST_BRACKET = "0.06 0.35 0"    # on link_5, on the joint-5 axis line
TOOL_INLET = "0.09 0 0.21"       # on link_6
FOREARM_RUN_LENGTH = 0.58
# ROBOT.md gives the loop 0.45 m, but the bracket and the inlet are 0.24-0.59 m apart as joint 6
# turns (0.45 m at q6 = 0, more for q6 in (0, pi)): a 0.45 m hose could not reach. Near
# q6 = pi / 2 the straight line between them crosses the wrist, so the hose has to go round it:
# at 0.62 m (the largest distance plus 5 %) every rest shape at q6 = 75 and 105 degrees came out
# stretched 6-100 % over the tool (taut), 20 % of the loop's shapes in all. At 0.80 m none of
# robot1's samples is taut from every start and 7 of robot2's (its nail gun is bulkier) are; a
# 0.90 m loop for robot2 left 2, but hung onto the table while nailing (docs/cable.md, "The
# wrist-to-tool loop").
TOOL_LOOP_LENGTH = 0.80

ARM_JOINTS = [  # name suffix, axis, origin xyz, lower, upper, velocity, acceleration
    ("1", "0 0 1", "0 0 0", -2.96706, 2.96706, 2.618, 3.0),
    ("2", "0 1 0", "0.32 0 0.68", -1.13446, 2.44346, 2.618, 3.0),
    ("3", "0 1 0", "0 0 0.975", -3.14159, 1.22173, 2.618, 3.0),
    ("4", "1 0 0", "0.182 0 0.2", -5.23599, 5.23599, 6.2832, 6.0),
    ("5", "0 1 0", "0.705 0 0", -2.26893, 2.26893, 6.2832, 6.0),
    ("6", "1 0 0", "0.163 0 0", -5.23599, 5.23599, 7.854, 6.0),
]
X_UPPER = {1: 13.0, 2: 14.4}
BASE_RPY = {1: "%r 0 0" % -PI, 2: "%r 0 %r" % (-PI, -PI)}
TOOLS = {1: ("timber_gripper", "robot1_gripper", "0 0 0.30"),
         2: ("nail_gun", "robot2_nailgun", "0 0 0.38")}


def urdf_text(mesh_links):
    out = ['<?xml version="1.0"?>',
           "<!-- bar_lab: the seed paper's 18-DoF dual-gantry cell (shared/design/ROBOT.md).",
           "     Generated by generate.py; do not edit. -->",
           '<robot name="bar_lab">']

    def link(name):
        if name not in mesh_links:
            out.append('  <link name="%s"/>' % name)
            return
        out.extend(['  <link name="%s">' % name,
                    "    <collision>",
                    '      <origin xyz="0 0 0" rpy="0 0 0"/>',
                    '      <geometry><mesh filename="collision/%s.obj"/></geometry>' % name,
                    "    </collision>",
                    "  </link>"])

    def joint(name, kind, parent, child, xyz="0 0 0", rpy="0 0 0", axis=None, limit=None):
        out.append('  <joint name="%s" type="%s">' % (name, kind))
        out.append('    <parent link="%s"/>' % parent)
        out.append('    <child link="%s"/>' % child)
        out.append('    <origin xyz="%s" rpy="%s"/>' % (xyz, rpy))
        if axis:
            out.append('    <axis xyz="%s"/>' % axis)
        if limit:
            out.append('    <limit lower="%r" upper="%r" velocity="%r" effort="0"/>' % limit)
        out.append("  </joint>")

    for name in ("world", "columns", "x_rail"):
        link(name)
    joint("world_columns", "fixed", "world", "columns")
    joint("columns_x_rail", "fixed", "columns", "x_rail")

    for k in (1, 2):
        r = "robot%d" % k
        chain = ["bridge%d" % k, r + "_xy_cart", r + "_base", r + "_base_link"]
        chain += ["%s_link_%d" % (r, i) for i in range(1, 7)]
        tool_name, tool_link, _ = TOOLS[k]
        chain += [r + "_tool0", tool_link]
        for name in chain:
            link(name)
        joint("bridge%d_joint_EA_X" % k, "prismatic", "x_rail", chain[0], axis="1 0 0",
              limit=(0.0, X_UPPER[k], GANTRY_VELOCITY))
        joint(r + "_joint_EA_Y", "prismatic", chain[0], chain[1], axis="0 1 0",
              limit=(0.0, 7.3, GANTRY_VELOCITY))
        joint(r + "_joint_EA_Z", "prismatic", chain[1], chain[2], xyz="0 0 2.956", axis="0 0 1",
              limit=(0.0, 1.75, GANTRY_VELOCITY))
        joint(r + "_joint_0", "fixed", chain[2], chain[3], rpy=BASE_RPY[k])
        parent = chain[3]
        for suffix, axis, xyz, lower, upper, velocity, _ in ARM_JOINTS:
            child = "%s_link_%s" % (r, suffix)
            joint("%s_joint_%s" % (r, suffix), "revolute", parent, child, xyz=xyz, axis=axis,
                  limit=(lower, upper, velocity))
            parent = child
        joint(r + "_joint_6-tool0", "fixed", parent, r + "_tool0", xyz="0.037 0 0",
              rpy="0 %r 0" % (PI / 2.0))
        joint(r + "_tool0-" + tool_link.split("_", 1)[1], "fixed", r + "_tool0", tool_link)

    out.append("  <cast>")
    for k in (1, 2):
        r = "robot%d" % k
        out.append('    <group name="%s">' % r)
        names = ["bridge%d_joint_EA_X" % k, r + "_joint_EA_Y", r + "_joint_EA_Z"]
        names += ["%s_joint_%s" % (r, j[0]) for j in ARM_JOINTS]
        out += ['      <joint name="%s"/>' % n for n in names]
        out.append("    </group>")
    for k in (1, 2):
        r = "robot%d" % k
        tool_name, _, tcp = TOOLS[k]
        out += ['    <tool name="%s" group="%s" link="%s_tool0">' % (tool_name, r, r),
                '      <tcp xyz="%s" rpy="0 0 0"/>' % tcp,
                "    </tool>"]
    for k in (1, 2):
        r = "robot%d" % k
        for name in ("bridge%d_joint_EA_X" % k, r + "_joint_EA_Y", r + "_joint_EA_Z"):
            out.append('    <acceleration joint="%s" limit="%r"/>' % (name, GANTRY_ACCELERATION))
        for suffix, _, _, _, _, _, acceleration in ARM_JOINTS:
            out.append('    <acceleration joint="%s_joint_%s" limit="%r"/>'
                       % (r, suffix, acceleration))
    # Sphere budgets where the default (16) does not fit: the flat carts and the tools get more,
    # the small flange fewer. The bridges only ever meet each other (one rail, high above the
    # work), so a coarse model serves and they are kept out of the obstacle-facing figures.
    for k in (1, 2):
        r = "robot%d" % k
        tool_link = TOOLS[k][1]
        out.append('    <spheres link="%s_xy_cart" budget="30"/>' % r)
        out.append('    <spheres link="%s" budget="26"/>' % tool_link)
        out.append('    <spheres link="%s_link_6" budget="4"/>' % r)
        out.append('    <spheres link="bridge%d" budget="20" only_meets="bridge%d"/>'
                   % (k, 3 - k))
    # The cable housings (ROBOT.md): the forearm run, predicted in link_1's frame from joints
    # 2..6, and the wrist-to-tool loop, enveloped in link_5's frame over joints 5 and 6.
    for k in (1, 2):
        r = "robot%d" % k
        runs = [("cable", "curve", "link_1", FOREARM_RUN_LENGTH,
                 ("link_4", FOREARM_BRACKET), ("link_5", WRIST_BRACKET), range(2, 7)),
                ("tool_loop", "envelope", "link_5", TOOL_LOOP_LENGTH,
                 ("link_5", WRIST_BRACKET), ("link_6", TOOL_INLET), range(5, 7))]
        for name, model, frame, length, a, b, inputs in runs:
            out.append('    <cable name="%s_%s" group="%s" model="%s" frame="%s_%s" '
                       'rest_length="%r" radius="%r" mass_per_m="%r" bending_stiffness="%r">'
                       % (r, name, r, model, r, frame, length, CABLE_RADIUS, CABLE_MASS_PER_M,
                          CABLE_BENDING_STIFFNESS))
            out.append('      <attach link="%s_%s" xyz="%s"/>' % (r, a[0], a[1]))
            out.append('      <attach link="%s_%s" xyz="%s"/>' % (r, b[0], b[1]))
            out += ['      <input joint="%s_joint_%d"/>' % (r, j) for j in inputs]
            out.append("    </cable>")
    out.append("  </cast>")
    out.append("</robot>")
    return "\n".join(out) + "\n"


def main():
    out_dir = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(os.path.abspath(__file__))
    meshes = dict(fixed_geometry())
    for k in (1, 2):
        meshes.update(robot_geometry(k))
    meshes.update(tool_geometry())
    os.makedirs(os.path.join(out_dir, "collision"), exist_ok=True)
    for name in sorted(meshes):
        write_obj(os.path.join(out_dir, "collision", name + ".obj"), name, meshes[name])
    with open(os.path.join(out_dir, "bar_lab.urdf"), "w", newline="\n") as f:
        f.write(urdf_text(set(meshes)))


if __name__ == "__main__":
    main()

#!/usr/bin/env python3
"""Checks the committed post-and-lintel example against ROBOT.md (stdlib only).

Loads the OBJ meshes, the binary STLs, the COMPAS Mesh JSONs, scene.json and placements.json and
asserts: every mesh closed and outward, the three formats agree, the dimensions of ROBOT.md in
world coordinates, the columns stand on the base and the beam on the columns, the nails sit on
the members, and no two objects interpenetrate; objects may only touch where a contact is
declared below.

Every part of every mesh is an axis-aligned box and every frame maps axes to axes, so world
axis-aligned bounding boxes of the parts are exact and the interpenetration test on them is too
(the script asserts both premises).

Usage: check_post_and_lintel_geometry.py [REPO_ROOT]
"""

import itertools
import json
import math
import os
import struct
import sys

EPS = 1e-6
TABLE_TOP_Z = 0.75

# Contacts that are meant to be there; every other pair of objects must be apart.
FIRST_STEP_CONTACTS = {
    ("base", "table"), ("clamp_left", "base"), ("clamp_left", "table"),
    ("clamp_right", "base"), ("clamp_right", "table"),
    ("column_left", "rack"), ("column_right", "rack"), ("beam", "rack"),
}
ASSEMBLED_CONTACTS = {
    ("base", "table"), ("clamp_left", "base"), ("clamp_left", "table"),
    ("clamp_right", "base"), ("clamp_right", "table"),
    ("column_left", "base"), ("column_right", "base"),
    ("beam", "column_left"), ("beam", "column_right"),
}
SCENE_IDS = ["table", "base", "clamp_left", "clamp_right", "rack", "column_left",
             "column_right", "beam", "building_column", "fence"]
TIMBER = ["base", "column_left", "column_right", "beam"]
COMPAS_MESH_KEYS = {"attributes", "default_vertex_attributes", "default_edge_attributes",
                    "default_face_attributes", "vertex", "face", "facedata", "edgedata",
                    "max_vertex", "max_face"}

failures = []


def check(condition, message):
    if not condition:
        failures.append(message)
    return condition


def close(a, b, tol=EPS):
    return abs(a - b) <= tol


def close_all(a, b, tol=EPS):
    return len(a) == len(b) and all(close(x, y, tol) for x, y in zip(a, b))


# ---------------------------------------------------------------------------------------------
# Mesh loading and topology.


def load_obj(path):
    verts, tris = [], []
    with open(path) as f:
        for line in f:
            fields = line.split()
            if not fields:
                continue
            if fields[0] == "v":
                verts.append(tuple(float(x) for x in fields[1:4]))
            elif fields[0] == "f":
                tris.append(tuple(int(x.split("/")[0]) - 1 for x in fields[1:]))
    return verts, tris


def load_stl(path):
    with open(path, "rb") as f:
        data = f.read()
    check(not data[:5].lower().startswith(b"solid"), "%s: binary header starts with 'solid'" % path)
    (count,) = struct.unpack_from("<I", data, 80)
    check(len(data) == 84 + 50 * count, "%s: size does not match %d triangles" % (path, count))
    out = []
    for i in range(count):
        values = struct.unpack_from("<12fH", data, 84 + 50 * i)
        out.append((values[0:3], (values[3:6], values[6:9], values[9:12])))
    return out


def sub(a, b):
    return tuple(a[k] - b[k] for k in range(3))


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def dot(a, b):
    return sum(a[k] * b[k] for k in range(3))


def check_closed(name, faces):
    """Every edge shared by exactly two faces, traversed in opposite directions."""
    directed = {}
    for face in faces:
        for k in range(len(face)):
            edge = (face[k], face[(k + 1) % len(face)])
            directed[edge] = directed.get(edge, 0) + 1
    ok = check(all(n == 1 for n in directed.values()),
               "%s: a directed edge is used twice (inconsistent orientation)" % name)
    ok &= check(all((v, u) in directed for u, v in directed),
                "%s: an edge is not shared by two faces (open mesh)" % name)
    return ok


def signed_volume(verts, tris):
    return sum(dot(verts[a], cross(verts[b], verts[c])) for a, b, c in tris) / 6.0


def components(tris):
    """Triangle lists of the connected parts (by shared vertex indices)."""
    parent = {}

    def find(x):
        while parent.setdefault(x, x) != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for a, b, c in tris:
        parent[find(b)] = find(a)
        parent[find(c)] = find(a)
    groups = {}
    for t in tris:
        groups.setdefault(find(t[0]), []).append(t)
    return [groups[k] for k in sorted(groups)]


def aabb(points):
    return (tuple(min(p[k] for p in points) for k in range(3)),
            tuple(max(p[k] for p in points) for k in range(3)))


def size_of(box):
    return tuple(box[1][k] - box[0][k] for k in range(3))


def check_box_part(name, verts, tris):
    """A part is one closed, outward, axis-aligned box."""
    used = sorted({i for t in tris for i in t})
    points = [verts[i] for i in used]
    box = aabb(points)
    distinct = [len({round(p[k], 9) for p in points}) for k in range(3)]
    volume = signed_volume(verts, tris)
    sx, sy, sz = size_of(box)
    check(len(used) == 8 and len(tris) == 12 and distinct == [2, 2, 2],
          "%s: a part is not an axis-aligned box" % name)
    check(close(volume, sx * sy * sz, 1e-9), "%s: part volume %.9f is not its box's %.9f"
          % (name, volume, sx * sy * sz))
    return box


# ---------------------------------------------------------------------------------------------
# Frames.


def frame_of(value, where):
    check(value.get("dtype") == "compas.geometry/Frame", "%s: not a compas 2.x Frame" % where)
    data = value["data"]
    x, y = tuple(data["xaxis"]), tuple(data["yaxis"])
    check(close(dot(x, x), 1.0) and close(dot(y, y), 1.0) and close(dot(x, y), 0.0),
          "%s: frame axes not orthonormal" % where)
    axes = (x, y, cross(x, y))
    check(all(sorted(abs(c) for c in a) == [0.0, 0.0, 1.0] for a in axes),
          "%s: frame axes are not world axes (the AABB tests assume so)" % where)
    return tuple(data["point"]), axes


def apply(frame, p):
    point, (x, y, z) = frame
    return tuple(point[k] + p[0] * x[k] + p[1] * y[k] + p[2] * z[k] for k in range(3))


def world_parts(mesh, frame):
    verts, parts = mesh
    return [aabb([apply(frame, verts[i]) for t in part for i in t]) for part in parts]


def overlap(a, b):
    """Per-axis overlap lengths of two boxes (negative: apart on that axis)."""
    return [min(a[1][k], b[1][k]) - max(a[0][k], b[0][k]) for k in range(3)]


def check_contacts(label, objects, declared):
    """objects: id -> world part boxes. No interpenetration; touching only where declared."""
    found = set()
    for (na, pa), (nb, pb) in itertools.combinations(sorted(objects.items()), 2):
        for a in pa:
            for b in pb:
                o = overlap(a, b)
                if all(v > EPS for v in o):
                    check(False, "%s: %s and %s interpenetrate (%s)" % (label, na, nb, o))
                elif all(v >= -EPS for v in o):
                    found.add((na, nb))
    pairs = {tuple(sorted(p)) for p in found}
    wanted = {tuple(sorted(p)) for p in declared}
    for p in sorted(pairs - wanted):
        check(False, "%s: %s and %s touch without a declared contact" % (label, p[0], p[1]))
    for p in sorted(wanted - pairs):
        check(False, "%s: declared contact %s - %s is not there" % (label, p[0], p[1]))


def union(boxes):
    return (tuple(min(b[0][k] for b in boxes) for k in range(3)),
            tuple(max(b[1][k] for b in boxes) for k in range(3)))


def inside(point, box, tol=EPS):
    return all(box[0][k] - tol <= point[k] <= box[1][k] + tol for k in range(3))


def strictly_inside(point, box):
    return all(box[0][k] + EPS < point[k] < box[1][k] - EPS for k in range(3))


# ---------------------------------------------------------------------------------------------


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(
        os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    mesh_dir = os.path.join(root, "meshes", "post_and_lintel")
    example_dir = os.path.join(root, "examples", "post_and_lintel")

    # Meshes: OBJ closed and outward, STL and COMPAS JSON the same geometry.
    meshes = {}
    for name in SCENE_IDS:
        verts, tris = load_obj(os.path.join(mesh_dir, name + ".obj"))
        check(all(len(t) == 3 for t in tris), "%s.obj: not all faces are triangles" % name)
        check_closed(name + ".obj", tris)
        check(signed_volume(verts, tris) > 0.0, "%s.obj: signed volume not positive" % name)
        parts = components(tris)
        for part in parts:
            check_box_part(name + ".obj", verts, part)
        meshes[name] = (verts, parts)

        with open(os.path.join(example_dir, "meshes", name + ".json")) as f:
            cm = json.load(f)
        check(cm.get("dtype") == "compas.datastructures/Mesh", "%s.json: dtype" % name)
        data = cm["data"]
        check(set(data) == COMPAS_MESH_KEYS, "%s.json: data keys %s" % (name, sorted(data)))
        keys = sorted(data["vertex"], key=int)
        check(keys == [str(i) for i in range(len(verts))], "%s.json: vertex keys" % name)
        check(all(close_all((v["x"], v["y"], v["z"]), verts[i])
                  for i, v in enumerate(data["vertex"][k] for k in keys)),
              "%s.json: vertices differ from the OBJ" % name)
        faces = [data["face"][k] for k in sorted(data["face"], key=int)]
        check(all(len(f) >= 3 and all(isinstance(i, int) for i in f) for f in faces),
              "%s.json: faces are not integer lists of >= 3 vertices" % name)
        check_closed(name + ".json", faces)
        fan = [(f[0], f[k], f[k + 1]) for f in faces for k in range(1, len(f) - 1)]
        check(fan == tris, "%s.json: faces do not triangulate to the OBJ's triangles" % name)
        check(data["max_vertex"] == len(verts) - 1 and data["max_face"] == len(faces) - 1,
              "%s.json: max_vertex / max_face" % name)

        if name in TIMBER:
            stl = load_stl(os.path.join(mesh_dir, name + ".stl"))
            check(len(stl) == len(tris), "%s.stl: triangle count" % name)
            for (normal, corners), t in zip(stl, tris):
                check(all(close_all(c, verts[i], 1e-6) for c, i in zip(corners, t)),
                      "%s.stl: a triangle differs from the OBJ" % name)
                n = cross(sub(verts[t[1]], verts[t[0]]), sub(verts[t[2]], verts[t[0]]))
                check(dot(normal, n) / math.sqrt(dot(n, n)) > 0.999,
                      "%s.stl: a facet normal is not the outward normal" % name)

    with open(os.path.join(example_dir, "scene.json")) as f:
        scene = json.load(f)
    with open(os.path.join(example_dir, "placements.json")) as f:
        placements = json.load(f)

    check(scene["robot"] == "bar_lab", "scene: robot")
    ids = [o["id"] for o in scene["objects"]]
    check(ids == SCENE_IDS, "scene: objects %s" % ids)
    frames, world = {}, {}
    for o in scene["objects"]:
        with open(os.path.join(example_dir, "meshes", o["id"] + ".json")) as f:
            check(o["mesh"] == json.load(f), "scene: %s's mesh is not meshes/%s.json"
                  % (o["id"], o["id"]))
        frames[o["id"]] = frame_of(o["frame"], "scene/" + o["id"])
        world[o["id"]] = world_parts(meshes[o["id"]], frames[o["id"]])
    box = {name: union(parts) for name, parts in world.items()}

    # ROBOT.md's dimensions, in world coordinates.
    table_top = max(world["table"], key=lambda b: b[1][2])
    check(close_all(size_of(table_top)[:2], (1.80, 0.90)), "table: top is not 1.80 x 0.90")
    check(close(table_top[1][2], TABLE_TOP_Z), "table: top surface not at z = 0.75")
    check(close_all([(table_top[0][k] + table_top[1][k]) / 2 for k in (0, 1)], (6.5, 3.65)),
          "table: top not centred at (6.5, 3.65)")
    legs = [b for b in world["table"] if b is not table_top]
    check(len(legs) == 4 and all(close(b[0][2], 0.0) and close(b[1][2], table_top[0][2])
                                 for b in legs), "table: four legs from the floor to the top")
    check(close(box["table"][0][2], 0.0), "table: not on the floor")

    def on_table(name, size):
        check(close_all(size_of(box[name]), size), "%s: size %s, expected %s"
              % (name, size_of(box[name]), size))
        check(close(box[name][0][2], TABLE_TOP_Z), "%s: not on the table top" % name)
        check(all(table_top[0][k] - EPS <= box[name][0][k] and box[name][1][k] <= table_top[1][k]
                  + EPS for k in (0, 1)), "%s: not within the table top" % name)

    on_table("base", (1.20, 0.14, 0.09))
    check(close_all([(box["base"][0][k] + box["base"][1][k]) / 2 for k in (0, 1)], (6.5, 3.65)),
          "base: not centred on the table")
    for clamp in ("clamp_left", "clamp_right"):
        on_table(clamp, (0.10, 0.20, 0.12))

    rack = box["rack"]
    check(close_all(rack[0], (3.0, 1.0, 0.0)) and close_all(rack[1], (4.2, 1.6, 0.90)),
          "rack: not x 3.0-4.2, y 1.0-1.6 from the floor to z = 0.90")
    on_rack = {"column_left": (0.60, 0.09, 0.09), "column_right": (0.60, 0.09, 0.09),
               "beam": (1.20, 0.14, 0.09)}
    for name, size in on_rack.items():
        b = box[name]
        check(close_all(size_of(b), size), "%s on the rack: size %s (long axis along x)"
              % (name, size_of(b)))
        check(close(b[0][2], 0.90), "%s on the rack: bottom not at z = 0.90" % name)
        check(all(rack[0][k] - EPS <= b[0][k] and b[1][k] <= rack[1][k] + EPS for k in (0, 1)),
              "%s: not within the rack" % name)
    for a, b in itertools.combinations(sorted(on_rack), 2):
        gap = -overlap(box[a], box[b])[1]
        check(gap >= 0.10 - EPS, "rack: %s and %s only %.3f apart in y" % (a, b, gap))

    bc = box["building_column"]
    check(close_all(size_of(bc), (0.40, 0.40, 4.5)) and close(bc[0][2], 0.0)
          and close_all([(bc[0][k] + bc[1][k]) / 2 for k in (0, 1)], (8.6, 2.2)),
          "building column: not 0.40 x 0.40 x 4.5 at (8.6, 2.2)")
    fence = box["fence"]
    check(close_all(size_of(fence), (3.0, 0.05, 2.0)) and close(fence[0][0], 5.0)
          and close(fence[1][0], 8.0) and close((fence[0][1] + fence[1][1]) / 2, 5.6)
          and close(fence[0][2], 0.0), "fence: not 3.0 x 0.05 x 2.0 along x at y = 5.6, x 5-8")

    check_contacts("first step", world, FIRST_STEP_CONTACTS)

    # The field box covers the rack, the table and everything on them, floor to z = 2.5.
    field = scene["field"]
    lo, hi = tuple(field["min"]), tuple(field["max"])
    check(field["cell_m"] == 0.02, "field: cell_m")
    check(close(lo[2], 0.0) and close(hi[2], 2.5), "field: not from the floor to z = 2.5")
    work = union([box[n] for n in ("table", "base", "clamp_left", "clamp_right", "rack",
                                   "column_left", "column_right", "beam")])
    check(all(lo[k] <= work[0][k] - 0.1 and work[1][k] + 0.1 <= hi[k] for k in (0, 1)),
          "field: does not cover the table and rack with 0.10 to spare")
    dims = [int(round((hi[k] - lo[k]) / field["cell_m"])) + 1 for k in range(3)]
    nodes = dims[0] * dims[1] * dims[2]

    # Placements: pick frames are the scene's; the assembled structure.
    members = {m["id"]: m for m in placements["members"]}
    check(sorted(members) == sorted(on_rack), "placements: members %s" % sorted(members))
    check(frame_of(placements["base"]["frame"], "placements/base") == frames["base"],
          "placements: base frame differs from the scene's")
    placed = {}
    for name, m in members.items():
        check(frame_of(m["pick"], "placements/%s/pick" % name) == frames[name],
              "placements: %s's pick frame is not its frame on the rack in the scene" % name)
        placed[name] = world_parts(meshes[name], frame_of(m["place"], name + "/place"))
    pbox = {name: union(parts) for name, parts in placed.items()}
    base = box["base"]
    for name in ("column_left", "column_right"):
        b = pbox[name]
        check(close_all(size_of(b), (0.09, 0.09, 0.60)), "%s placed: not standing (size %s)"
              % (name, size_of(b)))
        check(close(b[0][2], base[1][2]), "%s placed: not standing on the base" % name)
        check(all(base[0][k] - EPS <= b[0][k] and b[1][k] <= base[1][k] + EPS for k in (0, 1)),
              "%s placed: not within the base's top" % name)
        check(close((b[0][1] + b[1][1]) / 2, (base[0][1] + base[1][1]) / 2),
              "%s placed: not centred on the base" % name)
    check(close(pbox["column_left"][0][0] - base[0][0], 0.10)
          and close(base[1][0] - pbox["column_right"][1][0], 0.10),
          "columns placed: not 0.10 in from the base's ends")
    beam = pbox["beam"]
    check(close_all(size_of(beam), (1.20, 0.14, 0.09)), "beam placed: size %s" % (size_of(beam),))
    for name in ("column_left", "column_right"):
        c = pbox[name]
        check(close(beam[0][2], c[1][2]), "beam placed: not resting on %s's top" % name)
        check(all(beam[0][k] - EPS <= c[0][k] and c[1][k] <= beam[1][k] + EPS for k in (0, 1)),
              "beam placed: does not cover %s's top" % name)
    check(close(beam[0][0], base[0][0]) and close(beam[1][0], base[1][0]),
          "beam placed: not aligned with the base along x")
    check(all(inside(p, (lo, hi)) for b in pbox.values() for p in b),
          "field: does not cover the assembled structure")

    assembled = {n: p for n, p in world.items() if n not in members}
    assembled.update(placed)
    check_contacts("assembled", assembled, ASSEMBLED_CONTACTS)

    # Nails: counts, on the member's surface, pointing into it, an axis-aligned approach.
    count = {}
    for n in placements["nails"]:
        where = "nail %s" % n["id"]
        member, into = n["member"], n["into"]
        count[(member, into)] = count.get((member, into), 0) + 1
        p, d = tuple(n["point"]), tuple(n["direction"])
        check(close(dot(d, d), 1.0) and sorted(abs(c) for c in d) == [0.0, 0.0, 1.0],
              "%s: direction is not a unit world axis" % where)
        mb = pbox[member]
        check(inside(p, mb) and not strictly_inside(p, mb), "%s: not on %s's surface"
              % (where, member))
        check(strictly_inside(tuple(p[k] + 0.005 * d[k] for k in range(3)), mb),
              "%s: does not point into %s" % (where, member))
        axis = [abs(c) for c in d].index(1.0)
        check(n["approach"]["joint"] == "robot2_joint_EA_" + "XYZ"[axis]
              and close(n["approach"]["delta"], 0.05 * d[axis]),
              "%s: approach is not a 0.05 robot2 gantry move along the nail" % where)
        if member == "beam":
            depth = size_of(mb)[2] + 0.01
            check(strictly_inside(tuple(p[k] + depth * d[k] for k in range(3)), pbox[into]),
                  "%s: does not go down through the beam into %s" % (where, into))
            check(d == (0.0, 0.0, -1.0), "%s: beam nails go straight down" % where)
        else:
            check(into == "base" and d[2] == 0.0 and p[2] > base[1][2],
                  "%s: side nails are horizontal, above the base" % where)
    expected = {("column_left", "base"): 2, ("column_right", "base"): 4,
                ("beam", "column_left"): 2, ("beam", "column_right"): 2}
    check(count == expected, "nails: %s, expected %s" % (count, expected))

    print("post_and_lintel: %d meshes, %d nails, field %s = %d nodes at %.2f m"
          % (len(meshes), len(placements["nails"]), "x".join(map(str, dims)), nodes,
             field["cell_m"]))
    if failures:
        print("\n".join("FAIL: " + f for f in failures))
        return 1
    print("post_and_lintel geometry OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())

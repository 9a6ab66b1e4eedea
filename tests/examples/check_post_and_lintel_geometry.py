#!/usr/bin/env python3
"""Checks the committed post-and-lintel example against ROBOT.md (stdlib only).

Loads the OBJ meshes, the binary STLs, the COMPAS Mesh JSONs, scene.json, placements.json and
assembly.json and asserts: every mesh closed and outward, the three formats agree, the dimensions
of ROBOT.md in world coordinates, the columns stand on the base and the beam on the columns, the
nails sit on the members, and no two objects interpenetrate; objects may only touch where a
contact is declared below. The assembly sequence is followed maneuver by maneuver (frame goals
set a tool centre point, scripted gantry moves translate it, a picked member moves rigidly with
robot1's tool): the grasps, the pre-grasp, pre-place and pre-nail offsets, each member arriving
at its place frame, the nails driven, the retreats and the allowed contacts.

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
NAIL_APPROACH = 0.10    # scripted nail approach; the gun starts this far back from the nail
GRASP_ALONG = {"column_left": 0.15, "column_right": 0.15, "beam": 0.0}  # along local x
STAGING = 0.10          # robot2's planned goal is this far above a nail's pre-nail pose
NAILGUN_HALF_WIDTH = 0.20   # the gun body is 0.40 along tool y (ROBOT.md), along world x
                            # when nailing from the side (tool x up)

# Assembly sequence (assembly.json).
START_DOF = 18
GROUP_JOINTS = {"robot%d" % k: ["bridge%d_joint_EA_X" % k, "robot%d_joint_EA_Y" % k,
                                "robot%d_joint_EA_Z" % k]
                + ["robot%d_joint_%d" % (k, j) for j in range(1, 7)] for k in (1, 2)}
GRIPPER_LINK = "robot1_tool0"
JAW_GAP = 0.12          # robot1's jaws straddle along tool x
JAW_TIP = 0.03          # the jaws reach tool z 0.33 (body 0.15 + jaws 0.18); the TCP is at 0.30
PRE_OFFSET = 0.15       # pre-grasp / pre-place above the grasp, along world z
MEMBER_STEPS = [("left column", "column_left"), ("right column", "column_right"),
                ("top beam", "beam")]
PLACE_TOOL_Z = {"column_left": (1.0, 0.0, 0.0), "column_right": (0.0, 1.0, 0.0),
                "beam": (0.0, 1.0, 0.0)}
MANEUVER_KEYS = {"name", "goal", "scripted", "pick", "allow_contact"}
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


def any_frame(value, where):
    """A COMPAS 2.x Frame with orthonormal axes; z = x cross y makes it right-handed."""
    ok = check(isinstance(value, dict) and value.get("dtype") == "compas.geometry/Frame"
               and set(value.get("data", {})) == {"point", "xaxis", "yaxis"},
               "%s: not a compas 2.x Frame" % where)
    if not ok:
        return None
    data = value["data"]
    p, x, y = (tuple(float(c) for c in data[k]) for k in ("point", "xaxis", "yaxis"))
    check(len(p) == 3 and len(x) == 3 and len(y) == 3, "%s: not 3-vectors" % where)
    check(close(dot(x, x), 1.0) and close(dot(y, y), 1.0) and close(dot(x, y), 0.0),
          "%s: frame axes not orthonormal" % where)
    z = cross(x, y)
    check(close(dot(z, z), 1.0) and close(dot(cross(y, z), x), 1.0),
          "%s: frame not right-handed" % where)
    return p, (x, y, z)


def same_frame(a, b, tol=EPS):
    return close_all(a[0], b[0], tol) and all(close_all(u, v, tol) for u, v in zip(a[1], b[1]))


def rotate(frame, v):
    _, (x, y, z) = frame
    return tuple(v[0] * x[k] + v[1] * y[k] + v[2] * z[k] for k in range(3))


def relative(outer, inner):
    """inner expressed in outer's frame (both world frames)."""
    (po, (x, y, z)), (pi, axes) = outer, inner
    d = sub(pi, po)
    return ((dot(d, x), dot(d, y), dot(d, z)),
            tuple((dot(a, x), dot(a, y), dot(a, z)) for a in axes))


def compose(outer, inner):
    """inner (given in outer's frame) in world."""
    return (apply(outer, inner[0]), tuple(rotate(outer, a) for a in inner[1]))


def translate(frame, offset):
    return (tuple(frame[0][k] + offset[k] for k in range(3)), frame[1])


def extent_along(size, frame, axis):
    """Length of a centred box of local `size` at `frame` along the world direction `axis`."""
    return sum(abs(dot(a, axis)) * s for a, s in zip(frame[1], size))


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


def touching(parts, others):
    """Ids of the objects in `others` (id -> world part boxes) that touch or overlap `parts`."""
    return sorted(name for name, boxes in others.items()
                  if any(all(v >= -EPS for v in overlap(a, b)) for a in parts for b in boxes))


# ---------------------------------------------------------------------------------------------
# The assembly sequence.


def check_grasp(where, member, tcp, member_frame, tool_z):
    """robot1's TCP on the member's axis (GRASP_ALONG from its centre), tool z as given, the
    jaws across a side <= 0.12."""
    x = member_frame[1][0]
    at = tuple(member_frame[0][k] + GRASP_ALONG[member["id"]] * x[k] for k in range(3))
    check(close_all(tcp[0], at), "%s: robot1's TCP %s is not at %s's grasp point %s"
          % (where, tcp[0], member["id"], at))
    check(close_all(tcp[1][2], tool_z), "%s: robot1's tool z %s, expected %s"
          % (where, tcp[1][2], tool_z))
    width = extent_along(member["size"], member_frame, tcp[1][0])
    check(width <= JAW_GAP - EPS, "%s: the jaws (gap %.2f, along tool x) straddle %.3f of %s"
          % (where, JAW_GAP, width, member["id"]))


def check_assembly(assembly, scene, placements, meshes, world):
    """Follows the build maneuver by maneuver; world: the first step's object part boxes."""
    check(assembly.get("robot") == "bar_lab" and assembly.get("units") == "m",
          "assembly: robot / units")
    check(assembly.get("objects") == scene["objects"], "assembly: objects are not scene.json's")
    check(assembly.get("field") == scene["field"], "assembly: field is not scene.json's")
    start = assembly["start"]["joint_values"]
    check(len(start) == START_DOF and all(isinstance(v, (int, float)) for v in start),
          "assembly: start is not %d joint values" % START_DOF)
    check(assembly["options"].get("clearance_m") == 0.10,
          "assembly: clearance_m is not the paper's 0.10")

    scene_ids = {o["id"] for o in scene["objects"]}
    members = {m["id"]: m for m in placements["members"]}
    places = {n: frame_of(m["place"], n + "/place") for n, m in members.items()}
    picks = {o["id"]: frame_of(o["frame"], "scene/" + o["id"]) for o in scene["objects"]
             if o["id"] in members}
    static = dict(world)             # the field: id -> world part boxes
    tcp = {"robot1": None, "robot2": None}
    last_goal = {"robot1": None, "robot2": None}
    held = None                      # (member id, its frame in robot1's tool frame)
    placed, arrived, nailed = [], set(), []
    steps = assembly["steps"]
    for si, step in enumerate(steps):
        label = "assembly step %d (%s)" % (si, step.get("name"))
        maneuvers = step["maneuvers"]
        check(set(step) <= {"name", "maneuvers", "place"} and maneuvers, "%s: keys" % label)
        step_nails = [n for n in placements["nails"] if n["step"] == step.get("name")]
        done, picked = [], []
        pending = None               # (stage of the nail in progress, nail, pre-nail frame)
        if placed:
            # robot1 let go of the last member it placed: it backs off along its tool's -z.
            m, where = maneuvers[0], "%s maneuver 0 (%s)" % (label, maneuvers[0].get("name"))
            sc = m.get("scripted", {})
            joints = GROUP_JOINTS["robot1"]
            ok = check(sc.get("group") == "robot1" and sc.get("joint") in joints[:3],
                       "%s: the step does not start with robot1 backing off %s (a robot1 "
                       "gantry move)" % (where, placed[-1]))
            if ok and tcp["robot1"] is not None:
                move = [0.0, 0.0, 0.0]
                move[joints.index(sc["joint"])] = sc["delta"]
                z = tcp["robot1"][1][2]
                check(close(dot(move, z), -math.sqrt(dot(move, move))),
                      "%s: robot1 does not move against its tool z %s" % (where, z))
                # The jaw tips (tool z 0.33, the TCP at 0.30) end clear of the released member.
                member = members[placed[-1]]
                tip = apply(translate(tcp["robot1"], move), (0.0, 0.0, JAW_TIP))
                half = extent_along(member["size"], places[member["id"]], z) / 2.0
                gap = dot(sub(places[member["id"]][0], tip), z) - half
                check(gap >= 0.10 - EPS, "%s: the jaws end only %.3f from %s"
                      % (where, gap, member["id"]))
        for mi, m in enumerate(maneuvers):
            where = "%s maneuver %d (%s)" % (label, mi, m.get("name"))
            check(set(m) <= MANEUVER_KEYS and isinstance(m.get("name"), str) and m["name"],
                  "%s: keys %s" % (where, sorted(m)))
            check(("goal" in m) != ("scripted" in m), "%s: not exactly one of goal, scripted"
                  % where)
            allow = m.get("allow_contact", [])
            check(isinstance(allow, list) and len(set(allow)) == len(allow)
                  and all(a in scene_ids for a in allow),
                  "%s: allow_contact %s are not scene objects" % (where, allow))
            expected_allow = []
            if "pick" in m:
                obj, link = m["pick"].get("object"), m["pick"].get("link")
                check(obj in scene_ids, "%s: picks %s, not a scene object" % (where, obj))
                ok = check(obj in members and obj in static and link == GRIPPER_LINK
                           and held is None, "%s: robot1 (%s) cannot pick %s here"
                           % (where, GRIPPER_LINK, obj))
                if ok and check(tcp["robot1"] is not None, "%s: robot1's TCP unknown" % where):
                    check_grasp(where + " (pick)", members[obj], tcp["robot1"], picks[obj],
                                (0.0, 0.0, -1.0))
                    check(last_goal["robot1"] is not None and same_frame(
                        last_goal["robot1"], translate(tcp["robot1"], (0.0, 0.0, PRE_OFFSET))),
                          "%s: robot1's goal before the pick is not the grasp %.2f above"
                          % (where, PRE_OFFSET))
                    held = (obj, relative(tcp["robot1"], picks[obj]))
                    picked.append(obj)
                    del static[obj]
                    # The member leaves what it lies on.
                    expected_allow = touching(world[obj], static)
            if "goal" in m:
                check(pending is None, "%s: the nail %s is not finished" % (where, pending
                                                                             and pending[1]["id"]))
                pending = None
                for group, g in sorted(m["goal"].items()):
                    if group == "robot2" and isinstance(g, dict) and set(g) == {"configuration"}:
                        # robot2 parks where it started, out of robot1's way.
                        check(g["configuration"] == {"joint_values": start[9:]},
                              "%s: robot2's configuration goal is not its start" % where)
                        tcp[group] = last_goal[group] = None  # the start pose (no FK here)
                        continue
                    ok = check(group in GROUP_JOINTS and isinstance(g, dict)
                               and set(g) == {"frame"}, "%s: goal %s" % (where, group))
                    f = any_frame(g["frame"], "%s/goal/%s" % (where, group)) if ok else None
                    if f is None:
                        continue
                    tcp[group] = last_goal[group] = f
                    if group == "robot2":
                        # The staging pose STAGING above a nail's pre-nail pose.
                        down = translate(f, (0.0, 0.0, -STAGING))
                        match = [("lower", n, down) for n in step_nails
                                 if pre_nail_matches(down, n)]
                        if check(len(match) == 1, "%s: robot2's goal is no staging pose of "
                                 "this step's nails" % where):
                            pending = match[0]
            if "scripted" in m:
                sc = m["scripted"]
                group, joint, delta = sc.get("group"), sc.get("joint"), sc.get("delta")
                check(set(sc) == {"group", "joint", "delta"}, "%s: scripted keys" % where)
                ok = check(group in GROUP_JOINTS and joint in GROUP_JOINTS[group],
                           "%s: %s is not a joint of group %s" % (where, joint, group))
                ok = ok and check(GROUP_JOINTS[group].index(joint) < 3
                                  and isinstance(delta, float) and 0.0 < abs(delta) <= 0.20 + EPS,
                                  "%s: not a short single-axis gantry move" % where)
                ok = ok and check(tcp[group] is not None, "%s: %s's TCP unknown" % (where, group))
                if ok:
                    move = [0.0, 0.0, 0.0]
                    move[GROUP_JOINTS[group].index(joint)] = delta
                    tcp[group] = translate(tcp[group], move)
                if pending is not None:
                    kind, nail, pre = pending
                    member = nail["member"]
                    expected_allow = [member]
                    approach = nail["approach"]
                    vertical = {"group": "robot2", "joint": "robot2_joint_EA_Z"}
                    if kind in ("lower", "raise"):
                        expected_allow = []
                        sign = -1.0 if kind == "lower" else 1.0
                        check(sc == dict(vertical, delta=sign * STAGING),
                              "%s: not the %.2f staging move of nail %s" % (where, sign * STAGING,
                                                                           nail["id"]))
                        if kind == "lower":
                            check(ok and same_frame(tcp["robot2"], pre),
                                  "%s: the gun is not at nail %s's pre-nail pose"
                                  % (where, nail["id"]))
                            pending = ("approach", nail, pre)
                        else:
                            done.append(nail["id"])
                            pending = None
                    elif kind == "approach":
                        check(sc == approach, "%s: not nail %s's approach %s"
                              % (where, nail["id"], approach))
                        check(ok and close_all(tcp["robot2"][0], nail["point"]),
                              "%s: the gun does not end at nail %s" % (where, nail["id"]))
                        check(held is not None and held[0] == member
                              and same_frame(compose(tcp["robot1"], held[1]), places[member]),
                              "%s: %s is not held in place while nailed" % (where, member))
                        pending = ("withdraw", nail, pre)
                    else:
                        check(sc == dict(approach, delta=-approach["delta"]),
                              "%s: not nail %s's withdraw" % (where, nail["id"]))
                        check(ok and same_frame(tcp["robot2"], pre),
                              "%s: the gun is not back at nail %s's pre-nail pose"
                              % (where, nail["id"]))
                        pending = ("raise", nail, pre)
            if held is not None and "pick" not in m:
                name = held[0]
                now = compose(tcp["robot1"], held[1])
                if same_frame(now, places[name]) and name not in arrived:
                    # The member arrives: it is lowered onto what it rests on.
                    arrived.add(name)
                    expected_allow = touching(world_parts(meshes[name], places[name]), static)
            check(sorted(allow) == sorted(expected_allow), "%s: allow_contact %s, expected %s"
                  % (where, allow, expected_allow))
        check(pending is None, "%s: ends inside a nail's approach" % label)
        check(sorted(done) == sorted(n["id"] for n in step_nails) and len(set(done)) == len(done),
              "%s: nails %s, expected %s" % (label, done, [n["id"] for n in step_nails]))
        nailed += done
        for name in step.get("place", []):
            where = "%s place %s" % (label, name)
            ok = check(name in picked and held is not None and held[0] == name,
                       "%s: not picked and held in this step" % where)
            if not ok:
                continue
            check(members[name]["step"] == step["name"], "%s: placements has %s in step %s"
                  % (where, name, members[name]["step"]))
            check(same_frame(compose(tcp["robot1"], held[1]), places[name]),
                  "%s: not at its place frame" % where)
            check_grasp(where, members[name], tcp["robot1"], places[name], PLACE_TOOL_Z[name])
            check(last_goal["robot1"] is not None and same_frame(
                last_goal["robot1"], translate(tcp["robot1"], (0.0, 0.0, PRE_OFFSET))),
                  "%s: robot1's last goal is not the pre-place pose %.2f above" % (where,
                                                                                  PRE_OFFSET))
            static[name] = world_parts(meshes[name], places[name])
            placed.append(name)
            held = None
        check(held is None, "%s: robot1 still holds %s after the step" % (label, held and held[0]))
    check(placed == [name for _, name in MEMBER_STEPS], "assembly: placed %s" % placed)
    check(sorted(nailed) == sorted(n["id"] for n in placements["nails"]),
          "assembly: nails driven %s" % nailed)
    check(steps and not steps[-1].get("place"), "assembly: the last step does not clear robot1")
    return sum(len(s["maneuvers"]) for s in steps)


def pre_nail_matches(f, nail):
    """robot2's TCP NAIL_APPROACH back from the nail, tool z along it; tool x up for side
    nails, tool y along world y for the beam nails."""
    d = tuple(nail["direction"])
    (x, y, z) = f[1]
    back = tuple(nail["point"][k] - NAIL_APPROACH * d[k] for k in range(3))
    axes = close_all(x, (0.0, 0.0, 1.0)) if d[2] == 0.0 else close_all(y, (0.0, 1.0, 0.0))
    return close_all(f[0], back) and close_all(z, d) and axes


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
    # The members lie along x; the beam stands on its edge (0.09 across, for the gripper's jaws).
    on_rack = {"column_left": (0.60, 0.09, 0.09), "column_right": (0.60, 0.09, 0.09),
               "beam": (1.20, 0.09, 0.14)}
    for name, size in on_rack.items():
        b = box[name]
        check(close_all(size_of(b), size), "%s on the rack: size %s, expected %s"
              % (name, size_of(b), size))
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
        check(n["approach"]["group"] == "robot2"
              and n["approach"]["joint"] == "robot2_joint_EA_" + "XYZ"[axis]
              and close(n["approach"]["delta"], NAIL_APPROACH * d[axis]),
              "%s: approach is not a %.2f robot2 gantry move along the nail"
              % (where, NAIL_APPROACH))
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

    # Clamps: against the base's -y face, between the columns, and clear of the nail gun's body
    # at every side nail (the body is 0.40 wide along x there).
    nearest = None
    for clamp in ("clamp_left", "clamp_right"):
        c = box[clamp]
        check(close(c[1][1], base[0][1]), "%s: not against the base's -y face" % clamp)
        check(pbox["column_left"][1][0] < c[0][0] and c[1][0] < pbox["column_right"][0][0],
              "%s: not between the columns" % clamp)
        for n in placements["nails"]:
            if n["member"] != "beam":
                x = n["point"][0]
                gap = max(c[0][0] - x, x - c[1][0])
                nearest = gap if nearest is None else min(nearest, gap)
                check(gap >= NAILGUN_HALF_WIDTH + EPS, "nail %s: only %.3f in x from %s, the "
                      "nail gun is %.2f wide" % (n["id"], gap, clamp, 2 * NAILGUN_HALF_WIDTH))

    with open(os.path.join(example_dir, "assembly.json")) as f:
        assembly = json.load(f)
    maneuvers = check_assembly(assembly, scene, placements, meshes, world)

    print("post_and_lintel: %d meshes, %d nails (nearest clamp %.3f m in x), field %s = %d nodes "
          "at %.2f m, assembly: %d steps, %d maneuvers"
          % (len(meshes), len(placements["nails"]), nearest, "x".join(map(str, dims)), nodes,
             field["cell_m"], len(assembly["steps"]), maneuvers))
    if failures:
        print("\n".join("FAIL: " + f for f in failures))
        return 1
    print("post_and_lintel geometry OK")
    return 0


if __name__ == "__main__":
    sys.exit(main())

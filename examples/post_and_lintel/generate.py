#!/usr/bin/env python3
"""Generates the post-and-lintel example: meshes, the first step's scene, the placements and the
whole build as an assembly sequence.

Dimensions are the facts of ../../../shared/design/ROBOT.md ("The post-and-lintel example");
everything ROBOT.md leaves open is chosen here and documented in README.md (table legs and top
thickness, the rack, the clamps' position, the layout on the rack, the nails, the grasps and the
maneuvers of the assembly).

Writes, under OUT_ROOT (default: the repository root):
  meshes/post_and_lintel/NAME.obj       every item, in its own frame (metres, 6 decimals,
                                        outward counter-clockwise triangles)
  meshes/post_and_lintel/NAME.stl       the same for the timber members, binary STL
  examples/post_and_lintel/meshes/NAME.json   the same as a COMPAS 2.x Mesh (quad faces)
  examples/post_and_lintel/scene.json         POST /v1/scenes body of the first assembly step
  examples/post_and_lintel/placements.json    pick and place frames of the members, the nails
  examples/post_and_lintel/assembly.json      the build in API.md's assembly format (cast assemble)
  examples/post_and_lintel/plan.json          its first maneuver as a plan request (cast plan)

Usage: generate.py [OUT_ROOT]
The output is deterministic; tests/examples regenerate it and compare with the committed files.
"""

import json
import os
import struct
import sys
import uuid

# ---------------------------------------------------------------------------------------------
# Facts (ROBOT.md) and our choices (README.md). World: z up, metres.

TABLE_CENTER = (6.5, 3.65)
TABLE_TOP_SIZE = (1.80, 0.90)
TABLE_TOP_Z = 0.75          # upper surface of the top
TABLE_TOP_THICKNESS = 0.04  # chosen
TABLE_LEG = 0.06            # chosen: 0.06 x 0.06 section, flush with the top's corners

TIMBER_LONG = (1.20, 0.14, 0.09)   # base and beam, lying: 0.14 wide (y), 0.09 high (z)
COLUMN = (0.60, 0.09, 0.09)        # local x = long axis
CLAMP = (0.10, 0.20, 0.12)
COLUMN_INSET = 0.10                # chosen reading: outer face 0.10 from the base's end

RACK_X = (3.0, 4.2)
RACK_Y = (1.0, 1.6)
RACK_MEMBER_BOTTOM_Z = 0.90        # chosen reading: members' bottom faces at z = 0.90
RACK_TOP_THICKNESS = 0.04          # chosen
RACK_LEG = 0.06                    # chosen
RACK_MARGIN = 0.04                 # chosen: rack edge (y = 1.0) to the first member
RACK_GAP = 0.10                    # chosen: free space between members (gripper jaws)

BUILDING_COLUMN = ((0.40, 0.40, 4.5), (8.6, 2.2))
FENCE = ((3.0, 0.05, 2.0), (6.5, 5.6))   # along x from 5.0 to 8.0, centred on y = 5.6

CLAMP_X = (6.40, 6.60)             # chosen: between the columns, clear of the nail gun
NAIL_SIDE_HEIGHT = 0.03            # chosen: side nails 0.03 above the base's top face
NAIL_SPACING = 0.02                # chosen: the two nails of a pair at +-0.02 from the axis
NAIL_APPROACH = 0.10               # scripted approach/withdraw length: the pre-nail pose keeps
                                   # the 0.10 clearance target from the member

FIELD_CELL = 0.02
FIELD_MARGIN = 0.30                # chosen: around the rack and the table's top, in x and y
FIELD_TOP_Z = 2.5

IDENTITY = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0))
# Standing columns: local x (the long axis) along world z. robot1 grips along local -z: the left
# column has local z = world -x (robot1 holds it from its -x side, facing it as robot1 faces +x);
# the right column local z = world -y (held from its -y side), so that robot1's forearm does not
# reach over the standing left column while it sets the right one.
# The beam lies turned half a turn about world z (local x = world -x): robot1, gripping along
# local -y, holds it from its -y side, its bridge left of the beam's centre, so that robot2's
# bridge (the bridges cannot pass) can reach the left column's nails.
LYING_TURNED = ((-1.0, 0.0, 0.0), (0.0, -1.0, 0.0))
STANDING_LEFT = ((0.0, 0.0, 1.0), (0.0, 1.0, 0.0))
STANDING_RIGHT = ((0.0, 0.0, 1.0), (-1.0, 0.0, 0.0))
ON_EDGE = ((1.0, 0.0, 0.0), (0.0, 0.0, 1.0))    # local y (0.14) up, local z (0.09) = world -y

RACK_AXES = {"column_left": IDENTITY, "column_right": IDENTITY, "beam": ON_EDGE}

TIMBER = ("base", "column_left", "column_right", "beam")
MEMBERS = (("left column", "column_left"), ("right column", "column_right"), ("top beam", "beam"))

# ---------------------------------------------------------------------------------------------
# Frames: (point, xaxis, yaxis) as in COMPAS; zaxis = xaxis x yaxis.


def cross(a, b):
    return (a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0])


def to_world(frame, v):
    """A vector given in the frame's axes, in world axes."""
    _, xaxis, yaxis = frame
    zaxis = cross(xaxis, yaxis)
    return tuple(v[0] * xaxis[k] + v[1] * yaxis[k] + v[2] * zaxis[k] for k in range(3))


def translated(frame, offset):
    point, xaxis, yaxis = frame
    return (tuple(point[k] + offset[k] for k in range(3)), xaxis, yaxis)


# ---------------------------------------------------------------------------------------------
# Geometry: an item is a list of axis-aligned boxes (size, centre) in its own frame.

BOX_QUADS = [(0, 1, 3, 2), (4, 6, 7, 5), (0, 4, 5, 1), (2, 3, 7, 6), (0, 2, 6, 4), (1, 5, 7, 3)]


def box_part(size, center):
    """8 corners (index = 4 ix + 2 iy + iz) and 6 outward counter-clockwise quads."""
    hx, hy, hz = (s / 2.0 for s in size)
    cx, cy, cz = center
    verts = [(cx + dx * hx, cy + dy * hy, cz + dz * hz)
             for dx in (-1, 1) for dy in (-1, 1) for dz in (-1, 1)]
    return verts, list(BOX_QUADS)


def table_parts():
    sx, sy = TABLE_TOP_SIZE
    top_z = TABLE_TOP_Z - TABLE_TOP_THICKNESS / 2.0
    leg_h = TABLE_TOP_Z - TABLE_TOP_THICKNESS
    parts = [((sx, sy, TABLE_TOP_THICKNESS), (0.0, 0.0, top_z))]
    for x in (-1, 1):
        for y in (-1, 1):
            parts.append(((TABLE_LEG, TABLE_LEG, leg_h),
                          (x * (sx - TABLE_LEG) / 2.0, y * (sy - TABLE_LEG) / 2.0, leg_h / 2.0)))
    return parts


def rack_parts():
    sx, sy = RACK_X[1] - RACK_X[0], RACK_Y[1] - RACK_Y[0]
    top_z = RACK_MEMBER_BOTTOM_Z - RACK_TOP_THICKNESS / 2.0
    leg_h = RACK_MEMBER_BOTTOM_Z - RACK_TOP_THICKNESS
    parts = [((sx, sy, RACK_TOP_THICKNESS), (0.0, 0.0, top_z))]
    for x in (-1, 1):
        for y in (-1, 1):
            parts.append(((RACK_LEG, RACK_LEG, leg_h),
                          (x * (sx - RACK_LEG) / 2.0, y * (sy - RACK_LEG) / 2.0, leg_h / 2.0)))
    return parts


def centred(size):
    return [(size, (0.0, 0.0, 0.0))]


def on_floor(size):
    return [(size, (0.0, 0.0, size[2] / 2.0))]


# ---------------------------------------------------------------------------------------------
# Where everything is.

BASE_TOP_Z = TABLE_TOP_Z + TIMBER_LONG[2]
BASE_X = (TABLE_CENTER[0] - TIMBER_LONG[0] / 2.0, TABLE_CENTER[0] + TIMBER_LONG[0] / 2.0)
COLUMN_X = (BASE_X[0] + COLUMN_INSET + COLUMN[1] / 2.0, BASE_X[1] - COLUMN_INSET - COLUMN[1] / 2.0)
COLUMN_TOP_Z = BASE_TOP_Z + COLUMN[0]
BEAM_TOP_Z = COLUMN_TOP_Z + TIMBER_LONG[2]


def world_size(size, axes):
    """World extents of a centred box of local size `size` under axis-aligned frame axes."""
    x, y = axes
    z = cross(x, y)
    return tuple(sum(abs(a[k]) * s for a, s in zip((x, y, z), size)) for k in range(3))


def rack_slots():
    """Members on the rack, side by side along y in this order, centred on the rack in x."""
    y = RACK_Y[0] + RACK_MARGIN
    slots = {}
    for name, size in (("column_left", COLUMN), ("column_right", COLUMN), ("beam", TIMBER_LONG)):
        _, width, height = world_size(size, RACK_AXES[name])
        slots[name] = ((RACK_X[0] + RACK_X[1]) / 2.0, y + width / 2.0,
                       RACK_MEMBER_BOTTOM_Z + height / 2.0)
        y += width + RACK_GAP
    return slots


def items():
    """name -> (parts, world frame (point, xaxis, yaxis), role) for the first step's scene."""
    slots = rack_slots()
    clamp_y = TABLE_CENTER[1] - TIMBER_LONG[1] / 2.0 - CLAMP[1] / 2.0
    clamp_z = TABLE_TOP_Z + CLAMP[2] / 2.0
    return {
        "table": (table_parts(), ((TABLE_CENTER[0], TABLE_CENTER[1], 0.0),) + IDENTITY,
                  "fixture"),
        "base": (centred(TIMBER_LONG),
                 ((TABLE_CENTER[0], TABLE_CENTER[1], TABLE_TOP_Z + TIMBER_LONG[2] / 2.0),)
                 + IDENTITY, "fixed member"),
        "clamp_left": (centred(CLAMP), ((CLAMP_X[0], clamp_y, clamp_z),) + IDENTITY, "fixture"),
        "clamp_right": (centred(CLAMP), ((CLAMP_X[1], clamp_y, clamp_z),) + IDENTITY, "fixture"),
        "rack": (rack_parts(), (((RACK_X[0] + RACK_X[1]) / 2.0, (RACK_Y[0] + RACK_Y[1]) / 2.0,
                                 0.0),) + IDENTITY, "fixture"),
        "column_left": (centred(COLUMN), (slots["column_left"],) + RACK_AXES["column_left"],
                        "member"),
        "column_right": (centred(COLUMN), (slots["column_right"],) + RACK_AXES["column_right"],
                         "member"),
        "beam": (centred(TIMBER_LONG), (slots["beam"],) + RACK_AXES["beam"], "member"),
        "building_column": (on_floor(BUILDING_COLUMN[0]),
                            ((BUILDING_COLUMN[1][0], BUILDING_COLUMN[1][1], 0.0),) + IDENTITY,
                            "obstacle"),
        "fence": (on_floor(FENCE[0]), ((FENCE[1][0], FENCE[1][1], 0.0),) + IDENTITY, "obstacle"),
    }


SCENE_ORDER = ["table", "base", "clamp_left", "clamp_right", "rack", "column_left",
               "column_right", "beam", "building_column", "fence"]


def places():
    return {
        "column_left": ((COLUMN_X[0], TABLE_CENTER[1], BASE_TOP_Z + COLUMN[0] / 2.0),)
        + STANDING_LEFT,
        "column_right": ((COLUMN_X[1], TABLE_CENTER[1], BASE_TOP_Z + COLUMN[0] / 2.0),)
        + STANDING_RIGHT,
        "beam": ((TABLE_CENTER[0], TABLE_CENTER[1], COLUMN_TOP_Z + TIMBER_LONG[2] / 2.0),)
        + LYING_TURNED,
    }


def nails():
    """(id, step, member, into, point, direction, approach joint) in world coordinates."""
    y0 = TABLE_CENTER[1]
    half = COLUMN[1] / 2.0
    z_side = BASE_TOP_Z + NAIL_SIDE_HEIGHT
    out = []

    def side(prefix, step, member, x, faces):
        for face in faces:  # +1: the column's +y face, nailed towards -y; -1: the -y face
            for dx in (-NAIL_SPACING, NAIL_SPACING):
                out.append(("%s%d" % (prefix, len([n for n in out if n[2] == member]) + 1),
                            step, member, "base", (x + dx, y0 + face * half, z_side),
                            (0.0, -float(face), 0.0), "robot2_joint_EA_Y"))

    side("L", "left column", "column_left", COLUMN_X[0], (1,))
    side("R", "right column", "column_right", COLUMN_X[1], (1, -1))
    for k, (column, x) in enumerate((("column_left", COLUMN_X[0]), ("column_right", COLUMN_X[1]))):
        for j, dy in enumerate((-NAIL_SPACING, NAIL_SPACING)):
            out.append(("B%d" % (2 * k + j + 1), "top beam", "beam", column,
                        (x, y0 + dy, BEAM_TOP_Z), (0.0, 0.0, -1.0), "robot2_joint_EA_Z"))
    return out


def nail_approach(nail):
    """The scripted robot2 gantry move that ends at the nail's point (API.md `scripted`)."""
    _, _, _, _, _, direction, joint = nail
    return {"group": "robot2", "joint": joint, "delta": num(NAIL_APPROACH * sum(direction))}


def field_box():
    xs = [RACK_X[0], RACK_X[1], TABLE_CENTER[0] - TABLE_TOP_SIZE[0] / 2.0,
          TABLE_CENTER[0] + TABLE_TOP_SIZE[0] / 2.0]
    ys = [RACK_Y[0], RACK_Y[1], TABLE_CENTER[1] - TABLE_TOP_SIZE[1] / 2.0,
          TABLE_CENTER[1] + TABLE_TOP_SIZE[1] / 2.0]
    lo = [min(xs) - FIELD_MARGIN, min(ys) - FIELD_MARGIN, 0.0]
    hi = [max(xs) + FIELD_MARGIN, max(ys) + FIELD_MARGIN, FIELD_TOP_Z]
    return [num(v) for v in lo], [num(v) for v in hi]


# ---------------------------------------------------------------------------------------------
# The assembly sequence (API.md "Assembly sequences", plus `allow_contact` per maneuver: the
# objects that the maneuver is meant to touch).

START = (4.0, 2.0, 1.0, 0.0, 0.3, -0.4, 0.0, -1.4708, 0.0,
         9.0, 3.0, 1.0, 0.0, 0.3, -0.4, 0.0, -1.4708, 0.0)
# Measured: robot2's simulated tool loop lies on the table at the low nailing poses (8 of the 19
# planned maneuvers), so the build reports cable contacts instead of failing on them
# (docs/cable.md, "What the certificate enforces"); the planner's default fails them.
PLAN_OPTIONS = (("clearance_m", 0.10), ("speed_scale", 0.25), ("seed", 1),
                ("cable_contact_fails", False))
GRIPPER_LINK = "robot1_tool0"
GANTRY = {"robot1": ("bridge1_joint_EA_X", "robot1_joint_EA_Y", "robot1_joint_EA_Z"),
          "robot2": ("bridge2_joint_EA_X", "robot2_joint_EA_Y", "robot2_joint_EA_Z")}
PRE_OFFSET = 0.15   # chosen: pre-grasp and pre-place 0.15 above the grasp, along world z (the
                    # jaws reach 0.03 below the TCP: 0.10 would leave them level with the beam)
STAGING = 0.10      # chosen: robot2's planned goal for a nail is 0.10 above the pre-nail pose
RETREAT = 0.20      # chosen: robot1 backs off a placed member by 0.20 along its tool's -z
# The grasp, X_OT: the tool's x and y axes in the member's frame, the TCP at the member's centre.
# The jaws (inner gap 0.12) straddle along tool x, so tool x is along a 0.09 side of the member.
GRASP = {"column_left": ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0)),    # tool z = local -z
         "column_right": ((0.0, 1.0, 0.0), (1.0, 0.0, 0.0)),
         "beam": ((0.0, 0.0, 1.0), (-1.0, 0.0, 0.0))}          # tool z = local -y
PICK_CONTACTS = ("rack",)                                      # what a member leaves
SUPPORTS = {"column_left": ("base",), "column_right": ("base",),   # what it is lowered onto
            "beam": ("column_left", "column_right")}


# Where along its long axis (local x) robot1 grips a member: the columns 0.15 above their
# centre once standing (chosen: it keeps the gripper 0.20 from the nail gun at the side nails).
GRASP_ALONG = {"column_left": 0.15, "column_right": 0.15, "beam": 0.0}


def grasp_frame(member_frame, name):
    """robot1's TCP in world while it holds `name` at `member_frame`: member frame * X_OT."""
    tx, ty = GRASP[name]
    along = to_world(member_frame, (GRASP_ALONG[name], 0.0, 0.0))
    origin = tuple(member_frame[0][k] + along[k] for k in range(3))
    return (origin, to_world(member_frame, tx), to_world(member_frame, ty))


def pre_nail_frame(point, direction):
    """robot2's TCP NAIL_APPROACH back from the nail, tool z along the nail."""
    z = direction
    if z[2] == 0.0:   # side nail: tool x up
        x = (0.0, 0.0, 1.0)
        y = cross(z, x)
    else:             # beam nail, straight down: tool y along world y
        y = (0.0, 1.0, 0.0)
        x = cross(y, z)
    return (tuple(point[k] - NAIL_APPROACH * z[k] for k in range(3)), x, y)


def scripted(group, joint, delta):
    return {"group": group, "joint": joint, "delta": num(delta)}


def goal(group, frame):
    return {group: {"frame": compas_frame(frame)}}


def retreat(name, place_frame):
    """robot1 backs off the member it has just placed, against its tool z (one gantry axis)."""
    z = cross(*grasp_frame(place_frame, name)[1:])
    axis = [abs(c) for c in z].index(1.0)
    return {"name": "retreat from " + name,
            "scripted": scripted("robot1", GANTRY["robot1"][axis], -RETREAT * z[axis])}


def member_maneuvers(name, pick, place):
    """robot1 fetches `name` from the rack and lowers it into place."""
    up = (0.0, 0.0, PRE_OFFSET)
    z_joint = GANTRY["robot1"][2]
    return [
        {"name": "reach " + name, "goal": goal("robot1", translated(grasp_frame(pick, name), up))},
        {"name": "descend to " + name, "scripted": scripted("robot1", z_joint, -PRE_OFFSET)},
        {"name": "lift " + name, "pick": {"object": name, "link": GRIPPER_LINK},
         "scripted": scripted("robot1", z_joint, PRE_OFFSET), "allow_contact": list(PICK_CONTACTS)},
        {"name": "carry " + name, "goal": goal("robot1", translated(grasp_frame(place, name), up))},
        {"name": "lower " + name, "scripted": scripted("robot1", z_joint, -PRE_OFFSET),
         "allow_contact": list(SUPPORTS[name])},
    ]


def nail_maneuvers(nail):
    """robot2 goes to a staging pose STAGING above the pre-nail pose, is lowered to it, drives
    the nail, withdraws and rises again. The pre-nail pose is closer to the work than the sphere
    model resolves (a side nail's gun body is 0.06 above the table, a beam nail's nose 0.10 above
    the beam robot1 holds), so the last STAGING down and up is scripted, like the nail itself."""
    nid, _, member, _, point, direction, _ = nail
    approach = nail_approach(nail)
    withdraw = dict(approach, delta=num(-approach["delta"]))
    pre = pre_nail_frame(point, direction)
    z_joint = GANTRY["robot2"][2]
    return [{"name": "to nail " + nid, "goal": goal("robot2", translated(pre, (0.0, 0.0, STAGING)))},
            {"name": "lower to nail " + nid, "scripted": scripted("robot2", z_joint, -STAGING)},
            {"name": "nail %s approach" % nid, "scripted": approach, "allow_contact": [member]},
            {"name": "nail %s withdraw" % nid, "scripted": withdraw, "allow_contact": [member]},
            {"name": "raise from nail " + nid, "scripted": scripted("robot2", z_joint, STAGING)}]


def assembly(scene, picks, places_):
    """The whole build. Each later step starts with robot1 backing off the member it placed."""
    steps, previous = [], None
    for step, name in MEMBERS:
        maneuvers = [retreat(previous, places_[previous])] if previous else []
        maneuvers += member_maneuvers(name, picks[name], places_[name])
        for nail in nails():
            if nail[1] == step:
                maneuvers += nail_maneuvers(nail)
        # robot2 goes back to where it started, out of robot1's way (the bridges cannot pass).
        maneuvers.append({"name": "park robot2", "goal": {"robot2": {"configuration": {
            "joint_values": [num(v) for v in START[9:]]}}}})
        steps.append({"name": step, "maneuvers": maneuvers, "place": [name]})
        previous = name
    steps.append({"name": "clear", "maneuvers": [retreat(previous, places_[previous])]})
    return {"robot": scene["robot"], "units": scene["units"], "objects": scene["objects"],
            "field": scene["field"], "start": {"joint_values": [num(v) for v in START]},
            "options": dict(PLAN_OPTIONS), "steps": steps}


def plan_request(scene, build):
    """A POST /v1/plans body (inline scene, for `cast plan`): the build's first maneuver."""
    first = build["steps"][0]["maneuvers"][0]
    return {"scene": {"robot": scene["robot"], "units": scene["units"],
                      "objects": scene["objects"], "field": scene["field"]},
            "start": build["start"], "goal": first["goal"], "options": build["options"]}


# ---------------------------------------------------------------------------------------------
# Writers.


def num(x):
    """Rounded to 6 decimals, without a negative zero (JSON output)."""
    r = round(x, 6)
    return 0.0 if r == 0.0 else r


def fmt(x):
    text = "%.6f" % x
    return "0.000000" if text == "-0.000000" else text


def mesh_of(parts):
    """One vertex list and quad list for all parts (each part stays a closed box)."""
    verts, quads = [], []
    for size, center in parts:
        v, q = box_part(size, center)
        offset = len(verts)
        verts += v
        quads += [tuple(i + offset for i in quad) for quad in q]
    return verts, quads


def triangles(quads):
    tris = []
    for a, b, c, d in quads:
        tris += [(a, b, c), (a, c, d)]
    return tris


def write_obj(path, name, verts, quads):
    lines = ["# post_and_lintel mesh '%s' in its own frame, generated by generate.py; do not edit"
             % name, "o %s" % name]
    lines += ["v %s %s %s" % tuple(fmt(c) for c in v) for v in verts]
    lines += ["f %d %d %d" % (a + 1, b + 1, c + 1) for a, b, c in triangles(quads)]
    with open(path, "w", newline="\n") as f:
        f.write("\n".join(lines) + "\n")


def write_stl(path, name, verts, quads):
    header = ("CAST post_and_lintel '%s', binary STL, metres, generated by generate.py" % name)
    data = [header.encode("ascii").ljust(80, b" ")[:80]]
    tris = triangles(quads)
    data.append(struct.pack("<I", len(tris)))
    for a, b, c in tris:
        p = [tuple(float(fmt(x)) for x in verts[i]) for i in (a, b, c)]
        u = [p[1][k] - p[0][k] for k in range(3)]
        w = [p[2][k] - p[0][k] for k in range(3)]
        n = [u[1] * w[2] - u[2] * w[1], u[2] * w[0] - u[0] * w[2], u[0] * w[1] - u[1] * w[0]]
        length = sum(x * x for x in n) ** 0.5
        n = [num(x / length) for x in n]
        data.append(struct.pack("<12fH", *(n + list(p[0]) + list(p[1]) + list(p[2])), 0))
    with open(path, "wb") as f:
        f.write(b"".join(data))


def compas_mesh(name, verts, quads):
    """compas 2.x Mesh JSON: Mesh.__jsondump__ with the keys of Mesh.DATASCHEMA."""
    return {
        "dtype": "compas.datastructures/Mesh",
        "data": {
            "attributes": {},
            "default_vertex_attributes": {"x": 0.0, "y": 0.0, "z": 0.0},
            "default_edge_attributes": {},
            "default_face_attributes": {},
            "vertex": {str(i): {"x": num(v[0]), "y": num(v[1]), "z": num(v[2])}
                       for i, v in enumerate(verts)},
            "face": {str(i): list(q) for i, q in enumerate(quads)},
            "facedata": {str(i): {} for i in range(len(quads))},
            "edgedata": {},
            "max_vertex": len(verts) - 1,
            "max_face": len(quads) - 1,
        },
        "name": name,
        "guid": str(uuid.uuid5(uuid.NAMESPACE_URL, "cast:examples/post_and_lintel/" + name)),
    }


def compas_frame(frame):
    point, xaxis, yaxis = frame
    return {"dtype": "compas.geometry/Frame",
            "data": {"point": [num(c) for c in point], "xaxis": [num(c) for c in xaxis],
                     "yaxis": [num(c) for c in yaxis]}}


def write_json(path, value):
    with open(path, "w", newline="\n") as f:
        f.write(json.dumps(value, indent=1) + "\n")


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else os.path.dirname(
        os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    mesh_dir = os.path.join(root, "meshes", "post_and_lintel")
    example_dir = os.path.join(root, "examples", "post_and_lintel")
    json_dir = os.path.join(example_dir, "meshes")
    for d in (mesh_dir, json_dir):
        os.makedirs(d, exist_ok=True)

    scene_items = items()
    meshes = {}
    for name in SCENE_ORDER:
        parts = scene_items[name][0]
        verts, quads = mesh_of(parts)
        meshes[name] = compas_mesh(name, verts, quads)
        write_obj(os.path.join(mesh_dir, name + ".obj"), name, verts, quads)
        if name in TIMBER:
            write_stl(os.path.join(mesh_dir, name + ".stl"), name, verts, quads)
        write_json(os.path.join(json_dir, name + ".json"), meshes[name])

    lo, hi = field_box()
    scene = {
        "robot": "bar_lab",
        "units": "m",
        "objects": [{"id": name, "mesh": meshes[name],
                     "frame": compas_frame(scene_items[name][1])} for name in SCENE_ORDER],
        "field": {"cell_m": FIELD_CELL, "min": lo, "max": hi},
    }
    write_json(os.path.join(example_dir, "scene.json"), scene)

    place = places()
    sizes = {"column_left": COLUMN, "column_right": COLUMN, "beam": TIMBER_LONG}
    steps = {name: step for step, name in MEMBERS}
    placements = {
        "units": "m",
        "frame_convention": "object frame in world; the member's mesh is centred at the frame "
                            "origin with its long axis along the frame's x axis",
        "base": {"id": "base", "size": list(TIMBER_LONG),
                 "frame": compas_frame(scene_items["base"][1])},
        "members": [{"id": name, "step": steps[name], "size": list(sizes[name]),
                     "mesh": "meshes/post_and_lintel/%s.obj" % name,
                     "pick": compas_frame(scene_items[name][1]),
                     "place": compas_frame(place[name])}
                    for _, name in MEMBERS],
        "nails": [{"id": nail[0], "step": nail[1], "member": nail[2], "into": nail[3],
                   "point": [num(c) for c in nail[4]], "direction": [num(c) for c in nail[5]],
                   "approach": nail_approach(nail)}
                  for nail in nails()],
    }
    write_json(os.path.join(example_dir, "placements.json"), placements)

    picks = {name: scene_items[name][1] for _, name in MEMBERS}
    build = assembly(scene, picks, place)
    write_json(os.path.join(example_dir, "assembly.json"), build)
    write_json(os.path.join(example_dir, "plan.json"), plan_request(scene, build))


if __name__ == "__main__":
    main()

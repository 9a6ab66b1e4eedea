#!/usr/bin/env python3
"""The public cells of compas_fab's robot library, uploaded through the Python client to the
real cast-server and planned for (docs/API.md "Robots").

Each cell (UR10e with COLLADA visual meshes, ABB IRB 4600 with STL meshes, the panda with
primitive shapes, a mimic finger and visual meshes missing on purpose) is read from its URDF +
SRDF + package folders as compas_robots reads it, uploaded, fitted within the sphere bound, and a
table-top transit around a box is planned and certified in a scene of a table and a box.

The cells are found in $CAST_ROBOT_LIBRARY or ../shared/robots beside the project; without them
the script says so and exits 77 (ctest: skipped).

Usage: test_robot_cells.py [CAST_SERVER] [unittest options] (or $CAST_SERVER)
"""

import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(REPO, "clients", "python"))
sys.path.insert(0, HERE)

from cast_client import CastClient, CastError, mesh_digest, robot_upload  # noqa: E402
from server_process import ServerProcess, server_binary  # noqa: E402

SERVER_BINARY = server_binary(__name__ == "__main__")
LIBRARY = os.environ.get("CAST_ROBOT_LIBRARY") or os.path.join(REPO, "..", "shared", "robots")

# Per cell: its folder, start and goal (the arm in front of it on either side of a box on the
# table; at the midway configuration the arm passes through the box), and the table's centre x.
CELLS = {
    "ur10e_robot": ([0.6, -1.2, 1.4, -1.77, -1.57, 0.0], [-0.6, -1.2, 1.4, -1.77, -1.57, 0.0], 0.9),
    "abb_irb4600_40_255": ([0.6, 0.3, 0.6, 0.0, 1.0, 0.0], [-0.6, 0.3, 0.6, 0.0, 1.0, 0.0], 1.4),
    "panda": ([0.6, 0.2, 0.0, -1.8, 0.0, 2.0, 0.8, 0.02],
              [-0.6, 0.2, 0.0, -1.8, 0.0, 2.0, 0.8, 0.02], 0.55),
}
BOUND_P95_M = 0.05
BOUND_MAX_M = 0.10


def cell_files(cell):
    folder = os.path.join(LIBRARY, cell)
    return (os.path.join(folder, "urdf", "robot_description.urdf"),
            os.path.join(folder, "robot_description_semantic.srdf"))


def box(cx, cy, cz, sx, sy, sz):
    return {"dtype": "compas.geometry/Box",
            "data": {"frame": {"point": [cx, cy, cz], "xaxis": [1, 0, 0], "yaxis": [0, 1, 0]},
                     "xsize": sx, "ysize": sy, "zsize": sz}}


def table_top(x, table_height):
    """A table in front of the robot (its top at table_height) with a 0.2 m box on it."""
    return [{"id": "table", "mesh": box(x, 0.0, table_height / 2, 0.5, 1.4, table_height)},
            {"id": "box", "mesh": box(x, 0.0, table_height + 0.1, 0.2, 0.2, 0.2)}]


def sphere_depth_in_box(sphere, centre, size):
    """How far a sphere reaches into an axis-aligned box (> 0: it overlaps)."""
    outside = 0.0
    for c, lo, hi in zip(sphere["center"], [centre[i] - size[i] / 2 for i in range(3)],
                         [centre[i] + size[i] / 2 for i in range(3)]):
        d = max(lo - c, 0.0, c - hi)
        outside += d * d
    return sphere["radius"] - outside ** 0.5


SERVER = None


def setUpModule():
    global SERVER
    SERVER = ServerProcess(SERVER_BINARY).start()


def tearDownModule():
    if SERVER is not None:
        SERVER.stop()


class RobotCellsTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.client = CastClient(SERVER.url, timeout=300)
        cls.fitted = {}
        cls.progress = {}
        for cell in CELLS:
            urdf, srdf = cell_files(cell)
            seen = cls.progress.setdefault(cell, [])
            cls.fitted[cell] = cls.client.create_robot(urdf, srdf, robot_id=cell,
                                                       on_progress=seen.append)

    def test_every_cell_is_fitted_within_the_bound(self):
        for cell, robot in self.fitted.items():
            with self.subTest(cell=cell):
                self.assertEqual(robot["state"], "ready", robot.get("error"))
                spheres = robot["fit"]["spheres"]
                self.assertEqual(spheres["total"]["links_outside_bound"], 0)
                self.assertEqual(spheres["total"]["coverage"], 1.0)
                for link, quality in spheres["links"].items():
                    self.assertLessEqual(quality["protrusion_p95_m"], BOUND_P95_M, link)
                    self.assertLessEqual(quality["protrusion_max_m"], BOUND_MAX_M, link)
                self.assertGreater(robot["fit"]["pairs"], 0)
                self.assertEqual(robot["spheres"]["count"], spheres["total"]["count"])
                kinds = set(job["kind"] for job in self.progress[cell])
                self.assertLessEqual(kinds, {"robot"})

    def test_the_srdf_gives_groups_tools_states_and_disabled_pairs(self):
        ur = self.fitted["ur10e_robot"]
        self.assertEqual(ur["dof"], 6)
        self.assertEqual(list(ur["groups"]), ["manipulator"])
        self.assertEqual(ur["warnings"], [])
        panda = self.fitted["panda"]
        self.assertEqual(panda["dof"], 8)  # 7 arm joints and one finger; its twin mimics it
        self.assertIn("panda_arm", panda["groups"])
        self.assertIn("ready", panda["group_states"]["panda_arm"])
        reasons = set(pair[2] for pair in panda["disabled_collisions"])
        self.assertTrue({"Never", "Default"} <= reasons, reasons)
        # The visual meshes left out of the library are warnings naming link and file.
        missing = [w for w in panda["warnings"] if "link0.dae" in w]
        self.assertEqual(len(missing), 1, panda["warnings"])
        self.assertIn("panda_link0", missing[0])

    def test_a_table_top_transit_is_planned_and_certified_for_each_cell(self):
        for cell, (start, goal, x) in CELLS.items():
            with self.subTest(cell=cell):
                table_height = 0.2 if cell == "panda" else 0.4
                objects = table_top(x, table_height)
                # The straight joint motion would pass through the box: midway, a sphere of the
                # arm overlaps it, so the plan has to go around.
                midway = [(a + b) / 2 for a, b in zip(start, goal)]
                spheres = self.client.spheres(cell, midway)
                deepest = max(sphere_depth_in_box(s, [x, 0.0, table_height + 0.1],
                                                  [0.2, 0.2, 0.2]) for s in spheres)
                self.assertGreater(deepest, 0.0, "the straight motion misses the box")
                scene = self.client.create_scene(cell, objects)
                plan = self.client.plan(scene["id"], start, goal)
                self.assertEqual(plan["status"], "succeeded")
                self.assertGreater(plan["certified_configurations"], 0)
                self.assertGreaterEqual(plan["mesh_clearance_m"]["obstacle"], 0.0)
                self.assertGreaterEqual(plan["mesh_clearance_m"]["self"], 0.0)
                points = plan["trajectory"]["data"]["points"]
                for got, want in ((points[0], start), (points[-1], goal)):
                    for a, b in zip(got["joint_values"], want):
                        self.assertAlmostEqual(a, b, places=6)

    def test_a_second_upload_of_the_same_cell_refits_nothing(self):
        urdf, srdf = cell_files("abb_irb4600_40_255")
        # Its meshes are known by their digests: the client sends those instead.
        body = robot_upload(urdf, srdf)
        digests = [mesh_digest(value) for value in body["meshes"].values()]
        self.assertEqual(sorted(self.client.known_meshes(digests)), sorted(digests))
        again = self.client.create_robot(urdf, srdf, robot_id="abb_again")
        self.assertEqual(again["state"], "ready")
        self.assertTrue(again["fit"]["from_cache"])
        self.assertEqual(again["fit"]["spheres"]["total"],
                         self.fitted["abb_irb4600_40_255"]["fit"]["spheres"]["total"])
        self.client.delete_robot("abb_again")
        with self.assertRaises(CastError) as caught:
            self.client.robot("abb_again")
        self.assertEqual(caught.exception.status, 404)

    def test_a_missing_collision_mesh_names_its_link_and_uri(self):
        urdf, srdf = cell_files("ur10e_robot")
        body = robot_upload(urdf, srdf, robot_id="ur_broken")
        uri = "package://ur_description/meshes/ur10e/collision/forearm.stl"
        del body["meshes"][uri]
        with self.assertRaises(CastError) as caught:
            self.client._post("/v1/robots", body)
        e = caught.exception
        self.assertEqual((e.status, e.name, e.path), (400, "INVALID_REQUEST", "/meshes"))
        self.assertIn("forearm_link", e.message)
        self.assertIn(uri, e.message)
        with self.assertRaises(CastError) as unknown:
            self.client.robot("ur_broken")
        self.assertEqual(unknown.exception.status, 404)  # nothing was stored

    def test_a_robot_a_stored_scene_uses_is_not_deleted(self):
        self.client.create_scene("panda", table_top(0.55, 0.2))
        with self.assertRaises(CastError) as caught:
            self.client.delete_robot("panda")
        self.assertEqual(caught.exception.status, 409)
        self.assertIn("scene", caught.exception.message)
        with self.assertRaises(CastError) as builtin:
            self.client.delete_robot("bar_lab")
        self.assertEqual(builtin.exception.status, 409)


if __name__ == "__main__":
    if not SERVER_BINARY:
        print("test_robot_cells: no cast-server binary (give it or set CAST_SERVER)")
        sys.exit(77)
    if not os.path.isdir(LIBRARY):
        print("test_robot_cells: skipped: no robot library at %s (set CAST_ROBOT_LIBRARY)"
              % LIBRARY)
        sys.exit(77)
    unittest.main()

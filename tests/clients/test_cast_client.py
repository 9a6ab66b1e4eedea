#!/usr/bin/env python3
"""Tests of clients/python/cast_client.py (stdlib unittest).

The pure helpers are tested alone; the rest drives the real cast-server binary through the
client: it is started on 127.0.0.1 with an ephemeral port and a temporary data directory, and
stopped at the end.

Usage: test_cast_client.py [CAST_SERVER] [unittest options]
       (or the environment variable CAST_SERVER; without a binary the server tests are skipped)
"""

import io
import json
import math
import os
import shutil
import socket
import sys
import tempfile
import time
import unittest
from unittest import mock

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
EXAMPLE = os.path.join(REPO, "examples", "post_and_lintel")
sys.path.insert(0, os.path.join(REPO, "clients", "python"))
sys.path.insert(0, HERE)

import cast_client  # noqa: E402
from server_process import ServerProcess, server_binary  # noqa: E402
from cast_client import (CastClient, CastConnectionError, CastError, configuration,  # noqa: E402
                         joint_trajectory, measurement_from_rrc, mesh_from_file, parse_sse,
                         rrc_instructions, scene_object, to_data)

SERVER_BINARY = server_binary(__name__ == "__main__")  # before the skip decorators read it
os.environ.pop("CAST_TOKEN", None)  # neither the client nor the servers here read a stray one


def load_example(name):
    with open(os.path.join(EXAMPLE, name)) as f:
        return json.load(f)


PLAN = load_example("plan.json")
START = PLAN["start"]["joint_values"]
GOAL = PLAN["goal"]
OPTIONS = PLAN["options"]
FENCE = load_example(os.path.join("meshes", "fence.json"))
FENCE_FRAME = {"dtype": "compas.geometry/Frame",
               "data": {"point": [6.5, 5.6, 0.0], "xaxis": [1.0, 0.0, 0.0],
                        "yaxis": [0.0, 1.0, 0.0]}}
# Coarse, so that building the field of the small test scene takes little time.
SMALL_FIELD = {"cell_m": 0.05}


def frame_data(point):
    return {"dtype": "compas.geometry/Frame",
            "data": {"point": list(point), "xaxis": [1.0, 0.0, 0.0], "yaxis": [0.0, 1.0, 0.0]}}


def box_data(point, size):
    return {"dtype": "compas.geometry/Box", "data": {"frame": frame_data(point)["data"],
                                                    "xsize": size, "ysize": size, "zsize": size}}


def small_scene_objects():
    """The fence of the example (its COMPAS Mesh envelope), far from the robots' paths."""
    return [{"id": "fence", "mesh": FENCE, "frame": FENCE_FRAME}]


# ----------------------------------------------------------------------------------------------
# Pure helpers


class ToDataTest(unittest.TestCase):

    # COMPAS objects, numpy arrays: tests/clients/test_real_compas.py, with the real packages.

    def test_dicts_lists_and_tuples_are_walked(self):
        value = {"a": [frame_data([0, 0, 1]), (1, 2)], "b": {"c": box_data([0, 0, 0], 0.5)},
                 "d": None, "e": True, "f": "text", 3: 1.5}
        data = to_data(value)
        self.assertEqual(data["a"], [frame_data([0, 0, 1]), [1, 2]])
        self.assertEqual(data["b"]["c"], box_data([0, 0, 0], 0.5))
        self.assertEqual((data["d"], data["e"], data["f"], data["3"]), (None, True, "text", 1.5))

    def test_unsupported_value_raises_type_error(self):
        with self.assertRaises(TypeError) as caught:
            to_data(object())
        self.assertIn("cannot send a object", str(caught.exception))

    def test_configuration_from_values(self):
        self.assertEqual(configuration([1, 2]), {"joint_values": [1.0, 2.0]})
        self.assertEqual(configuration((1, 2), ["a", "b"]),
                         {"joint_values": [1.0, 2.0], "joint_names": ["a", "b"]})
        self.assertEqual(configuration({"joint_values": [1]}), {"joint_values": [1]})

    def test_plan_body_wraps_frames_and_configurations_of_groups(self):
        body = CastClient.plan_body("s_1", START, {
            "robot1": frame_data([3.75, 1.085, 1.095]),
            "robot2": [0.0] * 9,
            "robot3": {"frame": frame_data([0, 0, 0])},
            "robot4": {"dtype": "compas.geometry/Frame", "data": {}}}, revision=2,
            options={"seed": 1}, attached=[{"object": "o", "link": "l",
                                            "frame": frame_data([0, 0, 0])}])
        self.assertEqual(body["scene"], "s_1")
        self.assertEqual(body["revision"], 2)
        self.assertEqual(body["start"], {"joint_values": START})
        self.assertEqual(body["goal"]["robot1"]["frame"]["dtype"], "compas.geometry/Frame")
        self.assertEqual(body["goal"]["robot2"], {"configuration": {"joint_values": [0.0] * 9}})
        self.assertEqual(body["goal"]["robot3"]["frame"]["dtype"], "compas.geometry/Frame")
        self.assertEqual(body["goal"]["robot4"]["frame"]["dtype"], "compas.geometry/Frame")
        self.assertEqual(body["attached"][0]["frame"]["dtype"], "compas.geometry/Frame")
        self.assertNotIn("async", body)

    def test_plan_body_full_configuration_goal_and_inline_scene(self):
        body = CastClient.plan_body({"robot": "bar_lab", "objects": {"box": box_data([0, 0, 0], 1)}},
                                    START, START)
        self.assertEqual(body["goal"], {"joint_values": START})
        self.assertEqual(body["scene"]["objects"][0]["id"], "box")
        self.assertEqual(body["scene"]["objects"][0]["mesh"]["dtype"], "compas.geometry/Box")


class SceneObjectTest(unittest.TestCase):

    def setUp(self):
        self.tmp = tempfile.mkdtemp()

    def tearDown(self):
        shutil.rmtree(self.tmp)

    def test_objects_as_dicts_tuples_or_a_mapping(self):
        box = box_data([0, 0, 0], 1)
        from_dicts = cast_client._scene_objects([{"id": "a", "mesh": box,
                                                  "frame": frame_data([1, 0, 0])}])
        from_tuples = cast_client._scene_objects([("a", box, frame_data([1, 0, 0]))])
        self.assertEqual(from_dicts, from_tuples)
        self.assertEqual(from_dicts[0]["frame"]["data"]["point"], [1, 0, 0])
        from_mapping = cast_client._scene_objects({"a": box, "b": box})
        self.assertEqual([o["id"] for o in from_mapping], ["a", "b"])
        single = cast_client._scene_objects({"id": "c", "mesh": box})
        self.assertEqual([o["id"] for o in single], ["c"])
        with self.assertRaises(TypeError):
            cast_client._scene_objects([42])

    def test_a_mesh_path_is_read_as_a_file(self):
        path = os.path.join(self.tmp, "part.obj")
        with open(path, "wb") as f:
            f.write(b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 3\n")
        obj = scene_object("part", path)
        self.assertEqual(obj["mesh"]["format"], "obj")
        self.assertEqual(obj["mesh"]["data_base64"], "diAwIDAgMAp2IDEgMCAwCnYgMCAxIDAKZiAxIDIgMwo=")
        self.assertNotIn("frame", obj)


class MeshFromFileTest(unittest.TestCase):

    def setUp(self):
        self.tmp = tempfile.mkdtemp()

    def tearDown(self):
        shutil.rmtree(self.tmp)

    def test_every_format_round_trips_base64(self):
        import base64
        payload = bytes(range(256)) * 3
        for ext in ("stl", "obj", "ply", "gltf", "glb", "dae"):
            path = os.path.join(self.tmp, "mesh." + ext.upper())
            with open(path, "wb") as f:
                f.write(payload)
            mesh = mesh_from_file(path)
            self.assertEqual(mesh["format"], ext)
            self.assertEqual(base64.b64decode(mesh["data_base64"]), payload)

    def test_format_override_and_real_stl(self):
        stl = os.path.join(REPO, "meshes", "post_and_lintel", "column_left.stl")
        self.assertEqual(mesh_from_file(stl)["format"], "stl")
        path = os.path.join(self.tmp, "mesh.bin")
        with open(path, "wb") as f:
            f.write(b"x")
        self.assertEqual(mesh_from_file(path, format="STL")["format"], "stl")

    def test_unknown_format_is_refused(self):
        path = os.path.join(self.tmp, "mesh.3ds")
        with open(path, "wb") as f:
            f.write(b"x")
        with self.assertRaises(ValueError) as caught:
            mesh_from_file(path)
        self.assertIn("stl, obj, ply, gltf, glb", str(caught.exception))
        with self.assertRaises(OSError):
            mesh_from_file(os.path.join(self.tmp, "missing.stl"))


class ParseSseTest(unittest.TestCase):

    def test_events_from_a_byte_stream(self):
        stream = io.BytesIO(
            b"event: progress\n"
            b"data: {\"state\": \"running\", \"progress\": {\"fraction\": 0.5}}\n"
            b"\n"
            b": a comment\n"
            b"id: 7\n"
            b"retry: 100\n"
            b"event: done\r\n"
            b"data: {\"state\": \"succeeded\"}\r\n"
            b"\r\n")
        self.assertEqual(list(parse_sse(stream)), [
            ("progress", {"state": "running", "progress": {"fraction": 0.5}}),
            ("done", {"state": "succeeded"})])

    def test_default_event_multiline_and_text_data(self):
        stream = io.BytesIO(b"data: first\ndata: second\n\n\n\nevent: x\ndata:{\"a\":1}\n")
        self.assertEqual(list(parse_sse(stream)),
                         [("message", "first\nsecond"), ("x", {"a": 1})])

    def test_an_event_without_data_is_not_dispatched(self):
        self.assertEqual(list(parse_sse(["event: progress\n", "\n"])), [])


class CastErrorTest(unittest.TestCase):

    def test_from_error_body(self):
        body = {"error": {"code": -100, "name": "INVALID_REQUEST", "message": "expected 18",
                          "source": "request", "path": "/start/joint_values"}}
        e = CastError.from_response(400, json.dumps(body).encode(), {}, "POST", "http://x/v1")
        self.assertEqual((e.status, e.code, e.name, e.path, e.source, e.message),
                         (400, -100, "INVALID_REQUEST", "/start/joint_values", "request",
                          "expected 18"))
        self.assertIsNone(e.plan_id)
        self.assertIsNone(e.retry_after)
        self.assertEqual(str(e), "400 INVALID_REQUEST (-100) at /start/joint_values: "
                                 "expected 18 [POST http://x/v1]")

    def test_failed_plan_keeps_its_id(self):
        body = {"id": "p_1", "status": "failed",
                "error": {"code": -31, "name": "NO_IK_SOLUTION", "message": "m"}}
        e = CastError.from_response(422, json.dumps(body).encode())
        self.assertEqual((e.status, e.name, e.plan_id), (422, "NO_IK_SOLUTION", "p_1"))
        self.assertEqual(e.body["status"], "failed")

    def test_retry_after_and_a_body_that_is_no_json(self):
        e = CastError.from_response(429, b"busy", {"Retry-After": "3"})
        self.assertEqual((e.status, e.name, e.message, e.retry_after), (429, None, "busy", 3.0))
        self.assertEqual(CastError.from_response(502, b"").message, "HTTP 502")

    def test_connection_error_is_a_cast_error(self):
        e = CastConnectionError("cannot reach", "GET", "http://x")
        self.assertIsInstance(e, CastError)
        self.assertEqual((e.status, e.name), (None, "CONNECTION_ERROR"))


class ClientSetupTest(unittest.TestCase):

    def test_base_url_forms(self):
        self.assertEqual(CastClient().base_url, "http://127.0.0.1:8080")
        self.assertEqual(CastClient("http://h:1/").base_url, "http://h:1")
        self.assertEqual(CastClient("http://h:1/v1/").base_url, "http://h:1")
        self.assertEqual(CastClient("h:1").base_url, "http://h:1")

    def test_token_from_argument_or_environment(self):
        with mock.patch.dict(os.environ, {"CAST_TOKEN": "from-env"}):
            self.assertEqual(CastClient().token, "from-env")
            self.assertEqual(CastClient(token="given").token, "given")
        with mock.patch.dict(os.environ, {}, clear=True):
            self.assertIsNone(CastClient().token)

    def test_unknown_trajectory_format_is_refused_before_sending(self):
        with self.assertRaises(ValueError):
            CastClient("http://127.0.0.1:1").trajectory("p_1", format="yaml")

    def test_connection_refused_is_wrapped(self):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            port = s.getsockname()[1]
        client = CastClient("http://127.0.0.1:%d" % port, timeout=5)
        with self.assertRaises(CastConnectionError) as caught:
            client.health()
        self.assertIsNone(caught.exception.status)
        self.assertIn("cannot reach cast-server at http://127.0.0.1:%d" % port,
                      str(caught.exception))


def trajectory_body(n=3, dof=2):
    points = [{"joint_values": [0.1 * i] * dof, "joint_types": [0] * dof,
               "joint_names": ["a", "b"][:dof], "velocities": [0.0] * dof,
               "accelerations": [0.0] * dof, "effort": [],
               "time_from_start": {"secs": i, "nsecs": 0}} for i in range(n)]
    return {"dtype": "compas_fab.robots/JointTrajectory",
            "data": {"points": points, "joint_names": ["a", "b"][:dof],
                     "start_configuration": {"joint_values": [0.0] * dof,
                                             "joint_types": [0] * dof,
                                             "joint_names": ["a", "b"][:dof]},
                     "fraction": 1.0, "planning_time": 0.5, "attributes": {}}}


RRC = {"robots": {
    "robot1": {"namespace": "rob1", "instructions": [
        {"instruction": "MoveToJoints", "joints": [0, 1, 2, 3, 4, 5], "ext_axes": [4000, 2000, 1000],
         "speed": 250.0, "zone": "Z5"},
        {"instruction": "MoveToJoints", "joints": [1, 1, 2, 3, 4, 5], "ext_axes": [4000, 2000, 1000],
         "speed": 100.0, "zone": "FINE"}]},
    "robot2": {"namespace": "rob2", "instructions": []}}, "sync": []}


class MeasurementFromRrcTest(unittest.TestCase):

    NAMES = ["bridge1_joint_EA_X", "robot1_joint_EA_Y", "robot1_joint_EA_Z"] + [
        "robot1_joint_%d" % k for k in range(1, 7)]

    def test_degrees_and_millimetres_become_radians_and_metres_in_group_order(self):
        m = measurement_from_rrc(1.5, [90, 0, -45, 0, 30, 180], [4000, 250.5, -1200],
                                 self.NAMES, sigma=0.001)
        self.assertEqual(m["t"], 1.5)
        self.assertEqual(m["sigma"], 0.001)
        expected = [4.0, 0.2505, -1.2, math.pi / 2, 0.0, -math.pi / 4, 0.0, math.pi / 6, math.pi]
        for a, b in zip(m["joint_values"], expected):
            self.assertAlmostEqual(a, b, places=12)
        shuffled = measurement_from_rrc(0.0, range(1, 7), [1, 2, 3], list(reversed(self.NAMES)))
        self.assertAlmostEqual(shuffled["joint_values"][0], math.radians(6), places=12)
        self.assertAlmostEqual(shuffled["joint_values"][-1], 0.001, places=12)

    def test_unknown_joints_and_missing_axes_are_refused(self):
        with self.assertRaises(ValueError):
            measurement_from_rrc(0.0, [0] * 6, [0, 0, 0], ["robot1_gripper"])
        with self.assertRaises(ValueError):
            measurement_from_rrc(0.0, [0] * 6, [0], self.NAMES)


class CompasHelpersTest(unittest.TestCase):

    def test_joint_trajectory_without_compas_fab_is_the_data_dict(self):
        body = trajectory_body()
        with mock.patch.dict(sys.modules, {"compas_fab": None, "compas_fab.robots": None}):
            self.assertIs(joint_trajectory(body), body["data"])
            self.assertIs(joint_trajectory({"id": "p_1", "trajectory": body}), body["data"])
            self.assertIs(joint_trajectory(body["data"]), body["data"])
            compas1 = {"dtype": body["dtype"], "value": body["data"]}
            self.assertIs(joint_trajectory(compas1), body["data"])
        with self.assertRaises(ValueError):
            joint_trajectory({"nothing": 1})

    def test_rrc_instructions_without_compas_rrc_are_dicts(self):
        with mock.patch.dict(sys.modules, {"compas_rrc": None}):
            instructions = rrc_instructions(RRC)
        self.assertEqual(instructions, RRC["robots"]["robot1"]["instructions"])
        self.assertIsNot(instructions[0], RRC["robots"]["robot1"]["instructions"][0])

    def test_rrc_unknown_robot(self):
        with self.assertRaises(KeyError):
            rrc_instructions(RRC, robot="robot3")


# ----------------------------------------------------------------------------------------------
# The real server


SERVER = None


def setUpModule():
    global SERVER
    if SERVER_BINARY:
        SERVER = ServerProcess(SERVER_BINARY).start()


def tearDownModule():
    if SERVER is not None:
        SERVER.stop()


def needs_server(cls):
    return unittest.skipUnless(SERVER_BINARY, "no cast-server binary (CAST_SERVER)")(cls)


class ServerTestCase(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.client = CastClient(SERVER.url, timeout=300)

    def assertCastError(self, call, status, name=None, path=None):
        """Runs call, which must raise CastError with this status (and name and path)."""
        with self.assertRaises(CastError) as caught:
            call()
        e = caught.exception
        self.assertEqual(e.status, status, str(e))
        self.assertIsInstance(e.message, str)
        if name is not None:
            self.assertEqual(e.name, name, str(e))
            self.assertEqual(e.code, {"NOT_FOUND": -104, "INVALID_REQUEST": -100,
                                      "UNAUTHORIZED": -105}.get(name, e.code))
        if path is not None:
            self.assertEqual(e.path, path, str(e))
        return e


def small_scene(client):
    return client.create_scene("bar_lab", small_scene_objects(), field=SMALL_FIELD)


@needs_server
class ServiceAndRobotTest(ServerTestCase):

    def test_health_and_version(self):
        health = self.client.health()
        self.assertEqual(health["status"], "ok")
        self.assertGreaterEqual(health["uptime_s"], 0.0)
        self.assertEqual(self.client.version()["version"], health["version"])

    def test_robots(self):
        robots = self.client.robots()
        self.assertEqual([r["id"] for r in robots], ["bar_lab"])
        self.assertEqual(robots[0]["dof"], 18)
        self.assertEqual(sorted(robots[0]["groups"]), ["robot1", "robot2"])
        self.assertEqual([len(g) for g in robots[0]["groups"].values()], [9, 9])

    def test_robot_and_spheres(self):
        robot = self.client.robot("bar_lab")
        self.assertEqual(len(robot["joints"]), 18)
        spheres = self.client.spheres("bar_lab", START)
        self.assertEqual(len(spheres), robot["spheres"]["count"])
        for sphere in spheres[:5]:
            self.assertEqual(len(sphere["center"]), 3)
            self.assertGreater(sphere["radius"], 0.0)
            self.assertIsInstance(sphere["link"], str)
        as_config = self.client.spheres("bar_lab", {"joint_values": START})
        self.assertEqual(as_config, spheres)

    def test_cable_preview(self):
        cables = self.client.cable("bar_lab", START)
        self.assertEqual([c["name"] for c in cables],
                         ["robot1_cable", "robot1_tool_loop", "robot2_cable", "robot2_tool_loop"])
        for cable in cables:
            if cable["model"] == "envelope":
                self.assertGreater(len(cable["spheres"]), 0)
                self.assertTrue(all(s["radius"] > 0.0 for s in cable["spheres"]))
            else:
                self.assertTrue(cable["learned"])
                for branch in cable["branches"]:
                    self.assertGreater(len(branch["points"]), 2)
                    self.assertTrue(all(len(p) == 3 for p in branch["points"]))
        # Both arms move their own cables only: robot2's joint 1 turns robot2's.
        moved = list(START)
        moved[12] += 0.4
        after = self.client.cable("bar_lab", moved)
        self.assertEqual(after[0], cables[0])
        self.assertNotEqual(after[2], cables[2])
        e = self.assertCastError(lambda: self.client.cable("bar_lab", START[:17]), 400,
                                 "INVALID_REQUEST", "/query/joint_values")
        self.assertEqual(e.message, "expected 18 joint values, got 17")

    def test_robot_meshes_without_compas(self):
        meshes = self.client.robot_meshes("bar_lab", links=["robot2_link_4"])
        self.assertEqual(list(meshes), ["robot2_link_4"])
        mesh = meshes["robot2_link_4"]
        self.assertTrue(all(len(f) == 3 and max(f) < len(mesh["vertices"]) for f in mesh["faces"]))
        self.assertCastError(lambda: self.client.robot_meshes("bar_lab", links=["nope"]), 400,
                             "INVALID_REQUEST", "/query/links")

    def test_spheres_bad_joint_count(self):
        e = self.assertCastError(lambda: self.client.spheres("bar_lab", START[:17]), 400,
                                 "INVALID_REQUEST", "/query/joint_values")
        self.assertEqual(e.message, "expected 18 joint values, got 17")

    def test_unknown_robot(self):
        self.assertCastError(lambda: self.client.robot("no_such_robot"), 404, "NOT_FOUND")

    def test_metrics(self):
        self.client.health()
        self.assertIn("cast_http_requests_total", self.client.metrics())


@needs_server
class SceneTest(ServerTestCase):

    def test_scene_lifecycle(self):
        created = small_scene(self.client)
        scene_id = created["id"]
        self.assertTrue(scene_id.startswith("s_"), scene_id)
        self.assertEqual(created["revision"], 1)
        self.assertEqual([o["id"] for o in created["objects"]], ["fence"])
        self.assertEqual(created["objects"][0]["triangles"], 12)
        self.assertEqual(len(created["field"]["dims"]), 3)
        self.assertAlmostEqual(created["field"]["cell_m"], 0.05)

        got = self.client.scene(scene_id)
        self.assertEqual((got["id"], got["robot"], got["revision"]), (scene_id, "bar_lab", 1))
        self.assertIn(scene_id, [s["id"] for s in self.client.scenes()])

        added = self.client.add_objects(scene_id, [("crate", box_data([5.0, 0.8, 0.15], 0.3))])
        self.assertEqual(added["revision"], 2)
        self.assertEqual(sorted(o["id"] for o in added["objects"]), ["crate", "fence"])
        self.assertIn("update_ms", added["field"])

        self.assertCastError(lambda: self.client.add_objects(
            scene_id, [("crate", box_data([5.0, 0.8, 0.15], 0.3))]), 409, "INVALID_OBJECT_NAME")

        stl = os.path.join(REPO, "meshes", "post_and_lintel", "column_left.stl")
        from_file = self.client.add_objects(scene_id, [{"id": "column", "mesh": stl,
                                                        "frame": frame_data([4.5, 0.8, 0.3])}])
        self.assertEqual(from_file["revision"], 3)

        removed = self.client.remove_object(scene_id, "crate")
        self.assertEqual(removed["revision"], 4)
        self.assertEqual(sorted(o["id"] for o in removed["objects"]), ["column", "fence"])

        latest = self.client.scene(scene_id)
        self.assertEqual((latest["revision"], latest["latest_revision"]), (4, 4))
        first = self.client.scene(scene_id, revision=1)
        self.assertEqual((first["revision"], first["latest_revision"]), (1, 4))
        self.assertEqual([o["id"] for o in first["objects"]], ["fence"])

    def test_unknown_scene_and_object(self):
        self.assertCastError(lambda: self.client.scene("s_does_not_exist"), 404, "NOT_FOUND")
        scene_id = small_scene(self.client)["id"]
        self.assertCastError(lambda: self.client.remove_object(scene_id, "nothing"), 404,
                             "NOT_FOUND")

    def test_bad_mesh_is_refused_with_its_path(self):
        bad = {"id": "bad", "mesh": {"format": "stl", "data_base64": "AAAA"}}
        with self.assertRaises(CastError) as caught:
            self.client.create_scene("bar_lab", [bad])
        self.assertEqual(caught.exception.status, 400)
        self.assertIn(caught.exception.name, ("INVALID_MESH", "INVALID_REQUEST"))
        self.assertTrue((caught.exception.path or "").startswith("/objects/0/mesh"),
                        str(caught.exception))


@needs_server
class ExecutionTest(ServerTestCase):

    @classmethod
    def setUpClass(cls):
        super(ExecutionTest, cls).setUpClass()
        cls.plan = cls.client.plan(small_scene(cls.client)["id"], START, GOAL, options=OPTIONS)

    @staticmethod
    def point_at(remainder, t):
        """The remainder's configuration at execution time t (its last point at or before)."""
        q = None
        for p in remainder["trajectory"]["data"]["points"]:
            at = remainder["start_s"] + p["time_from_start"]["secs"] + \
                1e-9 * p["time_from_start"]["nsecs"]
            if at > t + 1e-9 and q is not None:
                break
            q = (at, list(p["joint_values"]))
        return q

    def test_execute_with_a_callback_replans_and_ends(self):
        self.assertEqual(self.plan["status"], "succeeded", self.plan.get("error"))
        duration = self.plan["duration_s"]
        sent = []

        def next_measurement(remainder):
            if len(sent) == 2:
                return None
            t, q = self.point_at(remainder, (len(sent) + 1) * duration / 3.0)
            q[3] -= 0.005  # robot1's first axis lags a little
            sent.append(t)
            return {"t": t, "joint_values": q}

        seen = []
        result = self.client.execute(self.plan, next_measurement, on_update=seen.append)
        self.assertEqual(len(result["updates"]), 2)
        self.assertEqual(seen, result["updates"])
        self.assertEqual([u["batch"] for u in result["updates"]], [1, 2])
        for update in result["updates"]:
            self.assertIn("replanned", update)
            self.assertGreater(update["update_ms"], 0.0)
            self.assertAlmostEqual(update["deviation"]["max"], 0.005, places=6)
        self.assertEqual(self.client.execution(result["execution"])["state"], "ended")

    def test_execute_an_iterator_and_refusals(self):
        started = self.client.start_execution(self.plan)
        execution = started["execution"]
        t, q = self.point_at(started["remainder"], 0.5 * self.plan["duration_s"])
        update = self.client.measure(execution, {"t": t, "joint_values": q})
        self.assertEqual(update["batch"], 1)
        self.assertCastError(lambda: self.client.measure(execution, {"t": t, "joint_values": q}),
                             409, "MEASUREMENT_OUT_OF_ORDER", "/measurements/0/t")
        far = list(q)
        far[0] += 1.0
        self.assertCastError(
            lambda: self.client.measure(execution, {"t": t + 0.1, "joint_values": far}), 422,
            "MEASUREMENT_FAR_FROM_PLAN", "/measurements/0/joint_values")
        self.assertEqual(self.client.execution(execution)["batches"], 1)
        self.client.end_execution(execution)
        self.assertCastError(lambda: self.client.end_execution(execution), 409)
        events = list(self.client.execution_events(execution))
        self.assertEqual([name for name, _ in events], ["ended"])


class PlanTest(ServerTestCase):

    @classmethod
    def setUpClass(cls):
        super(PlanTest, cls).setUpClass()
        cls.scene_id = small_scene(cls.client)["id"]
        cls.result = cls.client.plan(cls.scene_id, START, GOAL, options=OPTIONS)

    def test_sync_plan(self):
        result = self.result
        self.assertEqual(result["status"], "succeeded", result.get("error"))
        self.assertTrue(result["id"].startswith("p_"), result["id"])
        self.assertEqual(result["scene"]["id"], self.scene_id)
        self.assertGreater(result["duration_s"], 0.0)
        for key in ("timing_ms", "clearance_m", "mesh_clearance_m", "iterations", "warnings"):
            self.assertIn(key, result)
        points = result["trajectory"]["data"]["points"]
        self.assertEqual(result["trajectory"]["dtype"], "compas_fab.robots/JointTrajectory")
        for a, b in zip(points[0]["joint_values"], START):
            self.assertAlmostEqual(a, b, places=9)
        stored = self.client.get_plan(result["id"])
        self.assertEqual((stored["id"], stored["status"]), (result["id"], "succeeded"))
        self.assertEqual(len(stored["trajectory"]["data"]["points"]), len(points))

    def test_joint_trajectory_of_the_plan_without_compas_fab(self):
        with mock.patch.dict(sys.modules, {"compas_fab": None, "compas_fab.robots": None}):
            data = joint_trajectory(self.result)
        self.assertEqual(len(data["joint_names"]), 18)

    def test_trajectory_compas_fab(self):
        body = self.client.trajectory(self.result["id"])
        self.assertEqual(body["dtype"], "compas_fab.robots/JointTrajectory")
        data = body["data"]
        self.assertEqual(len(data["joint_names"]), 18)
        self.assertEqual(data["fraction"], 1.0)
        times = [p["time_from_start"]["secs"] + 1e-9 * p["time_from_start"]["nsecs"]
                 for p in data["points"]]
        self.assertEqual(times[0], 0.0)
        self.assertAlmostEqual(times[-1], self.result["duration_s"], places=6)
        self.assertAlmostEqual(times[1], 1.0 / 50, places=6)  # the default rate_hz 50
        slow = self.client.trajectory(self.result["id"], rate_hz=10)["data"]["points"]
        self.assertLess(len(slow), len(data["points"]))
        # A page: from 0.2 s to 0.5 s at 10 Hz is 4 points.
        page = self.client.trajectory(self.result["id"], rate_hz=10, from_s=0.2,
                                      to_s=0.5)["data"]["points"]
        self.assertEqual([p["time_from_start"]["nsecs"] for p in page],
                         [200000000, 300000000, 400000000, 500000000])

    def test_poses_at_times(self):
        points = self.result["trajectory"]["data"]["points"]
        poses = self.client.poses(self.result["id"], [0.0, 0.5], links=["robot1_tool0"])
        self.assertEqual([p["t"] for p in poses], [0.0, 0.5])
        self.assertEqual(poses[0]["joint_values"], points[0]["joint_values"])
        self.assertEqual(list(poses[0]["links"]), ["robot1_tool0"])
        self.assertEqual(sorted(poses[1]["tools"]), ["nail_gun", "timber_gripper"])
        self.assertEqual(len(self.client.poses(self.result["id"], 0.25)[0]["links"]),
                         len(self.client.robot("bar_lab")["links"]))
        with self.assertRaises(cast_client.CastError) as caught:
            self.client.poses(self.result["id"], [1e6])
        self.assertEqual(caught.exception.path, "/query/t")

    def test_trajectory_compas_fab_0_28(self):
        body = self.client.trajectory(self.result["id"], format="compas_fab_0.28")
        self.assertEqual(body["dtype"], "compas_fab.robots/JointTrajectory")
        self.assertIn("value", body)
        self.assertEqual(body["value"]["attached_collision_meshes"], [])
        self.assertEqual(len(body["value"]["points"]),
                         len(self.result["trajectory"]["data"]["points"]))
        # The old name is an alias of the same encoding.
        self.assertEqual(self.client.trajectory(self.result["id"], format="compas_fab1"), body)

    def test_trajectory_rrc(self):
        body = self.client.trajectory(self.result["id"], format="rrc")
        self.assertEqual(sorted(body["robots"]), ["robot1", "robot2"])
        robot1 = body["robots"]["robot1"]
        self.assertEqual(robot1["namespace"], "rob1")
        self.assertTrue(robot1["instructions"])
        for instruction in robot1["instructions"]:
            self.assertEqual(instruction["instruction"], "MoveToJoints")
            self.assertEqual(len(instruction["joints"]), 6)
            self.assertEqual(len(instruction["ext_axes"]), 3)
            self.assertGreater(instruction["speed"], 0.0)
        self.assertEqual(robot1["instructions"][-1]["zone"], "FINE")

    def test_trajectory_csv(self):
        text = self.client.trajectory(self.result["id"], format="csv")
        lines = text.strip().splitlines()
        header = [h.strip() for h in lines[0].split(",")]
        self.assertEqual(header[0], "t")
        self.assertEqual(header[1:], self.result["trajectory"]["data"]["joint_names"])
        self.assertEqual(len(lines) - 1, len(self.result["trajectory"]["data"]["points"]))
        first = [float(v) for v in lines[1].split(",")]
        self.assertEqual(first[0], 0.0)
        for a, b in zip(first[1:], START):
            self.assertAlmostEqual(a, b, places=6)

    def test_inline_scene_plan(self):
        scene = {"robot": "bar_lab", "objects": small_scene_objects(), "field": SMALL_FIELD}
        result = self.client.plan(scene, START, GOAL, options=OPTIONS)
        self.assertEqual(result["status"], "succeeded")

    def test_start_with_joint_names_in_any_order(self):
        names = self.result["trajectory"]["data"]["joint_names"]
        start = configuration(list(reversed(START)), list(reversed(names)))
        result = self.client.plan(self.scene_id, start, GOAL, options=OPTIONS)
        self.assertEqual(result["status"], "succeeded")
        first = result["trajectory"]["data"]["points"][0]["joint_values"]
        for a, b in zip(first, START):
            self.assertAlmostEqual(a, b, places=9)

    def test_bad_joint_count(self):
        e = self.assertCastError(
            lambda: self.client.plan(self.scene_id, START[:17], GOAL, options=OPTIONS), 400,
            "INVALID_REQUEST")
        self.assertTrue((e.path or "").startswith("/start"), str(e))
        self.assertIn("expected 18 joint values, got 17", e.message)

    def test_unknown_scene(self):
        self.assertCastError(lambda: self.client.plan("s_does_not_exist", START, GOAL), 404,
                             "NOT_FOUND")

    def test_unknown_plan(self):
        self.assertCastError(lambda: self.client.get_plan("p_does_not_exist"), 404, "NOT_FOUND")
        self.assertCastError(lambda: self.client.trajectory("p_does_not_exist"), 404,
                             "NOT_FOUND")

    def test_planning_failure_keeps_the_plan_id(self):
        unreachable = {"robot1": {"frame": {"dtype": "compas.geometry/Frame", "data": {
            "point": [50.0, 50.0, 50.0], "xaxis": [1, 0, 0], "yaxis": [0, 1, 0]}}}}
        with self.assertRaises(CastError) as caught:
            self.client.plan(self.scene_id, START, unreachable, options=OPTIONS)
        e = caught.exception
        self.assertEqual((e.status, e.name, e.code), (422, "NO_IK_SOLUTION", -31), str(e))
        self.assertEqual(e.source, "planner")
        self.assertTrue((e.plan_id or "").startswith("p_"), str(e))
        stored = self.client.get_plan(e.plan_id)
        self.assertEqual(stored["status"], "failed")
        self.assertEqual(stored["error"]["name"], "NO_IK_SOLUTION")
        self.assertCastError(lambda: self.client.trajectory(e.plan_id), 409)


@needs_server
class JobTest(ServerTestCase):

    @classmethod
    def setUpClass(cls):
        super(JobTest, cls).setUpClass()
        cls.scene_id = small_scene(cls.client)["id"]

    def submit(self, seed=1):
        options = dict(OPTIONS, seed=seed)
        return self.client.plan_async(self.scene_id, START, GOAL, options=options)

    def test_async_plan_with_events(self):
        submitted = self.submit()
        self.assertTrue(submitted["job"].startswith("j_"), submitted)
        self.assertTrue(submitted["plan"].startswith("p_"), submitted)
        events = list(self.client.events(submitted["job"]))
        self.assertTrue(events, "no events")
        names = [name for name, _ in events]
        self.assertEqual(names[-1], "done", names)
        self.assertEqual(set(names[:-1]) - {"progress"}, set(), names)
        done = events[-1][1]
        self.assertEqual((done["id"], done["kind"], done["state"], done["plan"]),
                         (submitted["job"], "plan", "succeeded", submitted["plan"]))
        job = self.client.job(submitted["job"])
        self.assertEqual(job["state"], "succeeded")
        self.assertEqual(self.client.get_plan(submitted["plan"])["status"], "succeeded")
        self.assertEqual(self.client.trajectory(submitted["plan"])["dtype"],
                         "compas_fab.robots/JointTrajectory")

    def test_wait_reports_progress(self):
        submitted = self.submit(seed=2)
        seen = []
        job = self.client.wait(submitted["job"], on_progress=seen.append, timeout=300)
        self.assertEqual(job["state"], "succeeded", job)
        self.assertEqual(job["plan"], submitted["plan"])
        for update in seen:
            self.assertIn(update["state"], ("queued", "running", "succeeded"))
            self.assertIn("progress", update)

    def test_wait_falls_back_to_polling(self):
        submitted = self.submit(seed=3)

        def no_stream(job_id, timeout=None):
            raise CastError("no events here", status=501, name="NOT_IMPLEMENTED")
            yield  # a generator, like events()

        with mock.patch.object(self.client, "events", no_stream):
            job = self.client.wait(submitted["job"], timeout=300, poll_interval=0.1)
        self.assertEqual(job["state"], "succeeded", job)

    def test_cancel(self):
        # More jobs than workers: the last one is still queued when it is cancelled.
        submitted = [self.submit(seed=10 + i) for i in range(4)]
        last = submitted[-1]
        cancelled = self.client.cancel(last["job"])
        self.assertEqual(cancelled["id"], last["job"])
        self.assertIn(cancelled["state"], ("cancelled", "running"), cancelled)
        final = self.client.wait(last["job"], timeout=300)
        self.assertEqual(final["state"], "cancelled", final)
        self.assertEqual(self.client.get_plan(last["plan"])["status"], "cancelled")
        self.assertCastError(lambda: self.client.trajectory(last["plan"]), 409)
        for other in submitted[:-1]:
            self.assertIn(self.client.wait(other["job"], timeout=300)["state"],
                          ("succeeded", "cancelled"))
        # A finished job cannot be cancelled.
        self.assertCastError(lambda: self.client.cancel(last["job"]), 409)

    def test_unknown_job(self):
        self.assertCastError(lambda: self.client.job("j_does_not_exist"), 404, "NOT_FOUND")
        self.assertCastError(lambda: self.client.cancel("j_does_not_exist"), 404, "NOT_FOUND")
        self.assertCastError(lambda: list(self.client.events("j_does_not_exist")), 404,
                             "NOT_FOUND")
        self.assertCastError(lambda: self.client.wait("j_does_not_exist"), 404, "NOT_FOUND")


@needs_server
class AssemblyTest(ServerTestCase):

    def test_small_assembly(self):
        assembly = load_example("assembly.json")
        first = assembly["steps"][0]["maneuvers"]
        small = {"robot": "bar_lab", "objects": small_scene_objects(), "field": SMALL_FIELD,
                 "start": assembly["start"], "options": assembly["options"],
                 "steps": [{"name": "reach and descend", "maneuvers": first[:2]}]}
        self.assertEqual(first[1]["scripted"]["joint"], "robot1_joint_EA_Z")
        seen = []
        body = self.client.assemble(small, on_progress=seen.append, timeout=300)
        self.assertEqual(body["state"], "succeeded", body)
        result = body["result"]
        self.assertEqual(result["status"], "succeeded")
        maneuvers = result["maneuvers"]
        self.assertEqual([m["name"] for m in maneuvers], [first[0]["name"], first[1]["name"]])
        self.assertEqual([m["kind"] for m in maneuvers], ["planned", "scripted"])
        self.assertEqual(len(result["steps"]), 1)
        for maneuver in maneuvers:
            rrc = self.client.trajectory(maneuver["plan"], format="rrc")
            self.assertTrue(rrc["robots"]["robot1"]["instructions"])


@needs_server
class OverloadTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.server = ServerProcess(SERVER_BINARY, extra=["--workers", "1", "--max-queue", "1"])
        cls.server.start()
        cls.client = CastClient(cls.server.url, timeout=300)

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def test_a_full_queue_answers_429_with_retry_after(self):
        scene_id = small_scene(self.client)["id"]
        accepted, refused = [], None
        for seed in range(6):  # one running and one queued fill it; plans take far longer
            try:
                accepted.append(self.client.plan_async(scene_id, START, GOAL,
                                                       options=dict(OPTIONS, seed=seed)))
            except CastError as e:
                refused = e
                break
        self.assertIsNotNone(refused, "the queue never filled")
        self.assertEqual((refused.status, refused.name, refused.code), (429, "OVERLOADED", -106))
        self.assertIsNotNone(refused.retry_after)
        self.assertGreaterEqual(refused.retry_after, 0.0)
        self.assertEqual(len(accepted), 2)
        for job in accepted:
            try:
                self.client.cancel(job["job"])
            except CastError as e:  # it may have finished meanwhile
                self.assertEqual(e.status, 409)
        for job in accepted:
            self.assertIn(self.client.wait(job["job"], timeout=300)["state"],
                          ("cancelled", "succeeded"))


@needs_server
class TokenTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.server = ServerProcess(SERVER_BINARY, token="s3cret").start()

    @classmethod
    def tearDownClass(cls):
        cls.server.stop()

    def test_health_is_open(self):
        self.assertEqual(CastClient(self.server.url).health()["status"], "ok")

    def test_missing_and_wrong_token(self):
        for token in (None, "wrong"):
            with self.assertRaises(CastError) as caught:
                CastClient(self.server.url, token=token).robots()
            e = caught.exception
            self.assertEqual((e.status, e.name, e.code), (401, "UNAUTHORIZED", -105), str(e))

    def test_right_token_from_argument_or_environment(self):
        self.assertEqual(CastClient(self.server.url, token="s3cret").robots()[0]["id"], "bar_lab")
        with mock.patch.dict(os.environ, {"CAST_TOKEN": "s3cret"}):
            self.assertIn("cast_http_requests_total", CastClient(self.server.url).metrics())


if __name__ == "__main__":
    unittest.main(verbosity=2)

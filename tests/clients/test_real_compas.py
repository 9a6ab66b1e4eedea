#!/usr/bin/env python3
"""Tests of clients/python/cast_client.py with the real COMPAS packages.

Every client path that reads or writes a COMPAS type is run here with an unmodified upstream
tree: `compas2` (compas 2.0.4, compas_robots, compas_fab 1.1.4, compas_rrc 2.0.0) or `compas1`
(compas 1.17.5, compas_fab 0.28). The trees live beside the project, not in it: they are found
under the directory CAST_COMPAS_ROOT names (.ci/run sets it to ../shared/compas), and need
Debian's python3-numpy, -scipy, -networkx, -jsonschema, -matplotlib (scripts/setup installs them
for /usr/bin/python3). The server tests drive the real cast-server (CAST_SERVER).

Usage: test_real_compas.py compas2|compas1 [unittest options]

Without the tree or its packages the script says why and exits with 77, which ctest reports as
skipped.
"""

import json
import math
import os
import sys
import types
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
EXAMPLE = os.path.join(REPO, "examples", "post_and_lintel")
SKIP = 77


def skip(reason):
    print("test_real_compas: SKIPPED: %s" % reason)
    sys.exit(SKIP)


TREE = sys.argv.pop(1) if len(sys.argv) > 1 and not sys.argv[1].startswith("-") else None
if TREE not in ("compas2", "compas1"):
    sys.exit("usage: test_real_compas.py compas2|compas1 [unittest options]")
ROOT = os.environ.get("CAST_COMPAS_ROOT")
if not ROOT:
    skip("CAST_COMPAS_ROOT is not set (the directory holding compas2/ and compas1/)")
TREE_PATH = os.path.join(ROOT, TREE)
if not os.path.isdir(TREE_PATH):
    skip("no COMPAS tree at %s" % TREE_PATH)
sys.path.insert(0, TREE_PATH)
sys.path.insert(0, os.path.join(REPO, "clients", "python"))
sys.path.insert(0, HERE)


def register_empty_packages(names):
    """compas_rrc's and compas_fab.backends' __init__ import roslibpy and pybullet, which cannot
    be installed here: their packages are registered empty (with the real __path__), so that the
    real submodules (compas_rrc.motion, ...) import."""
    for name in names:
        module = types.ModuleType(name)
        module.__path__ = [os.path.join(TREE_PATH, *name.split("."))]
        sys.modules[name] = module


try:
    import numpy  # noqa: F401  (the trees need it; a clear skip rather than an ImportError)
    import compas
    from compas.geometry import Box, Frame, Transformation
    from compas.datastructures import Mesh
    if TREE == "compas2":
        from compas_robots import Configuration
        register_empty_packages(["compas_fab.backends", "compas_fab.backends.ros", "compas_rrc"])
        from compas_rrc.motion import MoveToJoints, Zone
        from compas_rrc.common import ExternalAxes, FutureResult, RobotJoints
    else:
        from compas.robots import Configuration
        MoveToJoints = Zone = FutureResult = RobotJoints = ExternalAxes = None
    from compas_fab.robots import JointTrajectory
except ImportError as e:
    skip("the %s tree does not import (%s): install python3-numpy python3-scipy "
         "python3-networkx python3-jsonschema python3-matplotlib" % (TREE, e))

import cast_client  # noqa: E402
from cast_client import (CastClient, configuration, joint_trajectory,  # noqa: E402
                         rrc_instructions, rrc_send, to_data)
from server_process import ServerProcess  # noqa: E402

SERVER_BINARY = os.environ.get("CAST_SERVER")
COMPAS2 = TREE == "compas2"


def load_example(name):
    with open(os.path.join(EXAMPLE, name)) as f:
        return json.load(f)


PLAN = load_example("plan.json")
START = PLAN["start"]["joint_values"]
OPTIONS = PLAN["options"]
GOAL_POINT = PLAN["goal"]["robot1"]["frame"]["data"]["point"]
FENCE = load_example(os.path.join("meshes", "fence.json"))


def frame(point):
    return Frame(point, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])


def box(point, size):
    if COMPAS2:
        return Box(size, size, size, frame=frame(point))
    return Box(frame(point), size, size, size)


def fence_mesh():
    """The example's fence as a real COMPAS Mesh (read from its COMPAS JSON)."""
    data = FENCE["data"] if "data" in FENCE else FENCE["value"]
    if COMPAS2:
        return Mesh.__from_data__(data)
    return Mesh.from_data(data)


def goal_frame():
    f = PLAN["goal"]["robot1"]["frame"]["data"]
    return Frame(f["point"], f["xaxis"], f["yaxis"])


def dtype_of(obj):
    return obj.__dtype__ if COMPAS2 else obj.dtype


class ToDataTest(unittest.TestCase):
    """What the client sends for real COMPAS objects."""

    def test_frame_box_and_mesh_become_data_envelopes(self):
        envelope = to_data(frame([1, 2, 3]))
        self.assertEqual(envelope["dtype"], "compas.geometry/Frame")
        self.assertEqual(envelope["data"]["point"], [1.0, 2.0, 3.0])
        self.assertNotIn("value", envelope)
        b = to_data(box([0, 0, 1], 0.5))
        self.assertEqual(b["dtype"], "compas.geometry/Box")
        self.assertEqual([b["data"][k] for k in ("xsize", "ysize", "zsize")], [0.5] * 3)
        m = to_data(fence_mesh())
        self.assertEqual(m["dtype"], "compas.datastructures/Mesh")
        self.assertEqual(len(m["data"]["face"]), len(fence_mesh().face))
        json.dumps([envelope, b, m])  # plain JSON all the way down

    def test_nested_objects_and_numpy_arrays(self):
        data = to_data({"a": [frame([0, 0, 1]), (1, 2)], "b": numpy.array([1.5, 2.5]),
                        "c": numpy.float64(0.25)})
        self.assertEqual(data["a"][0]["dtype"], "compas.geometry/Frame")
        self.assertEqual(data["a"][1], [1, 2])
        self.assertEqual(data["b"], [1.5, 2.5])
        self.assertEqual(data["c"], 0.25)
        json.dumps(data)

    def test_configuration_from_a_real_configuration_and_an_array(self):
        config = Configuration([0.5, 1.0], [0, 2], ["a", "b"])
        sent = configuration(config)
        self.assertEqual(sent["dtype"], dtype_of(config))
        self.assertEqual(sent["data"]["joint_values"], [0.5, 1.0])
        self.assertEqual(configuration(numpy.array([3, 4])), {"joint_values": [3.0, 4.0]})

    def test_plan_body_wraps_real_frames_and_configurations(self):
        body = CastClient.plan_body("s_1", numpy.array(START), {
            "robot1": goal_frame(), "robot2": Configuration([0.0] * 9, [0] * 9)},
            attached=[{"object": "o", "link": "l", "frame": frame([0, 0, 0])}])
        self.assertEqual(body["start"], {"joint_values": START})
        self.assertEqual(body["goal"]["robot1"]["frame"]["dtype"], "compas.geometry/Frame")
        self.assertEqual(body["goal"]["robot2"]["configuration"]["data"]["joint_values"],
                         [0.0] * 9)
        self.assertEqual(body["attached"][0]["frame"]["dtype"], "compas.geometry/Frame")


class JointTrajectoryTest(unittest.TestCase):
    """joint_trajectory() into the real compas_fab classes, on data in the server's shape."""

    def body(self):
        names = ["j1", "j2"]
        points = [{"joint_values": [0.1 * i, 0.2 * i], "joint_types": [0, 2], "joint_names": names,
                   "velocities": [0.0, 0.0], "accelerations": [0.0, 0.0], "effort": [],
                   "time_from_start": {"secs": i, "nsecs": 500000000}} for i in range(3)]
        return {"dtype": "compas_fab.robots/JointTrajectory",
                "data": {"points": points, "joint_names": names,
                         "start_configuration": {"joint_values": [0.0, 0.0],
                                                 "joint_types": [0, 2], "joint_names": names},
                         "fraction": 1.0, "planning_time": 0.5, "attributes": {}}}

    def test_a_real_joint_trajectory_with_its_start_configuration(self):
        trajectory = joint_trajectory(self.body())
        self.assertIsInstance(trajectory, JointTrajectory)
        self.assertEqual(len(trajectory.points), 3)
        self.assertEqual(list(trajectory.points[2].joint_values), [0.2, 0.4])
        self.assertAlmostEqual(trajectory.points[2].time_from_start.seconds, 2.5)
        self.assertEqual(list(trajectory.start_configuration.joint_values), [0.0, 0.0])
        self.assertEqual(list(trajectory.start_configuration.joint_types), [0, 2])
        self.assertEqual(list(trajectory.joint_names), ["j1", "j2"])
        self.assertEqual(trajectory.fraction, 1.0)

    def test_a_start_configuration_with_compas_0x_keys(self):
        body = self.body()
        body["data"]["start_configuration"] = {"values": [0.5, 0.5], "types": [0, 2]}
        trajectory = joint_trajectory(body)
        self.assertEqual(list(trajectory.start_configuration.joint_values), [0.5, 0.5])

    def test_the_callers_dict_is_left_alone(self):
        body = self.body()
        original = json.dumps(body, sort_keys=True)
        joint_trajectory(body)
        self.assertEqual(json.dumps(body, sort_keys=True), original)


RRC = {"robots": {
    "robot1": {"namespace": "rob1", "instructions": [
        {"instruction": "MoveToJoints", "joints": [0, 1, 2, 3, 4, 5], "ext_axes": [4000, 2000, 1000],
         "speed": 250.0, "zone": "Z5"},
        {"instruction": "MoveToJoints", "joints": [1, 1, 2, 3, 4, 5], "ext_axes": [4000, 2000, 1000],
         "speed": 100.0, "zone": "FINE"}]},
    "robot2": {"namespace": "rob2", "instructions": []}}, "sync": []}


@unittest.skipUnless(COMPAS2, "compas_rrc 2.0.0 is in the compas2 tree only")
class RrcInstructionsTest(unittest.TestCase):

    def test_real_move_to_joints_with_zones(self):
        moves = rrc_instructions(RRC, robot="robot1")
        self.assertEqual(rrc_instructions(RRC, robot="robot2"), [])
        self.assertEqual([type(m) for m in moves], [MoveToJoints, MoveToJoints])
        # compas_rrc's message: 6 joints, 6 external axes (padded), speed, zone
        self.assertEqual(moves[0].float_values,
                         [0, 1, 2, 3, 4, 5, 4000, 2000, 1000, 0, 0, 0, 250.0, Zone.Z5])
        self.assertEqual(moves[1].float_values[-1], Zone.FINE)

    def test_measurement_from_real_joint_feedback(self):
        # What compas_rrc's GetJoints answers: the arm in degrees, six external axes in mm.
        names = ["bridge1_joint_EA_X", "robot1_joint_EA_Y", "robot1_joint_EA_Z"] + [
            "robot1_joint_%d" % k for k in range(1, 7)]
        m = cast_client.measurement_from_rrc(
            2.5, RobotJoints(90, 0, 0, 0, -45, 180), ExternalAxes(4000, 2000, 1000, 0, 0, 0),
            names)
        self.assertEqual(m["t"], 2.5)
        expected = [4.0, 2.0, 1.0, math.pi / 2, 0, 0, 0, -math.pi / 4, math.pi]
        for a, b in zip(m["joint_values"], expected):
            self.assertAlmostEqual(a, b, places=12)

    def test_an_unknown_zone_is_refused(self):
        body = json.loads(json.dumps(RRC))
        body["robots"]["robot1"]["instructions"][0]["zone"] = "Z7"
        with self.assertRaises(ValueError):
            rrc_instructions(body)


class SimulatedController(object):
    """Stands in for one robot's compas_rrc AbbClient (the hardware is what we simulate): send()
    queues the instruction like the real client, a controller thread executes the queue in order,
    one instruction every `step_s`, and resolves the real FutureResult of an instruction that
    asked for feedback. It records when each instruction started and ended."""

    def __init__(self, step_s):
        import queue
        import threading
        self.step_s = step_s
        self.queue = queue.Queue()
        self.log = []  # (instruction, started, ended)
        self.thread = threading.Thread(target=self._run, daemon=True)
        self.thread.start()

    def send(self, instruction):
        future = FutureResult() if instruction.feedback_level > 0 else None
        self.queue.put((instruction, future))
        return future

    def _run(self):
        import time
        while True:
            instruction, future = self.queue.get()
            if instruction is None:
                return
            started = time.monotonic()
            time.sleep(self.step_s)
            self.log.append((instruction, started, time.monotonic()))
            if future is not None:
                future._set_result("done")

    def stop(self):
        self.queue.put((None, None))
        self.thread.join()


def moves(count, first):
    return [{"instruction": "MoveToJoints", "joints": [first + k, 0, 0, 0, 0, 0],
             "ext_axes": [0, 0, 0], "speed": 100.0, "zone": "Z5"} for k in range(count)]


@unittest.skipUnless(COMPAS2, "compas_rrc 2.0.0 is in the compas2 tree only")
class RrcSendTest(unittest.TestCase):
    """rrc_send keeps the sync points with the real compas_rrc instructions and futures."""

    def test_no_robot_passes_a_sync_point_before_both_reach_it(self):
        body = {"robots": {"robot1": {"instructions": moves(6, 0)},
                           "robot2": {"instructions": moves(4, 100)}},
                "sync": [{"name": "handover", "instructions": {"robot1": 2, "robot2": 0}},
                         {"name": "end", "instructions": {"robot1": 5, "robot2": 3}}]}
        # robot2 is slow: robot1 must wait for it at the handover.
        clients = {"robot1": SimulatedController(0.01), "robot2": SimulatedController(0.08)}
        try:
            sent = rrc_send(body, clients, timeout=10)
        finally:
            for c in clients.values():
                c.stop()
        self.assertEqual(sent, {"robot1": 6, "robot2": 4})
        log1, log2 = clients["robot1"].log, clients["robot2"].log
        self.assertEqual([m.float_values[0] for m, _, _ in log1], [0, 1, 2, 3, 4, 5])
        self.assertEqual([m.float_values[0] for m, _, _ in log2], [100, 101, 102, 103])
        handover_done = max(log1[2][2], log2[0][2])
        self.assertGreaterEqual(log1[3][1], handover_done)  # robot1 waited for robot2
        self.assertGreaterEqual(log2[1][1], handover_done)
        # The sync instructions asked for completion feedback, the others did not.
        self.assertEqual([m.feedback_level for m, _, _ in log1], [0, 0, 1, 0, 0, 1])

    def test_mismatched_robots_and_bad_indices_are_refused(self):
        body = {"robots": {"robot1": {"instructions": moves(2, 0)},
                           "robot2": {"instructions": moves(2, 0)}},
                "sync": [{"name": "end", "instructions": {"robot1": 1, "robot2": 2}}]}
        with self.assertRaisesRegex(ValueError, "clients for robot1, the trajectory has robot1, robot2"):
            rrc_send(body, {"robot1": None})
        clients = {"robot1": SimulatedController(0.0), "robot2": SimulatedController(0.0)}
        try:
            with self.assertRaisesRegex(ValueError, "robot2 index 2 outside"):
                rrc_send(body, clients)
        finally:
            for c in clients.values():
                c.stop()


# -- Grasshopper components (clients/grasshopper) -------------------------------------------------
# Rhino and Grasshopper are not here: thin stand-ins take their place and only record what would
# be drawn and said. The components, cast_gh, the client, compas and the server are real.

GH_DIR = os.path.join(REPO, "clients", "grasshopper")


class Drawn(object):
    """What compas_rhino would have turned into Rhino geometry."""

    def __init__(self, kind, item):
        self.kind, self.item = kind, item


class RhinoPlane(object):
    def __init__(self, origin, xaxis, yaxis):
        self.Origin, self.XAxis, self.YAxis = origin, xaxis, yaxis


class RhinoMesh(object):
    def __init__(self, vertices, faces):
        self.vertices, self.faces = vertices, faces


def install_rhino_stand_ins():
    grasshopper = types.ModuleType("Grasshopper")
    kernel = types.SimpleNamespace(
        GH_ScriptInstance=type("GH_ScriptInstance", (object,), {}),
        GH_RuntimeMessageLevel=types.SimpleNamespace(Remark="Remark", Warning="Warning",
                                                      Error="Error"))
    grasshopper.Kernel = kernel
    sys.modules["Grasshopper"] = grasshopper
    sticky = types.ModuleType("scriptcontext")
    sticky.sticky = {}
    sys.modules["scriptcontext"] = sticky
    compas_rhino = types.ModuleType("compas_rhino")
    conversions = types.ModuleType("compas_rhino.conversions")
    conversions.mesh_to_rhino = lambda mesh: Drawn("mesh", mesh)
    conversions.polyline_to_rhino = lambda polyline: Drawn("polyline", polyline)
    conversions.frame_to_rhino_plane = lambda frame: Drawn("plane", frame)
    conversions.plane_to_compas_frame = lambda p: Frame(p.Origin, p.XAxis, p.YAxis)
    conversions.mesh_to_compas = lambda m: Mesh.from_vertices_and_faces(m.vertices, m.faces)
    compas_rhino.conversions = conversions
    sys.modules["compas_rhino"] = compas_rhino
    sys.modules["compas_rhino.conversions"] = conversions
    if GH_DIR not in sys.path:
        sys.path.insert(0, GH_DIR)


class Component(object):
    """One component instance as Grasshopper would hold it: its code.py run with a ghenv whose
    Component records the runtime messages (the balloon) by level."""
    count = 0

    def __init__(self, name):
        Component.count += 1
        self.messages = []
        recorder = self
        component = types.SimpleNamespace(
            InstanceGuid="guid-%d" % Component.count,
            AddRuntimeMessage=lambda level, text: recorder.messages.append((level, text)))
        scope = {"ghenv": types.SimpleNamespace(Component=component), "__name__": name}
        with open(os.path.join(GH_DIR, "components", name, "code.py")) as f:
            exec(compile(f.read(), name + "/code.py", "exec"), scope)
        base = sys.modules["Grasshopper"].Kernel.GH_ScriptInstance
        (cls,) = [v for v in scope.values() if isinstance(v, type) and issubclass(v, base) and v is not base]
        self.instance = cls()
        with open(os.path.join(GH_DIR, "components", name, "metadata.json")) as f:
            self.metadata = json.load(f)

    def run(self, *inputs):
        self.messages = []
        declared = self.metadata["ghpython"]["inputParameters"]
        assert len(inputs) == len(declared), "%d inputs, metadata declares %d" % (len(inputs), len(declared))
        outputs = self.instance.RunScript(*inputs)
        assert len(outputs) == len(self.metadata["ghpython"]["outputParameters"])
        return outputs

    def said(self, level):
        return [text for lvl, text in self.messages if lvl == level]


@unittest.skipUnless(SERVER_BINARY and COMPAS2, "the components are for Rhino 8 (compas 2.x)")
class GrasshopperTest(unittest.TestCase):
    """Each component's RunScript with the real compas, client and server."""

    @classmethod
    def setUpClass(cls):
        install_rhino_stand_ins()
        cls.settings = Component("CAST_Settings").run(SERVER.url, None, False)[0]

    def test_every_component_declares_what_its_run_script_takes(self):
        import inspect
        for name in sorted(os.listdir(os.path.join(GH_DIR, "components"))):
            component = Component(name)
            parameters = list(inspect.signature(component.instance.RunScript).parameters)
            declared = [p["name"] for p in component.metadata["ghpython"]["inputParameters"]]
            self.assertEqual(parameters, declared, name)
            self.assertTrue(os.path.isfile(os.path.join(GH_DIR, "components", name, "icon.png")))

    def test_settings_check_the_server_and_say_when_it_is_not_there(self):
        settings = Component("CAST_Settings")
        config, health = settings.run(SERVER.url, None, True)
        self.assertEqual(health["status"], "ok")
        self.assertIn("cast-server", settings.said("Remark")[0])
        _, health = settings.run("http://127.0.0.1:9", None, True)
        self.assertIsNone(health)
        self.assertEqual(len(settings.said("Error")), 1)

    def test_scene_from_rhino_and_compas_meshes_then_changed(self):
        scene = Component("CAST_Scene")
        self.assertEqual(scene.run(self.settings, None, None, ["a"], [box([0, 0, 0], 0.3)], [], [],
                                   None, False), (None, None, None))
        self.assertIn("set update", scene.said("Remark")[0])
        rhino_box = RhinoMesh([[0, 0, 0], [0.4, 0, 0], [0.4, 0.4, 0], [0, 0.4, 0]],
                              [[0, 1, 2], [0, 2, 3]])
        plane = RhinoPlane([1.0, 6.0, 0.2], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
        scene_id, revision, objects = scene.run(
            self.settings, None, None, ["crate", "sheet"], [box([0, 0, 0], 0.3), rhino_box],
            [Frame([1.0, 6.5, 0.3], [1, 0, 0], [0, 1, 0]), plane], [], None, True)
        self.assertEqual((revision, sorted(objects)), (1, ["crate", "sheet"]))
        # The same inputs again: cached, no new revision.
        self.assertEqual(scene.run(self.settings, None, None, ["crate", "sheet"],
                                   [box([0, 0, 0], 0.3), rhino_box],
                                   [Frame([1.0, 6.5, 0.3], [1, 0, 0], [0, 1, 0]), plane], [], None,
                                   True)[1], 1)
        change = Component("CAST_Scene")
        _, revision, objects = change.run(self.settings, None, scene_id, ["post"],
                                          [box([2.0, 6.0, 0.5], 0.2)], [], ["sheet"], None, True)
        self.assertEqual(revision, 3)  # one revision to add, one to remove
        self.assertEqual(sorted(objects), ["crate", "post"])
        bad = Component("CAST_Scene")
        self.assertEqual(bad.run(self.settings, None, None, ["a", "b"], [box([0, 0, 0], 0.3)], [], [],
                                 None, True), (None, None, None))
        self.assertIn("one item per object", bad.said("Error")[0])

    def plan(self):
        scene_id = self.client_scene()
        planner = Component("CAST_PlanMotion")
        outputs = planner.run(self.settings, scene_id, START, goal_frame(), None, OPTIONS, True)
        return planner, outputs

    def client_scene(self):
        if not hasattr(GrasshopperTest, "_scene"):
            client = CastClient(SERVER.url, timeout=300)
            GrasshopperTest._scene = client.create_scene(
                "bar_lab", [("fence", fence_mesh(), frame([6.5, 5.6, 0.0]))],
                field={"cell_m": 0.05})["id"]
        return GrasshopperTest._scene

    def planned(self):
        if not hasattr(GrasshopperTest, "_plan"):
            GrasshopperTest._plan = self.plan()
        return GrasshopperTest._plan

    def test_plan_motion_plans_once_and_keeps_it(self):
        planner = Component("CAST_PlanMotion")
        self.assertEqual(planner.run(self.settings, self.client_scene(), START, goal_frame(), None,
                                     OPTIONS, False), (None, None, None, None))
        self.assertIn("set compute", planner.said("Remark")[0])
        _, (plan_id, trajectory, duration, clearance) = self.planned()
        self.assertTrue(plan_id.startswith("p_"))
        self.assertIsInstance(trajectory, JointTrajectory)
        self.assertGreater(duration, 0.0)
        self.assertGreater(clearance, 0.0)
        planner, _ = self.planned()
        again = planner.run(self.settings, self.client_scene(), START, goal_frame(), None, OPTIONS,
                            True)
        self.assertEqual(again[0], plan_id)  # cached: the same plan, not a new one
        self.assertEqual(planner.run(self.settings, self.client_scene(), START, goal_frame(), None,
                                     OPTIONS, False)[0], plan_id)

    def test_plan_motion_is_red_with_the_servers_message(self):
        planner = Component("CAST_PlanMotion")
        unreachable = Frame([40.0, 40.0, 1.0], [1, 0, 0], [0, 1, 0])
        self.assertEqual(planner.run(self.settings, self.client_scene(), START, unreachable, None,
                                     OPTIONS, True), (None, None, None, None))
        (error,) = planner.said("Error")
        self.assertTrue(error.split(":")[0] in ("NO_IK_SOLUTION", "INVALID_MOTION_PLAN",
                                                 "PLANNING_FAILED"), error)

    def test_trajectory_poses_the_link_meshes_and_draws_the_tool_paths(self):
        _, (plan_id, _, duration, _) = self.planned()
        viewer = Component("CAST_Trajectory")
        meshes, paths, hoses, clearance, t_s = viewer.run(self.settings, plan_id, 0.5)
        self.assertAlmostEqual(t_s, 0.5 * duration, places=9)
        client = CastClient(SERVER.url)
        link_meshes = client.robot_meshes("bar_lab")
        self.assertEqual(len(meshes), len(link_meshes))
        self.assertTrue(all(m.kind == "mesh" for m in meshes))
        # The forearm is drawn where the server's pose at t puts it.
        names = sorted(link_meshes)
        drawn = meshes[names.index("robot1_link_4")].item
        (pose,) = client.poses(plan_id, [t_s], links=["robot1_link_4"])
        expected = link_meshes["robot1_link_4"].transformed(
            Transformation.from_matrix(pose["links"]["robot1_link_4"]["matrix"]))
        for a, b in zip(drawn.vertex_coordinates(0), expected.vertex_coordinates(0)):
            self.assertAlmostEqual(a, b, places=9)
        self.assertEqual([p.kind for p in paths], ["polyline", "polyline"])
        self.assertEqual(len(paths[0].item.points), 60)
        self.assertIn("obstacle", clearance)
        self.assertIn("cable", clearance)
        # Every branch of both arms' learned hoses, where the server predicts them at t.
        cables = client.cable("bar_lab", pose["joint_values"])
        expected_hoses = [b["points"] for c in cables if c["model"] == "curve"
                          for b in c["branches"]]
        self.assertEqual(len(hoses), len(expected_hoses))
        self.assertGreaterEqual(len(hoses), 2)
        for drawn_hose, points in zip(hoses, expected_hoses):
            self.assertEqual(drawn_hose.kind, "polyline")
            for a, b in zip(drawn_hose.item.points, points):
                for u, v in zip(a, b):
                    self.assertAlmostEqual(u, v, places=9)

    def test_rrc_send_gives_both_robots_instructions_and_sends_them(self):
        _, (plan_id, _, _, _) = self.planned()
        sender = Component("CAST_RRCSend")
        robot1, robot2, sync, sent = sender.run(self.settings, plan_id, 5, None, None, False)
        self.assertTrue(all(isinstance(m, MoveToJoints) for m in robot1 + robot2))
        self.assertEqual(sync, ["end: robot1 #%d, robot2 #%d" % (len(robot1) - 1, len(robot2) - 1)])
        self.assertIsNone(sent)
        sender.run(self.settings, plan_id, 5, None, None, True)
        self.assertIn("connect a compas_rrc AbbClient", sender.said("Error")[0])
        controllers = [SimulatedController(0.0), SimulatedController(0.0)]
        try:
            _, _, _, sent = sender.run(self.settings, plan_id, 5, controllers[0], controllers[1],
                                       True)
        finally:
            for c in controllers:
                c.stop()
        self.assertEqual(sent, [len(robot1), len(robot2)])

    def test_assembly_runs_as_a_job_and_lists_its_maneuvers(self):
        assembly = {"robot": "bar_lab", "objects": [], "field": {"min": [0, 0, 0], "max": [12, 9, 3.5],
                                                                 "cell_m": 0.1},
                    "start": {"joint_values": START},
                    "steps": [{"name": "turn", "maneuvers": [
                        {"name": "wrist", "scripted": {"group": "robot1", "joint": "robot1_joint_6",
                                                       "delta": 0.2}}]}]}
        runner = Component("CAST_Assembly")
        assembly_id, state, lines, plans = runner.run(self.settings, json.dumps(assembly), True)
        self.assertTrue(assembly_id and assembly_id.startswith("a_"), runner.messages)
        # Poll as a Grasshopper Timer would, until the job is over.
        import time
        for _ in range(600):
            assembly_id, state, lines, plans = runner.run(self.settings, json.dumps(assembly),
                                                          False)
            if state in ("succeeded", "failed", "cancelled"):
                break
            time.sleep(0.1)
        self.assertEqual(state, "succeeded", runner.messages)
        self.assertEqual(lines, ["turn / wrist: succeeded"])
        self.assertEqual(len(plans), 1)  # its trajectory is a plan, as a planned one's
        self.assertTrue(plans[0].startswith("p_"))


SERVER = None


def setUpModule():
    global SERVER
    if SERVER_BINARY:
        SERVER = ServerProcess(SERVER_BINARY).start()


def tearDownModule():
    if SERVER is not None:
        SERVER.stop()


@unittest.skipUnless(SERVER_BINARY, "no cast-server binary (CAST_SERVER)")
class ServerTest(unittest.TestCase):
    """A scene of real COMPAS objects and a plan on the real server, read back with compas_fab."""

    @classmethod
    def setUpClass(cls):
        cls.client = CastClient(SERVER.url, timeout=300)
        fence_frame = frame([6.5, 5.6, 0.0])
        cls.scene = cls.client.create_scene(
            "bar_lab", [("fence", fence_mesh(), fence_frame), ("crate", box([1.0, 6.5, 0.3], 0.4))],
            field={"cell_m": 0.05})
        start = Configuration(START, [0] * len(START))
        cls.result = cls.client.plan(cls.scene["id"], start, {"robot1": goal_frame()},
                                     options=OPTIONS)

    def test_the_scene_holds_both_objects(self):
        scene = self.client.scene(self.scene["id"])
        self.assertEqual(sorted(o["id"] for o in scene["objects"]), ["crate", "fence"])

    def test_a_transformation_places_an_object_as_its_frame_does(self):
        placed = Frame([2.0, 6.0, 0.5], [0.0, 1.0, 0.0], [-1.0, 0.0, 0.0])
        scene = self.client.create_scene(
            "bar_lab", [("crate", box([0.0, 0.0, 0.0], 0.3), Transformation.from_frame(placed))],
            field={"cell_m": 0.1})
        (crate,) = self.client.scene(scene["id"])["objects"]
        for key, expected in (("point", [2.0, 6.0, 0.5]), ("xaxis", [0.0, 1.0, 0.0]),
                              ("yaxis", [-1.0, 0.0, 0.0])):
            for a, b in zip(crate["frame"][key], expected):
                self.assertAlmostEqual(a, b, places=9)

    def test_link_meshes_become_real_meshes(self):
        meshes = self.client.robot_meshes("bar_lab", links=["robot1_link_4", "robot2_nailgun"])
        self.assertEqual(sorted(meshes), ["robot1_link_4", "robot2_nailgun"])
        for mesh in meshes.values():
            self.assertIsInstance(mesh, Mesh)
            self.assertGreater(mesh.number_of_faces(), 10)
        xs = [meshes["robot1_link_4"].vertex_coordinates(v)[0] for v in meshes["robot1_link_4"].vertices()]
        self.assertAlmostEqual(max(xs), 0.825, places=2)  # the forearm capsule, in its own frame

    def test_the_plan_becomes_a_real_joint_trajectory(self):
        self.assertEqual(self.result["status"], "succeeded", self.result.get("error"))
        trajectory = joint_trajectory(self.result)
        self.assertIsInstance(trajectory, JointTrajectory)
        points = self.result["trajectory"]["data"]["points"]
        self.assertEqual(len(trajectory.points), len(points))
        self.assertEqual(len(trajectory.joint_names), 18)
        for a, b in zip(trajectory.start_configuration.joint_values, START):
            self.assertAlmostEqual(a, b, places=9)
        self.assertAlmostEqual(trajectory.time_from_start, self.result["duration_s"], places=6)

    def test_the_format_of_this_compas_version(self):
        fmt = "compas_fab" if COMPAS2 else "compas_fab_0.28"
        body = self.client.trajectory(self.result["id"], format=fmt, rate_hz=10)
        trajectory = joint_trajectory(body)
        self.assertIsInstance(trajectory, JointTrajectory)
        times = [p.time_from_start.seconds for p in trajectory.points]
        self.assertEqual(times[0], 0.0)
        self.assertAlmostEqual(times[1], 0.1, places=6)
        self.assertTrue(all(b > a for a, b in zip(times, times[1:])))
        if COMPAS2:  # the compas 2.x classes read their own output back
            again = JointTrajectory.__from_data__(trajectory.__data__)
            self.assertEqual(len(again.points), len(trajectory.points))

    @unittest.skipUnless(COMPAS2, "compas_rrc 2.0.0 is in the compas2 tree only")
    def test_the_plan_is_sent_to_both_robots_and_ends_together(self):
        body = self.client.trajectory(self.result["id"], format="rrc", rate_hz=5)
        clients = {"robot1": SimulatedController(0.0), "robot2": SimulatedController(0.0)}
        try:
            sent = rrc_send(body, clients, timeout=30)
        finally:
            for c in clients.values():
                c.stop()
        for robot in ("robot1", "robot2"):
            self.assertEqual(sent[robot], len(body["robots"][robot]["instructions"]))
            self.assertEqual(len(clients[robot].log), sent[robot])
            self.assertEqual(clients[robot].log[-1][0].feedback_level, 1)  # waited for at "end"

    @unittest.skipUnless(COMPAS2, "compas_rrc 2.0.0 is in the compas2 tree only")
    def test_rrc_instructions_of_the_plan(self):
        body = self.client.trajectory(self.result["id"], format="rrc")
        for robot in ("robot1", "robot2"):
            moves = rrc_instructions(body, robot)
            self.assertEqual(len(moves), len(body["robots"][robot]["instructions"]))
            self.assertTrue(all(isinstance(m, MoveToJoints) for m in moves))
        self.assertEqual(rrc_instructions(body, "robot1")[-1].float_values[-1], Zone.FINE)


LIBRARY = os.environ.get("CAST_ROBOT_LIBRARY") or os.path.join(REPO, "..", "shared", "robots")
ABB = os.path.join(LIBRARY, "abb_irb4600_40_255")


@unittest.skipUnless(COMPAS2 and SERVER_BINARY and os.path.isdir(ABB),
                     "compas_robots is in the compas2 tree; the cell in ../shared/robots")
class CompasRobotsCellTest(unittest.TestCase):
    """A cell as compas_robots loads it (RobotModel.from_urdf_file, LocalPackageMeshLoader),
    uploaded from the model and its loaded meshes; and the Grasshopper Robot component."""

    @classmethod
    def setUpClass(cls):
        cls.client = CastClient(SERVER.url, timeout=300)

    def test_a_robot_model_with_its_loaded_meshes_is_uploaded_and_fitted(self):
        from compas_robots import RobotModel
        from compas_robots.resources import LocalPackageMeshLoader
        model = RobotModel.from_urdf_file(os.path.join(ABB, "urdf", "robot_description.urdf"))
        model.load_geometry(LocalPackageMeshLoader(ABB, "abb_irb4600_40_255"))
        robot = self.client.create_robot(
            model, os.path.join(ABB, "robot_description_semantic.srdf"), robot_id="abb_model")
        self.assertEqual(robot["state"], "ready", robot.get("error"))
        self.assertEqual(robot["dof"], 6)
        self.assertEqual(robot["fit"]["spheres"]["total"]["links_outside_bound"], 0)
        # The same cell from its files: the meshes COMPAS read are the files' meshes.
        from_files = self.client.create_robot(
            os.path.join(ABB, "urdf", "robot_description.urdf"),
            os.path.join(ABB, "robot_description_semantic.srdf"), robot_id="abb_files")
        ours = self.client.robot_meshes("abb_model", links=["link_2"])["link_2"]
        theirs = self.client.robot_meshes("abb_files", links=["link_2"])["link_2"]
        self.assertAlmostEqual(ours.area(), theirs.area(), places=6)

    def test_the_grasshopper_robot_component_uploads_a_cell(self):
        install_rhino_stand_ins()
        settings = Component("CAST_Settings").run(SERVER.url, None, False)[0]
        component = Component("CAST_Robot")
        urdf = os.path.join(ABB, "urdf", "robot_description.urdf")
        srdf = os.path.join(ABB, "robot_description_semantic.srdf")
        self.assertEqual(component.run(settings, urdf, srdf, [], "abb_gh", False),
                         (None, None, None, None))
        self.assertIn("set upload", component.said("Remark")[0])
        robot_id, state, groups, warnings = component.run(settings, urdf, srdf, [], "abb_gh", True)
        self.assertEqual((robot_id, state, warnings), ("abb_gh", "ready", []))
        self.assertIn("manipulator: joint_1, joint_2, joint_3, joint_4, joint_5, joint_6", groups)
        self.assertEqual(component.run(settings, urdf, srdf, ["nonsense"], "abb_gh", True),
                         (None, None, None, None))
        self.assertIn("NAME=FOLDER", component.said("Error")[0])
        # Its id makes a scene for that cell.
        scene = Component("CAST_Scene")
        scene_id, revision, objects = scene.run(settings, robot_id, None, ["crate"],
                                                [box([1.4, 0.0, 0.2], 0.4)], [], [], None, True)
        self.assertEqual((revision, objects), (1, ["crate"]))
        self.assertEqual(self.client.scene(scene_id)["robot"], "abb_gh")


if __name__ == "__main__":
    print("test_real_compas: %s from %s (compas %s)" % (TREE, TREE_PATH, compas.__version__))
    unittest.main()

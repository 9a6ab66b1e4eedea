#!/usr/bin/env python3
"""Four arms on two bridges (examples/four_robots, 34 joints), uploaded as any cell is and
planned for in one stacked state: a joint transit of two arms that share their bridge's x axis,
to joint goals and to tool frames (one IK over both arms' joints); the two other arms hold still.

Usage: test_four_robots.py [CAST_SERVER] [unittest options] (or $CAST_SERVER)
"""

import os
import sys
import unittest

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.normpath(os.path.join(HERE, "..", ".."))
sys.path.insert(0, os.path.join(REPO, "clients", "python"))
sys.path.insert(0, HERE)

from cast_client import CastClient, CastError  # noqa: E402
from server_process import ServerProcess, server_binary  # noqa: E402

SERVER_BINARY = server_binary(__name__ == "__main__")
URDF = os.path.join(REPO, "examples", "four_robots", "four_robots.urdf")
# Each arm as bar_lab's example parks it: x (its bridge's), y and z carriages, six arm joints.
ARM = [0.0, 0.3, -0.4, 0.0, -1.4708, 0.0]
OPTIONS = {"clearance_m": 0.1, "seed": 1}
SERVER = None


def setUpModule():
    global SERVER
    SERVER = ServerProcess(SERVER_BINARY).start()


def tearDownModule():
    if SERVER is not None:
        SERVER.stop()


def box(cx, cy, cz, sx, sy, sz):
    return {"dtype": "compas.geometry/Box",
            "data": {"frame": {"point": [cx, cy, cz], "xaxis": [1, 0, 0], "yaxis": [0, 1, 0]},
                     "xsize": sx, "ysize": sy, "zsize": sz}}


class FourRobotsTest(unittest.TestCase):

    @classmethod
    def setUpClass(cls):
        cls.client = CastClient(SERVER.url, timeout=600)
        cls.robot = cls.client.create_robot(URDF, robot_id="four_robots")
        cls.names = [j["name"] for j in cls.robot["joints"]]
        cls.scene = cls.client.create_scene(
            "four_robots", [{"id": "crate", "mesh": box(5.0, 3.0, 0.4, 0.8, 0.8, 0.8)}],
            field={"cell_m": 0.05})

    def configuration(self, values):
        """Joint values by name (the arms' carriages and joints), the rest parked."""
        q = dict((name, 0.0) for name in self.names)
        for k, (x, y) in {1: (4.0, 1.0), 2: (9.0, 1.0), 3: (4.0, 1.0), 4: (9.0, 1.0)}.items():
            bridge = "bridge%d_joint_EA_X" % (1 if k in (1, 3) else 2)
            q[bridge] = x
            q["robot%d_joint_EA_Y" % k] = y
            q["robot%d_joint_EA_Z" % k] = 1.0
            for i, v in enumerate(ARM):
                q["robot%d_joint_%d" % (k, i + 1)] = v
        q.update(values)
        return [q[name] for name in self.names]

    def group_values(self, group, q):
        """A group's part of q, as a plan goal's configuration."""
        return {"joint_values": [q[self.names.index(name)]
                                 for name in self.robot["groups"][group]]}

    def test_the_cell_has_four_groups_sharing_their_bridges(self):
        self.assertEqual(self.robot["state"], "ready", self.robot.get("error"))
        self.assertEqual(self.robot["dof"], 34)
        groups = self.robot["groups"]
        self.assertEqual(sorted(groups), ["robot1", "robot2", "robot3", "robot4"])
        self.assertEqual(set(groups["robot1"]) & set(groups["robot3"]), {"bridge1_joint_EA_X"})
        self.assertEqual(set(groups["robot2"]) & set(groups["robot4"]), {"bridge2_joint_EA_X"})
        self.assertEqual(set(groups["robot1"]) & set(groups["robot2"]), set())

    def plan_pair(self, start, goal):
        return self.client.plan(self.scene["id"], start, goal, options=OPTIONS)

    def assert_still(self, plan, groups, start):
        for point in plan["trajectory"]["data"]["points"]:
            for group in groups:
                for name in self.robot["groups"][group]:
                    i = self.names.index(name)
                    self.assertAlmostEqual(point["joint_values"][i], start[i], places=9, msg=name)

    def test_two_arms_on_one_bridge_move_together_to_joint_goals(self):
        start = self.configuration({})
        goal = self.configuration({"bridge1_joint_EA_X": 6.0, "robot1_joint_1": 0.8,
                                   "robot3_joint_1": -0.8, "robot3_joint_EA_Y": 2.0})
        plan = self.plan_pair(start, {
            "robot1": {"configuration": self.group_values("robot1", goal)},
            "robot3": {"configuration": self.group_values("robot3", goal)}})
        self.assertEqual(plan["status"], "succeeded")
        self.assertGreaterEqual(plan["mesh_clearance_m"]["obstacle"], 0.0)
        self.assertGreaterEqual(plan["mesh_clearance_m"]["arm"], 0.0)
        last = plan["trajectory"]["data"]["points"][-1]["joint_values"]
        for a, b in zip(last, goal):
            self.assertAlmostEqual(a, b, places=6)
        self.assert_still(plan, ["robot2", "robot4"], start)

    def test_goals_that_disagree_on_a_shared_joint_are_refused(self):
        start = self.configuration({})
        one = self.group_values("robot1", self.configuration({"bridge1_joint_EA_X": 6.0}))
        other = self.group_values("robot3", self.configuration({"bridge1_joint_EA_X": 7.0}))
        with self.assertRaises(CastError) as caught:
            self.plan_pair(start, {"robot1": {"configuration": one},
                                   "robot3": {"configuration": other}})
        e = caught.exception
        self.assertEqual((e.status, e.path), (400, "/goal/robot3/configuration"))
        self.assertIn("bridge1_joint_EA_X", e.message)

    def test_two_tool_frames_that_share_the_bridge_are_solved_together(self):
        start = self.configuration({})
        target = self.configuration({"bridge1_joint_EA_X": 4.5, "robot1_joint_1": -0.5,
                                     "robot3_joint_1": 0.5, "robot3_joint_EA_Y": 1.5})
        # The tool frames at the target configuration, read from a plan that goes there.
        reached = self.plan_pair(start, {
            "robot1": {"configuration": self.group_values("robot1", target)},
            "robot3": {"configuration": self.group_values("robot3", target)}})
        (end,) = self.client.poses(reached["id"], [reached["duration_s"]], links=[])
        tools = dict((group, self.robot["tools"][group]["name"]) for group in ("robot1", "robot3"))
        frames = dict((group, end["tools"][tools[group]]["frame"]) for group in tools)
        plan = self.plan_pair(start, {"robot1": {"frame": frames["robot1"]},
                                      "robot3": {"frame": frames["robot3"]}})
        self.assertEqual(plan["status"], "succeeded")
        (pose,) = self.client.poses(plan["id"], [plan["duration_s"]], links=[])
        for group in ("robot1", "robot3"):
            for a, b in zip(pose["tools"][tools[group]]["frame"]["point"], frames[group]["point"]):
                self.assertAlmostEqual(a, b, delta=1e-3)
        self.assert_still(plan, ["robot2", "robot4"], start)


if __name__ == "__main__":
    if not SERVER_BINARY:
        print("test_four_robots: no cast-server binary (give it or set CAST_SERVER)")
        sys.exit(77)
    unittest.main()

#!/usr/bin/env python3
"""Prints `cast robot show` and `cast fk` output as a human-readable summary (scripts/demo)."""

import json
import sys


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def frame_matrix(frame):
    x, y, p = frame["xaxis"], frame["yaxis"], frame["point"]
    z = [x[1] * y[2] - x[2] * y[1], x[2] * y[0] - x[0] * y[2], x[0] * y[1] - x[1] * y[0]]
    return [[x[0], y[0], z[0], p[0]], [x[1], y[1], z[1], p[1]], [x[2], y[2], z[2], p[2]],
            [0.0, 0.0, 0.0, 1.0]]


def vec(values):
    return "(" + ", ".join("%7.3f" % (round(v, 3) + 0.0) for v in values) + ")"  # no -0.000


def main():
    robot, fk, sample = json.loads(sys.argv[1]), json.loads(sys.argv[2]), sys.argv[3]
    print("Robot %s: %d actuated joints, %d links" % (robot["id"], robot["dof"], len(robot["links"])))
    print()
    print("  %-20s %-10s %9s %9s %9s %9s" % ("joint", "type", "lower", "upper", "vel", "acc"))
    for j in robot["joints"]:
        print("  %-20s %-10s %9.4f %9.4f %9.4f %9.4f"
              % (j["name"], j["type"], j["lower"], j["upper"], j["velocity"], j["acceleration"]))
    print()
    for group, joints in robot["groups"].items():
        print("  group %-7s %s" % (group, ", ".join(joints)))
    print()
    values = [float(v) for v in sample.split(",")]
    names = [j["name"] for j in robot["joints"]]
    print("Tool frames at the sample configuration (world, metres):")
    print("  " + ", ".join("%s=%g" % (n, v) for n, v in zip(names, values)))
    for group, tool in robot["tools"].items():
        link = fk["links"][tool["link"]]
        tcp = matmul(link["matrix"], frame_matrix(tool["tcp"]))
        print()
        print("  %s: %s (TCP %s in %s)" % (group, tool["name"], vec(tool["tcp"]["point"]), tool["link"]))
        print("    %-6s point %s  z-axis %s" % (
            "tool0", vec(link["frame"]["point"]), vec([row[2] for row in link["matrix"][:3]])))
        print("    %-6s point %s  z-axis %s" % (
            "TCP", vec([row[3] for row in tcp[:3]]), vec([row[2] for row in tcp[:3]])))


if __name__ == "__main__":
    main()

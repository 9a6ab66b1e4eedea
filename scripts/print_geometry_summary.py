#!/usr/bin/env python3
"""Prints `cast spheres` and `cast field` output as a short summary (scripts/demo)."""

import json
import sys


def main():
    spheres, field = json.loads(sys.argv[1]), json.loads(sys.argv[2])
    report = spheres["report"]
    total, facing = report["total"], report["obstacle_facing"]
    print("Sphere model: %d spheres (%d on arms, tools, carts and Z columns), coverage %.3f"
          % (total["count"], facing["count"], total["coverage"]))
    print("  protrusion on those: mean %.1f cm, p95 %.1f cm, max %.1f cm"
          % (100 * facing["protrusion_mean_m"], 100 * facing["protrusion_p95_m"],
             100 * facing["protrusion_max_m"]))
    print("  %-20s %6s %10s" % ("link", "count", "p95 (cm)"))
    for name, link in report["links"].items():
        if name.startswith("robot1") or name == "bridge1":
            print("  %-20s %6d %10.1f" % (name, link["count"], 100 * link["protrusion_p95_m"]))
    print()
    print("Distance field of examples/post_and_lintel/scene.json: %s nodes at %.2f m, built in %.0f ms"
          % ("x".join(str(d) for d in field["dims"]), field["cell_m"], field["build_ms"]))
    for q in field["queries"]:
        print("  at (%5.2f, %5.2f, %5.2f): distance %6.3f m" % (tuple(q["point"]) + (q["distance"],)))


if __name__ == "__main__":
    main()

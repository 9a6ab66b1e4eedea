#!/usr/bin/env python3
"""The post-and-lintel build through cast-server's HTTP API, with the stdlib Python client.

Submits examples/post_and_lintel/assembly.json as one assembly job (POST /v1/assemblies),
follows its progress events, prints the per-maneuver table and the seed paper's two tables
(timing and clearance per member), and writes every maneuver's trajectory as compas_fab JSON and
as compas_rrc MoveToJoints lists:

    OUT/compas_fab/NN_step_maneuver.json   GET /v1/plans/{id}/trajectory?format=compas_fab
    OUT/rrc/NN_step_maneuver.json          GET /v1/plans/{id}/trajectory?format=rrc

Usage: build_over_http.py [--url URL] [--out DIR]  (CAST_URL and CAST_TOKEN are read too).
Exit status 0 when every maneuver succeeded, 3 when the build failed, 2 for a server error.
"""

import argparse
import json
import os
import re
import statistics
import sys
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
EXAMPLE = os.path.join(ROOT, "examples", "post_and_lintel")
sys.path.insert(0, os.path.join(ROOT, "clients", "python"))

import cast_client  # noqa: E402  (after the path above)


def fixed(value, digits):
    return "-" if value is None else "%.*f" % (digits, value)


def print_tables(result):
    maneuvers = result["maneuvers"]
    print("## Maneuvers\n")
    print("| # | step | maneuver | kind | status | RRT init (ms) | total (s) | duration (s) "
          "| mesh obstacle (m) | mesh self (m) | cable (m) | sphere obstacle (m) |")
    print("|---|---|---|---|---|---|---|---|---|---|---|---|")
    for n, m in enumerate(maneuvers, 1):
        ok = m["status"] == "succeeded"
        timing = m.get("timing_ms", {})
        status = "SUCCEEDED" if ok else m.get("error", {}).get("name", m["status"])
        print("| %d | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s | %s |" % (
            n, m["step"], m["name"], m["kind"], status,
            "-" if m["kind"] == "scripted" else fixed(timing.get("seed"), 1),
            fixed(timing.get("total", 0.0) / 1000.0, 3),
            fixed(m.get("duration_s"), 2) if ok else "-",
            fixed(m["mesh_clearance_m"]["obstacle"], 3) if ok else "-",
            fixed(m["mesh_clearance_m"]["self"], 3) if ok else "-",
            # null when the plan checked no cable
            fixed(m["mesh_clearance_m"].get("cable"), 3) if ok else "-",
            fixed(m["clearance_m"]["obstacle"], 3) if ok else "-"))

    steps = [s for s in result["steps"] if s["planned"] > 0]
    print("\n## Timing per member (planned maneuvers; the seed paper's Table I)\n")
    print("| member | planned | RRT init (ms) | offline trajectory generation (s) |")
    print("|---|---|---|---|")
    for s in steps:
        print("| %s | %d | %s | %s |" % (s["name"], s["planned"], fixed(s["rrt_init_ms"], 1),
                                        fixed(s["offline_generation_s"], 2)))
    print("\n## Average minimum clearance per member (m; planned maneuvers; the seed paper's "
          "Table II)\n")
    print("| member | obstacle (sphere) | self (sphere) | obstacle (mesh) | self (mesh) | cable |")
    print("|---|---|---|---|---|---|")
    for s in steps:
        c = s["clearance_m"]
        print("| %s | %s | %s | %s | %s | %s |" % (
            s["name"], fixed(c["sphere"]["obstacle"], 3), fixed(c["sphere"]["self"], 3),
            fixed(c["mesh"]["obstacle"], 3), fixed(c["mesh"]["self"], 3),
            fixed(c["mesh"].get("cable"), 3)))

    planned = [m for m in maneuvers if m["kind"] == "planned"]
    certified = [m for m in planned if m["status"] == "succeeded"]
    seeds = [m["timing_ms"]["seed"] for m in certified]
    totals = [m["timing_ms"]["total"] / 1000.0 for m in certified]
    warned = sum(1 for m in certified if m.get("warnings"))
    print("\nPlanned maneuvers: %d of %d certified; median RRT init %s ms, median offline "
          "generation %s s; %d with warnings (clearance below the target or a reported cable "
          "contact; scripted moves are not planned)." % (
              len(certified), len(planned), fixed(statistics.median(seeds) if seeds else 0, 1),
              fixed(statistics.median(totals) if totals else 0, 2), warned))
    if certified:
        closest = min(certified, key=lambda m: m["mesh_clearance_m"]["obstacle"])
        c = closest["closest"]["obstacle"]
        print("Lowest planned mesh obstacle clearance: %s m (%s, %s, %s to %s at t = %s s)." % (
            fixed(c["distance_m"], 3), closest["step"], closest["name"], c["link"], c["other"],
            fixed(c["time_s"], 2)))
    place_ms = sum(s["place_update_ms"] for s in result["steps"])
    print("\nField: built in %s ms; places updated it in %s ms in total." % (
        fixed(result.get("field_build_ms", 0.0), 0), fixed(place_ms, 0)))
    print("Result: succeeded" if result["status"] == "succeeded"
          else "Result: FAILED: " + result.get("failure", ""))


def cable_summary(result, target_m=0.10):
    """Planned maneuvers, certified ones, and how many keep each arm's learned hose (its tube:
    radius + validated p99, every branch) at least target_m from the scene, the floor and the other
    robot, with the mean of their minima."""
    planned = [m for m in result["maneuvers"] if m["kind"] == "planned"]
    certified = [m for m in planned if m["status"] == "succeeded"]
    cable = [m["mesh_clearance_m"].get("cable") for m in certified]
    cable = [c for c in cable if c is not None]
    return {"planned": len(planned), "certified": len(certified),
            "clear": sum(1 for c in cable if c >= target_m),
            "mean_m": statistics.mean(cable) if cable else None}


def print_cable_comparison(with_factor, without_factor):
    print("\n## The cable factor on and off (planned maneuvers; the hose's tube against the scene "
          "and the other robot)\n")
    print("| cable factor | planned | certified | hose >= 0.10 m "
          "| mean minimum hose clearance (m) |")
    print("|---|---|---|---|---|")
    for name, s in (("on", with_factor), ("off", without_factor)):
        print("| %s | %d | %d | %d | %s |" % (name, s["planned"], s["certified"], s["clear"],
                                             fixed(s["mean_m"], 3)))


def write_trajectories(client, result, out):
    written = 0
    for kind in ("compas_fab", "rrc"):
        os.makedirs(os.path.join(out, kind), exist_ok=True)
    for n, m in enumerate(result["maneuvers"], 1):
        if "plan" not in m:
            continue
        name = "%02d_%s" % (n, re.sub(r"[^A-Za-z0-9]", "_", m["step"] + " " + m["name"]))
        for kind in ("compas_fab", "rrc"):
            with open(os.path.join(out, kind, name + ".json"), "w") as f:
                json.dump(client.trajectory(m["plan"], format=kind), f)
                f.write("\n")
        written += 1
    return written


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--url", default=os.environ.get("CAST_URL", cast_client.DEFAULT_URL))
    parser.add_argument("--out", default=os.path.join(ROOT, "results", "post_and_lintel"))
    parser.add_argument("--id-file", help="write the assembly's id here (for cast execute)")
    parser.add_argument("--compare-cable", action="store_true",
                        help='plan the build again with "cable": false and compare the hoses')
    args = parser.parse_args(argv)
    client = cast_client.CastClient(args.url)
    with open(os.path.join(EXAMPLE, "assembly.json")) as f:
        assembly = json.load(f)

    started = time.time()
    last = [None]

    def progress(job):
        stage = (job.get("progress") or {}).get("stage", "")
        if stage != last[0]:
            last[0] = stage
            sys.stderr.write("cast: %s (%.1f s)\n" % (stage, time.time() - started))

    try:
        health = client.health()
        sys.stderr.write("cast: server %s at %s\n" % (health["version"], args.url))
        body = client.assemble(assembly, on_progress=progress)
        result = body.get("result")
        if result is None or "maneuvers" not in result:
            sys.stderr.write("cast: the assembly job ended %s: %s\n" % (
                body.get("state"), json.dumps(result)))
            return 2
        print_tables(result)
        if args.id_file:
            with open(args.id_file, "w") as f:
                f.write(body["id"] + "\n")
        written = write_trajectories(client, result, args.out)
        if args.compare_cable:
            off = json.loads(json.dumps(assembly))
            off.setdefault("options", {})["cable"] = False
            sys.stderr.write("cast: the same build with the cable factor off\n")
            result_off = client.assemble(off, on_progress=progress).get("result") or {}
            if "maneuvers" not in result_off:
                sys.stderr.write("cast: the build without the cable factor has no maneuvers\n")
                return 2
            print_cable_comparison(cable_summary(result), cable_summary(result_off))
    except cast_client.CastError as e:
        sys.stderr.write("cast: %s\n" % e)
        return 2
    print("\nTrajectories of %d maneuvers, fetched over HTTP: %s/compas_fab (compas_fab "
          "JointTrajectory JSON) and %s/rrc (compas_rrc MoveToJoints lists)." % (
              written, args.out, args.out))
    return 0 if result["status"] == "succeeded" else 3


if __name__ == "__main__":
    sys.exit(main())

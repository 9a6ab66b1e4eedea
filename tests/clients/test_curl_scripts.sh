#!/usr/bin/env bash
# Smoke test of clients/curl: starts cast-server on 127.0.0.1 (ephemeral port, temporary data
# directory) and runs the scripts against it on a small scene.
# Usage: test_curl_scripts.sh [CAST_SERVER]   (or the environment variable CAST_SERVER)
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
repo=$(cd "$here/../.." && pwd)
curl_dir=$repo/clients/curl
server=${1:-${CAST_SERVER:-}}
[[ -x "$server" ]] || { echo "usage: $0 CAST_SERVER (the cast-server binary)" >&2; exit 2; }

tmp=$(mktemp -d)
pids=()
cleanup() {
  for pid in "${pids[@]}"; do kill "$pid" 2>/dev/null || true; done
  for pid in "${pids[@]}"; do wait "$pid" 2>/dev/null || true; done
  rm -rf "$tmp"
}
trap cleanup EXIT
trap 'echo "test_curl_scripts.sh: a step failed at line $LINENO" >&2' ERR

# start_server NAME [ARGS...]: starts one server, sets $url to its address.
start_server() {
  local name=$1
  shift
  env -u CAST_TOKEN "$server" --host 127.0.0.1 --port 0 --data-dir "$tmp/$name-data" "$@" \
    >"$tmp/$name.out" 2>"$tmp/$name.err" &
  pids+=($!)
  local line="" tries=0
  while [[ -z "$line" ]]; do
    line=$(grep -m1 '^cast-server: listening on ' "$tmp/$name.out" || true)
    tries=$((tries + 1))
    if [[ $tries -gt 300 ]] || ! kill -0 "${pids[-1]}" 2>/dev/null; then
      echo "cast-server did not start: $(cat "$tmp/$name.err")" >&2
      exit 1
    fi
    [[ -n "$line" ]] || sleep 0.1
  done
  url=${line#cast-server: listening on }
}

passed=0
failed=0
check() {  # check NAME COMMAND...: runs the command, counts the result
  local name=$1
  shift
  if "$@" >"$tmp/out" 2>"$tmp/err"; then
    echo "ok - $name"
    passed=$((passed + 1))
  else
    echo "not ok - $name"
    sed 's/^/#   /' "$tmp/out" "$tmp/err" | head -20
    failed=$((failed + 1))
  fi
}

# expect PYTHON_EXPRESSION < JSON: the expression over `d` (the JSON) must be true.
expect() {
  python3 -c 'import json, sys
d = json.load(sys.stdin)
sys.exit(0 if eval(sys.argv[1]) else "expected " + sys.argv[1] + ", got " + json.dumps(d)[:400])' "$1"
}
field() { python3 -c 'import json, sys; print(json.load(sys.stdin)[sys.argv[1]])' "$1"; }
run() {  # run SCRIPT [ARGS...] CONDITION: the script's JSON output must satisfy CONDITION
  local condition=${*: -1}
  "${@:1:$#-1}" >"$tmp/json"
  expect "$condition" <"$tmp/json"
}
last_line() {  # last_line FILE CONDITION: the file's last line (JSON) must satisfy CONDITION
  tail -1 "$1" | expect "$2"
}
fails() { ! "$@"; }  # fails COMMAND...: the command must fail

# The small scene: the example's fence (far from the robots) with a coarse field.
python3 - "$repo" "$tmp" <<'EOF'
import json, os, sys
repo, tmp = sys.argv[1:]
example = os.path.join(repo, "examples", "post_and_lintel")
fence = json.load(open(os.path.join(example, "meshes", "fence.json")))
frame = {"dtype": "compas.geometry/Frame",
         "data": {"point": [6.5, 5.6, 0.0], "xaxis": [1, 0, 0], "yaxis": [0, 1, 0]}}
scene = {"robot": "bar_lab", "objects": [{"id": "fence", "mesh": fence, "frame": frame}],
         "field": {"cell_m": 0.05}}
json.dump(scene, open(os.path.join(tmp, "scene.json"), "w"))
assembly = json.load(open(os.path.join(example, "assembly.json")))
small = dict(scene, start=assembly["start"], options=assembly["options"],
             steps=[{"name": "reach", "maneuvers": assembly["steps"][0]["maneuvers"][:1]}])
json.dump(small, open(os.path.join(tmp, "assembly.json"), "w"))
EOF

start_server plain
export CAST_URL=$url
unset CAST_TOKEN

check "health.sh" run "$curl_dir/health.sh" 'd["status"] == "ok"'
check "version.sh" run "$curl_dir/version.sh" '"version" in d'
check "robots.sh" run "$curl_dir/robots.sh" 'd["robots"][0]["dof"] == 18'
check "robot.sh" run "$curl_dir/robot.sh" 'len(d["joints"]) == 18'
check "spheres.sh" run "$curl_dir/spheres.sh" 'len(d["spheres"]) > 0'
check "cable.sh" run "$curl_dir/cable.sh" \
  'len(d["cables"]) == 4 and all(c["model"] == "envelope" or c["branches"] for c in d["cables"])'
"$curl_dir/metrics.sh" >"$tmp/metrics"
check "metrics.sh" grep -q cast_http_requests_total "$tmp/metrics"

"$curl_dir/create_scene.sh" "$tmp/scene.json" >"$tmp/scene"
scene_id=$(field id <"$tmp/scene")
check "create_scene.sh" expect 'd["revision"] == 1 and d["id"].startswith("s_")' <"$tmp/scene"
check "add_object.sh" run "$curl_dir/add_object.sh" "$scene_id" 'd["revision"] == 2'
check "get_scene.sh" run "$curl_dir/get_scene.sh" "$scene_id" 2 \
  'sorted(o["id"] for o in d["objects"]) == ["crate", "fence"]'
check "remove_object.sh" run "$curl_dir/remove_object.sh" "$scene_id" crate 'd["revision"] == 3'
check "get_scene.sh at revision 1" run "$curl_dir/get_scene.sh" "$scene_id" 1 \
  '[o["id"] for o in d["objects"]] == ["fence"]'
check "scenes.sh" run "$curl_dir/scenes.sh" "\"$scene_id\" in [s[\"id\"] for s in d[\"scenes\"]]"

"$curl_dir/plan.sh" "$scene_id" >"$tmp/plan"
plan_id=$(field id <"$tmp/plan")
check "plan.sh" expect 'd["status"] == "succeeded"' <"$tmp/plan"
check "get_plan.sh" run "$curl_dir/get_plan.sh" "$plan_id" 'd["status"] == "succeeded"'
check "trajectory.sh compas_fab" run "$curl_dir/trajectory.sh" "$plan_id" \
  'd["dtype"] == "compas_fab.robots/JointTrajectory" and len(d["data"]["points"]) > 1'
check "trajectory.sh compas_fab_0.28" run "$curl_dir/trajectory.sh" "$plan_id" compas_fab_0.28 \
  '"value" in d'
check "poses.sh at 0 and 0.5 s" run "$curl_dir/poses.sh" "$plan_id" 0,0.5 robot1_tool0 \
  'len(d["poses"]) == 2 and list(d["poses"][1]["links"]) == ["robot1_tool0"]'
check "trajectory.sh rrc 10 Hz" run "$curl_dir/trajectory.sh" "$plan_id" rrc 10 \
  'd["robots"]["robot1"]["instructions"][-1]["zone"] == "FINE"'
"$curl_dir/trajectory.sh" "$plan_id" csv >"$tmp/csv"
check "trajectory.sh csv" grep -q '^t,' "$tmp/csv"

"$curl_dir/execute.sh" "$plan_id" >"$tmp/execution"
execution_id=$(field execution <"$tmp/execution")
check "execute.sh" expect 'd["remainder"]["revision"] == 1' <"$tmp/execution"
python3 -c 'import json,sys; d=json.load(sys.stdin)["remainder"]["trajectory"]["data"]["points"][5]
print("%.9f" % (d["time_from_start"]["secs"] + 1e-9 * d["time_from_start"]["nsecs"]),
      ",".join(repr(v) for v in d["joint_values"]))' <"$tmp/execution" >"$tmp/point"
read -r t_point q_point <"$tmp/point"
check "measure.sh" run "$curl_dir/measure.sh" "$execution_id" "$t_point" "$q_point" \
  'd["batch"] == 1 and "remainder" in d'
check "measure.sh at the same time fails (409)" fails "$curl_dir/measure.sh" "$execution_id" \
  "$t_point" "$q_point"
check "execution.sh" run "$curl_dir/execution.sh" "$execution_id" 'd["batches"] == 1'
check "execution.sh end" run "$curl_dir/execution.sh" "$execution_id" end \
  'd["state"] == "ended"'
"$curl_dir/execution.sh" "$execution_id" events >"$tmp/execution_events"
check "execution.sh events of an ended execution" grep -q '^event: ended' "$tmp/execution_events"

"$curl_dir/plan_async.sh" "$scene_id" >"$tmp/async"
check "plan_async.sh: events end with done" grep -q '^event: done' "$tmp/async"
check "plan_async.sh: the job succeeded" last_line "$tmp/async" 'd["state"] == "succeeded"'
job_id=$(head -1 "$tmp/async" | field job)
check "job.sh" run "$curl_dir/job.sh" "$job_id" 'd["state"] == "succeeded"'
check "cancel.sh of a finished job fails (409)" fails "$curl_dir/cancel.sh" "$job_id"
check "plan.sh on an unknown scene fails" fails "$curl_dir/plan.sh" s_unknown

"$curl_dir/assembly.sh" "$tmp/assembly.json" >"$tmp/assembly"
check "assembly.sh" last_line "$tmp/assembly" 'd["state"] == "succeeded"'

# A cell of compas_fab's robot library, where this machine has it (CAST_ROBOT_LIBRARY or
# ../shared/robots), uploaded and fitted.
library=${CAST_ROBOT_LIBRARY:-$repo/../shared/robots}
if [[ -d "$library/abb_irb4600_40_255" ]]; then
  abb=$library/abb_irb4600_40_255
  "$curl_dir/create_robot.sh" "$abb/urdf/robot_description.urdf" \
    "$abb/robot_description_semantic.srdf" lab_abb >"$tmp/robot"
  check "create_robot.sh" expect 'd["robot"]["id"] == "lab_abb" and d["robot"]["dof"] == 6' \
    <"$tmp/robot"
  robot_job=$(field job <"$tmp/robot")
  "$curl_dir/events.sh" "$robot_job" >"$tmp/robot_events"
  check "create_robot.sh: its fit's events end with done" grep -q '^event: done' \
    "$tmp/robot_events"
  check "create_robot.sh: its fit succeeds" run "$curl_dir/job.sh" "$robot_job" \
    'd["state"] == "succeeded" and d["kind"] == "robot" and d["robot"] == "lab_abb"'
  check "robot.sh of the uploaded cell" run "$curl_dir/robot.sh" lab_abb 'd["state"] == "ready"'
else
  echo "ok - create_robot.sh # SKIP no robot library at $library"
fi

start_server token --token s3cret
export CAST_URL=$url
check "robots.sh without CAST_TOKEN is refused" fails "$curl_dir/robots.sh"
check "robots.sh with CAST_TOKEN" env CAST_TOKEN=s3cret "$curl_dir/robots.sh"

echo "$passed passed, $failed failed"
[[ $failed -eq 0 ]]

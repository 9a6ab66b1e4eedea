#!/usr/bin/env bash
# POST /v1/robots -> 202 {"robot": {"id", "dof", "groups", "state": "fitting", "warnings"}, "job"}
# Uploads a cell: its URDF, its SRDF (optional) and every mesh file the URDF names, found as
# compas_robots finds them (package://NAME/... in a folder NAME next to the URDF or up to two
# levels above it; relative names against the URDF's folder). The body is built by the Python
# client's robot_upload (stdlib only). Follow the fit with job.sh or events.sh.
# Usage: create_robot.sh URDF [SRDF] [ID]
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 URDF [SRDF] [ID]" >&2; exit 2; }
python3 - "$(dirname "$0")/../python" "$@" <<'PY' | cast_post /v1/robots -
import json
import sys
sys.path.insert(0, sys.argv[1])
from cast_client import robot_upload
args = sys.argv[2:] + [None, None]
json.dump(robot_upload(args[0], args[1] or None, robot_id=args[2] or None), sys.stdout)
PY
echo

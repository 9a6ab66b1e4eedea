#!/usr/bin/env bash
# POST /v1/plans (sync) -> 200 {"id": "p_...", "status": "succeeded", "trajectory", ...}, or 422
# {"id", "status": "failed", "error"} when planning failed (the script then exits 22).
# Usage: plan.sh SCENE_ID [PLAN_JSON]   (default: examples/post_and_lintel/plan.json's start,
#        goal and options, planned in the stored scene SCENE_ID)
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 SCENE_ID [PLAN_JSON]" >&2; exit 2; }
python3 "$(dirname "$0")/plan_body.py" "$@" | cast_post /v1/plans -
echo

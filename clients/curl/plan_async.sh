#!/usr/bin/env bash
# POST /v1/plans with "async": true -> 202 {"job", "plan"}; then follows the job's events until
# "done" and prints the final job (GET /v1/jobs/{id}). Fetch the result with
# trajectory.sh PLAN_ID.
# Usage: plan_async.sh SCENE_ID [PLAN_JSON]
set -euo pipefail
here=$(dirname "$0")
source "$here/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 SCENE_ID [PLAN_JSON]" >&2; exit 2; }
submitted=$(python3 "$here/plan_body.py" "$@" --async | cast_post /v1/plans -)
echo "$submitted"
job=$(json_get job <<<"$submitted")
"$here/events.sh" "$job"
"$here/job.sh" "$job"

#!/usr/bin/env bash
# DELETE /v1/jobs/{id} -> the job: "cancelled" at once when queued; a running job stops at the
# planner's next check (see job.sh); a finished job -> 409.
# Usage: cancel.sh JOB_ID
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 JOB_ID" >&2; exit 2; }
cast_curl "/v1/jobs/$1" -X DELETE
echo

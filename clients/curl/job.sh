#!/usr/bin/env bash
# GET /v1/jobs/{id} -> {"id", "kind", "state", "progress": {"stage", "fraction"}, "plan"|"assembly"}
# Usage: job.sh JOB_ID
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 JOB_ID" >&2; exit 2; }
cast_curl "/v1/jobs/$1"
echo

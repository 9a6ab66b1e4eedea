#!/usr/bin/env bash
# GET /v1/plans/{id} -> the plan's latest revision (the sync answer of plan.sh)
# Usage: get_plan.sh PLAN_ID
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 PLAN_ID" >&2; exit 2; }
cast_curl "/v1/plans/$1"
echo

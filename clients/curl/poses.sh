#!/usr/bin/env bash
# GET /v1/plans/{id}/poses?t=...&links=...: the robot posed at those times (world frame, m).
# Usage: poses.sh PLAN_ID [TIMES (default 0)] [LINKS (comma-separated; default every link)]
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 PLAN_ID [T1,T2,...] [LINK,...]" >&2; exit 2; }
cast_curl "/v1/plans/$1/poses?t=${2:-0}${3:+&links=$3}"
echo

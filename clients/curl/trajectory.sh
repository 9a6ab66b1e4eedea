#!/usr/bin/env bash
# GET /v1/plans/{id}/trajectory?format=...&rate_hz=...
#   compas_fab   compas 2.x JointTrajectory {"dtype", "data"} (default)
#   compas_fab_0.28  compas 1.x envelope {"dtype", "value"} for compas_fab <= 0.28
#                (compas_fab1, its old name, is accepted too)
#   rrc          {"robots": {"robot1": {"namespace", "instructions": [MoveToJoints...]}, ...}}
#   csv          t, <joint names...>
# Usage: trajectory.sh PLAN_ID [FORMAT] [RATE_HZ]
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 PLAN_ID [compas_fab|compas_fab_0.28|rrc|csv] [RATE_HZ]" >&2; exit 2; }
cast_curl "/v1/plans/$1/trajectory?format=${2:-compas_fab}${3:+&rate_hz=$3}"
echo

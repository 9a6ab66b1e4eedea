#!/usr/bin/env bash
# POST /v1/plans/{id}/executions -> {"execution": "e_…", "remainder": {...}}: starts executing a
# plan; the plan's trajectory is the first remainder (see measure.sh, execution.sh).
# Usage: execute.sh PLAN_ID [compas_fab|compas_fab_0.28|rrc]
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 PLAN_ID [FORMAT]" >&2; exit 2; }
echo '{}' | cast_post "/v1/plans/$1/executions?format=${2:-compas_fab}" -
echo

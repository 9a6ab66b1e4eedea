#!/usr/bin/env bash
# POST /v1/executions/{id}/measurements: one measurement or a batch (API.md "Executions") -> the
# update, with the re-planned remainder to execute from its start_s. Times must increase (409),
# and a measurement far from the plan is refused (422).
# Usage: measure.sh EXECUTION_ID T V1,...,V18   (one measurement of every joint at time T)
#        measure.sh EXECUTION_ID BATCH_JSON     (a file, or - for stdin)
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 2 ]] || { echo "usage: $0 EXECUTION_ID (T V1,...,V18 | BATCH_JSON)" >&2; exit 2; }
if [[ $# -ge 3 ]]; then
  printf '{"measurements": [{"t": %s, "joint_values": [%s]}]}' "$2" "$3" |
    cast_post "/v1/executions/$1/measurements" -
else
  cast_post "/v1/executions/$1/measurements" "$2"
fi
echo

#!/usr/bin/env bash
# GET /v1/executions/{id} (its state, batches, remainder and estimate), or with "end" DELETE it.
# Usage: execution.sh EXECUTION_ID [end]
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 EXECUTION_ID [end]" >&2; exit 2; }
if [[ "${2:-}" == end ]]; then
  cast_curl "/v1/executions/$1" -X DELETE
else
  cast_curl "/v1/executions/$1"
fi
echo

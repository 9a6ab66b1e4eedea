#!/usr/bin/env bash
# GET /v1/executions/{id} (its state, batches, remainder, certificate and estimate); with
# "events" its server-sent events (until it ends); with "end" DELETE it.
# Usage: execution.sh EXECUTION_ID [events|end]
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 EXECUTION_ID [events|end]" >&2; exit 2; }
if [[ "${2:-}" == end ]]; then
  cast_curl "/v1/executions/$1" -X DELETE
elif [[ "${2:-}" == events ]]; then
  cast_curl "/v1/executions/$1/events" -N -H 'Accept: text/event-stream'
else
  cast_curl "/v1/executions/$1"
fi
echo

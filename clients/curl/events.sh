#!/usr/bin/env bash
# GET /v1/jobs/{id}/events: server-sent events, "event: progress" on each change, then
# "event: done"; the stream closes after it.
# Usage: events.sh JOB_ID
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 JOB_ID" >&2; exit 2; }
cast_curl "/v1/jobs/$1/events" -N -H 'Accept: text/event-stream'

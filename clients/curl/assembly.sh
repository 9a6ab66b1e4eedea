#!/usr/bin/env bash
# POST /v1/assemblies -> 202 {"job", "assembly"}; follows the job's events, then prints
# GET /v1/assemblies/{id} (the per-maneuver results; each maneuver's "plan" has a trajectory).
# Usage: assembly.sh [ASSEMBLY_JSON]   (default examples/post_and_lintel/assembly.json: the
#        whole post-and-lintel build, about 30 s on 2 cores)
set -euo pipefail
here=$(dirname "$0")
source "$here/common.sh"
submitted=$(cast_post /v1/assemblies "${1:-$CAST_EXAMPLES/assembly.json}")
echo "$submitted"
"$here/events.sh" "$(json_get job <<<"$submitted")"
cast_curl "/v1/assemblies/$(json_get assembly <<<"$submitted")"
echo

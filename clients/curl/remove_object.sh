#!/usr/bin/env bash
# DELETE /v1/scenes/{id}/objects/{object_id} -> {"id", "revision": r+1, "objects", "field"}
# Usage: remove_object.sh SCENE_ID [OBJECT_ID]   (default crate, what add_object.sh adds)
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 SCENE_ID [OBJECT_ID]" >&2; exit 2; }
cast_curl "/v1/scenes/$1/objects/${2:-crate}" -X DELETE
echo

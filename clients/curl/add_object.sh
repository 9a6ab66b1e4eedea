#!/usr/bin/env bash
# POST /v1/scenes/{id}/objects -> {"id", "revision": r+1, "objects", "field": {"update_ms"}}
# Usage: add_object.sh SCENE_ID [OBJECTS_JSON]
# OBJECTS_JSON is {"objects": [...]}; the default adds "crate", a 0.3 m COMPAS Box on the floor.
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 SCENE_ID [OBJECTS_JSON]" >&2; exit 2; }
if [[ $# -ge 2 ]]; then
  cast_post "/v1/scenes/$1/objects" "$2"
else
  cast_post "/v1/scenes/$1/objects" - <<'JSON'
{"objects": [{"id": "crate", "mesh": {"dtype": "compas.geometry/Box", "data": {
  "frame": {"point": [5.0, 0.8, 0.15], "xaxis": [1, 0, 0], "yaxis": [0, 1, 0]},
  "xsize": 0.3, "ysize": 0.3, "zsize": 0.3}}}]}
JSON
fi
echo

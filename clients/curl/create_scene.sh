#!/usr/bin/env bash
# POST /v1/scenes -> 201 {"id": "s_...", "revision": 1, "objects", "field"}
# Usage: create_scene.sh [SCENE_JSON]   (default examples/post_and_lintel/scene.json)
# Keep the id: id=$(create_scene.sh | python3 -c 'import json,sys; print(json.load(sys.stdin)["id"])')
set -euo pipefail
source "$(dirname "$0")/common.sh"
cast_post /v1/scenes "${1:-$CAST_EXAMPLES/scene.json}"
echo

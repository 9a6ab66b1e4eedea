#!/usr/bin/env bash
# GET /v1/scenes/{id}[?revision=r] ->
#   {"id", "robot", "revision", "latest_revision", "objects", "field"}
# Usage: get_scene.sh SCENE_ID [REVISION]
set -euo pipefail
source "$(dirname "$0")/common.sh"
[[ $# -ge 1 ]] || { echo "usage: $0 SCENE_ID [REVISION]" >&2; exit 2; }
cast_curl "/v1/scenes/$1${2:+?revision=$2}"
echo

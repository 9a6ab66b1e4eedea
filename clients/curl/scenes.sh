#!/usr/bin/env bash
# GET /v1/scenes -> {"scenes": [{"id", "robot", "revision"}]}
# Usage: scenes.sh
set -euo pipefail
source "$(dirname "$0")/common.sh"
cast_curl /v1/scenes
echo

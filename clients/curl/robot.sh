#!/usr/bin/env bash
# GET /v1/robots/{id} -> {"id", "dof", "joints", "groups", "links", "tools", "state", "fit", "warnings", "spheres": {"count"}}
# Usage: robot.sh [ROBOT_ID]      (default bar_lab)
set -euo pipefail
source "$(dirname "$0")/common.sh"
cast_curl "/v1/robots/${1:-bar_lab}"
echo

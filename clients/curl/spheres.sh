#!/usr/bin/env bash
# GET /v1/robots/{id}/spheres?joint_values=... -> {"spheres": [{"link", "center", "radius"}]}
# in the world frame at that configuration (all 18 joints, stacked order).
# Usage: spheres.sh [ROBOT_ID] [V1,...,V18]   (default: bar_lab at the example's start)
set -euo pipefail
source "$(dirname "$0")/common.sh"
values=${2:-4.0,2.0,1.0,0.0,0.3,-0.4,0.0,-1.4708,0.0,9.0,3.0,1.0,0.0,0.3,-0.4,0.0,-1.4708,0.0}
cast_curl "/v1/robots/${1:-bar_lab}/spheres?joint_values=$values"
echo

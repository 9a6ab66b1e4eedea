#!/usr/bin/env bash
# GET /v1/robots/{id}/cable?joint_values=... -> {"joint_values", "cables": [...]}: every cable of
# the robot at that configuration (all 18 joints, stacked order), world frame, metres: each
# learned curve's branches as points from one attachment to the other, each envelope's spheres.
# Usage: cable.sh [ROBOT_ID] [V1,...,V18]   (default: bar_lab at the example's start)
set -euo pipefail
source "$(dirname "$0")/common.sh"
values=${2:-4.0,2.0,1.0,0.0,0.3,-0.4,0.0,-1.4708,0.0,9.0,3.0,1.0,0.0,0.3,-0.4,0.0,-1.4708,0.0}
cast_curl "/v1/robots/${1:-bar_lab}/cable?joint_values=$values"
echo

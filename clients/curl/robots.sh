#!/usr/bin/env bash
# GET /v1/robots -> {"robots": [{"id", "dof", "groups"}]}
# Usage: robots.sh
set -euo pipefail
source "$(dirname "$0")/common.sh"
cast_curl /v1/robots
echo

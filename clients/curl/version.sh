#!/usr/bin/env bash
# GET /v1/version -> {"version"}
# Usage: version.sh
set -euo pipefail
source "$(dirname "$0")/common.sh"
cast_curl /v1/version
echo

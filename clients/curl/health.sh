#!/usr/bin/env bash
# GET /v1/health -> {"status": "ok", "version", "uptime_s"} (open without a token)
# Usage: health.sh
set -euo pipefail
source "$(dirname "$0")/common.sh"
cast_curl /v1/health
echo

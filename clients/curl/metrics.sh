#!/usr/bin/env bash
# GET /metrics -> Prometheus text (requests, latencies, queue length, plans by status)
# Usage: metrics.sh
set -euo pipefail
source "$(dirname "$0")/common.sh"
cast_curl /metrics

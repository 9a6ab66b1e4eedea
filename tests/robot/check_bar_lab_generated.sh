#!/usr/bin/env bash
# Regenerates bar_lab into a temporary folder and compares it with the committed files (the
# cable models and envelopes are trained and built by `cast cable`, not generated: left out).
set -euo pipefail
dir=$1
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
python3 "$dir/generate.py" "$out"
diff -r --exclude=generate.py --exclude=__pycache__ --exclude='*.cable' --exclude='*.envelope' \
  "$dir" "$out"
echo "bar_lab files match generate.py"

#!/usr/bin/env bash
# Regenerates bar_lab into a temporary folder and compares it with the committed files.
set -euo pipefail
dir=$1
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
python3 "$dir/generate.py" "$out"
diff -r --exclude=generate.py --exclude=__pycache__ "$dir" "$out"
echo "bar_lab files match generate.py"

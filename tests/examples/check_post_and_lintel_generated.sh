#!/usr/bin/env bash
# Regenerates the post-and-lintel example into a temporary folder and compares it with the
# committed files (meshes/post_and_lintel and examples/post_and_lintel).
set -euo pipefail
root=$1
out=$(mktemp -d)
trap 'rm -rf "$out"' EXIT
python3 "$root/examples/post_and_lintel/generate.py" "$out"
diff -r "$root/meshes/post_and_lintel" "$out/meshes/post_and_lintel"
diff -r --exclude=generate.py --exclude=README.md --exclude=__pycache__ \
  "$root/examples/post_and_lintel" "$out/examples/post_and_lintel"
echo "post_and_lintel files match generate.py"

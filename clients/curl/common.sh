# shellcheck shell=bash disable=SC2034
# Sourced by every script in clients/curl: the server, the token and three small helpers.
#   CAST_URL    the server (default http://127.0.0.1:8080)
#   CAST_TOKEN  the bearer token of a server started with --token (sent when set)
# JSON is handled with python3 (stdlib only), which CAST needs anyway; jq is not required.

CAST_URL=${CAST_URL:-http://127.0.0.1:8080}
CAST_URL=${CAST_URL%/}
CAST_EXAMPLES=$(cd "$(dirname "${BASH_SOURCE[0]}")/../../examples/post_and_lintel" && pwd)

cast_auth=()
if [[ -n "${CAST_TOKEN:-}" ]]; then cast_auth=(-H "Authorization: Bearer $CAST_TOKEN"); fi

# cast_curl PATH [CURL ARGS...]: one request; prints the body, fails (exit 22) on a non-2xx
# answer after printing its error body.
cast_curl() {
  local path=$1
  shift
  curl -sS --fail-with-body ${cast_auth[@]+"${cast_auth[@]}"} "$@" "$CAST_URL$path"
}

# cast_post PATH FILE|-: POST a JSON body from a file or stdin (curl sends its Content-Length).
cast_post() {
  cast_curl "$1" -H 'Content-Type: application/json' --data-binary "@$2"
}

# json_get KEY < JSON: prints one top-level field of the JSON on stdin.
json_get() {
  python3 -c 'import json, sys; print(json.load(sys.stdin)[sys.argv[1]])' "$1"
}

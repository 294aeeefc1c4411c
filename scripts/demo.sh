#!/usr/bin/env bash
# The main job end to end: start shape-server on a fresh SQLite database, ingest a labelled
# data set, train a vocabulary, query one shape by id and one by mesh, evaluate through the
# server, and stop the server with SIGTERM.
# Usage: scripts/demo.sh [DATASET] [BUILD_DIR]   (defaults: ../shared/data/shrec11-simplified, build)
set -euo pipefail
cd "$(dirname "$0")/.."
DATASET=${1:-../shared/data/shrec11-simplified}
BUILD=${2:-build}
if [ ! -d "$DATASET" ]; then
  echo "demo: data set folder '$DATASET' not found (give its path as the first argument)" >&2
  exit 2
fi
WORK=$(mktemp -d)
trap 'kill $SERVER 2>/dev/null || true; rm -rf "$WORK"' EXIT
"$BUILD/server/shape-server" --db "$WORK/shapes.db" --listen 127.0.0.1:0 --port-file "$WORK/port" &
SERVER=$!
for _ in $(seq 100); do [ -s "$WORK/port" ] && break; sleep 0.1; done
ADDR=127.0.0.1:$(cat "$WORK/port")
CLIENT="$BUILD/client/shape-client --server $ADDR"
echo "== ingest"; $CLIENT ingest "$DATASET" --jobs 2
echo "== train";  $CLIENT train
echo "== query by id 1"; $CLIENT query --id 1 -k 5
FIRST=$(find "$DATASET" -type f \( -name '*.off' -o -name '*.obj' -o -name '*.ply' -o -name '*.stl' \) | sort | sed -n 1p)  # sed reads all (head would SIGPIPE sort under pipefail)
echo "== query by mesh $FIRST"; $CLIENT query "$FIRST" -k 5
echo "== evaluate through the server"; $CLIENT evaluate "$DATASET" --plot pr.svg
echo "== stats"; $CLIENT stats
kill -TERM $SERVER; wait $SERVER

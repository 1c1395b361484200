#!/bin/bash
# Screenshot of a real run in Foxglove Studio 1.48 (open source), headless, offline.
# usage: docs/foxglove_screenshot/make.sh OUT.png [CASE.yaml] (from the repository's root,
# after the setup steps in docs/foxglove_screenshot/README.md; VIEWER: the npm folder).
set -eu
OUT=$(realpath -m "$1"); CASE=${2:-config/cases/case1.yaml}
HERE=$(cd "$(dirname "$0")" && pwd); VIEWER=${VIEWER:-/tmp/foxglove-viewer}
PORT=${PORT:-18766}; HTTP_PORT=${HTTP_PORT:-18000}
mkdir -p "$(dirname "$OUT")" "$VIEWER/www" && cd "$VIEWER/www"
cp "$HERE/index.html" "$HERE/main.js" . && cp "$HERE/shot.js" "$VIEWER/" && cp "$HERE/../../config/foxglove/dualfuel.json" .
ln -sfn "$VIEWER/node_modules/@foxglove/studio-base/assets" assets
cp "$VIEWER/node_modules/react/umd/react.production.min.js" \
   "$VIEWER/node_modules/react-dom/umd/react-dom.production.min.js" .
cd "$HERE/../.."
python3 -m http.server "$HTTP_PORT" --bind 127.0.0.1 --directory "$VIEWER/www" > "$VIEWER/http.log" 2>&1 &
HTTP=$!
.venv/bin/dualfuel live --port "$PORT" > "$VIEWER/live.log" 2>&1 &
LIVE=$!
until grep -q "serving ws://" "$VIEWER/live.log"; do
  kill -0 $LIVE 2>/dev/null || { echo "dualfuel live ended: $VIEWER/live.log" >&2; kill $HTTP; exit 1; }
  sleep 0.5
done
rm -f "$OUT.ready"
(cd "$VIEWER" && node "$VIEWER/shot.js" \
  "http://127.0.0.1:$HTTP_PORT/index.html?ds=foxglove-websocket&ds.url=ws://127.0.0.1:$PORT" \
  "$OUT" 200 > "$VIEWER/shot.log" 2>&1) &
SHOT=$!
until [ -f "$OUT.ready" ]; do   # the viewer is up and connected
  kill -0 $SHOT 2>/dev/null || { echo "the viewer ended: $VIEWER/shot.log" >&2; kill $HTTP; kill -INT $LIVE; exit 1; }
  sleep 1
done
: > "$VIEWER/run.log"
.venv/bin/python "$HERE/setparam.py" "$PORT" 1.0 120 "$VIEWER/run.log" > "$VIEWER/setparam.log" 2>&1 &
SETPARAM=$!
.venv/bin/dualfuel run "$CASE" --realtime --out "$VIEWER/run" > "$VIEWER/run.log" 2>&1
wait $SHOT || true
kill $SETPARAM 2>/dev/null || true   # a run shorter than 120 cycles: it would wait forever
kill $HTTP; kill -INT $LIVE; wait $LIVE || true
echo "screenshots: ${OUT%.png}_<i>.png every 5 s (the run: $VIEWER/run.log)"

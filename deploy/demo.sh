#!/usr/bin/env bash
# Installs what is missing, builds, and starts fluocast with the built-in demo dataset on
# http://127.0.0.1:8080 (Ctrl+C stops it). Run from anywhere: ./deploy/demo.sh
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

fc_install_packages
fc_build_web_client
# Tests are only built by test.sh; keep a tree configured with tests as it is.
if grep -q '^FLUOCAST_BUILD_TESTS:BOOL=ON$' "$FLUOCAST_BUILD_DIR/CMakeCache.txt" 2>/dev/null; then
  fc_build_server ON
else
  fc_build_server OFF
fi

port="${FLUOCAST_PORT:-8080}"
fc_log "open http://127.0.0.1:$port in a browser"
echo "http://127.0.0.1:$port"
exec "$FLUOCAST_BUILD_DIR/bin/fluocast" serve --demo --port "$port" --bind 127.0.0.1 --web-root "$FLUOCAST_ROOT/web-client/dist"

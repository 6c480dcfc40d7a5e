#!/usr/bin/env bash
# Installs what is missing, builds everything with tests, then runs every test: the C++ suites
# through ctest (all labels except `bench`), one short run of every benchmark (`ctest -L bench`,
# JSON in build/bench/), the web client's Vitest specs, and the Playwright browser tests
# against the real server. Exits non-zero on any failure. Run from anywhere: ./deploy/test.sh
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

fc_install_packages
fc_build_web_client
fc_build_server ON
fc_npm_ci "$FLUOCAST_ROOT/tests/e2e"

failures=()

fc_log "C++ tests (ctest -LE bench)"
ctest --test-dir "$FLUOCAST_BUILD_DIR" --output-on-failure -j2 -LE bench --timeout 600 || failures+=("ctest")

# Benchmarks measure rather than pass or fail, but each one is a short bounded run of real code:
# run them once so they cannot rot, and keep their JSON (build/bench/*.json) as CI artifacts.
fc_log "benchmarks, short runs (ctest -L bench; JSON in build/bench/)"
ctest --test-dir "$FLUOCAST_BUILD_DIR" --output-on-failure -L bench --timeout 300 || failures+=("bench")

fc_log "web client unit tests (vitest)"
(cd "$FLUOCAST_ROOT/web-client" && npm test --silent) || failures+=("vitest")

fc_log "browser tests (playwright + chromium)"
(cd "$FLUOCAST_ROOT/tests/e2e" &&
  FLUOCAST_BIN="$FLUOCAST_BUILD_DIR/bin/fluocast" FLUOCAST_E2E_OUT="$FLUOCAST_BUILD_DIR/e2e" \
    timeout 1200 npm test --silent) || failures+=("e2e")

if [ "${#failures[@]}" -ne 0 ]; then
  fc_log "FAILED: ${failures[*]}"
  exit 1
fi
fc_log "all tests passed (screenshots in ${FLUOCAST_BUILD_DIR#"$FLUOCAST_ROOT"/}/e2e)"

#!/usr/bin/env bash
# Installs what is missing, builds everything with tests, then runs every test: the C++ suites
# through ctest (all labels except `bench`), one short run of every benchmark (`ctest -L bench`,
# JSON in build/bench/), the libFuzzer targets briefly when clang is present, the web client's
# Vitest specs, and the Playwright browser tests against the real server. Exits non-zero on any
# failure. Run from anywhere: ./deploy/test.sh
set -euo pipefail
source "$(dirname "${BASH_SOURCE[0]}")/lib.sh"

fc_install_packages
fc_install_bench_packages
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

# libFuzzer targets (clang only): a separate instrumented build of the readers next to the main
# one; each fuzzer runs ~10 s from its seed corpus, bounded by the ctest timeout.
if command -v clang++ >/dev/null 2>&1 && command -v clang >/dev/null 2>&1; then
  fc_log "fuzzers, short runs (clang, ${FLUOCAST_BUILD_DIR#"$FLUOCAST_ROOT"/}-fuzz)"
  fuzz_dir="$FLUOCAST_BUILD_DIR-fuzz"
  (cmake -S "$FLUOCAST_ROOT" -B "$fuzz_dir" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo "${FLUOCAST_DEBUG_FLAGS[@]}" \
      -DCMAKE_C_COMPILER=clang -DCMAKE_CXX_COMPILER=clang++ -DFLUOCAST_BUILD_TESTS=ON \
      -DFLUOCAST_BUILD_FUZZERS=ON -DFLUOCAST_FUZZ_SECONDS=10 \
      "-DCMAKE_CXX_FLAGS=-fsanitize=fuzzer-no-link,address" >/dev/null &&
    ninja -C "$fuzz_dir" -j"$FLUOCAST_JOBS" \
      $(ninja -C "$fuzz_dir" -t targets all | sed -n 's/^\(fuzz_[a-z_0-9]*\): phony$/\1/p' | sort -u) &&
    ctest --test-dir "$fuzz_dir" --output-on-failure -L fuzz --timeout 120) || failures+=("fuzz")
else
  fc_log "fuzzers skipped (no clang)"
fi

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

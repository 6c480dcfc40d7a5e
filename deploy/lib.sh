# Shared install and build steps for deploy/demo.sh and deploy/test.sh (source it, don't run it).
# Every step checks first and does nothing when its result is already there, so a second run is
# quick. Environment overrides: FLUOCAST_BUILD_DIR (default <repo>/build), FLUOCAST_JOBS
# (default: number of CPUs), FLUOCAST_BUILD_TYPE (default RelWithDebInfo).

FLUOCAST_ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
FLUOCAST_BUILD_DIR="${FLUOCAST_BUILD_DIR:-$FLUOCAST_ROOT/build}"
FLUOCAST_JOBS="${FLUOCAST_JOBS:-$(nproc 2>/dev/null || echo 2)}"
FLUOCAST_BUILD_TYPE="${FLUOCAST_BUILD_TYPE:-RelWithDebInfo}"
# Line tables only (-g1): backtraces and perf keep file:line, while compiles take ~25 % less time
# and objects a quarter of the space than with full -g (measured on session.cpp and a GL test).
# A developer who wants full debug info configures a build of their own.
FLUOCAST_DEBUG_FLAGS=(-DCMAKE_C_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG" -DCMAKE_CXX_FLAGS_RELWITHDEBINFO="-O2 -g1 -DNDEBUG")
export PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 # playwright-core drives Debian's chromium; never download one

# Each line says how long the script has run, so a CI log shows where its time went.
fc_log() { printf '\033[1m[fluocast +%dm%02ds]\033[0m %s\n' $((SECONDS / 60)) $((SECONDS % 60)) "$*" >&2; }
fc_die() { printf '\033[1;31m[fluocast] error:\033[0m %s\n' "$*" >&2; exit 1; }

fc_as_root() {
  if [ "$(id -u)" -eq 0 ]; then
    "$@"
  elif command -v sudo >/dev/null 2>&1; then
    sudo "$@"
  else
    fc_die "installing needs root or sudo: $*"
  fi
}

# The Debian packages of deploy/apt-packages.txt (or of the list file $1) that are not installed yet
# (one dpkg-query call).
fc_missing_apt_packages() {
  local wanted installed package
  mapfile -t wanted < <(sed -e 's/#.*//' -e 's/[[:space:]]//g' -e '/^$/d' "${1:-$FLUOCAST_ROOT/deploy/apt-packages.txt}")
  [ "${#wanted[@]}" -gt 0 ] || return 0
  installed="$(dpkg-query -W -f='${Package} ${db:Status-Abbrev}\n' "${wanted[@]}" 2>/dev/null | awk '$2 == "ii" {print $1}')"
  for package in "${wanted[@]}"; do
    grep -qxF "$package" <<<"$installed" || printf '%s\n' "$package"
  done
}

fc_install_packages() {
  command -v dpkg-query >/dev/null 2>&1 || fc_die "this script expects Debian 12 (dpkg/apt)"
  local missing
  mapfile -t missing < <(fc_missing_apt_packages)
  # Node and npm from Debian only when no npm is on PATH: a NodeSource nodejs already brings npm
  # and conflicts with Debian's npm package.
  if ! command -v npm >/dev/null 2>&1; then
    missing+=(nodejs npm)
  fi
  if [ "${#missing[@]}" -eq 0 ]; then
    fc_log "system packages: all present"
    return
  fi
  fc_log "installing: ${missing[*]}"
  fc_as_root apt-get update
  fc_as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}"
}

# Packages only the benchmarks use (deploy/apt-packages-bench.txt: VTK for the side-by-side render
# benchmark), installed by test.sh, not demo.sh. Not fatal: without them those benchmarks skip.
fc_install_bench_packages() {
  local missing
  mapfile -t missing < <(fc_missing_apt_packages "$FLUOCAST_ROOT/deploy/apt-packages-bench.txt")
  if [ "${#missing[@]}" -eq 0 ]; then
    fc_log "benchmark packages: all present"
    return
  fi
  fc_log "installing (benchmarks only): ${missing[*]}"
  if ! { fc_as_root apt-get update &&
         fc_as_root env DEBIAN_FRONTEND=noninteractive apt-get install -y --no-install-recommends "${missing[@]}"; }; then
    fc_log "could not install ${missing[*]}: the benchmarks that need them will be skipped"
  fi
}

# npm ci in $1 unless node_modules already matches its package-lock.json.
fc_npm_ci() {
  local dir="$1"
  local stamp="$dir/node_modules/.package-lock.json"
  if [ -f "$stamp" ] && [ ! "$dir/package-lock.json" -nt "$stamp" ]; then
    fc_log "npm packages in ${dir#"$FLUOCAST_ROOT"/}: up to date"
    return
  fi
  fc_log "npm ci in ${dir#"$FLUOCAST_ROOT"/}"
  (cd "$dir" && npm ci --no-audit --no-fund)
}

# Builds web-client/dist unless it is newer than every client source and the .proto.
fc_build_web_client() {
  local web="$FLUOCAST_ROOT/web-client"
  fc_npm_ci "$web"
  local built="$web/dist/index.html"
  if [ -f "$built" ] && [ -z "$(find "$web/src" "$web/index.html" "$web/package-lock.json" "$web/vite.config.ts" \
      "$web/tsconfig.json" "$web/scripts" "$FLUOCAST_ROOT/protocol" -newer "$built" \
      -not -path "$web/src/generated/*" -print -quit)" ]; then
    fc_log "web client: up to date"
    return
  fi
  fc_log "building the web client"
  (cd "$web" && npm run build)
}

# Configures (once) and builds the C++ tree with Ninja; ninja itself skips what is up to date.
# $1: ON to build the tests too (default OFF).
fc_build_server() {
  local tests="${1:-OFF}"
  local cache="$FLUOCAST_BUILD_DIR/CMakeCache.txt"
  if [ ! -f "$FLUOCAST_BUILD_DIR/build.ninja" ] || ! grep -q "^FLUOCAST_BUILD_TESTS:BOOL=$tests$" "$cache" 2>/dev/null; then
    fc_log "configuring $FLUOCAST_BUILD_DIR (tests $tests)"
    cmake -S "$FLUOCAST_ROOT" -B "$FLUOCAST_BUILD_DIR" -G Ninja \
      -DCMAKE_BUILD_TYPE="$FLUOCAST_BUILD_TYPE" "${FLUOCAST_DEBUG_FLAGS[@]}" -DFLUOCAST_BUILD_TESTS="$tests"
  fi
  fc_log "building (ninja -j$FLUOCAST_JOBS)"
  ninja -C "$FLUOCAST_BUILD_DIR" -j"$FLUOCAST_JOBS"
}

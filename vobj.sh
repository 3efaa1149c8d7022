#!/usr/bin/env bash
# VObjects entry point. ./vobj.sh demo | test | build | setup | sample-data | vobj ARGS... | viewer ARGS...
set -euo pipefail
root=$(cd "$(dirname "$0")" && pwd)
cd "$root"
preset=${VOBJ_PRESET:-release}
build="$root/build/$preset"

setup() { "$root/scripts/setup"; }
build() {  # build [TARGET...]: everything when no target is named
  setup
  if [ ! -f "$build/CMakeCache.txt" ]; then cmake --preset "$preset" >/dev/null; fi
  local targets=()
  for t in "$@"; do targets+=(--target "$t"); done
  cmake --build "$build" -j "$(nproc)" "${targets[@]}"
}
app_targets=(vobj vobj-phantoms vobj-viewer)
sample() { "$root/sample_data/prepare" "$build/bin"; }

cmd=${1:-help}
shift || true
case "$cmd" in
  setup) setup ;;
  build) build ;;
  sample-data) build "${app_targets[@]}"; sample ;;
  demo)
    build "${app_targets[@]}"
    sample
    "$root/scripts/demo" "$build/bin" "$@"
    ;;
  test)
    if [ -z "${VOBJ_PRESET:-}" ]; then
      # Every test: the suite in the release build, then the same suite under AddressSanitizer and
      # UndefinedBehaviorSanitizer (the dev preset). VOBJ_PRESET=NAME runs one build's suite.
      for p in release dev; do
        echo "== ./vobj.sh test: the $p build's suite"
        VOBJ_PRESET=$p "$root/vobj.sh" test "$@"
      done
      exit 0
    fi
    build
    sample
    cmake "$build" >/dev/null  # re-configure: some tests are added only when the phantoms exist
    export LSAN_OPTIONS=${LSAN_OPTIONS:-suppressions=$root/tests/lsan.supp}  # dev preset (ASan)
    # ctest runs nproc tests at once, each with nproc OpenMP threads: threads that spin at a
    # barrier while the thread they wait for is descheduled slow every test down several times
    # on a busy machine. Sleeping waits instead.
    export OMP_WAIT_POLICY=${OMP_WAIT_POLICY:-passive}
    # Tests write under the temporary folder with fixed names: one per build, so that suites run
    # at the same time from other clones or presets never share (and delete) each other's files.
    export TMPDIR="$build/tmp"
    mkdir -p "$TMPDIR"
    cd "$build"
    QT_QPA_PLATFORM=offscreen ctest --output-on-failure -j "$(nproc)" --timeout 900 "$@"
    ;;
  vobj) build vobj >/dev/null; exec "$build/bin/vobj" "$@" ;;
  viewer) build vobj-viewer >/dev/null; exec "$build/bin/vobj-viewer" "$@" ;;
  help|-h|--help)
    echo "usage: ./vobj.sh demo | test | build | setup | sample-data | vobj ARGS... | viewer ARGS..."
    ;;
  *) echo "vobj.sh: unknown command '$cmd' (try ./vobj.sh help)" >&2; exit 2 ;;
esac

#!/usr/bin/env bash
# VObjects entry point. ./vobj.sh demo | test | build | setup | vobj ARGS...
set -euo pipefail
root=$(cd "$(dirname "$0")" && pwd)
cd "$root"
preset=${VOBJ_PRESET:-release}
build="$root/build/$preset"

setup() { "$root/scripts/setup"; }
build() {
  setup
  if [ ! -f "$build/CMakeCache.txt" ]; then cmake --preset "$preset" >/dev/null; fi
  local jobs; jobs=$(nproc)
  cmake --build "$build" -j "$jobs"
}
sample() { "$root/sample_data/prepare" "$build/bin"; }

cmd=${1:-help}
shift || true
case "$cmd" in
  setup) setup ;;
  build) build ;;
  sample-data) build; sample ;;
  demo)
    build
    sample
    "$root/scripts/demo" "$build/bin" "$@"
    ;;
  test)
    build
    sample
    cd "$build"
    QT_QPA_PLATFORM=offscreen ctest --output-on-failure -j "$(nproc)" --timeout 900 "$@"
    ;;
  vobj) build >/dev/null; exec "$build/bin/vobj" "$@" ;;
  help|-h|--help)
    echo "usage: ./vobj.sh demo | test | build | setup | sample-data | vobj ARGS..."
    ;;
  *) echo "vobj.sh: unknown command '$cmd' (try ./vobj.sh help)" >&2; exit 2 ;;
esac

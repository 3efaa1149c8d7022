#!/bin/sh
# mpirun --oversubscribe -np 2 vobj animate SCENE: the two processes share the frames (each renders
# every second one) and the frames are byte for byte those of one process. Skipped (77) when
# mpirun or vobj's MPI support is missing. Usage: animate_mpi.sh VOBJ SCENE WORKDIR
set -eu
vobj=$1 scene=$2 work=$3
command -v mpirun >/dev/null || { echo "skip: no mpirun (Debian package openmpi-bin)"; exit 77; }
"$vobj" about | grep -q '^MPI: no' && { echo "skip: this vobj was built without MPI (libopenmpi-dev)"; exit 77; }
rm -rf "$work" && mkdir -p "$work"
"$vobj" animate "$scene" -o "$work/one" --stats "$work/one.json" -q
# Open MPI refuses root without these; it keeps its own allocations to the end (no leak checks).
export OMPI_ALLOW_RUN_AS_ROOT=1 OMPI_ALLOW_RUN_AS_ROOT_CONFIRM=1 OMPI_MCA_btl_vader_single_copy_mechanism=none
export ASAN_OPTIONS="${ASAN_OPTIONS:+$ASAN_OPTIONS:}detect_leaks=0"
mpirun --oversubscribe -np 2 "$vobj" animate "$scene" -o "$work/two" --stats "$work/two.json" -q
n=0
for f in "$work"/one/frame_*.png; do
  cmp "$f" "$work/two/$(basename "$f")" || { echo "FAIL: $(basename "$f") differs"; exit 1; }
  n=$((n + 1))
done
[ "$(ls "$work/two" | wc -l)" -eq "$n" ] || { echo "FAIL: the two processes wrote other frames"; exit 1; }
/usr/bin/python3 - "$work/two.json" <<'PY'
import json, sys
s = json.load(open(sys.argv[1]))
f = s["frames"]
assert s["processes"] == 2, s["processes"]
assert [x["frame"] for x in f] == list(range(f[0]["frame"], f[0]["frame"] + len(f))), "frames not in order"
# Every second frame is the second process's.
assert [x["process"] for x in f] == [i % 2 for i in range(len(f))], [x["process"] for x in f]
PY
echo "ok: $n frames identical, shared by 2 processes"

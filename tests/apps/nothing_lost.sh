#!/bin/sh
# nothing_lost.sh CASE VOBJ SCENE: what `vobj` does to files it must not lose.
#   killed   the process is killed mid-write (SIGXFSZ at a 512-byte file size limit): the previous
#            PNG is intact
#   full     the same limit with SIGXFSZ ignored, as a full disk: exit 2, an error naming the file,
#            the previous PNG intact and no temporary file left
#   scene    `render S -o S` / `--stats S`: refused with exit 2, the scene unchanged
#   convert  `convert A -o A` (the same file by another path): refused with exit 2, A unchanged
set -u
case_=$1 vobj=$2 scene=$3
d=$(mktemp -d)
trap 'rm -rf "$d"' EXIT
fail() { echo "FAIL: $*"; ls -la "$d"; exit 1; }
echo previous > "$d/out.png"
case $case_ in
  killed)
    (ulimit -f 1; exec "$vobj" render "$scene" -o "$d/out.png" --width 128 --height 128) 2>"$d/err" && fail "render succeeded"
    [ "$(cat "$d/out.png")" = previous ] || fail "out.png changed"
    ;;
  full)
    (trap '' XFSZ; ulimit -f 1; exec "$vobj" render "$scene" -o "$d/out.png" --width 128 --height 128) 2>"$d/err"
    rc=$?
    cat "$d/err"
    [ $rc -eq 2 ] || fail "exit $rc, expected 2"
    grep -q "$d/out.png" "$d/err" || fail "the error does not name out.png"
    [ "$(cat "$d/out.png")" = previous ] || fail "out.png changed"
    [ "$(ls -A "$d" | tr '\n' ' ')" = "err out.png " ] || fail "files left behind"
    ;;
  scene)
    cp "$scene" "$d/s.json"
    for opt in -o --float --stats; do
      other="-o $d/out.png"
      [ "$opt" = -o ] && other=""
      "$vobj" render "$d/s.json" $other --width 8 --height 8 $opt "$d/./s.json" 2>"$d/err"
      rc=$?
      cat "$d/err"
      [ $rc -eq 2 ] || fail "$opt: exit $rc, expected 2"
      grep -q "same file as the input" "$d/err" || fail "$opt: not refused as the input"
      cmp -s "$scene" "$d/s.json" || fail "$opt: the scene changed"
    done
    ;;
  convert)
    echo data > "$d/a.nii"
    "$vobj" convert "$d/a.nii" -o "$d/../$(basename "$d")/a.nii" 2>"$d/err"
    rc=$?
    cat "$d/err"
    [ $rc -eq 2 ] || fail "exit $rc, expected 2"
    grep -q "same file as the input" "$d/err" || fail "not refused as the input"
    [ "$(cat "$d/a.nii")" = data ] || fail "a.nii changed"
    ;;
  *) fail "unknown case $case_" ;;
esac
echo "ok: $case_"

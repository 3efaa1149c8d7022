#!/bin/sh
# vobj scene ghost with the phantom CT's DICOM SEG gives the region its NIfTI labels give: the
# liver is Segment 3 of ct_seg.dcm and label 4 of ct_labels.nii.gz. The SEG scene then renders a
# frame through the scene loader (label_path naming the SEG).
# usage: ghost_seg.sh VOBJ PHANTOMS_DIR OUT_DIR
set -eu
vobj=$1 p=$2 out=$3
rm -rf "$out" && mkdir -p "$out"
seg=$("$vobj" scene ghost "$p/ct" --labels "$p/ct_seg.dcm" --label 3 -o "$out/seg.json" | sed -n 's/.*ct_seg.dcm: label 3 .*: \([0-9]*\) voxels$/\1/p')
nifti=$("$vobj" scene ghost "$p/ct" --labels "$p/ct_labels.nii.gz" --label 4 -o "$out/nifti.json" | sed -n 's/.*ct_labels.nii.gz: label 4: \([0-9]*\) voxels$/\1/p')
echo "liver: seg $seg voxels, nifti $nifti voxels"
if [ -z "$seg" ] || [ "$seg" != "$nifti" ] || [ "$seg" -eq 0 ]; then echo "FAIL: the regions differ"; exit 1; fi
# Everything but the label file and the label number is the same scene.
python3 -c "
import json, sys
a, b = (json.load(open(sys.argv[i])) for i in (1, 2))
for d in (a, b):
    d['sources'][0].pop('label_path'); d.pop('description')
    for o in d['objects']:
        for r in o['regions']: r.pop('label')
print('scenes equal' if a == b else 'FAIL: scenes differ')" "$out/seg.json" "$out/nifti.json"
"$vobj" animate "$out/seg.json" -o "$out/frames" --frames 12:12 --size 48x32 -q
echo "ok: ghost seg"

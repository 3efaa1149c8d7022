# Checks the JSON of `vobj bench accuracy` (tests/apps/CMakeLists.txt): every scene has a point
# for every option set at every step (and today's default), with finite metrics; the error to the
# ground truth falls as the step shrinks on the phantom's bone edge; a second run read the cached
# ground truth and measured the same errors. No timing is judged.
#   check_accuracy.py FIRST.json SECOND.json
import json
import math
import sys

first, second = (json.load(open(p)) for p in sys.argv[1:3])
sets = [s["name"] for s in first["sets"]]
steps = first["steps_voxels"]
names = [s["name"] for s in first["scenes"]]
assert names == ["ct-bone", "pet-threshold", "fusion", "overlap-clip"], names
for scene in first["scenes"]:
    got = sorted((p["set"], p["step_voxels"]) for p in scene["points"] if p["set"] != "today")
    want = sorted((s, v) for s in sets for v in steps)
    assert got == want, (scene["name"], got, want)
    assert sum(p["set"] == "today" for p in scene["points"]) == 1, scene["name"]
    for p in scene["points"]:
        for k in ("median_ms", "frame_ms", "rmse", "max_abs", "psnr_db"):
            assert p[k] is not None and math.isfinite(p[k]) and p[k] >= 0, (scene["name"], p["set"], k, p[k])
        assert p["max_abs"] >= p["rmse"], (scene["name"], p)
        assert abs(p["psnr_db"] + 20 * math.log10(p["rmse"])) < 1e-6, p
    assert any(p["pareto"] for p in scene["points"]), scene["name"]
    assert not scene["ground_truth"]["cached"], scene["name"]
    print("%s: %d points, %d on the front" % (scene["name"], len(scene["points"]),
                                              sum(p["pareto"] for p in scene["points"])))
bone = first["scenes"][0]
for s in ("default", "exact"):
    curve = sorted((p for p in bone["points"] if p["set"] == s), key=lambda p: -p["step_voxels"])
    errors = [p["rmse"] for p in curve]
    assert all(a > b for a, b in zip(errors, errors[1:])), (s, errors)
    print("ct-bone %s: RMSE %s at steps %s voxels" % (s, ["%.3g" % e for e in errors], [p["step_voxels"] for p in curve]))
for a, b in zip(first["scenes"], second["scenes"]):
    assert b["ground_truth"]["cached"], b["name"]
    ra = {(p["set"], p["step_voxels"]): p["rmse"] for p in a["points"]}
    rb = {(p["set"], p["step_voxels"]): p["rmse"] for p in b["points"]}
    assert ra == rb, (a["name"], ra, rb)
print("ACCURACY-OK")

#!/usr/bin/python3
"""Checks a `vobj bench interaction --json` file: the full frame first, without error against
itself; every other level with a positive error and fewer samples; one level marked as the scene's
default; finite times. Prints INTERACTION-OK."""
import json, math, sys

doc = json.load(open(sys.argv[1]))
levels = doc["levels"]
full = levels[0]
assert full["full"] and full["pixel_size"] == 1 and full["step_scale"] == 1, full
assert full["rmse"] == 0 and full["max_abs"] == 0, full
assert len(levels) == 4, len(levels)
for lv in levels[1:]:
    assert not lv["full"], lv
    assert lv["rmse"] > 0 and lv["max_abs"] >= lv["rmse"], lv
    assert lv["samples_per_frame"] < full["samples_per_frame"], lv
    assert lv["coarse_width"] == -(-doc["width"] // lv["pixel_size"]), lv
for lv in levels:
    assert math.isfinite(lv["wall_ms"]) and lv["wall_ms"] > 0 and math.isfinite(lv["cpu_ms"]), lv
assert sum(1 for lv in levels if lv["scene_default"]) == 1, [lv["scene_default"] for lv in levels]
print("INTERACTION-OK")

#!/usr/bin/env python3
"""vobj register --apply-to places the moving object on the fixed volume's object.

The fixed (CT) object of the scene has a known transform T (90 degrees about z, then a shift), so
the PET object must get T * fixedFromMoving, with fixedFromMoving as written to T.json; the
phantoms share a Frame of Reference, so fixedFromMoving is near the identity and the PET lands
near T itself. Checked with the fixed object found by its source path, named with
--fixed-object, and absent from the scene (the PET then gets fixedFromMoving alone).

usage: check_apply_to.py VOBJ PHANTOMS_DIR WORK_DIR
"""
import json
import os
import subprocess
import sys

vobj, phantoms, work = sys.argv[1:4]
os.makedirs(work, exist_ok=True)
T = [[0.0, -1.0, 0.0, 100.0], [1.0, 0.0, 0.0, -50.0], [0.0, 0.0, 1.0, 20.0], [0.0, 0.0, 0.0, 1.0]]


def matmul(a, b):
    return [[sum(a[r][k] * b[k][c] for k in range(4)) for c in range(4)] for r in range(4)]


def scene(with_ct):
    tf = [[-1000, 0, 0, 0, 0], [3000, 1, 1, 1, 0.01]]
    objects = [{"id": "pet", "source": "pet", "transfer": tf}]
    sources = [{"id": "pet", "path": os.path.join(phantoms, "pet")}]
    if with_ct:
        # Relative to the scene's folder, as scene files usually name their sources.
        sources.append({"id": "ct", "path": os.path.relpath(os.path.join(phantoms, "ct"), work)})
        objects.insert(0, {"id": "ct", "source": "ct", "transfer": tf,
                           "transform": {"rotate": {"axis": [0, 0, 1], "degrees": 90}, "translate": [100, -50, 20]}})
    return {"version": 1, "sources": sources, "objects": objects}


def run(name, with_ct, extra):
    path = os.path.join(work, name + ".json")
    with open(path, "w") as f:
        json.dump(scene(with_ct), f)
    out = os.path.join(work, name + "_t.json")
    cmd = [vobj, "register", os.path.join(phantoms, "ct"), os.path.join(phantoms, "pet"), "-o", out, "--refine",
           "--levels", "2", "--iterations", "60", "-q", "--apply-to", path, "--object", "pet"] + extra
    subprocess.run(cmd, check=True)
    with open(out) as f:
        F = json.load(f)["fixedFromMoving"]
    with open(path) as f:
        pet = [o for o in json.load(f)["objects"] if o["id"] == "pet"][0]
    flat = pet["transform"]["matrix"]
    return F, [flat[r * 4:(r + 1) * 4] for r in range(4)]


def close(a, b, tol):
    return all(abs(a[r][c] - b[r][c]) <= tol for r in range(4) for c in range(4))


failed = False
for name, with_ct, extra in [("by_path", True, []), ("named", True, ["--fixed-object", "ct"]), ("absent", False, [])]:
    F, M = run(name, with_ct, extra)
    want = matmul(T, F) if with_ct else F
    ok = close(M, want, 1e-9)
    # fixedFromMoving near the identity (one Frame of Reference): the PET sits within 3 mm of T.
    near = close(M, T if with_ct else [[float(r == c) for c in range(4)] for r in range(4)], 3.0)
    print(f"{name}: {'ok' if ok and near else 'FAIL'} matrix {M}")
    failed |= not (ok and near)
print("FAIL" if failed else "APPLY-TO-OK")
sys.exit(1 if failed else 0)

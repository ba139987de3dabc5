#!/usr/bin/env python3
"""2D windows of visp_rbt_rgbd_sequence's objects from its approximate ground truth
(docs/track2d.md): cMo_k = grid[k] inverse(grid[0]) cMo_0 (SOURCE.md), the model's vertices
projected through cam.json, the bounding box and the projected centre of the model's box.

  track2d_rbt.py window OBJECT                 the start window "x y w h" of frame 0
  track2d_rbt.py score OBJECT CSV [PX]         centres of a camshift_vs_opencv CSV against the
                                               projected centre: the fraction within PX (10)
"""
import json
import math
import os
import sys

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data", "visp_rbt_rgbd_sequence")


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(4)) for j in range(4)] for i in range(4)]


def inverse_rigid(m):
    r = [[m[j][i] for j in range(3)] for i in range(3)]
    t = [-sum(r[i][k] * m[k][3] for k in range(3)) for i in range(3)]
    return [r[0] + [t[0]], r[1] + [t[1]], r[2] + [t[2]], [0.0, 0.0, 0.0, 1.0]]


def load():
    cam = json.load(open(os.path.join(DATA, "cam.json")))
    grid = json.load(open(os.path.join(DATA, "apriltag_data.json")))["grid"]
    return cam, grid


def vertices(obj):
    out = []
    for line in open(os.path.join(DATA, "models", obj, obj + ".obj")):
        if line.startswith("v "):
            out.append([float(v) for v in line.split()[1:4]])
    return out


def project(cam, m, p):
    x = [sum(m[i][k] * p[k] for k in range(3)) + m[i][3] for i in range(3)]
    return cam["px"] * x[0] / x[2] + cam["u0"], cam["py"] * x[1] / x[2] + cam["v0"]


def poses(obj):
    cam, grid = load()
    c0 = json.load(open(os.path.join(DATA, "init", obj + ".json")))
    g0inv = inverse_rigid(grid[0])
    return cam, [matmul(matmul(g, g0inv), c0) for g in grid]


def boxes(obj):
    cam, ms = poses(obj)
    v = vertices(obj)
    lo = [min(p[i] for p in v) for i in range(3)]
    hi = [max(p[i] for p in v) for i in range(3)]
    centre = [(lo[i] + hi[i]) / 2 for i in range(3)]
    step = max(1, len(v) // 2000)
    out = []
    for m in ms:
        uv = [project(cam, m, p) for p in v[::step]]
        xs, ys = [u for u, _ in uv], [w for _, w in uv]
        out.append((min(xs), min(ys), max(xs), max(ys), project(cam, m, centre)))
    return out


def main():
    if len(sys.argv) >= 3 and sys.argv[1] == "window":
        x0, y0, x1, y1, _ = boxes(sys.argv[2])[0]
        print(f"{int(round(x0))} {int(round(y0))} {int(round(x1 - x0 + 1))} {int(round(y1 - y0 + 1))}")
        return 0
    if len(sys.argv) >= 4 and sys.argv[1] == "score":
        px = float(sys.argv[4]) if len(sys.argv) > 4 else 10.0
        truth = boxes(sys.argv[2])
        import csv
        rows = list(csv.DictReader(open(sys.argv[3])))
        for who in ("posekit", "opencv"):
            errors = []
            for r in rows:
                k = int(r["frame"])
                cx = float(r[who + "_x"]) + float(r[who + "_w"]) / 2
                cy = float(r[who + "_y"]) + float(r[who + "_h"]) / 2
                gx, gy = truth[k][4]
                errors.append(math.hypot(cx - gx, cy - gy))
            within = sum(e <= px for e in errors)
            errors.sort()
            print(f"{who}: centre within {px:g} px on {within} of {len(errors)} frames ({100.0 * within / len(errors):.1f} %), "
                  f"median {errors[len(errors) // 2]:.1f} px, worst {errors[-1]:.1f} px")
        return 0
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())

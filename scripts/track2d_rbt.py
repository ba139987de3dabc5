#!/usr/bin/env python3
"""2D windows of visp_rbt_rgbd_sequence's objects from its approximate ground truth
(docs/track2d.md): cMo_k = grid[k] inverse(grid[0]) cMo_0 (SOURCE.md), the model's vertices
projected through cam.json, the bounding box and the projected centre of the model's box.

  track2d_rbt.py window OBJECT                 the start window "x y w h" of frame 0
  track2d_rbt.py score OBJECT FILE [PX] [--poses FILE] [--require FRACTION]
                                               window centres of a camshift_vs_opencv CSV, or of
                                               a track_color --windows file (its first frame, the
                                               given start window, left out), against the
                                               projected centre: the fraction within PX (10);
                                               with --poses, the centre at a posekit poses file's
                                               poses (frame tx ty tz qx qy qz qw) instead of the
                                               board's, e.g. track_depth's run from init/*.json;
                                               with --require, exit 1 unless posekit's fraction
                                               within PX of the silhouette's centroid is at least
                                               FRACTION; "-- TOOL ARGS" after it runs the tool
                                               that writes FILE first (a ctest)

The board's poses are accurate to ~1-3 cm (SOURCE.md): their projected centres lie 9-12 px
(median) and up to 58 px from those of track_depth's given-pose run, which fits the depth.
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
    """The model's vertices in the frame of init/*.json: the OBJ's Y-up mesh turned +90 deg
    about X into Z-up, (x, y, z) -> (x, -z, y), as track_depth --model-z-up loads it."""
    out = []
    for line in open(os.path.join(DATA, "models", obj, obj + ".obj")):
        if line.startswith("v "):
            x, y, z = (float(v) for v in line.split()[1:4])
            out.append([x, -z, y])
    return out


def faces(obj):
    """The OBJ's faces as vertex-index triangles (polygons fanned)."""
    out = []
    for line in open(os.path.join(DATA, "models", obj, obj + ".obj")):
        if line.startswith("f "):
            idx = [int(f.split("/")[0]) - 1 for f in line.split()[1:]]
            out += [(idx[0], idx[i], idx[i + 1]) for i in range(1, len(idx) - 1)]
    return out


def silhouette_centroid(cam, m, verts, tris):
    """The centroid of the pixels whose centres the projected mesh covers (its silhouette's
    first moment: what a colour-mass tracker such as CAMSHIFT estimates), by scan-line fill."""
    w, h = int(cam["w"]), int(cam["h"])
    uv = [project(cam, m, p) for p in verts]
    mask = bytearray(w * h)
    for a, b, c in tris:
        pts = sorted((uv[a], uv[b], uv[c]), key=lambda q: q[1])
        y0, y1 = max(0, math.ceil(pts[0][1])), min(h - 1, math.floor(pts[2][1]))
        for y in range(y0, y1 + 1):
            xs = []
            for (xa, ya), (xb, yb) in ((pts[0], pts[2]), (pts[0], pts[1]), (pts[1], pts[2])):
                if ya != yb and min(ya, yb) <= y <= max(ya, yb):
                    xs.append(xa + (y - ya) * (xb - xa) / (yb - ya))
            if len(xs) >= 2:
                x0, x1 = max(0, math.ceil(min(xs))), min(w - 1, math.floor(max(xs)))
                if x1 >= x0:
                    mask[y * w + x0:y * w + x1 + 1] = b"\x01" * (x1 - x0 + 1)
    n = sx = sy = 0
    for y in range(h):
        row = mask[y * w:(y + 1) * w]
        k = row.count(1)
        if k:
            n += k
            sy += k * y
            sx += sum(x for x, v in enumerate(row) if v)
    return (sx / n, sy / n) if n else (float("nan"), float("nan"))


def project(cam, m, p):
    x = [sum(m[i][k] * p[k] for k in range(3)) + m[i][3] for i in range(3)]
    return cam["px"] * x[0] / x[2] + cam["u0"], cam["py"] * x[1] / x[2] + cam["v0"]


def poses(obj):
    cam, grid = load()
    c0 = json.load(open(os.path.join(DATA, "init", obj + ".json")))
    g0inv = inverse_rigid(grid[0])
    return cam, [matmul(matmul(g, g0inv), c0) for g in grid]


def quaternion_pose(tx, ty, tz, qx, qy, qz, qw):
    return [[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw), tx],
            [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw), ty],
            [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy), tz],
            [0.0, 0.0, 0.0, 1.0]]


def pose_file(path):
    """frame -> 4x4 cMo of a posekit poses file."""
    out = {}
    for line in open(path):
        f = line.split()
        if len(f) == 8 and not line.startswith("#"):
            out[int(f[0])] = quaternion_pose(*(float(v) for v in f[1:8]))
    return out


def boxes(obj, reference=None, silhouette=False):
    cam, ms = poses(obj)
    if reference:
        track = pose_file(reference)
        missing = [k for k in range(len(ms)) if k not in track]
        if missing:
            sys.exit(f"{reference}: no pose for frames {missing[:5]}...")
        ms = [track[k] for k in range(len(ms))]
    v = vertices(obj)
    lo = [min(p[i] for p in v) for i in range(3)]
    hi = [max(p[i] for p in v) for i in range(3)]
    centre = [(lo[i] + hi[i]) / 2 for i in range(3)]
    step = max(1, len(v) // 2000)
    tris = faces(obj) if silhouette else None
    out = []
    for m in ms:
        uv = [project(cam, m, p) for p in v[::step]]
        xs, ys = [u for u, _ in uv], [w for _, w in uv]
        c = silhouette_centroid(cam, m, v, tris) if silhouette else project(cam, m, centre)
        out.append((min(xs), min(ys), max(xs), max(ys), c))
    return out


def windows(path):
    """The per-frame windows of `path` as rows with {who}_x/_y/_w/_h and frame, and the trackers in it:
    a camshift_vs_opencv CSV (posekit and opencv), or a track_color --windows file (posekit; the first
    line, the start window, left out)."""
    import csv
    with open(path) as f:
        head = f.readline()
    if head.startswith("frame,"):
        return list(csv.DictReader(open(path))), ("posekit", "opencv")
    rows = []
    for line in open(path).read().splitlines()[1:]:
        v = line.split()
        if len(v) >= 5:
            rows.append({"frame": v[0], "posekit_x": v[1], "posekit_y": v[2], "posekit_w": v[3], "posekit_h": v[4]})
    return rows, ("posekit",)


def main():
    if len(sys.argv) >= 3 and sys.argv[1] == "window":
        x0, y0, x1, y1, _ = boxes(sys.argv[2])[0]
        print(f"{int(round(x0))} {int(round(y0))} {int(round(x1 - x0 + 1))} {int(round(y1 - y0 + 1))}")
        return 0
    if len(sys.argv) >= 4 and sys.argv[1] == "score":
        if "--" in sys.argv:
            import subprocess
            sep = sys.argv.index("--")
            if subprocess.run(sys.argv[sep + 1:]).returncode != 0:
                sys.exit("the tool failed")
            del sys.argv[sep:]
        args = sys.argv[4:]
        reference = required = None
        if "--poses" in args:
            i = args.index("--poses")
            reference = args[i + 1]
            del args[i:i + 2]
        if "--require" in args:
            i = args.index("--require")
            required = float(args[i + 1])
            del args[i:i + 2]
        px = float(args[0]) if args else 10.0
        rows, trackers = windows(sys.argv[3])
        met = True
        for label, silhouette in (("the projected silhouette's centroid", True), ("the model box's projected centre", False)):
            truth = boxes(sys.argv[2], reference, silhouette)
            for who in trackers:
                errors = []
                for r in rows:
                    k = int(r["frame"])
                    cx = float(r[who + "_x"]) + float(r[who + "_w"]) / 2
                    cy = float(r[who + "_y"]) + float(r[who + "_h"]) / 2
                    gx, gy = truth[k][4]
                    errors.append(math.hypot(cx - gx, cy - gy))
                within = sum(e <= px for e in errors)
                errors.sort()
                print(f"{who}: centre within {px:g} px of {label} on {within} of {len(errors)} frames "
                      f"({100.0 * within / len(errors):.1f} %), median {errors[len(errors) // 2]:.1f} px, worst {errors[-1]:.1f} px")
                if required is not None and who == "posekit" and silhouette and within < required * len(errors):
                    met = False
        if not met:
            print(f"posekit: fewer than {100 * required:g} % of the frames within {px:g} px", file=sys.stderr)
        return 0 if met else 1
    print(__doc__, file=sys.stderr)
    return 2


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Per-frame pose errors of a tool's --poses file against ground-truth 4x4 files.

    scripts/pose_errors.py POSES GT_PATTERN [--from K] [--max-deg D --max-mm M]

POSES: lines "frame tx ty tz qx qy qz qw" (cMo, metres). GT_PATTERN: a printf pattern of 4x4
row-major cMo text files (e.g. ground-truth/Camera_L_%04d.txt). Prints frame, rotation error
(deg) and translation error (mm) per frame, then the median and 90th percentile. With --max-deg
and --max-mm, exits 1 unless every frame from --from on is within both (the failing frames are
listed). Standard library only."""
import argparse
import math
import sys


def quat_to_matrix(qx, qy, qz, qw):
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    x, y, z, w = qx / n, qy / n, qz / n, qw / n
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def read_truth(path):
    with open(path) as f:
        v = [float(t) for t in f.read().split()]
    if len(v) != 16:
        raise ValueError(f"{path}: expected 16 numbers, found {len(v)}")
    return [v[0:3], v[4:7], v[8:11]], [v[3], v[7], v[11]]


def errors(R, t, Rg, tg):
    trace = sum(R[i][k] * Rg[i][k] for i in range(3) for k in range(3))  # trace(R^T Rg)
    angle = math.degrees(math.acos(max(-1.0, min(1.0, (trace - 1) / 2))))
    return angle, 1000 * math.dist(t, tg)


def percentile(values, q):
    s = sorted(values)
    return s[min(len(s) - 1, int(q * len(s)))] if s else float("nan")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("poses")
    ap.add_argument("truth_pattern")
    ap.add_argument("--from", dest="start", type=int, default=None, help="first frame the bounds apply to")
    ap.add_argument("--max-deg", type=float, default=None)
    ap.add_argument("--max-mm", type=float, default=None)
    ap.add_argument("--quiet", action="store_true", help="print only the summary")
    a = ap.parse_args()
    rows = []
    with open(a.poses) as f:
        for line in f:
            p = line.split()
            if len(p) != 8:
                continue
            k = int(p[0])
            tx, ty, tz, qx, qy, qz, qw = map(float, p[1:])
            Rg, tg = read_truth(a.truth_pattern % k)
            d, mm = errors(quat_to_matrix(qx, qy, qz, qw), [tx, ty, tz], Rg, tg)
            rows.append((k, d, mm))
            if not a.quiet:
                print(f"{k} {d:.3f} {mm:.2f}")
    if not rows:
        sys.exit(f"{a.poses}: no pose lines")
    checked = [r for r in rows if a.start is None or r[0] >= a.start]
    if not checked:
        sys.exit(f"{a.poses}: no frame from {a.start} on")
    print(f"{len(checked)} frames{'' if a.start is None else f' from {a.start}'}: rotation median "
          f"{percentile([r[1] for r in checked], 0.5):.3f} / p90 {percentile([r[1] for r in checked], 0.9):.3f} / max "
          f"{max(r[1] for r in checked):.3f} deg, translation median {percentile([r[2] for r in checked], 0.5):.2f} / p90 "
          f"{percentile([r[2] for r in checked], 0.9):.2f} / max {max(r[2] for r in checked):.2f} mm")
    if a.max_deg is not None or a.max_mm is not None:
        bad = [r for r in checked if (a.max_deg is not None and r[1] > a.max_deg) or (a.max_mm is not None and r[2] > a.max_mm)]
        if bad:
            print("outside the bounds: " + ", ".join(f"{k} ({d:.2f} deg, {mm:.1f} mm)" for k, d, mm in bad))
            sys.exit(1)
        print(f"every frame within {a.max_deg} deg / {a.max_mm} mm")


if __name__ == "__main__":
    main()

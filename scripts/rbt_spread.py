#!/usr/bin/env python3
"""The steadiness of two objects tracked in one sequence: the pose of B in A's frame, which must
be constant when both stand still on the same desk (visp_rbt_rgbd_sequence's cube and dragon).

    scripts/rbt_spread.py A_POSES B_POSES [--first K --last L] [--about F]

A_POSES, B_POSES: lines "frame tx ty tz qx qy qz qw" (cMo, metres), e.g. track_depth's or
track_rgbd's --poses. Per common frame k, X_k = (cMa_k)^-1 cMb_k. Prints the spread of the X_k
at the 90th percentile (translation mm, rotation deg) about their medoid (the X_j whose summed
distance to the others, mm + deg, is least) and about frame F's (--about, default 49).
Standard library only."""
import argparse
import math
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
from pose_errors import quat_to_matrix  # noqa: E402  (the same quaternion convention)


def read_poses(path):
    poses = {}
    with open(path) as f:
        for line in f:
            v = line.split()
            if len(v) < 8 or v[0].startswith("#"):
                continue
            t = [float(s) for s in v[1:4]]
            poses[int(v[0])] = (quat_to_matrix(*[float(s) for s in v[4:8]]), t)
    return poses


def relative(a, b):
    """a^-1 b for (R, t) pairs."""
    Ra, ta = a
    Rb, tb = b
    R = [[sum(Ra[k][i] * Rb[k][j] for k in range(3)) for j in range(3)] for i in range(3)]
    d = [tb[k] - ta[k] for k in range(3)]
    t = [sum(Ra[k][i] * d[k] for k in range(3)) for i in range(3)]
    return R, t


def distance(x, y):
    """Translation (mm) and rotation (deg) between two poses."""
    (R1, t1), (R2, t2) = x, y
    trace = sum(R1[i][k] * R2[i][k] for i in range(3) for k in range(3))
    angle = math.degrees(math.acos(max(-1.0, min(1.0, (trace - 1) / 2))))
    return 1000 * math.dist(t1, t2), angle


def p90(values):
    s = sorted(values)
    return s[min(len(s) - 1, int(0.9 * len(s)))]


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("a")
    ap.add_argument("b")
    ap.add_argument("--first", type=int, default=0)
    ap.add_argument("--last", type=int, default=10**9)
    ap.add_argument("--about", type=int, default=49)
    args = ap.parse_args()
    a, b = read_poses(args.a), read_poses(args.b)
    frames = [k for k in sorted(set(a) & set(b)) if args.first <= k <= args.last]
    if not frames:
        raise SystemExit("rbt_spread.py: the two files have no frame in common")
    X = {k: relative(a[k], b[k]) for k in frames}
    medoid = min(frames, key=lambda j: sum(sum(distance(X[j], X[k])) for k in frames))
    for name, ref in (("medoid (frame %d)" % medoid, medoid), ("frame %d" % args.about, args.about)):
        if ref not in X:
            print("about %s: not in both files" % name)
            continue
        d = [distance(X[ref], X[k]) for k in frames]
        print("%d frames, spread p90 about the %s: %.1f mm / %.2f deg" % (len(frames), name, p90([m for m, _ in d]),
                                                                         p90([g for _, g in d])))


if __name__ == "__main__":
    main()

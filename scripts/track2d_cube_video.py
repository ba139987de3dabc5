#!/usr/bin/env python3
"""2D windows on visp_cube_video (docs/track2d.md) against the cube's projection at track_edges'
poses, which is the only reference the video has (no ground truth): on each frame track_edges
calls Tracking, the reference is the bounding box of the model's 8 corners projected through
the video's intrinsics, and a 2D tracker is on the cube when its window's centre lies inside it.

  track2d_cube_video.py POSES FRAMES_CSV WINDOWS_CSV [--mug FIRST LAST]

POSES, FRAMES_CSV: track_edges --poses / --csv (frame tx ty tz qx qy qz qw; its state column).
WINDOWS_CSV: a camshift_vs_opencv --csv (posekit_* and opencv_* windows). Prints, per tracker,
the frames on the cube before the first frame off it, the frames on it among those with a
reference before, during and after the mug's pass (default frames 560-719), and the
re-acquisitions (a frame on the cube after one off it). Standard library only.
"""
import csv
import math
import os
import sys

from pose_errors import quat_to_matrix

DATA = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "shared", "data", "visp_cube_video")
FX, FY, CX, CY = 605.146728515625, 604.79150390625, 325.53253173828125, 244.95083618164063


def corners():
    v = [[float(t) for t in line.split()[1:4]] for line in open(os.path.join(DATA, "model", "cube.obj")) if line.startswith("v ")]
    lo = [min(p[i] for p in v) for i in range(3)]
    hi = [max(p[i] for p in v) for i in range(3)]
    return [[(lo, hi)[(k >> i) & 1][i] for i in range(3)] for k in range(8)]


def references(poses_path, frames_path):
    states = {int(r["frame"]): r["state"] for r in csv.DictReader(open(frames_path))}
    box = corners()
    out = {}
    for line in open(poses_path):
        v = line.split()
        if len(v) != 8 or states.get(int(v[0])) != "Tracking":
            continue
        t = [float(a) for a in v[1:4]]
        R = quat_to_matrix(*(float(a) for a in v[4:8]))
        uv = []
        for p in box:
            c = [sum(R[i][j] * p[j] for j in range(3)) + t[i] for i in range(3)]
            uv.append((FX * c[0] / c[2] + CX, FY * c[1] / c[2] + CY))
        out[int(v[0])] = (min(u for u, _ in uv), min(w for _, w in uv), max(u for u, _ in uv), max(w for _, w in uv))
    return out


def main():
    if len(sys.argv) < 4:
        print(__doc__, file=sys.stderr)
        return 2
    mug = (560, 719)
    if "--mug" in sys.argv:
        i = sys.argv.index("--mug")
        mug = (int(sys.argv[i + 1]), int(sys.argv[i + 2]))
    ref = references(sys.argv[1], sys.argv[2])
    rows = list(csv.DictReader(open(sys.argv[3])))
    print(f"reference (track_edges Tracking) on {len(ref)} of {len(rows)} frames")
    for who in ("posekit", "opencv"):
        on = {}
        for r in rows:
            k = int(r["frame"])
            if k not in ref:
                continue
            cx = float(r[who + "_x"]) + float(r[who + "_w"]) / 2
            cy = float(r[who + "_y"]) + float(r[who + "_h"]) / 2
            x0, y0, x1, y1 = ref[k]
            on[k] = x0 <= cx <= x1 and y0 <= cy <= y1
        frames = sorted(on)
        first_off = next((k for k in frames if not on[k]), None)
        before = sum(1 for k in frames if on[k] and (first_off is None or k < first_off))
        reacquired = sum(1 for a, b in zip(frames, frames[1:]) if not on[a] and on[b])
        parts = [("before the mug", lambda k: k < mug[0]), ("during", lambda k: mug[0] <= k <= mug[1]),
                 ("after", lambda k: k > mug[1])]
        text = ", ".join(f"{name} {sum(on[k] for k in frames if test(k))} of {sum(1 for k in frames if test(k))}"
                         for name, test in parts)
        print(f"{who}: on the cube on {sum(on.values())} of {len(frames)}; {before} before the first frame off it"
              f" (frame {first_off}); {text}; re-acquisitions {reacquired}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

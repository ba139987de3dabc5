#!/usr/bin/env python3
"""Runs a tracking tool, then checks its --poses file against a REFERENCE poses file (another
run's "frame tx ty tz qx qy qz qw" lines): every frame from FROM on is within MAX_MM
millimetres and MAX_DEG degrees of the reference's pose of that frame.

Usage: check_reference.py [--cube] POSES REFERENCE FROM MAX_MM MAX_DEG -- TOOL ARGS...
With --cube the rotation is compared up to a cube's 24 symmetries (the rotations that map the
axes onto the axes, in the object frame). Exit 0 when the tool succeeds and every such frame is
within the bounds."""
import itertools
import math
import subprocess
import sys

from posefile import load

cube = "--cube" in sys.argv[:sys.argv.index("--")]
if cube:
    sys.argv.remove("--cube")
sep = sys.argv.index("--")
poses_path, reference_path = sys.argv[1:3]
first, max_mm, max_deg = int(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
if subprocess.run(sys.argv[sep + 1:]).returncode != 0:
    sys.exit("the tool failed")


def matrix(q):
    x, y, z, w = q
    return [[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
            [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
            [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]]


def det(m):
    return (m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1]) - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0]) +
            m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0]))


# The cube's rotation group: signed permutation matrices of determinant +1.
CUBE = [g for g in ([[s[i] if j == p[i] else 0 for j in range(3)] for i in range(3)]
                    for p in itertools.permutations(range(3)) for s in itertools.product((1, -1), repeat=3)) if det(g) > 0]


def angle_deg(a, b):
    if not cube:
        dot = abs(sum(x * y for x, y in zip(a[3:], b[3:])))
        return math.degrees(2 * math.acos(min(1.0, dot)))
    ra, rb = matrix(a[3:]), matrix(b[3:])
    best = 180.0
    for g in CUBE:  # the angle of ra^T rb g
        rel = [[sum(ra[k][i] * sum(rb[k][m] * g[m][j] for m in range(3)) for k in range(3)) for j in range(3)] for i in range(3)]
        c = max(-1.0, min(1.0, (rel[0][0] + rel[1][1] + rel[2][2] - 1) / 2))
        best = min(best, math.degrees(math.acos(c)))
    return best


poses, reference = load(poses_path), load(reference_path)
frames = [k for k in sorted(poses) if k >= first and k in reference]
bad = []
worst_mm = worst_deg = 0.0
for k in frames:
    mm, deg = 1000 * math.dist(poses[k][:3], reference[k][:3]), angle_deg(poses[k], reference[k])
    worst_mm, worst_deg = max(worst_mm, mm), max(worst_deg, deg)
    if mm > max_mm or deg > max_deg:
        bad.append(f"frame {k}: {mm:.1f} mm / {deg:.2f} deg from the reference")
if not frames:
    bad.append("no frame to compare")
print(f"frames {first}-{frames[-1] if frames else '?'}: at most {worst_mm:.1f} mm / {worst_deg:.2f} deg from the reference")
for b in bad[:10]:
    print(b)
sys.exit(1 if bad else 0)

#!/usr/bin/env python3
"""Runs a tracking tool, then checks its --poses file against a REFERENCE poses file (another
run's "frame tx ty tz qx qy qz qw" lines): every frame from FROM on is within MAX_MM
millimetres and MAX_DEG degrees of the reference's pose of that frame.

Usage: check_reference.py POSES REFERENCE FROM MAX_MM MAX_DEG -- TOOL ARGS...
Exit 0 when the tool succeeds and every such frame is within the bounds."""
import math
import subprocess
import sys

from posefile import load

sep = sys.argv.index("--")
poses_path, reference_path = sys.argv[1:3]
first, max_mm, max_deg = int(sys.argv[3]), float(sys.argv[4]), float(sys.argv[5])
if subprocess.run(sys.argv[sep + 1:]).returncode != 0:
    sys.exit("the tool failed")


def angle_deg(a, b):
    dot = abs(sum(x * y for x, y in zip(a[3:], b[3:])))
    return math.degrees(2 * math.acos(min(1.0, dot)))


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

#!/usr/bin/env python3
"""Runs track_objects, then checks each object's --poses file against a reference run's and its
rows of the --csv file (one row per frame and object).

Usage: check_objects.py --csv CSV --object POSES REFERENCE [--object ...] --from K --max-mm M
           --max-deg D [--blank A B --within W [--blank-states L]] -- TOOL ARGS...

Every object's frames from K on are within M millimetres and D degrees of its REFERENCE poses
(another run's "frame tx ty tz qx qy qz qw" lines). With --blank, every object is Lost on the
blank frames A-B (or in one of the --blank-states letters: L Lost, U Uncertain) and Tracking
again at most W frames after B, and the bounds hold from frame B + W + 1 on. Exit 0 when the tool succeeds and all of this holds."""
import argparse
import csv
import math
import subprocess
import sys

from posefile import load

sep = sys.argv.index("--")
parser = argparse.ArgumentParser()
parser.add_argument("--csv", required=True)
parser.add_argument("--object", nargs=2, action="append", required=True, metavar=("POSES", "REFERENCE"))
parser.add_argument("--from", dest="first", type=int, required=True)
parser.add_argument("--max-mm", type=float, required=True)
parser.add_argument("--max-deg", type=float, required=True)
parser.add_argument("--blank", nargs=2, type=int)
parser.add_argument("--within", type=int, default=3)
parser.add_argument("--blank-states", default="L")
args = parser.parse_args(sys.argv[1:sep])
if subprocess.run(sys.argv[sep + 1:]).returncode != 0:
    sys.exit("the tool failed")


def angle_deg(a, b):
    dot = abs(sum(x * y for x, y in zip(a[3:], b[3:])))
    return math.degrees(2 * math.acos(min(1.0, dot)))


rows = list(csv.DictReader(open(args.csv)))
bad = []
for i, (poses_path, reference_path) in enumerate(args.object):
    states = {int(r["frame"]): r["state"] for r in rows if int(r["object"]) == i}
    first = args.first
    if args.blank:
        a, b = args.blank
        bad += [f"object {i}, frame {k}: {states.get(k)}, expected one of {args.blank_states}" for k in range(a, b + 1)
                if (states.get(k) or "?")[0] not in args.blank_states]
        back = next((k for k in sorted(states) if k > b and states[k] == "Tracking"), None)
        if back is None or back > b + args.within:
            bad.append(f"object {i}: Tracking again at frame {back}, later than {b + args.within}")
        else:
            print(f"object {i}: Tracking again at frame {back}, {back - b} frame(s) after the data's return")
        first = max(first, b + args.within + 1)
    poses, reference = load(poses_path), load(reference_path)
    frames = [k for k in sorted(poses) if k >= first and k in reference]
    if not frames:
        bad.append(f"object {i}: no frame to compare")
        continue
    worst_mm = worst_deg = 0.0
    for k in frames:
        mm, deg = 1000 * math.dist(poses[k][:3], reference[k][:3]), angle_deg(poses[k], reference[k])
        worst_mm, worst_deg = max(worst_mm, mm), max(worst_deg, deg)
        if mm > args.max_mm or deg > args.max_deg:
            bad.append(f"object {i}, frame {k}: {mm:.1f} mm / {deg:.2f} deg from the reference")
    print(f"object {i}, frames {frames[0]}-{frames[-1]}: at most {worst_mm:.1f} mm / {worst_deg:.2f} deg from the reference")
for b in bad[:20]:
    print(b)
sys.exit(1 if bad else 0)

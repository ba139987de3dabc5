#!/usr/bin/env python3
"""Runs track_depth with blank depth frames, then checks its --csv and --poses files: every
blank frame BLANK_FROM-BLANK_TO is Lost, a frame at most WITHIN frames after the data's return
(BLANK_TO + 1) is Tracking again, no later frame is Lost, and from then on the object's origin
is within MAX_MM millimetres of the REFERENCE poses (another run's "frame tx ty tz ..." file).

Usage: check_reseed.py CSV POSES REFERENCE BLANK_FROM BLANK_TO WITHIN MAX_MM -- TOOL ARGS...
Exit 0 when the tool succeeds and all of the above holds."""
import csv
import math
import subprocess
import sys

from posefile import load

sep = sys.argv.index("--")
csv_path, poses_path, reference_path = sys.argv[1:4]
blank_from, blank_to, within = (int(v) for v in sys.argv[4:7])
max_mm = float(sys.argv[7])
if subprocess.run(sys.argv[sep + 1:]).returncode != 0:
    sys.exit("the tool failed")


states = {int(r["frame"]): r["state"] for r in csv.DictReader(open(csv_path))}
poses, reference = load(poses_path), load(reference_path)
bad = [f"frame {k}: {states[k]}, expected Lost" for k in range(blank_from, blank_to + 1) if states.get(k) != "Lost"]
back = next((k for k in sorted(states) if k > blank_to and states[k] == "Tracking"), None)
if back is None or back > blank_to + within:
    bad.append(f"Tracking again at frame {back}, later than {blank_to + within}")
else:
    print(f"Tracking again at frame {back}, {back - blank_to} frame(s) after the data's return")
    worst = 0.0
    for k in sorted(states):
        if k < back:
            continue
        if states[k] == "Lost":
            bad.append(f"frame {k}: Lost after the tracker was found again")
        if k in poses and k in reference:
            mm = 1000 * math.dist(poses[k][:3], reference[k][:3])
            worst = max(worst, mm)
            if mm > max_mm:
                bad.append(f"frame {k}: {mm:.1f} mm from the reference run")
    print(f"from frame {back} on: at most {worst:.1f} mm from the reference run")
for b in bad:
    print(b)
sys.exit(1 if bad else 0)

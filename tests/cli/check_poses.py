#!/usr/bin/env python3
"""Runs a tracking tool, then holds its --poses file to ground truth (scripts/pose_errors.py).

Usage: check_poses.py POSES GT_PATTERN FROM MAX_DEG MAX_MM [CSV LOST_FROM LOST_TO] -- TOOL ARGS...
Exit 0 when the tool succeeds and every frame from FROM on is within MAX_DEG / MAX_MM, and
(with CSV) the tool's --csv file says Lost on every frame LOST_FROM-LOST_TO."""
import csv
import os
import subprocess
import sys

sep = sys.argv.index("--")
poses, truth, start, max_deg, max_mm = sys.argv[1:6]
lost = sys.argv[6:sep]
if subprocess.run(sys.argv[sep + 1:]).returncode != 0:
    sys.exit("the tool failed")
if lost:
    states = {int(r["frame"]): r["state"] for r in csv.DictReader(open(lost[0]))}
    bad = [k for k in range(int(lost[1]), int(lost[2]) + 1) if states.get(k) != "Lost"]
    if bad:
        sys.exit(f"{lost[0]}: frames {bad} are not Lost")
script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts", "pose_errors.py")
sys.exit(subprocess.run([sys.executable, script, poses, truth, "--from", start, "--max-deg", max_deg, "--max-mm", max_mm,
                         "--quiet"]).returncode)

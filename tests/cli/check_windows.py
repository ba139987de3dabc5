#!/usr/bin/env python3
"""Runs track_color, then checks its --windows file: every frame of LOST_FROM-LOST_TO is Lost and
every frame after LOST_TO + 1 is not (the first frame back may be a re-acquisition, Uncertain).

Usage: check_windows.py WINDOWS LOST_FROM LOST_TO -- TOOL ARGS...
Exit 0 when the tool succeeds and the states are as above."""
import subprocess
import sys

sep = sys.argv.index("--")
windows, lost_from, lost_to = sys.argv[1], int(sys.argv[2]), int(sys.argv[3])
if subprocess.run(sys.argv[sep + 1:]).returncode != 0:
    sys.exit("the tool failed")
bad = []
rows = [line.split() for line in open(windows) if line.strip()]
for r in rows:
    k, state = int(r[0]), r[7]
    if lost_from <= k <= lost_to and state != "Lost":
        bad.append(f"frame {k}: {state}, expected Lost")
    if k > lost_to and state == "Lost":
        bad.append(f"frame {k}: Lost after the blank frames")
if not any(int(r[0]) > lost_to + 1 for r in rows):
    bad.append("no frame after the blank ones")
for b in bad:
    print(b)
sys.exit(1 if bad else 0)

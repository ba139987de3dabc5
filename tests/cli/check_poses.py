#!/usr/bin/env python3
"""Runs a tracking tool, then holds its --poses file to ground truth (scripts/pose_errors.py).

Usage: check_poses.py POSES GT_PATTERN FROM MAX_DEG MAX_MM -- TOOL ARGS...
Exit 0 when the tool succeeds and every frame from FROM on is within MAX_DEG / MAX_MM."""
import os
import subprocess
import sys

sep = sys.argv.index("--")
poses, truth, start, max_deg, max_mm = sys.argv[1:sep]
if subprocess.run(sys.argv[sep + 1:]).returncode != 0:
    sys.exit("the tool failed")
script = os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "..", "scripts", "pose_errors.py")
sys.exit(subprocess.run([sys.executable, script, poses, truth, "--from", start, "--max-deg", max_deg, "--max-mm", max_mm,
                         "--quiet"]).returncode)

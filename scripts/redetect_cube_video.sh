#!/usr/bin/env bash
# Re-detection on ../shared/data/visp_cube_video (docs/solve.md, "In the tracking tools"; and
# docs/filter.md for --particles): the MP4 decoded by Debian's ffmpeg into a temporary folder,
# the cube tracked by track_edges from a start pose through all 989 frames alone, with
# --redetect and with --particles 1000, and the states per stretch of the video printed (the mug
# passes in front of the cube at about frames 560-720).
#   scripts/redetect_cube_video.sh [BUILD_DIR]     (default build-rel; the examples built there)
# The start pose is ours, made by eye: the front face's four corners and three back corners
# clicked on frame 0, EPnP and refine_pnp through the camera of megapose_cube.json; the
# tracker refines it on frame 0. There is no 6-DoF ground truth.
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
build="${1:-$root/build-rel}"
data="$root/../shared/data/visp_cube_video"
[ -f "$data/cube_video.mp4" ] || { echo "redetect_cube_video: $data/cube_video.mp4 is absent" >&2; exit 1; }
[ -x "$build/examples/track_edges" ] || { echo "redetect_cube_video: $build/examples/track_edges is not built" >&2; exit 1; }
command -v ffmpeg >/dev/null || bash "$root/scripts/install_deps.sh" ffmpeg
frames="$(mktemp -d)"
trap 'rm -rf "$frames"' EXIT
ffmpeg -loglevel error -i "$data/cube_video.mp4" -start_number 0 "$frames/frame_%04d.png"
args=(--model "$data/model/cube.obj" --frames "$frames/frame_%04d.png"
      --intrinsics "605.146728515625 604.79150390625 325.53253173828125 244.95083618164063"
      --init "0.077980 0.021449 0.415062 0.055333 -0.042579 -0.006057 0.997541")
for mode in off redetect particles; do
  extra=(); [ "$mode" = redetect ] && extra=(--redetect); [ "$mode" = particles ] && extra=(--particles 1000)
  OMP_NUM_THREADS=1 "$build/examples/track_edges" "${args[@]}" "${extra[@]}" --poses "$frames/poses_$mode.txt" \
    --csv "$frames/frames_$mode.csv" 2>/dev/null
  python3 - "$frames/frames_$mode.csv" "$mode" <<'PY'
import csv, sys
rows = list(csv.DictReader(open(sys.argv[1])))
s = "".join(r["state"][0] for r in rows)
ms = sorted(float(r["ms"]) for r in rows)
print(f"{sys.argv[2]}: first Lost frame {s.find('L')}, median {ms[len(ms) // 2]:.2f} ms per frame")
for a, b in [(0, 329), (330, 559), (560, 719), (720, len(s) - 1)]:
    part = s[a:b + 1]
    print(f"  frames {a}-{b}: Tracking {part.count('T')}, Uncertain {part.count('U')}, Lost {part.count('L')}")
if "redetect" in rows[0] and rows[0]["redetect"] != "":
    outcomes = {}
    for r in rows:
        outcomes[r["redetect"]] = outcomes.get(r["redetect"], 0) + 1
    print("  detector:", ", ".join(f"{k} {v}" for k, v in sorted(outcomes.items())))
PY
done

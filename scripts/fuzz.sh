#!/usr/bin/env bash
# Builds the libFuzzer targets of the examples' readers (fuzz/) with Clang in build-fuzz/ and
# runs each for SECONDS (default 180), nproc at a time, on a working corpus seeded by
# fuzz/make_corpus.py (the seeds are written into build-fuzz/seeds/TARGET; the working copy
# grows, the seeds do not), inputs up to 4 KiB, 1 s a run at most. Prints each target's
# executions and coverage, and exits non-zero at the first target (in their order) that found
# a crash, leak or timeout, whose input libFuzzer leaves in build-fuzz/artifacts/.
#   scripts/fuzz.sh [SECONDS] [TARGET...]     (default: every target)
# POSEKIT_FUZZ_RUNS=N also stops each target after N executions (the long runs: 10000000 and
# 7200 s, whichever comes first).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
seconds="${1:-180}"
shift || true
source "$root/scripts/packages.sh"
bash "$root/scripts/install_deps.sh" "${POSEKIT_BUILD_PACKAGES[@]}" "${POSEKIT_EXAMPLE_PACKAGES[@]}" \
  "${POSEKIT_SANITIZE_PACKAGES[@]}" python3
build="$root/build-fuzz"
cmake -S "$root" -B "$build" -DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=RelWithDebInfo -DPOSEKIT_BUILD_FUZZERS=ON \
  -DPOSEKIT_BUILD_TESTS=OFF -DPOSEKIT_BUILD_EXAMPLES=OFF -DPOSEKIT_BUILD_BENCH=OFF -DPOSEKIT_WARNINGS_AS_ERRORS=ON >/dev/null
targets=("$@")
[ ${#targets[@]} -eq 0 ] && targets=(fuzz_ply_cloud fuzz_pcd fuzz_ply_mesh fuzz_obj fuzz_pose fuzz_cao fuzz_image fuzz_tum fuzz_keyframes)
cmake --build "$build" -j"$(nproc)" --target "${targets[@]}"
mkdir -p "$build/artifacts"
python3 "$root/fuzz/make_corpus.py" "$build/seeds"
# halt_on_error=0 lets only the third-party code (built recoverable, fuzz/CMakeLists.txt) go on
# after undefined behaviour; posekit's own code is built to stop at it.
export ASAN_OPTIONS=detect_leaks=1 UBSAN_OPTIONS=print_stacktrace=0:halt_on_error=0
# The targets run nproc at a time (each is one process on one core); the table is printed in
# the targets' order once all have finished.
run_one() {
  local t="$1" work="$build/corpus/$1" log="$build/$1.log"
  mkdir -p "$work"
  if "$build/fuzz/$t" -max_total_time="$seconds" -runs="${POSEKIT_FUZZ_RUNS:--1}" -max_len=4096 -timeout=1 -rss_limit_mb=2048 \
       -print_final_stats=1 -artifact_prefix="$build/artifacts/$t-" "$work" "$build/seeds/$t" >"$log" 2>&1; then
    echo 0 >"$build/$t.rc"
  else
    echo 1 >"$build/$t.rc"
  fi
}
parallel="$(nproc)"
for t in "${targets[@]}"; do
  rm -f "$build/$t.rc"
  run_one "$t" &
  while [ "$(jobs -rp | wc -l)" -ge "$parallel" ]; do wait -n || true; done
done
wait
printf '%-16s %12s %10s %8s\n' target executions exec/s coverage
for t in "${targets[@]}"; do
  log="$build/$t.log"
  if [ "$(cat "$build/$t.rc" 2>/dev/null || echo 1)" != 0 ]; then
    echo "posekit: $t failed (crash, leak or timeout); the tail of $log:" >&2
    tail -n 40 "$log" >&2
    exit 1
  fi
  runs=$(sed -n 's/^stat::number_of_executed_units: *//p' "$log")
  rate=$(sed -n 's/^stat::average_exec_per_sec: *//p' "$log")
  cov=$(grep -o 'cov: [0-9]*' "$log" | tail -n 1 | cut -d' ' -f2)
  printf '%-16s %12s %10s %8s\n' "$t" "$runs" "$rate" "$cov"
  # Undefined behaviour reported in Debian's stb_image / tinyobjloader (each site once).
  grep -o '/usr/include/[^ ]*: runtime error: .*' "$log" | sort -u | sed "s|^|  $t, third-party: |" || true
done

#!/usr/bin/env bash
# Builds and runs posekit's whole test suite (Catch2 tests, consumer projects, example and
# benchmark smoke runs), warnings as errors.
#   scripts/test.sh              the source checks (format, function length), then a Release
#                                build in build-test/
#   scripts/test.sh --sanitize   -fsanitize=address,undefined build by Clang in build-sanitize/:
#                                the Catch2 tests (their data tests read through the examples' io/
#                                headers); the examples and benchmarks build and run in the
#                                Release pass
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
source "$root/scripts/packages.sh"
packages=("${POSEKIT_BUILD_PACKAGES[@]}" "${POSEKIT_EXAMPLE_PACKAGES[@]}" "${POSEKIT_TEST_PACKAGES[@]}")
if [ "${1:-}" = "--sanitize" ]; then packages+=("${POSEKIT_SANITIZE_PACKAGES[@]}"); else packages+=("${POSEKIT_DETECTOR_PACKAGES[@]}"); fi
bash "$root/scripts/install_deps.sh" "${packages[@]}"
if [ "${1:-}" = "--sanitize" ]; then
  build="$root/build-sanitize"
  # Debug keeps the asserts on; -O1 keeps Eigen-heavy tests quick to run, and -g1 (line tables
  # only, enough for sanitizer stack traces) keeps their build short. Clang builds them: a
  # second compiler beside the Release pass's GCC, and the quicker instrumented build (README).
  flags=(-DCMAKE_CXX_COMPILER=clang++ -DCMAKE_BUILD_TYPE=Debug "-DCMAKE_CXX_FLAGS_DEBUG=-O1 -g1" -DPOSEKIT_SANITIZE=ON
         -DPOSEKIT_BUILD_BENCH=OFF -DPOSEKIT_BUILD_EXAMPLES=OFF)
  export ASAN_OPTIONS=detect_leaks=1:abort_on_error=1 UBSAN_OPTIONS=print_stacktrace=1:halt_on_error=1
  # The consumer projects only build and link posekit as a user would: the Release pass runs them.
  skip=(-E '^consumer_')
else
  build="$root/build-test"
  flags=(-DCMAKE_BUILD_TYPE=Release)
  skip=()
  # Source checks first, they take seconds: the layout (.clang-format) and no function in
  # include/ longer than 80 lines.
  bash "$root/scripts/check_format.sh"
  python3 "$root/scripts/check_function_length.py"
fi
cmake -S "$root" -B "$build" -DPOSEKIT_BUILD_TESTS=ON -DPOSEKIT_BUILD_EXAMPLES=ON "${flags[@]}" \
  -DPOSEKIT_WARNINGS_AS_ERRORS=ON -DPOSEKIT_BENCH_PEERS=OFF >/dev/null
cmake --build "$build" -j"$(nproc)"
cd "$build"
OMP_NUM_THREADS=1 ctest --output-on-failure -j"$(nproc)" "${skip[@]}"

#!/usr/bin/env bash
# posekit's main job: build the demo and run it on a sequence the library synthesises itself.
# Extra arguments go to the demo (see `build-demo/examples/depth_demo --help`).
set -euo pipefail
root="$(cd "$(dirname "$0")/.." && pwd)"
source "$root/scripts/packages.sh"
bash "$root/scripts/install_deps.sh" "${POSEKIT_BUILD_PACKAGES[@]}" "${POSEKIT_EXAMPLE_PACKAGES[@]}"
build="$root/build-demo"
cmake -S "$root" -B "$build" -DCMAKE_BUILD_TYPE=Release \
  -DPOSEKIT_BUILD_TESTS=OFF -DPOSEKIT_BUILD_BENCH=OFF -DPOSEKIT_BUILD_EXAMPLES=ON >/dev/null
cmake --build "$build" --target depth_demo pnp_demo -j"$(nproc)"
mkdir -p "$root/demo-output"
"$build/examples/depth_demo" --overlay "$root/demo-output" "$@"

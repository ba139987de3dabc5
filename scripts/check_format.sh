#!/usr/bin/env bash
# Checks that C++ files follow .clang-format (Debian's clang-format 14).
#   scripts/check_format.sh          every tracked .hpp/.cpp
#   scripts/check_format.sh BASE     only those changed since the git revision BASE
# Prints each file that differs and exits non-zero; `clang-format -i FILE` fixes one.
set -euo pipefail
cd "$(dirname "$0")/.."
if [ $# -ge 1 ]; then
  mapfile -t files < <(git diff --name-only --diff-filter=d "$1" -- '*.hpp' '*.cpp')
else
  mapfile -t files < <(git ls-files -- '*.hpp' '*.cpp')
fi
bad=()
for f in "${files[@]}"; do
  clang-format --dry-run -Werror "$f" >/dev/null 2>&1 || bad+=("$f")
done
if [ ${#bad[@]} -gt 0 ]; then
  printf 'posekit: not formatted by .clang-format (run clang-format -i on it): %s\n' "${bad[@]}" >&2
  exit 1
fi
echo "posekit: ${#files[@]} C++ files formatted"

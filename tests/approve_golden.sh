#!/usr/bin/env bash
# Approves new golden images: copies build/test-output/NAME-actual.png over tests/golden/NAME.png.
# Look at the actual (and diff) images first. Usage: tests/approve_golden.sh [NAME ...]
set -euo pipefail
cd "$(dirname "$0")/.."
names=("$@")
if [ "${#names[@]}" -eq 0 ]; then
  for f in build/test-output/*-actual.png; do [ -e "$f" ] && names+=("$(basename "$f" -actual.png)"); done
fi
for n in "${names[@]}"; do
  cp "build/test-output/$n-actual.png" "tests/golden/$n.png"
  echo "approved tests/golden/$n.png"
done

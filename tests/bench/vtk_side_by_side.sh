#!/bin/bash
# Ablate's named head-CT render case and VTK's CPU ray caster on the same volume, framing and
# transfer functions, run alternately so that both see the same machine load (a shared VM's
# speed drifts by tens of percent within minutes). Optional; needs python3-vtk9 and xvfb:
#   apt-get install python3-vtk9 xvfb
#   tests/bench/vtk_side_by_side.sh [BUILD_DIR] [ROUNDS]
set -euo pipefail
here=$(cd "$(dirname "$0")" && pwd)
root=$(cd "$here/../.." && pwd)
build=${1:-$root/build/release}
rounds=${2:-3}
tmp=$(mktemp -d)
trap 'rm -rf "$tmp"' EXIT
"$build/app/ablate" convert "$root/data/Cranium.inv3" "$tmp/cranium.nii" >/dev/null
for r in $(seq "$rounds"); do
  echo "# round $r"
  OMP_WAIT_POLICY=passive "$build/tests/bench/ablate_bench_render" \
    --benchmark_filter='HeadCt' --benchmark_min_time=1 2>/dev/null |
    awk '/^BM_/ {print $1, $2, $3, $NF}'
  xvfb-run -a /usr/bin/python3 "$here/vtk_peer.py" "$tmp/cranium.nii" --frames 10 2>/dev/null |
    grep '^VTK_'
done

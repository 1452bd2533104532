#!/usr/bin/env bash
# Builds the scenario-loader libFuzzer target with clang (the rest of the project may use g++)
# and runs it for a bounded time, seeded with the scenarios in scenarios/. The loader's own
# sources are instrumented; what they call is linked from the project's static libraries.
# Usage: run_fuzz_scenario.sh SOURCE_DIR BINARY_DIR SECONDS
set -euo pipefail
src=$1 bin=$2 seconds=$3
out="$bin/fuzz_scenario"
mkdir -p "$out/corpus"
inc=()
for d in app engine/include engine/error/include engine/tool_state/include devices/include; do
  inc+=("-I$src/$d")
done
clang++ -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
  -DABLATE_PRESETS_DIR="\"$src/scenarios/presets\"" "${inc[@]}" \
  "$src/app/fuzz/fuzz_scenario.cpp" "$src/app/scenario.cpp" "$src/app/json_reader.cpp" "$src/app/scenario_bounds.cpp" \
  "$bin/app/libablate_app.a" "$bin/devices/libablate_devices.a" "$bin/engine/libablate_engine.a" \
  -o "$out/fuzz_scenario"
for s in "$src"/scenarios/*.json; do
  cp "$s" "$out/corpus/seed_$(basename "$s")"
done
cd "$out"
exec ./fuzz_scenario -max_total_time="$seconds" -rss_limit_mb=2048 -max_len=8192 \
  -print_final_stats=1 corpus

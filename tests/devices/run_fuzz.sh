#!/usr/bin/env bash
# Builds the HID libFuzzer target with clang (the rest of the project may use g++) and runs it
# for a bounded time, seeded with the real descriptors when ../shared is present.
# Usage: run_fuzz.sh SOURCE_DIR BINARY_DIR SHARED_DIR SECONDS
set -euo pipefail
src=$1 bin=$2 shared=$3 seconds=$4
out="$bin/fuzz_hid"
mkdir -p "$out/corpus"
clang++ -std=c++20 -g -O1 -fsanitize=fuzzer,address,undefined -fno-sanitize-recover=undefined \
  -I"$src/devices/include" -I"$src/engine/error/include" -I"$src/engine/tool_state/include" \
  "$src/devices/fuzz/fuzz_hid.cpp" "$src/devices/src/hid_descriptor.cpp" "$src/devices/src/hid_files.cpp" \
  "$src/devices/src/hid_tool.cpp" -o "$out/fuzz_hid"
# Seeds: mode 0, descriptor length, descriptor, a 16-byte report of its first ID (or zeros).
i=0
for d in "$shared"/data/hid/*/descriptor*.bin; do
  [ -f "$d" ] || continue
  n=$(stat -c %s "$d")
  for mode in 0 2; do
    { printf "\\x$(printf %02x $mode)\\x$(printf %02x $((n & 255)))\\x$(printf %02x $((n >> 8)))"; cat "$d";
      printf '\x01\x00\x00\x05\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00\x00'; } > "$out/corpus/seed_$i"
    i=$((i + 1))
  done
done
for r in "$shared"/data/hid/*/reports.txt; do
  [ -f "$r" ] || continue
  { printf '\x01'; head -c 2000 "$r"; } > "$out/corpus/seed_$i"
  i=$((i + 1))
done
cd "$out"
exec ./fuzz_hid -max_total_time="$seconds" -rss_limit_mb=2048 -max_len=4096 -print_final_stats=1 corpus

#!/usr/bin/env bash
# Installs everything Ablate's build, tests and main job need on Debian 12, and fetches the
# real head CT that Debian ships (invesalius-examples) into data/. Safe to run again.
set -euo pipefail
here=$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)
SUDO=""
if [ "$(id -u)" != 0 ]; then SUDO=sudo; fi

packages=(
  cmake ninja-build g++ pkg-config git ca-certificates
  libglm-dev nlohmann-json3-dev libcli11-dev
  libinsighttoolkit5-dev libdcmtk-dev zlib1g-dev libopenimageio-dev openimageio-tools
  libhidapi-dev libusb-1.0-0-dev umockdev libumockdev-dev
  libglfw3-dev libgl-dev libgl1-mesa-dri libimgui-dev xvfb xauth
  libgtest-dev libgmock-dev libbenchmark-dev
  clang clang-tidy clang-format libclang-rt-14-dev
  fonts-dejavu-core
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if [ ${#missing[@]} -gt 0 ]; then
  echo "setup: installing ${missing[*]}"
  $SUDO apt-get update -qq
  DEBIAN_FRONTEND=noninteractive $SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

# The head CT: Debian's invesalius-examples package ships Cranium.inv3 (GPL-2).
ct="$here/data/Cranium.inv3"
if [ ! -s "$ct" ]; then
  tmp=$(mktemp -d)
  trap 'rm -rf "$tmp"' EXIT
  (cd "$tmp" && apt-get download invesalius-examples >/dev/null 2>&1) || {
    $SUDO apt-get update -qq
    (cd "$tmp" && apt-get download invesalius-examples)
  }
  dpkg -x "$tmp"/invesalius-examples_*.deb "$tmp/x"
  mkdir -p "$here/data"
  found=$(find "$tmp/x" -name 'Cranium.inv3*' | head -n 1)
  case "$found" in
    *.gz) gunzip -c "$found" > "$ct.part" ;;
    *) cp "$found" "$ct.part" ;;
  esac
  mv "$ct.part" "$ct"
  echo "setup: head CT at data/Cranium.inv3"
fi

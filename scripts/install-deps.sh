#!/usr/bin/env bash
# Installs SensorClouds' build and test dependencies from Debian 12's packages.
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libnanoflann-dev libtbb-dev libyaml-cpp-dev libcli11-dev libfmt-dev libspdlog-dev liblzf-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libtiff-dev libpng-dev zlib1g-dev
  libpcl-dev liboctomap-dev
  liburdfdom-dev liborocos-kdl-dev
  python3 gnuplot-nox
)
missing=()
for p in "${packages[@]}"; do
  dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed" || missing+=("$p")
done
if ((${#missing[@]})); then
  sudo_cmd=()
  [[ $(id -u) -eq 0 ]] || sudo_cmd=(sudo)
  echo "Installing: ${missing[*]}"
  "${sudo_cmd[@]}" apt-get update -qq
  DEBIAN_FRONTEND=noninteractive "${sudo_cmd[@]}" apt-get install -y -qq --no-install-recommends "${missing[@]}"
fi

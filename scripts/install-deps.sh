#!/usr/bin/env bash
# Installs SensorClouds' build and test dependencies from Debian 12's packages (--tests: also
# what only the tests need).
set -euo pipefail
packages=(
  build-essential cmake ninja-build pkg-config
  libeigen3-dev libnanoflann-dev libtbb-dev libyaml-cpp-dev libcli11-dev libfmt-dev libspdlog-dev liblzf-dev
  libgtest-dev libgmock-dev libbenchmark-dev
  libtiff-dev libpng-dev zlib1g-dev
  libpcl-dev liboctomap-dev
  liburdfdom-dev liborocos-kdl-dev
  libboost-dev nlohmann-json3-dev
  cyclonedds-dev cyclonedds-tools libzstd-dev liblz4-dev
  # Fast DDS (ROS 2's default middleware) and its serializer: the tests' second DDS vendor
  libfastcdr-dev libfastrtps-dev
  python3 gnuplot-nox
)
# The viewer's page is bundled with npm at build time; a Node.js that is already there (with its
# npm) is used as it is.
command -v npm >/dev/null 2>&1 || packages+=(nodejs npm)
# The viewer's browser tests drive Debian's Chromium: for the test command only.
[[ ${1:-} == --tests ]] && packages+=(chromium)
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

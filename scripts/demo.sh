#!/usr/bin/env bash
# The main job: install, build, and run the embedded default application.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh
scripts/build.sh
exec build/bin/sensorclouds demo "$@"

#!/usr/bin/env bash
# Installs what the benchmark needs, builds the CLI, runs every workload of `sensorclouds bench`
# (ours and the peers, PCL and OctoMap, in one process) and regenerates docs/bench/ and the
# README's benchmark section. Arguments go to the bench, e.g. `scripts/bench.sh --reps 50`.
set -euo pipefail
cd "$(dirname "$0")/.."
scripts/install-deps.sh  # includes python3 and gnuplot for the report
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build --parallel "$(nproc)" --target sensorclouds
mkdir -p docs/bench
build/bin/sensorclouds bench --json docs/bench/results.json "$@" | tee docs/bench/results.txt
python3 scripts/bench_report.py docs/bench/results.json --readme README.md \
  --chart docs/bench/bench.png --table docs/bench/results.md
echo "Wrote docs/bench/results.json, docs/bench/bench.png, docs/bench/results.md and README.md's benchmark section"

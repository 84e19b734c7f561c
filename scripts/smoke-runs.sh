#!/usr/bin/env bash
# Runs every algorithm's smoke preset (seed 0) into DIR/ALGO with the release binaries: the record a
# refactoring is checked against (scripts/compare_runs.py BEFORE AFTER). ~10 s with data and skills cached.
set -euo pipefail
out=${1:?usage: scripts/smoke-runs.sh DIR}
cd "$(dirname "$0")/.."
mkdir -p "$out"
for algo in sac sac-rnd sac-her pearl pearl-rnd spirl simpl sisl; do
  rm -rf "${out:?}/$algo"
  if target/release/sisl run configs/maze2d-smoke.toml --algo "$algo" --seed 0 --out "$out/$algo" >"$out/$algo.log" 2>&1; then
    echo "$algo: ok"
  else
    echo "$algo: FAILED (see $out/$algo.log)"; exit 1
  fi
done

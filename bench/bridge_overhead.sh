#!/usr/bin/env bash
# Median seconds per meta-training iteration with ACTORS actors on this host vs the same actors on
# "another host" (a second iceoryx2 domain reached only through the zenoh bridges over loopback TCP).
# Usage: bench/bridge_overhead.sh [ACTORS=2] [ITERATIONS=30]   (after cargo build --release)
set -euo pipefail
cd "$(dirname "$0")/.."
actors=${1:-2}; iterations=${2:-30}
sisl=target/release/sisl
tmp=$(mktemp -d); trap 'rm -rf "$tmp"' EXIT
median() { # median time between consecutive train rows of a metrics.csv (wall_s is since the start)
  python3 - "$1" <<'PY'
import csv, statistics, sys
wall = [float(r["wall_s"]) for r in csv.DictReader(open(sys.argv[1])) if r["phase"] == "train"]
print(f"{statistics.median(b - a for a, b in zip(wall, wall[1:])):.4f}")
PY
}
one() { # one run: $1 = local | bridged
  local dir=$tmp/$1 tag=$$$1
  "$sisl" run configs/maze2d-smoke.toml --algo=simpl --set run.iterations="$iterations" --out "$dir/run" \
    --cache "$tmp/cache" --prepare-only "$dir/current" >/dev/null 2>&1
  local remote=hub$tag pids=()
  [ "$1" = bridged ] && remote=remote$tag
  SISL_IPC_DOMAIN=hub$tag "$sisl" role skill-trainer "$dir/current" >/dev/null 2>&1 & pids+=($!)
  if [ "$1" = bridged ]; then
    local port=$((20000 + RANDOM % 20000))
    SISL_IPC_DOMAIN=hub$tag "$sisl" role bridge "$dir/current" --listen "tcp/127.0.0.1:$port" >/dev/null 2>&1 & pids+=($!)
    SISL_IPC_DOMAIN=$remote "$sisl" role bridge "$dir/current" --connect "tcp/127.0.0.1:$port" >/dev/null 2>&1 & pids+=($!)
  fi
  for _ in $(seq "$actors"); do SISL_IPC_DOMAIN=$remote "$sisl" role actor "$dir/current" >/dev/null 2>&1 & pids+=($!); done
  SISL_IPC_DOMAIN=hub$tag "$sisl" role learner "$dir/current" >"$dir/learner.log" 2>&1
  wait "${pids[@]}"
  rm -rf "/tmp/iceoryx2/domains/hub$tag" "/tmp/iceoryx2/domains/remote$tag" /dev/shm/iox2_hub"$tag"_* /dev/shm/iox2_remote"$tag"_*
  median "$(dirname "$(readlink -f "$dir/run/run.json")")/metrics.csv"
}
local_s=$(one local); bridged_s=$(one bridged)
python3 -c "import sys; l, b = map(float, sys.argv[1:]); print(f'median s/iteration, $actors actors, $iterations iterations: local {l:.3f}, bridged {b:.3f} ({b / l:.2f}x)')" "$local_s" "$bridged_s"

#!/usr/bin/env bash
# The docker compose smoke run (CI): `docker compose up --scale actor=3` on the smoke config from the
# release binaries already built, then checks the run directory and every container's exit code.
# Usage: scripts/compose-smoke.sh   (after cargo build --release; needs Docker Engine and compose)
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/compose-common.sh
compose_setup compose-smoke
start=$(date +%s)
SISL_CONFIG=configs/maze2d-smoke.toml SISL_ALGO=${SISL_ALGO:-simpl} SISL_TRACE=1 timeout 600 "${compose[@]}" -p "$project" "${compose_args[@]}" up --build --scale actor=3 --no-color >"$log" 2>&1 \
  || fail "docker compose up failed"
for id in $(dc ps -q); do
  name=$(docker inspect -f '{{.Name}}' "$id")
  code=$(docker inspect -f '{{.State.ExitCode}}' "$id")
  [ "$code" = 0 ] || fail "container $name exited with $code"
done
[ "$(dc ps -q actor | wc -l)" = 3 ] || fail "expected 3 actor containers"
grep -q "learner: 3 actors connected" "$log" || fail "the learner did not see 3 actors"
run_dir=runs/$(basename "$(cat runs/compose/current)")   # the file holds the container's path
for f in summary.json metrics.csv returns.csv checkpoints/learner/state.json plots/meta-train.png plots/meta-test.png; do
  [ -e "$run_dir/$f" ] || fail "$run_dir/$f missing"
done
for f in learner actor-0 actor-1 actor-2; do
  python3 -c "import json,sys; e=json.load(open(sys.argv[1])); sys.exit(0 if any(x.get('name') == 'collect' or x.get('name') == 'env_step' for x in e) else 1)" \
    "$run_dir/traces/$f.json" || fail "$run_dir/traces/$f.json is not a trace with spans"
done
train=$(grep -c '^train,' "$run_dir/metrics.csv"); test=$(grep -c '^test,' "$run_dir/metrics.csv")
[ "$train" = 4 ] && [ "$test" = 3 ] || fail "$run_dir/metrics.csv: $train train and $test test rows (want 4 and 3)"
echo "compose-smoke: ok: 3 actors, $train + $test iterations and 4 traces in $run_dir, $(( $(date +%s) - start )) s"

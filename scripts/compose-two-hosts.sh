#!/usr/bin/env bash
# The two-host bridge run (CI): docker/two-hosts.yml on the smoke config — a "learner host" and an
# "actor host" with separate IPC namespaces and iceoryx2 directories, joined only by the zenoh bridges
# over a network — then checks that the run completed with every actor remote.
# Usage: scripts/compose-two-hosts.sh   (after cargo build --release; needs Docker Engine and compose)
set -euo pipefail
cd "$(dirname "$0")/.."
. scripts/compose-common.sh
compose_setup compose-two-hosts -f docker/two-hosts.yml --project-directory .
start=$(date +%s)
SISL_CONFIG=configs/maze2d-smoke.toml SISL_ALGO=${SISL_ALGO:-simpl} timeout 600 "${compose[@]}" -p "$project" "${compose_args[@]}" up --build --scale actor=2 --no-color >"$log" 2>&1 || fail "docker compose up failed"
for id in $(dc ps -q); do
  name=$(docker inspect -f '{{.Name}}' "$id")
  code=$(docker inspect -f '{{.State.ExitCode}}' "$id")
  [ "$code" = 0 ] || fail "container $name exited with $code"
done
# The learner joined the hub bridge's IPC namespace, the actors the remote bridge's: two, not one.
ipc_of() { docker inspect -f '{{.HostConfig.IpcMode}}' "$1"; }
[ "$(ipc_of "$(dc ps -q learner)")" = "container:$(dc ps -q bridge-hub)" ] || fail "the learner is not in the learner host's IPC namespace"
for a in $(dc ps -q actor); do
  [ "$(ipc_of "$a")" = "container:$(dc ps -q bridge-remote)" ] || fail "actor $a is not in the actor host's IPC namespace"
done
[ "$(dc ps -q bridge-hub)" != "$(dc ps -q bridge-remote)" ] || fail "one IPC namespace for both hosts"
grep -q "learner: 2 actors connected" "$log" || fail "the learner did not see the 2 remote actors"
grep -q "remote actor 32 joined" "$log" && grep -q "remote actor 33 joined" "$log" || fail "the hub bridge did not see actors 32 and 33"
sent=$(grep -o "actor host): done: [0-9]* blobs, [0-9]* trajectories" "$log" | grep -o "[0-9]* trajectories" | grep -o "[0-9]*")
got=$(grep -o "learner host): done: [0-9]* blobs, [0-9]* trajectories" "$log" | grep -o "[0-9]* trajectories" | grep -o "[0-9]*")
[ -n "$sent" ] && [ "$sent" -gt 0 ] && [ "$sent" = "$got" ] || fail "trajectories sent $sent, received $got"
run_dir=runs/$(basename "$(cat runs/two-hosts/current)")
train=$(grep -c '^train,' "$run_dir/metrics.csv"); test=$(grep -c '^test,' "$run_dir/metrics.csv")
[ "$train" = 4 ] && [ "$test" = 3 ] || fail "$run_dir/metrics.csv: $train train and $test test rows (want 4 and 3)"
echo "compose-two-hosts: ok: 2 remote actors, $sent trajectories over the bridge, $train + $test iterations in $run_dir, $(( $(date +%s) - start )) s"

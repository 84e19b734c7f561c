# Sourced by the compose scripts: `compose_setup NAME [COMPOSE ARGS...]` picks docker compose v2 or
# docker-compose v1, names a project, and defines `dc` (compose on that project), `log`, `fail` (one
# line plus the log's tail, exit 1) and the cleanup on exit; it also checks the release binaries.
compose_setup() {
  script=$1; shift
  if docker compose version >/dev/null 2>&1; then compose=(docker compose); else compose=(docker-compose); fi
  project="sisl-$script-$$"
  compose_args=("$@")
  log=$(mktemp)
  trap 'dc down --volumes --remove-orphans >/dev/null 2>&1 || true; rm -f "$log"' EXIT
  for b in sisl sisl-skill-trainer sisl-learner sisl-actor sisl-bridge; do
    [ -x "target/release/$b" ] || { echo "$script: target/release/$b missing: run cargo build --release first" >&2; exit 1; }
  done
}
dc() { "${compose[@]}" -p "$project" "${compose_args[@]}" "$@"; }
fail() { echo "$script: $*" >&2; tail -n 40 "$log" >&2; exit 1; }

# `docker compose up` (or docker-compose up): the run of SISL_CONFIG (default: the smoke preset) as
# containers — prepare (data, skills, run directory), skill-trainer, learner, actors — talking through
# iceoryx2 shared memory exactly as `sisl run`'s processes do. Needs `cargo build --release` first:
# the image is the release binaries FROM scratch (docker/Dockerfile).
#   SISL_CONFIG=configs/maze2d-small.toml SISL_ALGO=sisl docker compose up --scale actor=3
# Results land in ./runs/ (the run directory's path is in runs/compose/current).
x-sisl: &sisl
  image: sisl-local:latest
  # iceoryx2 needs the same /dev/shm (ipc: host) and the same service directory in every container.
  ipc: host
  working_dir: /work
  environment:
    # SISL_TRACE=1: the learner and each actor write a Chrome trace into RUN_DIR/traces/.
    SISL_TRACE: ${SISL_TRACE:-}
  volumes:
    - ./configs:/work/configs:ro
    - ./runs:/work/runs
    - /tmp/iceoryx2:/tmp/iceoryx2
    # The C runtime the binaries link, from the host that built them (the image has no base).
    - /lib/x86_64-linux-gnu:/lib/x86_64-linux-gnu:ro
    - /lib64:/lib64:ro

services:
  prepare:
    <<: *sisl
    build:
      context: .
      dockerfile: docker/Dockerfile
    # SISL_ALGO (sac, sac-rnd, spirl, simpl, sisl) overrides the config's run.algo when set.
    command: ["run", "${SISL_CONFIG:-configs/maze2d-smoke.toml}", "--algo=${SISL_ALGO:-}", "--prepare-only", "runs/compose/current"]
  skill-trainer:
    <<: *sisl
    command: ["role", "skill-trainer", "runs/compose/current"]
    depends_on:
      prepare:
        condition: service_completed_successfully
  learner:
    <<: *sisl
    command: ["role", "learner", "runs/compose/current"]
    depends_on:
      prepare:
        condition: service_completed_successfully
  actor:
    <<: *sisl
    command: ["role", "actor", "runs/compose/current"]
    # A killed actor comes back and takes the free id; meanwhile the learner gave its episodes away.
    restart: on-failure
    depends_on:
      prepare:
        condition: service_completed_successfully

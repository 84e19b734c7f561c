# Two hosts that share no memory, on one machine (CI's bridge test, and a template for a real second
# host): the "learner host" containers share one IPC namespace and iceoryx2 directory, the "actor host"
# containers another, and the only way between them is the zenoh bridges over the network.
#   docker compose -f docker/two-hosts.yml --project-directory . up --scale actor=2
# On real hosts: run the learner-host services on one, and on each actor host the bridge with
# --connect tcp/LEARNER_HOST:7447 and its actors with --first-id N (ids must be unique per run).
x-learner-host: &learner_host
  image: sisl-local:latest
  working_dir: /work
  volumes:
    - ./configs:/work/configs:ro
    - ./runs:/work/runs
    - /lib/x86_64-linux-gnu:/lib/x86_64-linux-gnu:ro
    - /lib64:/lib64:ro
    - learner-iceoryx2:/tmp/iceoryx2
x-actor-host: &actor_host
  image: sisl-local:latest
  working_dir: /work
  volumes:
    - ./configs:/work/configs:ro
    - ./runs:/work/runs
    - /lib/x86_64-linux-gnu:/lib/x86_64-linux-gnu:ro
    - /lib64:/lib64:ro
    - actor-iceoryx2:/tmp/iceoryx2
x-prepared: &prepared
  prepare:
    condition: service_completed_successfully

services:
  prepare:
    <<: *learner_host
    build:
      context: .
      dockerfile: docker/Dockerfile
    network_mode: none
    command: ["run", "${SISL_CONFIG:-configs/maze2d-smoke.toml}", "--algo=${SISL_ALGO:-}", "--prepare-only", "runs/two-hosts/current"]

  # The learner's host: its bridge owns the IPC namespace the skill-trainer and learner join.
  bridge-hub:
    <<: *learner_host
    ipc: shareable
    networks: [wan]
    command: ["role", "bridge", "runs/two-hosts/current", "--listen", "tcp/0.0.0.0:7447"]
    depends_on: *prepared
  skill-trainer:
    <<: *learner_host
    ipc: "service:bridge-hub"
    network_mode: none
    command: ["role", "skill-trainer", "runs/two-hosts/current"]
    depends_on: {bridge-hub: {condition: service_started}}
  learner:
    <<: *learner_host
    ipc: "service:bridge-hub"
    network_mode: none
    command: ["role", "learner", "runs/two-hosts/current"]
    depends_on: {bridge-hub: {condition: service_started}}

  # The actor host: its own IPC namespace and iceoryx2 directory; the network is its only way out.
  bridge-remote:
    <<: *actor_host
    ipc: shareable
    networks: [wan]
    command: ["role", "bridge", "runs/two-hosts/current", "--connect", "tcp/bridge-hub:7447"]
    depends_on: *prepared
  actor:
    <<: *actor_host
    ipc: "service:bridge-remote"
    network_mode: none
    command: ["role", "actor", "runs/two-hosts/current", "--first-id", "32"]
    restart: on-failure
    depends_on: {bridge-remote: {condition: service_started}}

networks:
  wan: {}

volumes:
  learner-iceoryx2: {}
  actor-iceoryx2: {}

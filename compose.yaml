# The single definition of the system. `docker compose up` runs it in containers;
# `alex up` runs the same commands, with the same environment, as local processes.
# Every endpoint is on 127.0.0.1 by default (network_mode: host); point
# ALEX_ZENOH_CONNECT at a router elsewhere to spread services over machines.
# Healthchecks read the age of each service's heartbeat file, which it touches from
# its working loop while its session has a router ($ALEX_HEALTH_DIR/<service>;
# alex_platform/heartbeat.py, docs/docker.md "Healthchecks"): no Python, no session.
name: alex

x-service: &service
  image: ${ALEX_IMAGE:-alex-ambient:latest}
  # Only used when the image is missing (or `docker compose build`): with a
  # registry this builds on python:3.11-slim; scripts/build-image.sh builds it
  # without one. `network: host` because the engine may run with no bridge.
  build:
    context: .
    dockerfile: Dockerfile
    network: host
    args:
      BASE_IMAGE: ${BASE_IMAGE:-python:3.11-slim}
  network_mode: host
  init: true
  restart: unless-stopped
  volumes:
    - secrets:/app/.alex/secrets  # the logins (and certificates) of this system

x-env: &env
  ALEX_ZENOH_CONNECT: ${ALEX_ZENOH_CONNECT:-tcp/127.0.0.1:7447}
  # Locked by default (docs/security.md): each service logs in as itself (its
  # ALEX_ZENOH_USER below) with its own password, from the store the router makes on
  # its first start in the volume `secrets`; the router's ACL lets it write only its
  # own keys. ALEX_INSECURE=1: an open bus, for development. ALEX_TLS=1: TLS.
  ALEX_ZENOH_LOGINS: .alex/secrets/logins.json
  ALEX_INSECURE: ${ALEX_INSECURE:-}
  ALEX_TLS: ${ALEX_TLS:-}
  ALEX_PREFIX: ${ALEX_PREFIX:-alex}
  ALEX_LOG_LEVEL: ${ALEX_LOG_LEVEL:-INFO}

x-device-env: &device-env
  <<: *env
  ALEX_DEVICE_STALE_AFTER_S: ${ALEX_DEVICE_STALE_AFTER_S:-1.0}
  ALEX_CAMERA_WIDTH: ${ALEX_CAMERA_WIDTH:-160}
  ALEX_CAMERA_HEIGHT: ${ALEX_CAMERA_HEIGHT:-120}
  ALEX_CAMERA_COLOURS: ${ALEX_CAMERA_COLOURS:-blue,white,green,red,yellow}  # yellow: obstacles

x-after-router: &after-router
  router:
    condition: service_healthy

x-after-world: &after-world
  router:
    condition: service_healthy
  world:
    condition: service_started

services:
  router:
    <<: *service
    command: ["python", "-m", "services.router"]
    environment:
      <<: *env
      ALEX_ROUTER_HOST: ${ALEX_ROUTER_HOST:-127.0.0.1}
      ALEX_ROUTER_PORT: ${ALEX_ROUTER_PORT:-7447}
      ALEX_TLS_HOSTS: ${ALEX_TLS_HOSTS:-}  # with ALEX_TLS=1: more names its certificate is for
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/router" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 1s
      timeout: 2s
      retries: 3
      start_period: 30s

  # The simulated world: PyBullet arena, rover and door (privileged ground truth).
  world:
    <<: *service
    command: ["python", "-m", "services.world"]
    environment:
      <<: *env
      ALEX_ZENOH_USER: world
      ALEX_WORLD_CLOCK: ${ALEX_WORLD_CLOCK:-realtime}
      ALEX_WORLD_SEED: ${ALEX_WORLD_SEED:-0}
      ALEX_WORLD_EPISODE_S: ${ALEX_WORLD_EPISODE_S:-30}
      ALEX_WORLD_BEAM_DEG: ${ALEX_WORLD_BEAM_DEG:-0}  # the distance sensor's half-angle ...
      ALEX_WORLD_BEAM_RAYS: ${ALEX_WORLD_BEAM_RAYS:-1}  # ... and rays: one thin ray
      ALEX_WORLD_OBSTACLES: ${ALEX_WORLD_OBSTACLES:-yellow}  # or grey (README)
      ALEX_CAMERA_WIDTH: ${ALEX_CAMERA_WIDTH:-160}
      ALEX_CAMERA_HEIGHT: ${ALEX_CAMERA_HEIGHT:-120}
    depends_on: *after-router
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/world" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 2s
      timeout: 2s
      retries: 3
      start_period: 60s

  # Sensors and effectors of the rover, each an autonomous device.
  distance:
    <<: *service
    command: ["python", "-m", "devices", "distance"]
    environment:
      <<: *device-env
      ALEX_ZENOH_USER: distance
    depends_on: *after-world
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/distance" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 2s
      timeout: 2s
      retries: 3
      start_period: 60s

  encoders:
    <<: *service
    command: ["python", "-m", "devices", "encoders"]
    environment:
      <<: *device-env
      ALEX_ZENOH_USER: encoders
    depends_on: *after-world
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/encoders" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 2s
      timeout: 2s
      retries: 3
      start_period: 60s

  camera:
    <<: *service
    profiles: ["camera"]
    command: ["python", "-m", "devices", "camera"]
    environment:
      <<: *device-env
      ALEX_ZENOH_USER: camera
    depends_on: *after-world
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/camera" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 2s
      timeout: 2s
      retries: 3
      start_period: 60s

  left-wheel:
    <<: *service
    command: ["python", "-m", "devices", "left-wheel"]
    environment:
      <<: *device-env
      ALEX_ZENOH_USER: left-wheel
    depends_on: *after-world
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/left-wheel" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 2s
      timeout: 2s
      retries: 3
      start_period: 60s

  right-wheel:
    <<: *service
    command: ["python", "-m", "devices", "right-wheel"]
    environment:
      <<: *device-env
      ALEX_ZENOH_USER: right-wheel
    depends_on: *after-world
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/right-wheel" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 2s
      timeout: 2s
      retries: 3
      start_period: 60s

  door:
    <<: *service
    profiles: ["door"]
    command: ["python", "-m", "devices", "door"]
    environment:
      <<: *device-env
      ALEX_ZENOH_USER: door
    depends_on: *after-world
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/door" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 2s
      timeout: 2s
      retries: 3
      start_period: 60s

  # One ALEX learner per effector; each keeps its agents in a volume.
  alex-left-wheel:
    <<: *service
    command: ["python", "-m", "services.learner"]
    environment:
      <<: *env
      ALEX_ZENOH_USER: alex-left-wheel
      ALEX_LEARNER_EFFECTOR: left-wheel
      ALEX_LEARNER_STORE: ${ALEX_STORE_DIR:-.alex/stores}/left-wheel.sqlite
      ALEX_LEARNER: ${ALEX_LEARNER:-}  # separating, consistent, memory or spec; empty: separating, or the store's
      ALEX_LEARNER_CONFIG: ${ALEX_LEARNER_CONFIG:-}  # JSON of AlexConfig fields on top of it
      ALEX_WORLD_CLOCK: ${ALEX_WORLD_CLOCK:-realtime}
    volumes:
      - secrets:/app/.alex/secrets
      - learner-stores:/app/.alex/stores
    depends_on:
      <<: *after-world
      left-wheel:
        condition: service_started
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/alex-left-wheel" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 2s
      timeout: 2s
      retries: 3
      start_period: 60s

  alex-right-wheel:
    <<: *service
    command: ["python", "-m", "services.learner"]
    environment:
      <<: *env
      ALEX_ZENOH_USER: alex-right-wheel
      ALEX_LEARNER_EFFECTOR: right-wheel
      ALEX_LEARNER_STORE: ${ALEX_STORE_DIR:-.alex/stores}/right-wheel.sqlite
      ALEX_LEARNER: ${ALEX_LEARNER:-}  # separating, consistent, memory or spec; empty: separating, or the store's
      ALEX_LEARNER_CONFIG: ${ALEX_LEARNER_CONFIG:-}  # JSON of AlexConfig fields on top of it
      ALEX_WORLD_CLOCK: ${ALEX_WORLD_CLOCK:-realtime}
    volumes:
      - secrets:/app/.alex/secrets
      - learner-stores:/app/.alex/stores
    depends_on:
      <<: *after-world
      right-wheel:
        condition: service_started
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/alex-right-wheel" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 2s
      timeout: 2s
      retries: 3
      start_period: 60s

  alex-door:
    <<: *service
    profiles: ["door"]
    command: ["python", "-m", "services.learner"]
    environment:
      <<: *env
      ALEX_ZENOH_USER: alex-door
      ALEX_LEARNER_EFFECTOR: door
      ALEX_LEARNER_STORE: ${ALEX_STORE_DIR:-.alex/stores}/door.sqlite
      ALEX_LEARNER: ${ALEX_LEARNER:-}  # separating, consistent, memory or spec; empty: separating, or the store's
      ALEX_LEARNER_CONFIG: ${ALEX_LEARNER_CONFIG:-}  # JSON of AlexConfig fields on top of it
      ALEX_WORLD_CLOCK: ${ALEX_WORLD_CLOCK:-realtime}
    volumes:
      - secrets:/app/.alex/secrets
      - learner-stores:/app/.alex/stores
    depends_on:
      <<: *after-world
      door:
        condition: service_started
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/alex-door" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 2s
      timeout: 2s
      retries: 3
      start_period: 60s

  # The virtual tutor: a planner with ground truth, demonstrating on alex/tutor/<effector>.
  tutor:
    <<: *service
    command: ["python", "-m", "services.tutor"]
    environment:
      <<: *env
      ALEX_ZENOH_USER: tutor
      ALEX_TUTOR_MODE: ${ALEX_TUTOR_MODE:-demonstrate}
    depends_on: *after-world
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/tutor" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 2s
      timeout: 2s
      retries: 3
      start_period: 60s

  # The web dashboard: the live map, signals, actions and learners, and teaching by hand
  # (hold a key). http://127.0.0.1:8088 (host network; ALEX_DASHBOARD_HOST to listen
  # elsewhere).
  dashboard:
    <<: *service
    command: ["python", "-m", "services.dashboard"]
    environment:
      <<: *env
      ALEX_ZENOH_USER: dashboard
      ALEX_DASHBOARD_HOST: ${ALEX_DASHBOARD_HOST:-127.0.0.1}
      ALEX_DASHBOARD_PORT: ${ALEX_DASHBOARD_PORT:-8088}
    depends_on: *after-router
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/dashboard" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 2s
      timeout: 2s
      retries: 3
      start_period: 60s

  # Toy devices that need no world: they exercise the runtime (`alex up sine lamp`).
  sine:
    <<: *service
    profiles: ["toy"]
    command: ["python", "-m", "devices", "sine"]
    environment:
      <<: *env
      ALEX_ZENOH_USER: sine
    depends_on: *after-router
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/sine" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 2s
      timeout: 2s
      retries: 3
      start_period: 60s

  lamp:
    <<: *service
    profiles: ["toy"]
    command: ["python", "-m", "devices", "lamp"]
    environment:
      <<: *env
      ALEX_ZENOH_USER: lamp
    depends_on: *after-router
    healthcheck:
      test: ["CMD-SHELL", '[ $$(( $$(date +%s) - $$(stat -c %Y "$${ALEX_HEALTH_DIR:-/tmp/alex-health}/lamp" 2>/dev/null || echo 0) )) -lt 5 ]']
      interval: 2s
      timeout: 2s
      retries: 3
      start_period: 60s

  # Tools (profile `tools`, never started by `up`): the zenoh CLI on the bus, e.g.
  #   docker compose run --rm cli subscribe -k 'alex/**' --decoder json
  #   docker compose run --rm cli liveliness get -k 'alex/**'
  # It logs in as `user` with the config file the router writes next to the logins
  # (none on an open bus), deciding ALEX_INSECURE and ALEX_TLS by the rule every service
  # reads them (alex_platform/zenoh_cli.py: ALEX_INSECURE=0 is a locked bus). (The
  # local launcher ignores `entrypoint`; use the host's `zenoh` there, README.)
  cli:
    <<: *service
    profiles: ["tools"]
    restart: "no"
    entrypoint: ["python", "-m", "alex_platform.zenoh_cli"]
    command: ["liveliness", "get", "-k", "${ALEX_PREFIX:-alex}/**"]
    environment:
      <<: *env
      ALEX_ZENOH_USER: user

  # The experiment runner: `docker compose run --rm runner` (or with its own
  # arguments: `docker compose run --rm runner alex experiment paper ...`).
  # It starts the system as processes inside its container (on a free port);
  # results go to /app/results/paper (`--out` default), the named volume `results`.
  runner:
    <<: *service
    profiles: ["tools"]
    restart: "no"
    command: ["alex", "experiment", "paper"]
    environment:
      <<: *env
    volumes:
      - results:/app/results

volumes:
  learner-stores:
  results:
  secrets:

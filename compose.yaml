# The single definition of the system. `docker compose up` runs it in containers;
# `alex up` runs the same commands, with the same environment, as local processes.
# Every endpoint is on 127.0.0.1 by default (network_mode: host); point
# ALEX_ZENOH_CONNECT at a router elsewhere to spread services over machines.
name: alex

x-service: &service
  image: ${ALEX_IMAGE:-alex-ambient:latest}
  network_mode: host
  init: true
  restart: unless-stopped

x-env: &env
  ALEX_ZENOH_CONNECT: ${ALEX_ZENOH_CONNECT:-tcp/127.0.0.1:7447}
  ALEX_PREFIX: ${ALEX_PREFIX:-alex}
  ALEX_LOG_LEVEL: ${ALEX_LOG_LEVEL:-INFO}

x-after-router: &after-router
  router:
    condition: service_healthy

services:
  router:
    <<: *service
    command: ["python", "-m", "services.router"]
    environment:
      <<: *env
      ALEX_ROUTER_HOST: ${ALEX_ROUTER_HOST:-127.0.0.1}
      ALEX_ROUTER_PORT: ${ALEX_ROUTER_PORT:-7447}
    healthcheck:
      test: ["CMD", "alex", "health", "router"]
      interval: 2s
      timeout: 10s
      retries: 15
      start_period: 1s

  # Toy devices that need no world: they exercise the runtime (`alex up sine lamp`).
  sine:
    <<: *service
    command: ["python", "-m", "devices", "sine"]
    environment: *env
    depends_on: *after-router
    healthcheck:
      test: ["CMD", "alex", "health", "device", "sine"]
      interval: 2s
      timeout: 10s
      retries: 15

  lamp:
    <<: *service
    profiles: ["toy"]
    command: ["python", "-m", "devices", "lamp"]
    environment: *env
    depends_on: *after-router
    healthcheck:
      test: ["CMD", "alex", "health", "device", "lamp"]
      interval: 2s
      timeout: 10s
      retries: 15

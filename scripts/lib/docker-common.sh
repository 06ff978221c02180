# shellcheck shell=bash disable=SC2034  # the variables are for the scripts that source this
# Helpers shared by the Docker scripts (docker-env.sh, build-image.sh,
# compose-e2e.sh). Sourced, never run:
#
#   . "$(dirname "${BASH_SOURCE[0]}")/lib/docker-common.sh" NAME
#
# NAME prefixes every log line ("NAME: ..."). Defines ROOT (the repository),
# the ALEX_DOCKER_* locations of the private engine, and log, die, elapsed,
# step, docker_ok. Meant for a script's own shell only: die exits it.

[[ -n "${1:-}" ]] || { echo "docker-common.sh: source it with the script's name" >&2; return 2; }
ALEX_LOG_NAME="$1"

ROOT=$(cd "$(dirname "${BASH_SOURCE[0]}")/../.." && pwd)

# The private engine's locations and versions; the environment may override the
# first five (see the knobs in docker-env.sh and docs/docker.md).
ALEX_DOCKER_DIR="${ALEX_DOCKER_DIR:-/var/lib/alex-docker}"
ALEX_DOCKER_RUN="${ALEX_DOCKER_RUN:-/tmp/alex-docker}"
ALEX_CACHE_DIR="${ALEX_CACHE_DIR:-/var/cache/alex-ci}"
ALEX_BASE_IMAGE="${ALEX_BASE_IMAGE:-alex-base:bookworm}"
ALEX_COMPOSE_VERSION="${ALEX_COMPOSE_VERSION:-v2.40.3}"
ALEX_DOCKER_SOCK="$ALEX_DOCKER_RUN/docker.sock"
ALEX_DOCKER_PIDFILE="$ALEX_DOCKER_RUN/docker.pid"
ALEX_DOCKER_LOG="$ALEX_DOCKER_RUN/dockerd.log"

log() { echo "$ALEX_LOG_NAME: $*" >&2; }
die() { log "ERROR: $*"; exit 1; }

# elapsed T0: seconds since T0 (a `date +%s.%N`), one decimal
elapsed() { awk -v a="$1" -v b="$(date +%s.%N)" 'BEGIN { printf "%.1f", b - a }'; }

# step NAME CMD... : run a step and print how long it took
step() {
    local name="$1"; shift
    local t0
    t0=$(date +%s.%N)
    "$@"
    printf '%s: [%-14s] %6s s\n' "$ALEX_LOG_NAME" "$name" "$(elapsed "$t0")" >&2
}

# Does the engine at DOCKER_HOST answer?
docker_ok() { docker info >/dev/null 2>&1; }

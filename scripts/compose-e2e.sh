#!/usr/bin/env bash
# End-to-end check of compose.yaml under a real Docker engine and Compose v2:
# the default system comes up, learners learn, the camera hot-plugs without
# restarting anything, the system survives a stopped sensor, a learner keeps
# its agents across a restart (SQLite store in a named volume), the `cli` and
# `runner` tools work, the bus is locked (a session without a login is
# refused, a device's login cannot forge another effector's action, a tutor
# action or a world reset, the dashboard still drives), `docker compose
# --profile '*' down` leaves nothing running, hot-plugged profile services
# included, and keeps the logins, and `down -v` leaves nothing behind.
#
#   bash scripts/compose-e2e.sh          (CI: .ci/run, after the test suite)
#
# Needs the host venv (.venv, made by `make test`) for the bus probe
# (scripts/bus_probe.py). Uses its own COMPOSE_PROJECT_NAME and a free router
# port, so it never touches a system on 7447. Stops the dockerd it started on
# exit, failure included (a dockerd that was already running is left running).
#
# Knobs: ALEX_E2E_PORT (router port, default: a free one), ALEX_E2E_SKIP_BUILD=1
# (use the existing image), ALEX_E2E_KEEP_DOCKERD=1 (never stop dockerd).
set -euo pipefail

# shellcheck source=scripts/lib/docker-common.sh
. "$(dirname "${BASH_SOURCE[0]}")/lib/docker-common.sh" compose-e2e
cd "$ROOT"
PY="$ROOT/.venv/bin/python"
[[ -x "$PY" ]] || die "$PY missing; run 'make test' first"
PROBE=("$PY" "$ROOT/scripts/bus_probe.py")

T_ALL=$(date +%s.%N)
TIMINGS=()
fail() { log "FAILED: $*"; exit 1; }
# remember NAME SECONDS: keep a duration for the timings printed at the end
remember() { TIMINGS+=("$(printf '%-14s %6s s' "$1" "$2")"); }
# step NAME FUNCTION: run a step, print and remember its duration (unlike the
# shared step, it also marks where each step begins: the checks log a lot)
step() {
    local name="$1"; shift
    local t0
    t0=$(date +%s.%N)
    log "--- $name"
    "$@"
    local d
    d=$(elapsed "$t0")
    remember "$name" "$d"
    log "[$name] $d s"
}
# docker compose, bounded: no single compose command may hang the script
dc() { timeout "${DC_TIMEOUT:-180}" docker compose "$@"; }

# ------------------------------------------------------------ clean-up trap --
STARTED_DOCKERD=0
DOCKERD_PID=
UP=0
cleanup() {
    local rc=$?
    set +e
    [[ -z "${SECRETS_DIR:-}" ]] || rm -rf "$SECRETS_DIR"
    if [[ $UP == 1 ]]; then
        if [[ $rc != 0 ]]; then
            log "state at failure:"
            docker compose --profile '*' ps -a >&2
            log "docker compose logs --tail 50:"
            docker compose --profile '*' logs --no-color --tail 50 >&2
        fi
        local t0
        t0=$(date +%s.%N)
        timeout 120 docker compose --profile '*' down -v --remove-orphans --timeout 10 >&2
        remember "down -v" "$(elapsed "$t0")"
        log "[down -v] $(elapsed "$t0") s"
        left=$(docker ps -aq --filter "label=com.docker.compose.project=$COMPOSE_PROJECT_NAME"; \
               docker volume ls -q --filter "label=com.docker.compose.project=$COMPOSE_PROJECT_NAME")
        if [[ -n "$left" ]]; then
            log "FAILED: left behind after down -v: $left"
            [[ $rc != 0 ]] || rc=1
        fi
    fi
    if [[ $STARTED_DOCKERD == 1 && "${ALEX_E2E_KEEP_DOCKERD:-0}" != 1 ]]; then
        log "stopping dockerd pid $DOCKERD_PID"
        local t1
        t1=$(date +%s.%N)
        "$ROOT/scripts/docker-env.sh" stop
        remember "dockerd stop" "$(elapsed "$t1")"
    elif [[ -n "$DOCKERD_PID" ]]; then
        log "dockerd pid $DOCKERD_PID was running before this script: left running"
    fi
    if ((${#TIMINGS[@]})); then
        log "timings:"
        printf 'compose-e2e:   %s\n' "${TIMINGS[@]}" >&2
    fi
    log "total $(elapsed "$T_ALL") s: $([[ $rc == 0 ]] && echo PASSED || echo "FAILED (exit $rc)")"
    exit "$rc"
}
trap cleanup EXIT
trap 'exit 130' INT
trap 'exit 143' TERM

# ------------------------------------------------------------------- steps --
setup_engine() {
    if "$ROOT/scripts/docker-env.sh" status >/dev/null 2>&1; then STARTED_DOCKERD=0; else STARTED_DOCKERD=1; fi
    # shellcheck source=scripts/docker-env.sh
    . "$ROOT/scripts/docker-env.sh"
    DOCKERD_PID=$(cat "$ALEX_DOCKER_PIDFILE")
    log "dockerd pid $DOCKERD_PID ($([[ $STARTED_DOCKERD == 1 ]] && echo "started here" || echo "already running"))"
}

build_image() {
    if [[ "${ALEX_E2E_SKIP_BUILD:-0}" == 1 ]]; then
        docker image inspect "${ALEX_IMAGE:-alex-ambient:latest}" >/dev/null || fail "no image"
        log "ALEX_E2E_SKIP_BUILD=1: using the existing image"
        return 0
    fi
    "$ROOT/scripts/build-image.sh"
}

free_port() {
    "$PY" -c 'import socket; s = socket.socket(); s.bind(("127.0.0.1", 0)); print(s.getsockname()[1])'
}

choose_port() {
    local port="${ALEX_E2E_PORT:-}"
    if [[ -z "$port" ]]; then
        port=$(free_port)
    fi
    export COMPOSE_PROJECT_NAME="alex-e2e-$$-$(date +%s)"
    export ALEX_ROUTER_HOST=127.0.0.1 ALEX_ROUTER_PORT="$port"
    export ALEX_ZENOH_CONNECT="tcp/127.0.0.1:$port"
    ALEX_DASHBOARD_PORT=$(free_port)
    export ALEX_DASHBOARD_PORT
    PREFIX="${ALEX_PREFIX:-alex}"
    log "project $COMPOSE_PROJECT_NAME, router tcp/127.0.0.1:$port, prefix $PREFIX"
}

DEFAULT_TOKENS=(service/router service/world service/tutor service/dashboard device/distance
                device/encoders device/left-wheel device/right-wheel learner/left-wheel
                learner/right-wheel)

SECRETS_DIR=
# user_login: the store the router made on its first start, copied out of the
# volume into a private folder; the host's probes log in as `user` with it
user_login() {
    [[ -n "$SECRETS_DIR" ]] || SECRETS_DIR=$(mktemp -d /tmp/alex-e2e-secrets.XXXXXX)
    chmod 700 "$SECRETS_DIR"
    dc exec -T router cat .alex/secrets/logins.json >"$SECRETS_DIR/logins.json" \
        || fail "no logins store in the router's volume"
    export ALEX_ZENOH_USER=user ALEX_ZENOH_LOGINS="$SECRETS_DIR/logins.json"
}

compose_up() {
    UP=1
    dc up -d
    user_login
    "${PROBE[@]}" alive --timeout 120 "${DEFAULT_TOKENS[@]}" || fail "not every service became alive"
    local want
    want=$(dc config --services | sort | tr '\n' ' ')
    local running
    running=$(dc ps --status running --services | sort | tr '\n' ' ')
    [[ "$running" == "$want" ]] || fail "running: $running; expected: $want"
    log "running: $running"
}

stat_field() {  # stat_field EFFECTOR FIELD
    "${PROBE[@]}" stats "$1" | "$PY" -c "import json, sys; print(json.load(sys.stdin)['$2'])"
}

learners_learn() {
    local e t1
    for e in left-wheel right-wheel; do
        "${PROBE[@]}" wait-signals --timeout 30 "$e" distance/range 'encoders/*' \
            || fail "$e does not see distance/range and encoders/*"
        t1=$(stat_field "$e" ticks)
        sleep 1
        "${PROBE[@]}" wait-ticks --timeout 20 "$e" "$t1" || fail "$e ticks stuck at $t1"
    done
}

containers() {  # "service id startedAt restarts" of every container of the project
    local id
    for id in $(docker ps -aq --filter "label=com.docker.compose.project=$COMPOSE_PROJECT_NAME"); do
        docker inspect -f '{{index .Config.Labels "com.docker.compose.service"}} {{.Id}} {{.State.StartedAt}} {{.RestartCount}}' "$id"
    done | sort
}

hot_plug_camera() {
    local before after
    before=$(containers)
    local t0
    t0=$(date +%s.%N)
    dc up -d --no-deps camera
    "${PROBE[@]}" alive --timeout 30 device/camera || fail "camera not alive"
    log "camera alive $(elapsed "$t0") s after 'up -d --no-deps camera'"
    local e
    for e in left-wheel right-wheel; do
        "${PROBE[@]}" wait-signals --timeout 20 "$e" camera/white_x 'camera/*' \
            || fail "$e did not gain the camera's signals"
    done
    log "camera signals in both learners $(elapsed "$t0") s after 'up -d --no-deps camera'"
    after=$(containers | grep -v '^camera ')
    if [[ "$before" != "$after" ]]; then
        log "before:"; echo "$before" >&2
        log "after:"; echo "$after" >&2
        fail "a container restarted or changed during the camera hot-plug"
    fi
    log "no other container restarted ($(echo "$before" | wc -l) compared)"
}

stop_encoders() {
    dc stop encoders
    "${PROBE[@]}" gone --timeout 20 device/encoders || fail "encoders still alive after stop"
    local e t1
    for e in left-wheel right-wheel; do
        t1=$(stat_field "$e" ticks)
        sleep 1
        "${PROBE[@]}" wait-ticks --timeout 20 "$e" "$t1" || fail "$e stopped ticking without encoders"
    done
    "${PROBE[@]}" alive --timeout 10 service/world service/router device/distance device/camera \
        || fail "world or sensors gone after stopping encoders"
}

restart_learner() {
    # Wait until the learner has something to keep (the tutor demonstrates).
    "${PROBE[@]}" wait-ticks --timeout 60 --min-agents 1 left-wheel 0 || fail "left-wheel has no agents"
    local agents started_before started_after
    agents=$(stat_field left-wheel agents)
    started_before=$(docker inspect -f '{{.State.StartedAt}}' "$(dc ps -q alex-left-wheel)")
    log "left-wheel before restart: $agents agents (container started $started_before)"
    local t0
    t0=$(date +%s.%N)
    dc restart alex-left-wheel
    log "docker compose restart alex-left-wheel: $(elapsed "$t0") s"
    started_after=$(docker inspect -f '{{.State.StartedAt}}' "$(dc ps -q alex-left-wheel)")
    [[ "$started_after" != "$started_before" ]] || fail "alex-left-wheel did not restart"
    "${PROBE[@]}" alive --timeout 60 learner/left-wheel || fail "learner/left-wheel not back"
    log "learner/left-wheel alive again $(elapsed "$t0") s after the restart began"
    "${PROBE[@]}" wait-ticks --timeout 30 --min-agents "$agents" left-wheel 0 \
        || fail "left-wheel has fewer than $agents agents after the restart (store not kept?)"
    log "left-wheel after restart: $(stat_field left-wheel agents) agents (>= $agents)"
    dc logs --no-color alex-left-wheel 2>&1 | grep -E "agents from" | tail -n 2 >&2 || true
    local store
    store=$(dc exec -T alex-left-wheel sh -c 'ls -ln /app/.alex/stores; stat -c "%U %u" /app/.alex/stores/left-wheel.sqlite')
    echo "$store" >&2
    [[ "$(echo "$store" | tail -n 1)" == "alex 1000" ]] || fail "store not written by alex (uid 1000)"
}

cli_tool() {
    local out
    out=$(dc run --rm -T cli liveliness get -k "$PREFIX/**")
    echo "$out" | head -n 20 >&2
    local t
    for t in service/router service/world device/distance device/left-wheel device/right-wheel \
             device/camera learner/left-wheel learner/right-wheel; do
        grep -q "\"$PREFIX/$t\"" <<<"$out" || fail "cli liveliness get does not list $PREFIX/$t"
    done
    ! grep -q "\"$PREFIX/device/encoders\"" <<<"$out" || fail "cli lists the stopped encoders"
}

dashboard_page() {  # the page is served and its state carries live signals and learners
    "$PY" - "http://127.0.0.1:$ALEX_DASHBOARD_PORT" <<'PYEOF' || fail "dashboard: no live state"
import json, sys, time, urllib.request
url = sys.argv[1]
assert b"Teach by hand" in urllib.request.urlopen(url + "/", timeout=5).read()
deadline = time.monotonic() + 30
while True:
    state = json.load(urllib.request.urlopen(url + "/api/state", timeout=5))
    if "distance/range" in state["signals"] and state["layout"] and state["learners"]:
        break
    assert time.monotonic() < deadline, state
    time.sleep(0.5)
print(f"dashboard: {len(state['signals'])} signals, learners {state['learners']}", file=sys.stderr)
PYEOF
}

locked() {  # the default bus is locked; --profile '*' down takes the hot-plugged too
    local out
    out=$(dc run --rm -T cli liveliness get -k "$PREFIX/service/*")  # the cli logs in as user
    grep -q "\"$PREFIX/service/router\"" <<<"$out" || fail "the cli (as user) lists nothing: $out"
    "${PROBE[@]}" locked "$ALEX_ZENOH_LOGINS" "http://127.0.0.1:$ALEX_DASHBOARD_PORT" \
        || fail "the locked bus let something through, or the dashboard could not drive"
    dc logs --no-color router 2>&1 | grep -q "locked: " || fail "the router does not say it is locked"
    if out=$(dc run --rm -T --no-deps -e ALEX_ZENOH_USER=ghost sine 2>&1); then
        fail "a device that was never paired was taken: $out"
    fi
    grep -q "not paired" <<<"$out" || fail "the refusal of an unpaired device does not say why: $out"
    log "an unpaired device is refused, saying so: $(grep -m1 -o "no router.*not paired?)" <<<"$out")"
    dc exec -T router alex pair thermo >/dev/null || fail "alex pair in the router's container"
    local t0
    t0=$(date +%s.%N)
    until dc logs --no-color router 2>&1 | grep -q "opening again"; do
        awk -v e="$(elapsed "$t0")" 'BEGIN { exit !(e < 20) }' || fail "the router did not take the paired device"
        sleep 0.5
    done
    "${PROBE[@]}" alive --timeout 30 service/router service/world service/tutor service/dashboard \
        device/distance device/camera learner/left-wheel learner/right-wheel \
        || fail "not every service came back after the router opened again"
    log "paired thermo: the router took it and every service was back $(elapsed "$t0") s later"
    local before
    user_login
    before=$(cat "$ALEX_ZENOH_LOGINS")
    dc up -d --no-deps door alex-door  # hot-plug two profile services next to the camera
    "${PROBE[@]}" alive --timeout 60 device/door learner/door || fail "door or alex-door not alive"
    dc --profile '*' down --timeout 10
    local left
    left=$(docker ps -q --filter "label=com.docker.compose.project=$COMPOSE_PROJECT_NAME")
    [[ -z "$left" ]] || fail "running after --profile '*' down: $(docker ps --filter "label=com.docker.compose.project=$COMPOSE_PROJECT_NAME" --format '{{.Names}}')"
    log "--profile '*' down: nothing of the project is running (camera, door and alex-door included)"
    dc up -d router
    user_login
    [[ "$(cat "$ALEX_ZENOH_LOGINS")" == "$before" ]] || fail "the logins changed across down and up"
    log "the logins made on the first start are kept in the volume across down and up"
}

runner_tool() {
    local help
    help=$(dc run --rm -T runner alex --help)
    grep -q "usage: alex" <<<"$help" || fail "runner: alex --help printed: $help"
    if grep -qw experiment <<<"$help"; then
        dc run --rm -T runner alex experiment paper --help >/dev/null \
            || fail "runner: alex experiment paper --help failed"
        log "runner: alex experiment paper --help ok"
    else
        log "runner: 'alex experiment' not in this build yet; alex --help ok"
    fi
    dc run --rm -T runner sh -c 'touch /app/results/.e2e && stat -c "%U %n" /app/results/.e2e' \
        || fail "runner cannot write the results volume"
}

step engine setup_engine
step build-image build_image
step port choose_port
step up compose_up
step learners learners_learn
step dashboard dashboard_page
step hot-plug hot_plug_camera
step stop-encoders stop_encoders
step restart restart_learner
step cli cli_tool
step runner runner_tool
step locked locked
log "all checks passed"

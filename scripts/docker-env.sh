#!/usr/bin/env bash
# Prepare a real Docker engine + Compose v2 on a registry-less Debian 12 machine.
#
#   scripts/docker-env.sh [up]     install, start dockerd, base image, compose plugin
#   scripts/docker-env.sh daemon   only start dockerd (no base image, no compose)
#   scripts/docker-env.sh stop     stop the dockerd started here (by its pid)
#   scripts/docker-env.sh status   say whether it is running
#   scripts/docker-env.sh env      print the export lines (eval "$(... env)")
#   . scripts/docker-env.sh        run "up" in a child bash, then export
#                                  DOCKER_HOST and COMPOSE_BAKE in the caller
#
# Idempotent: every step is skipped when its result already exists, so a second
# run on the same machine takes a few seconds. See docs/docker.md.
#
# Knobs (environment):
#   ALEX_DOCKER_DIR     data root, survives runs        (/var/lib/alex-docker)
#   ALEX_DOCKER_RUN     exec-root, socket, pid, log     (/tmp/alex-docker)
#   ALEX_CACHE_DIR      cached compose binary           (/var/cache/alex-ci)
#   ALEX_BASE_IMAGE     base image name                 (alex-base:bookworm)
#   ALEX_COMPOSE_VERSION                                (v2.40.3)
#   ALEX_STORAGE_DRIVER force a driver (overlay2|vfs)   (overlay2, vfs fallback)
#   DEBIAN_MIRROR       override the mirror found in /etc/apt/sources.list*

# --- sourced: do the work in a child bash (so set -e and the helpers never
# leak into the caller's shell), then export its environment in the caller. --
if [[ "${BASH_SOURCE[0]}" != "$0" ]]; then
    if bash "${BASH_SOURCE[0]}" up; then
        eval "$(bash "${BASH_SOURCE[0]}" env)"
        echo "docker-env: exported DOCKER_HOST=$DOCKER_HOST COMPOSE_BAKE=false DOCKER_BUILDKIT=0" >&2
    else
        echo "docker-env: setup failed" >&2
        return 1
    fi
    return 0
fi

set -euo pipefail
# shellcheck source=scripts/lib/docker-common.sh
. "$(dirname "${BASH_SOURCE[0]}")/lib/docker-common.sh" docker-env
export DOCKER_HOST="unix://$ALEX_DOCKER_SOCK"
export COMPOSE_BAKE=false
# The Debian engine is 20.10 and there is no buildx plugin: use the classic
# builder (a 23+ client with BuildKit on and no buildx refuses to build).
export DOCKER_BUILDKIT=0
# Go from the official tarball lives here on this kind of machine.
case ":$PATH:" in *:/usr/local/go/bin:*) ;; *) PATH="$PATH:/usr/local/go/bin" ;; esac

# ---------------------------------------------------------------- packages --
install_packages() {
    local missing=()
    command -v dockerd >/dev/null 2>&1 || missing+=(docker.io)
    command -v debootstrap >/dev/null 2>&1 || missing+=(debootstrap)
    # /usr/local/bin/docker may be a client only; the engine comes from docker.io.
    if ((${#missing[@]} == 0)); then
        log "packages: dockerd and debootstrap present, skip"
        return 0
    fi
    log "packages: installing ${missing[*]}"
    # Keep apt's postinst from starting a default dockerd (with iptables and a
    # bridge) via invoke-rc.d: policy-rc.d exit 101 = "do not start".
    local made_policy=0
    if [[ ! -e /usr/sbin/policy-rc.d ]]; then
        printf '#!/bin/sh\nexit 101\n' >/usr/sbin/policy-rc.d
        chmod +x /usr/sbin/policy-rc.d
        made_policy=1
    fi
    export DEBIAN_FRONTEND=noninteractive
    apt-get update -qq
    apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
    ((made_policy)) && rm -f /usr/sbin/policy-rc.d
    command -v dockerd >/dev/null || die "dockerd still missing after apt-get install"
    command -v debootstrap >/dev/null || die "debootstrap still missing after apt-get install"
}

# ------------------------------------------------------------------ daemon --
daemon_pid() {
    [[ -s "$ALEX_DOCKER_PIDFILE" ]] || return 1
    local pid
    pid=$(cat "$ALEX_DOCKER_PIDFILE")
    [[ "$pid" =~ ^[0-9]+$ ]] || return 1
    # Only our dockerd: a pidfile left by an earlier boot may name a reused pid,
    # and a SIGKILLed daemon may linger as a zombie (kill -0 still succeeds).
    [[ "$(cat "/proc/$pid/comm" 2>/dev/null)" == dockerd ]] || return 1
    [[ "$(awk '{print $3}' "/proc/$pid/stat" 2>/dev/null)" != Z ]] || return 1
    echo "$pid"
}

# poll TENTHS CMD...: run CMD every 0.1 s until it succeeds (0), at most TENTHS times (1)
poll() {
    local n="$1" _; shift
    for _ in $(seq 1 "$n"); do
        "$@" && return 0
        sleep 0.1
    done
    return 1
}

gone() { ! kill -0 "$1" 2>/dev/null; }

# The engine answers, or the dockerd that should answer has died: stop waiting.
ready_or_gone() { docker_ok || gone "$1"; }

wait_ready() { poll 300 ready_or_gone "$1" && docker_ok; }   # up to 30 s

start_daemon_with() {
    local driver="$1" pid
    mkdir -p "$ALEX_DOCKER_DIR/data" "$ALEX_DOCKER_RUN/exec"
    rm -f "$ALEX_DOCKER_PIDFILE" "$ALEX_DOCKER_SOCK"
    log "daemon: starting dockerd (storage driver $driver), log $ALEX_DOCKER_LOG"
    # setsid + nohup: the daemon outlives this script and its terminal.
    setsid nohup dockerd \
        --iptables=false --ip6tables=false --bridge=none --ip-masq=false \
        --storage-driver="$driver" \
        --data-root "$ALEX_DOCKER_DIR/data" \
        --exec-root "$ALEX_DOCKER_RUN/exec" \
        --pidfile "$ALEX_DOCKER_PIDFILE" \
        -H "unix://$ALEX_DOCKER_SOCK" \
        >>"$ALEX_DOCKER_LOG" 2>&1 </dev/null 9>&- &
    pid=$!
    if wait_ready "$pid"; then
        log "daemon: ready, pid $pid, driver $(docker info -f '{{.Driver}}')"
        echo "$driver" >"$ALEX_DOCKER_RUN/driver"
        return 0
    fi
    log "daemon: dockerd with $driver did not come up; last log lines:"
    tail -n 15 "$ALEX_DOCKER_LOG" >&2 || true
    kill "$pid" 2>/dev/null || true
    poll 50 gone "$pid" || true
    kill -9 "$pid" 2>/dev/null || true
    return 1
}

start_daemon() {
    mkdir -p "$ALEX_DOCKER_RUN"
    local pid
    if pid=$(daemon_pid) && docker_ok; then
        log "daemon: already running, pid $pid, skip"
        return 0
    fi
    if [[ -n "${pid:-}" ]]; then
        log "daemon: pid $pid alive but not answering; stopping it first"
        stop_daemon
    fi
    if [[ -n "${ALEX_STORAGE_DRIVER:-}" ]]; then
        start_daemon_with "$ALEX_STORAGE_DRIVER" || die "dockerd failed with $ALEX_STORAGE_DRIVER"
        return 0
    fi
    if start_daemon_with overlay2; then return 0; fi
    log "daemon: WARNING overlay2 failed; falling back to vfs (slower, bigger: every layer is a full copy)"
    start_daemon_with vfs || die "dockerd failed with both overlay2 and vfs; see $ALEX_DOCKER_LOG"
}

# dockerd leaves its data root bind-mounted on itself and the default netns
# file mounted under the exec-root; undo both so the folders can be removed.
unmount_leftovers() {
    local m
    for m in "$ALEX_DOCKER_RUN/exec/netns/default" "$ALEX_DOCKER_DIR/data"; do
        if grep -qs " $m " /proc/mounts; then umount "$m" 2>/dev/null || umount -l "$m" 2>/dev/null || true; fi
    done
}

stop_daemon() {
    local pid
    if ! pid=$(daemon_pid); then
        log "stop: no dockerd running from $ALEX_DOCKER_PIDFILE"
        rm -f "$ALEX_DOCKER_PIDFILE"
        unmount_leftovers
        return 0
    fi
    log "stop: stopping dockerd pid $pid"
    kill -TERM "$pid"
    if poll 300 gone "$pid"; then   # dockerd stops its containers first (up to ~15 s)
        log "stop: dockerd stopped"
    else
        log "stop: dockerd pid $pid still alive after 30 s, SIGKILL"
        kill -KILL "$pid" 2>/dev/null || true
        sleep 0.5
    fi
    rm -f "$ALEX_DOCKER_PIDFILE"
    unmount_leftovers
}

# -------------------------------------------------------------- base image --
# The bookworm (not -security / -updates) mirror: DEBIAN_MIRROR if set, else
# the first enabled `deb` entry for bookworm in the machine's own apt sources,
# deb822 (*.sources) or one-line (sources.list, *.list) format. No mirror
# address is written here: with none found, say where we looked and stop.
find_mirror() {
    if [[ -n "${DEBIAN_MIRROR:-}" ]]; then echo "$DEBIAN_MIRROR"; return; fi
    local f uri read_files=()
    shopt -s nullglob
    for f in /etc/apt/sources.list.d/*.sources; do
        read_files+=("$f")
        uri=$(awk '
            BEGIN { RS=""; FS="\n" }   # one deb822 stanza per record
            {
                uris=""; suites=""; types=""; enabled="yes"
                for (i = 1; i <= NF; i++) {
                    line = $i
                    if (line ~ /^[ \t]*#/) continue
                    if (tolower(line) ~ /^uris:/)    { sub(/^[^:]*:[ \t]*/, "", line); uris = line }
                    if (tolower(line) ~ /^suites:/)  { sub(/^[^:]*:[ \t]*/, "", line); suites = " " line " " }
                    if (tolower(line) ~ /^types:/)   { sub(/^[^:]*:[ \t]*/, "", line); types = " " line " " }
                    if (tolower(line) ~ /^enabled:/) { sub(/^[^:]*:[ \t]*/, "", line); enabled = tolower(line) }
                }
                if (enabled != "no" && types ~ / deb / && suites ~ / bookworm /) {
                    split(uris, u, /[ \t]+/); print u[1]; exit
                }
            }' "$f")
        [[ -n "$uri" ]] && { echo "$uri"; return; }
    done
    for f in /etc/apt/sources.list /etc/apt/sources.list.d/*.list; do
        [[ -f "$f" ]] || continue
        read_files+=("$f")
        uri=$(awk '$1 == "deb" {
                  i = 2; if ($2 ~ /^\[/) { while ($i !~ /\]$/) i++; i++ }
                  if ($(i+1) == "bookworm") { print $i; exit } }' "$f")
        [[ -n "$uri" ]] && { echo "$uri"; return; }
    done
    die "no bookworm 'deb' mirror in the apt sources (read: ${read_files[*]:-no /etc/apt/sources.list, no /etc/apt/sources.list.d/*.list or *.sources}); set DEBIAN_MIRROR to a Debian mirror URL"
}

build_base_image() {
    if docker image inspect "$ALEX_BASE_IMAGE" >/dev/null 2>&1; then
        log "base image: $ALEX_BASE_IMAGE exists, skip"
        return 0
    fi
    local mirror rootfs
    mirror=$(find_mirror)
    rootfs="$ALEX_DOCKER_DIR/rootfs-bookworm"
    log "base image: debootstrap --variant=minbase bookworm from $mirror"
    rm -rf "$rootfs"
    debootstrap --variant=minbase --include=python3,python3-venv,python3-pip,ca-certificates \
        bookworm "$rootfs" "$mirror" >"$ALEX_DOCKER_RUN/debootstrap.log" 2>&1 \
        || { tail -n 20 "$ALEX_DOCKER_RUN/debootstrap.log" >&2; die "debootstrap failed"; }
    # Slim the rootfs: package caches and lists are not needed at run time.
    rm -rf "$rootfs"/var/cache/apt/archives/*.deb "$rootfs"/var/lib/apt/lists/* \
        "$rootfs"/var/log/*.log "$rootfs"/tmp/* 2>/dev/null || true
    log "base image: docker import -> $ALEX_BASE_IMAGE"
    tar -C "$rootfs" -c . | docker import \
        --change 'ENV LANG=C.UTF-8' \
        --change 'ENV PATH=/usr/local/sbin:/usr/local/bin:/usr/sbin:/usr/bin:/sbin:/bin' \
        --change 'CMD ["/bin/bash"]' \
        - "$ALEX_BASE_IMAGE" >/dev/null
    rm -rf "$rootfs"
    docker run --rm "$ALEX_BASE_IMAGE" python3 --version >&2
}

# ---------------------------------------------------------- compose plugin --
compose_ok() {
    local out
    out=$(docker compose version 2>/dev/null) || return 1
    [[ "$out" == *"${ALEX_COMPOSE_VERSION#v}"* ]]
}

install_compose() {
    local plugin_dir="$HOME/.docker/cli-plugins"
    local plugin="$plugin_dir/docker-compose"
    local cached="$ALEX_CACHE_DIR/docker-compose-$ALEX_COMPOSE_VERSION"
    mkdir -p "$plugin_dir" "$ALEX_CACHE_DIR"
    if [[ -x "$plugin" ]] && compose_ok; then
        log "compose: $plugin is $ALEX_COMPOSE_VERSION, skip"
        [[ -x "$cached" ]] || cp "$plugin" "$cached"
        return 0
    fi
    if [[ -x "$cached" ]]; then
        log "compose: reuse cached $cached"
        install -m 0755 "$cached" "$plugin"
        compose_ok && return 0
        log "compose: cached binary does not report $ALEX_COMPOSE_VERSION; rebuilding"
    fi
    command -v go >/dev/null || die "go not found (expected /usr/local/go/bin/go); cannot build compose"
    log "compose: building github.com/docker/compose/v2@$ALEX_COMPOSE_VERSION with $(go version) (~3-4 min on 2 cores)"
    local work dir
    work=$(mktemp -d /tmp/alex-compose-build.XXXXXX)
    # `go install ...@version` refuses this module (exclude directives in go.mod);
    # build from a writable copy of the downloaded module instead.
    dir=$(cd "$work" && GOFLAGS=-mod=mod go mod download -json "github.com/docker/compose/v2@$ALEX_COMPOSE_VERSION" \
        | sed -n 's/^[[:space:]]*"Dir": "\(.*\)",$/\1/p')
    [[ -n "$dir" && -d "$dir" ]] || die "go mod download gave no module Dir"
    cp -r "$dir" "$work/src"
    chmod -R u+w "$work/src"
    local blog="$ALEX_DOCKER_RUN/compose-build.log"
    (cd "$work/src" && CGO_ENABLED=0 GOFLAGS="-mod=mod -buildvcs=false" go build -trimpath \
        -ldflags "-s -w -X github.com/docker/compose/v2/internal.Version=$ALEX_COMPOSE_VERSION" \
        -o "$cached.tmp" ./cmd) >"$blog" 2>&1 \
        || { tail -n 30 "$blog" >&2; die "go build of compose failed (full log $blog)"; }
    mv "$cached.tmp" "$cached"
    rm -rf "$work"
    install -m 0755 "$cached" "$plugin"
    compose_ok || die "docker compose version does not report $ALEX_COMPOSE_VERSION: $(docker compose version 2>&1)"
}

# -------------------------------------------------------------------- main --
cmd_up() {
    local t0=$SECONDS
    step packages install_packages
    step daemon start_daemon
    step base-image build_base_image
    step compose install_compose
    log "$(docker version -f 'client {{.Client.Version}} / engine {{.Server.Version}} (API {{.Server.APIVersion}})' 2>/dev/null || true)"
    log "$(docker compose version)"
    log "ready in $((SECONDS - t0)) s. Use:  export DOCKER_HOST=$DOCKER_HOST COMPOSE_BAKE=false DOCKER_BUILDKIT=0"
}

cmd_env() {
    echo "export DOCKER_HOST=$DOCKER_HOST"
    echo "export COMPOSE_BAKE=false"
    echo "export DOCKER_BUILDKIT=0"
}

cmd_status() {
    local pid
    if pid=$(daemon_pid) && docker_ok; then
        echo "running: pid $pid, DOCKER_HOST=$DOCKER_HOST, driver $(docker info -f '{{.Driver}}')"
    else
        echo "not running"
        return 1
    fi
}

# One setup at a time on a machine (CI and a developer may both call this).
lock() {
    mkdir -p "$ALEX_DOCKER_RUN"
    exec 9>"$ALEX_DOCKER_RUN/.lock"
    flock -w 900 9 || die "another docker-env.sh holds $ALEX_DOCKER_RUN/.lock"
}

case "${1:-up}" in
    up|start|daemon|stop) lock ;;
esac
case "${1:-up}" in
    up|start) cmd_up ;;
    daemon)   step daemon start_daemon ;;   # only the engine, no image or plugin
    stop)     stop_daemon ;;
    status)   cmd_status ;;
    env)      cmd_env ;;
    mirror)   find_mirror ;;
    *) echo "usage: $0 [up|daemon|stop|status|env|mirror]" >&2; exit 2 ;;
esac

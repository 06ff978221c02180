#!/usr/bin/env bash
# Build the one ALEX ambient image (alex-ambient:latest) without an image
# registry: download every dependency wheel on the host into wheels/, then
# `docker build` on top of alex-base:bookworm (made by scripts/docker-env.sh),
# installing offline from wheels/.
#
#   scripts/docker-env.sh && scripts/build-image.sh
#
# Knobs (environment):
#   BASE_IMAGE        base image build-arg              (alex-base:bookworm)
#   ALEX_IMAGE        tag to build                      (alex-ambient:latest)
#   ALEX_WHEELS       1: offline wheels/; 0: let the image build use the index (1)
#   ALEX_CACHE_DIR    wheel cache, kept between runs    (/var/cache/alex-ci)
#   ALEX_PRUNE        1: remove dangling images of earlier builds (1)
#   PYTHON            host python with pip              (.venv/bin/python, else python3)
#   DOCKER_HOST       defaults to the socket of scripts/docker-env.sh
set -euo pipefail

# shellcheck source=scripts/lib/docker-common.sh
. "$(dirname "${BASH_SOURCE[0]}")/lib/docker-common.sh" build-image
cd "$ROOT"
BASE_IMAGE="${BASE_IMAGE:-alex-base:bookworm}"
ALEX_IMAGE="${ALEX_IMAGE:-alex-ambient:latest}"
DEPS_TAG="${ALEX_IMAGE%:*}-deps:cache"
ALEX_WHEELS="${ALEX_WHEELS:-1}"
WHEEL_DIR="$ROOT/wheels"
BUILD_LOG="${TMPDIR:-/tmp}/alex-build-image.log"
if [[ -z "${PYTHON:-}" ]]; then
    if [[ -x "$ROOT/.venv/bin/python" ]]; then PYTHON="$ROOT/.venv/bin/python"; else PYTHON=python3; fi
fi
if [[ -z "${DOCKER_HOST:-}" ]]; then
    eval "$("$ROOT/scripts/docker-env.sh" env)"
fi
export DOCKER_BUILDKIT="${DOCKER_BUILDKIT:-0}" COMPOSE_BAKE="${COMPOSE_BAKE:-false}"

docker_ok || die "no Docker engine at DOCKER_HOST=$DOCKER_HOST; run scripts/docker-env.sh first"

# Target: CPython 3.11 on Debian bookworm, x86_64, glibc 2.36. Every
# manylinux tag up to 2_36 is listed: pip (23.x at least) does NOT expand
# manylinux_2_36 to older perennial tags, and with manylinux2014 alone it
# silently picks older releases (numpy 2.2 instead of 2.4: 2.3+ ship 2_28 only).
PY_VERSION=3.11
PLATFORMS=()
for m in $(seq 36 -1 17); do PLATFORMS+=("manylinux_2_${m}_x86_64"); done
PLATFORMS+=(manylinux2014_x86_64)   # pip adds manylinux2010 and manylinux1
PIP_TARGET_ARGS=(--only-binary=:all: --python-version "$PY_VERSION" --implementation cp --abi cp311)
for p in "${PLATFORMS[@]}"; do PIP_TARGET_ARGS+=(--platform "$p"); done

# Requirements: [project].dependencies + zenoh-cli (for the `cli` service, from
# the dev extra) + [build-system].requires (so the image builds the project's
# wheel offline).
requirements() {
    "$PYTHON" - <<'EOF'
import tomllib
with open("pyproject.toml", "rb") as f:
    d = tomllib.load(f)
reqs = list(d["project"]["dependencies"])
reqs += [r for r in d["project"].get("optional-dependencies", {}).get("dev", []) if r.startswith("zenoh-cli")]
reqs += d.get("build-system", {}).get("requires", [])
print("\n".join(reqs))
EOF
}

download_wheels() {
    if [[ "$ALEX_WHEELS" != 1 ]]; then
        log "wheels: ALEX_WHEELS=$ALEX_WHEELS, the image build will use the package index"
        rm -f "$WHEEL_DIR"/*.whl
        return 0
    fi
    local reqs key cache
    reqs=$(requirements)
    # The cache key covers the requirements and the target; a hit needs no index.
    key=$(printf '%s\n%s\n' "$reqs" "${PIP_TARGET_ARGS[*]}" | sha256sum | cut -c1-16)
    cache="$ALEX_CACHE_DIR/wheels/$key"
    if [[ -f "$cache/.complete" ]]; then
        log "wheels: cache hit $cache ($(ls "$cache"/*.whl | wc -l) wheels)"
    else
        log "wheels: downloading for cp311 / manylinux <= 2_36 into $cache"
        mkdir -p "$cache"
        printf '%s\n' "$reqs" >"$cache/requirements.txt"
        # PIP_FIND_LINKS may point at a host-local folder; ignore it so the cache
        # depends only on the index.
        PIP_FIND_LINKS= "$PYTHON" -m pip download --quiet --disable-pip-version-check \
            "${PIP_TARGET_ARGS[@]}" -d "$cache" -r "$cache/requirements.txt"
        check_wheels "$cache"
        touch "$cache/.complete"
    fi
    mkdir -p "$WHEEL_DIR"
    rm -f "$WHEEL_DIR"/*.whl
    # Hard links when the cache is on the same file system, copies otherwise.
    cp -l "$cache"/*.whl "$WHEEL_DIR"/ 2>/dev/null || cp "$cache"/*.whl "$WHEEL_DIR"/
    log "wheels: $(ls "$WHEEL_DIR"/*.whl | wc -l) wheels, $(du -sh "$WHEEL_DIR" | cut -f1) in $WHEEL_DIR"
}

# Every wheel must be installable on CPython 3.11 / bookworm x86_64 (glibc 2.36).
check_wheels() {
    "$PYTHON" - "$1" <<'EOF'
import pathlib, sys
from pip._vendor.packaging import tags
from pip._vendor.packaging.utils import parse_wheel_filename

plats = [f"manylinux_2_{m}_x86_64" for m in range(36, 4, -1)]
plats += ["manylinux2014_x86_64", "manylinux2010_x86_64", "manylinux1_x86_64"]
ok = set(tags.cpython_tags((3, 11), abis=["cp311"], platforms=plats))
ok |= set(tags.compatible_tags((3, 11), "cp311", platforms=plats))
bad = []
for whl in sorted(pathlib.Path(sys.argv[1]).glob("*.whl")):
    _, _, _, wtags = parse_wheel_filename(whl.name)
    if not (set(wtags) & ok):
        bad.append(whl.name)
if bad:
    sys.exit("incompatible with cp311 / glibc 2.36: " + ", ".join(bad))
print(f"build-image: wheels: all {len(list(pathlib.Path(sys.argv[1]).glob('*.whl')))} compatible with cp311 / manylinux<=2_36", file=sys.stderr)
EOF
}

docker_build() {
    docker image inspect "$BASE_IMAGE" >/dev/null 2>&1 \
        || [[ "$BASE_IMAGE" != alex-base:* ]] \
        || die "$BASE_IMAGE missing; run scripts/docker-env.sh"
    # Tag the deps stage too: with the classic builder its layers are otherwise
    # untagged leaves, and `docker image prune` deletes them (next build then
    # reinstalls every wheel, ~40 s, and adds a new 670 MB layer).
    log "docker build --build-arg BASE_IMAGE=$BASE_IMAGE --target deps -t $DEPS_TAG ."
    docker build --build-arg "BASE_IMAGE=$BASE_IMAGE" --target deps -t "$DEPS_TAG" "$ROOT" >"$BUILD_LOG" 2>&1 \
        || { tail -n 40 "$BUILD_LOG" >&2; die "docker build (deps stage) failed (full log $BUILD_LOG)"; }
    log "docker build --build-arg BASE_IMAGE=$BASE_IMAGE -t $ALEX_IMAGE . (DOCKER_BUILDKIT=$DOCKER_BUILDKIT)"
    docker build --build-arg "BASE_IMAGE=$BASE_IMAGE" -t "$ALEX_IMAGE" "$ROOT" >>"$BUILD_LOG" 2>&1 \
        || { tail -n 40 "$BUILD_LOG" >&2; die "docker build failed (full log $BUILD_LOG)"; }
    grep -E '^Step |Using cache|Successfully' "$BUILD_LOG" | cut -c1-110 | sed 's/^/build-image:   /' >&2 || true
}

# Every build whose source changed leaves the previous build stage behind as a
# dangling image (it holds a copy of the context, wheels included: ~230 MB),
# plus the previous alex-ambient. Remove those from earlier builds only; the
# deps stage and the base image are tagged, so their cache survives.
prune_old() {
    [[ "${ALEX_PRUNE:-1}" == 1 ]] || return 0
    local out
    out=$(docker image prune -f --filter "until=$BUILD_START" 2>&1 | tail -n 1)
    log "prune: dangling images from earlier builds: $out"
}

smoke() {
    docker run --rm --network host "$ALEX_IMAGE" \
        python -c "import zenoh, pybullet, cv2, numpy, pydantic; print('ok')" 2>/dev/null
}

mkdir -p "$WHEEL_DIR"
t_all=$SECONDS
step wheels download_wheels
BUILD_START=$(date +%s)
step docker-build docker_build
step prune prune_old
step smoke smoke
size=$(docker image inspect -f '{{.Size}}' "$ALEX_IMAGE")
log "image $ALEX_IMAGE: $(awk -v s="$size" 'BEGIN { printf "%.0f MB", s / 1e6 }') ($size bytes), base $BASE_IMAGE"
log "done in $((SECONDS - t_all)) s"

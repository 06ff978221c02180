# One image for every ALEX ambient service (router, world, devices, alex, tutor,
# runner, cli); compose.yaml picks the command.
#
#   registry users:   docker build -t alex-ambient:latest .
#   this machine:     scripts/build-image.sh   (BASE_IMAGE=alex-base:bookworm,
#                     offline install from wheels/)
#
# Works with the classic builder (Debian's engine 20.10, DOCKER_BUILDKIT=0) and
# with BuildKit. Both bases carry CPython 3.11: python:3.11-slim, and Debian
# bookworm's python3 in alex-base:bookworm (whose pip is "externally managed",
# hence the venv in /opt/venv on both). The wheels never reach the final image:
# they are installed in the `deps` stage and only /opt/venv is copied over.
#
# Every module is compiled to bytecode here, once (compileall, in /opt/venv's
# __pycache__ folders, which the image keeps): no service, healthcheck or
# `alex` command compiles its imports at start. The runtime user cannot write
# /opt/venv, so nothing is written there later either. (A package's stray file
# that is not Python, e.g. a template named .py, is listed and skipped.)
ARG BASE_IMAGE=python:3.11-slim

FROM ${BASE_IMAGE} AS base
ENV VIRTUAL_ENV=/opt/venv \
    PATH=/opt/venv/bin:$PATH \
    LANG=C.UTF-8 \
    PYTHONUNBUFFERED=1 \
    PIP_DISABLE_PIP_VERSION_CHECK=1 \
    PIP_NO_CACHE_DIR=1 \
    PIP_ROOT_USER_ACTION=ignore \
    MPLBACKEND=Agg \
    MPLCONFIGDIR=/tmp/matplotlib

# ---- deps: third-party packages into /opt/venv ------------------------------
# Rebuilt only when pyproject.toml or wheels/ change. `wheels/*.whl` may match
# nothing (registry users): the COPY still succeeds because pyproject.toml does.
FROM base AS deps
COPY pyproject.toml wheels/*.whl /tmp/deps/
RUN set -eu; \
    python3 -m venv /opt/venv; \
    python3 -c 'import tomllib; p = tomllib.load(open("/tmp/deps/pyproject.toml", "rb"))["project"]; \
print("\n".join(p["dependencies"] + [d for d in p.get("optional-dependencies", {}).get("dev", []) if d.startswith("zenoh-cli")]))' \
        > /tmp/deps/requirements.txt; \
    cat /tmp/deps/requirements.txt; \
    if ls /tmp/deps/*.whl >/dev/null 2>&1; then \
        pip install --no-index --find-links /tmp/deps -r /tmp/deps/requirements.txt; \
    else \
        pip install -r /tmp/deps/requirements.txt; \
    fi; \
    python3 -m compileall -q -j 0 /opt/venv >/tmp/compileall.log || cat /tmp/compileall.log; \
    pip check

# ---- build: the project's own wheel, built fresh from this context ----------
# wheels/ (from scripts/build-image.sh) holds setuptools and wheel too, so this
# works without an index; without wheels/ pip uses the index as usual.
FROM base AS build
COPY . /src
RUN set -eu; \
    python3 -m venv /opt/build-venv; \
    if ls /src/wheels/*.whl >/dev/null 2>&1; then offline="--no-index --find-links /src/wheels"; else offline=""; fi; \
    /opt/build-venv/bin/pip wheel $offline --no-deps --wheel-dir /dist /src; \
    ls -l /dist

# ---- runtime image ---------------------------------------------------------
FROM base
# Non-root user; /app, /app/.alex/stores (learner stores), /app/.alex/secrets (the
# logins the router makes, mode 0700), /app/results (runner) and /data writable by it. A named volume mounted on one of them starts as a
# copy of that directory, so it inherits the alex ownership and stays writable
# (a directory missing from the image would be created root-owned).
RUN set -eu; \
    (getent group alex >/dev/null || groupadd --gid 1000 alex); \
    (id alex >/dev/null 2>&1 || useradd --uid 1000 --gid alex --home-dir /app --no-create-home --shell /bin/bash alex); \
    mkdir -p /app/.alex/stores /app/.alex/secrets /app/results /data; \
    chown -R alex:alex /app /data; chmod 700 /app/.alex/secrets
COPY --from=deps /opt/venv /opt/venv
# The project itself, non-editable, from the wheel built above (no deps: they
# are all installed already, and pip check proves it).
COPY --from=build /dist/ /tmp/dist/
RUN set -eu; pip install --no-index --no-deps /tmp/dist/*.whl; rm -rf /tmp/dist; \
    python -m compileall -q -j 0 /opt/venv >/tmp/compileall.log || cat /tmp/compileall.log; \
    rm -f /tmp/compileall.log; pip check
# compose.yaml: `alex up`, `alex demo` and the experiment runner read it next to
# the installed packages (their repo root), so link it there.
COPY --chown=alex:alex compose.yaml /app/compose.yaml
RUN ln -s /app/compose.yaml "$(python -c 'import sysconfig; print(sysconfig.get_paths()["purelib"])')/compose.yaml"

WORKDIR /app
USER alex
CMD ["python", "-c", "import zenoh, pybullet, cv2, numpy, pydantic; print('alex-ambient image ok')"]

"""The launcher reads compose.yaml as Docker Compose would."""

from __future__ import annotations

from pathlib import Path

import pytest

from alex_platform.heartbeat import shell_check
from services.launcher.compose import (
    ComposeError,
    default_set,
    interpolate,
    load_compose,
    start_order,
)
from services.launcher.processes import resolve

REPO_COMPOSE = Path(__file__).resolve().parents[4] / "compose.yaml"


def test_interpolation_forms():
    env = {"SET": "x", "EMPTY": ""}
    assert interpolate("${SET}-${MISSING:-d}-${EMPTY:-e}-${EMPTY-f}-$$", env) == "x-d-e--$"


def test_repo_compose_parses_with_env_overrides():
    services = load_compose(REPO_COMPOSE, {"ALEX_ZENOH_CONNECT": "tcp/127.0.0.1:9999"})
    assert services["router"].command == ("python", "-m", "services.router")
    assert services["sine"].environment["ALEX_ZENOH_CONNECT"] == "tcp/127.0.0.1:9999"
    assert services["sine"].depends_on == {"router": "service_healthy"}
    assert services["router"].healthcheck == ("sh", "-c", shell_check("router"))
    assert "lamp" not in default_set(services) and "lamp" in default_set(services, ("toy",))
    assert "camera" not in default_set(services) and "world" in default_set(services)


def test_every_healthcheck_is_its_heartbeat_files_age_in_sh():
    """No healthcheck starts Python or a Zenoh session: each is the shell one-liner on
    the heartbeat file named after its service (the learners' `alex-<effector>`)."""
    services = load_compose(REPO_COMPOSE, {})
    checked = {n: s for n, s in services.items() if s.healthcheck}
    assert {"router", "world", "alex-left-wheel", "tutor", "dashboard"} <= set(checked)
    for name, service in checked.items():
        assert service.healthcheck == ("sh", "-c", shell_check(name)), name


def test_healthcheck_forms(tmp_path):
    path = tmp_path / "compose.yaml"
    path.write_text("""
services:
  cmd: {command: x, healthcheck: {test: ["CMD", "alex", "health", "${WHO}"]}}
  shell: {command: x, healthcheck: {test: ["CMD-SHELL", "test -f $${DIR}/a && echo ${WHO}"]}}
  plain: {command: x, healthcheck: {test: "test -f /x || exit 1"}}
  none: {command: x, healthcheck: {test: ["NONE"]}}
  missing: {command: x}
""")
    services = load_compose(path, {"WHO": "me"})
    assert services["cmd"].healthcheck == ("alex", "health", "me")
    assert services["shell"].healthcheck == ("sh", "-c", "test -f ${DIR}/a && echo me")
    assert services["plain"].healthcheck == ("sh", "-c", "test -f /x || exit 1")
    assert services["none"].healthcheck == () and services["missing"].healthcheck == ()


def test_start_order_puts_dependencies_first(tmp_path):
    path = tmp_path / "compose.yaml"
    path.write_text("""
services:
  c: {command: "echo c", depends_on: [b]}
  b: {command: ["echo", "b"], depends_on: {a: {condition: service_healthy}}}
  a: {command: "echo a", environment: ["K=v", "MISSING"]}
""")
    services = load_compose(path, {})
    assert start_order(services, ["c"]) == ["a", "b", "c"]
    assert start_order(services, ["c"], with_deps=False) == ["c"]
    assert services["a"].environment == {"K": "v", "MISSING": ""}
    with pytest.raises(ComposeError, match="no service"):
        start_order(services, ["zzz"])


def test_cycles_and_unknown_dependencies_are_errors(tmp_path):
    path = tmp_path / "compose.yaml"
    path.write_text(
        "services:\n  a: {command: x, depends_on: [b]}\n  b: {command: y, depends_on: [a]}\n"
    )
    with pytest.raises(ComposeError, match="cycle"):
        start_order(load_compose(path, {}), ["a"])
    path.write_text("services:\n  a: {command: x, depends_on: [nope]}\n")
    with pytest.raises(ComposeError, match="unknown"):
        load_compose(path, {})


def test_image_commands_map_to_this_interpreter():
    import sys

    assert resolve(("python", "-m", "devices", "sine")) == [sys.executable, "-m", "devices", "sine"]
    assert resolve(("alex", "health", "router"))[:3] == [sys.executable, "-m", "services.cli"]


def test_every_service_logs_in_as_itself_with_a_login_of_the_routers_roster():
    from services.router.logins import roster

    services = load_compose(REPO_COMPOSE, {"ALEX_ZENOH_USER": "alice"})  # the shell's: unused
    users = {}
    for name, service in services.items():
        if name in ("router", "runner"):  # the router itself; the runner's system is its own
            assert "ALEX_ZENOH_USER" not in service.environment, name
            continue
        users[name] = service.environment["ALEX_ZENOH_USER"]
        assert service.environment["ALEX_ZENOH_LOGINS"] == ".alex/secrets/logins.json", name
    assert users.pop("cli") == "user"
    assert users == {name: name for name in users}, "each service is its own login"
    assert set(users) <= set(roster()), "the router makes a login for every one"
    assert load_compose(REPO_COMPOSE, {})["camera"].environment["ALEX_INSECURE"] == ""
    assert (
        load_compose(REPO_COMPOSE, {"ALEX_INSECURE": "1"})["camera"].environment["ALEX_INSECURE"]
        == "1"
    )


def test_the_obstacles_colour_reaches_the_world_and_the_camera_its_colours():
    services = load_compose(
        REPO_COMPOSE,
        {"ALEX_WORLD_OBSTACLES": "grey", "ALEX_CAMERA_COLOURS": "blue,white,green,red"},
    )
    assert services["world"].environment["ALEX_WORLD_OBSTACLES"] == "grey"
    assert services["camera"].environment["ALEX_CAMERA_COLOURS"] == "blue,white,green,red"
    from devices.vision import COLOURS
    from services.world.layout import DEFAULT_OBSTACLES

    default = load_compose(REPO_COMPOSE, {})  # compose's defaults are the code's
    assert default["world"].environment["ALEX_WORLD_OBSTACLES"] == DEFAULT_OBSTACLES
    assert default["camera"].environment["ALEX_CAMERA_COLOURS"] == ",".join(COLOURS)


def test_restart_policies_default_to_no_as_in_compose(tmp_path):
    compose = tmp_path / "compose.yaml"
    body = "services:\n" + "".join(
        f"  {name}: {{command: 'true'{restart}}}\n"
        for name, restart in [
            ("plain", ""),
            ("bare_no", ", restart: no"),
            ("quoted_no", ', restart: "no"'),
            ("always", ", restart: always"),
            ("failure", ", restart: on-failure"),
            ("unless", ", restart: unless-stopped"),
        ]
    )
    compose.write_text(body)
    services = load_compose(compose, {})
    assert {n: s.restart for n, s in services.items()} == {
        "plain": "no",
        "bare_no": "no",
        "quoted_no": "no",
        "always": "always",
        "failure": "on-failure",
        "unless": "unless-stopped",
    }
    compose.write_text("services:\n  svc: {command: 'true', restart: sometimes}\n")
    with pytest.raises(ComposeError, match="restart policy"):
        load_compose(compose, {})


def test_repo_compose_restarts_its_services_unless_stopped():
    services = load_compose(REPO_COMPOSE, {})
    assert services["router"].restart == services["sine"].restart == "unless-stopped"
    assert sorted(n for n, s in services.items() if s.restart == "no") == ["cli", "runner"]

"""Read `compose.yaml` the way Docker Compose does, for the local launcher.

Supports what this project's file uses: YAML anchors and merge keys, `${VAR}`,
`${VAR:-default}` and `${VAR-default}` interpolation from the environment, list or
mapping forms of `command`, `environment` and `depends_on`, `profiles` and
`healthcheck.test` (`CMD`, `CMD-SHELL` or a string, both run as `sh -c`, and `NONE`)
and `restart` (`no`, the default, `always`, `on-failure`, `unless-stopped`).
Services without profiles form the default set, as in Compose.
"""

from __future__ import annotations

import re
import shlex
from collections.abc import Mapping
from dataclasses import dataclass, field
from pathlib import Path

import yaml

_VAR = re.compile(r"\$\{([A-Za-z_][A-Za-z0-9_]*)(?:(:?-)([^}]*))?\}|\$\$")


class ComposeError(ValueError):
    pass


RESTART_POLICIES = ("no", "always", "on-failure", "unless-stopped")


def _restart(value: object, env: Mapping[str, str]) -> str:
    """The `restart` policy; an unquoted `no` reads as YAML's false. Compose's
    `on-failure:N` (a retry limit) is refused rather than taken without its limit."""
    if value is None or value is False:
        return "no"
    policy = interpolate(str(value), env).strip()
    if policy not in RESTART_POLICIES:
        raise ComposeError(f"bad restart policy {policy!r}; known: {', '.join(RESTART_POLICIES)}")
    return policy


PACKAGE_ROOT = Path(__file__).resolve().parents[2]


def compose_file(env: Mapping[str, str] | None = None) -> Path:
    """`ALEX_COMPOSE_FILE` if set, else `./compose.yaml` if there, else the repo's."""
    import os

    env = os.environ if env is None else env
    if env.get("ALEX_COMPOSE_FILE"):
        return Path(env["ALEX_COMPOSE_FILE"])
    here = Path.cwd() / "compose.yaml"
    return here if here.is_file() else PACKAGE_ROOT / "compose.yaml"


@dataclass(frozen=True)
class ServiceDef:
    name: str
    command: tuple[str, ...]
    environment: Mapping[str, str]
    depends_on: Mapping[str, str]  # dependency -> condition
    profiles: tuple[str, ...] = ()
    healthcheck: tuple[str, ...] = ()
    health_interval_s: float = 2.0
    health_retries: int = 15
    restart: str = "no"  # one of RESTART_POLICIES; only a foreground `alex up` acts on it
    extra: Mapping[str, object] = field(default_factory=dict)


def interpolate(text: str, env: Mapping[str, str]) -> str:
    def substitute(match: re.Match[str]) -> str:
        if match.group(0) == "$$":
            return "$"
        name, op, default = match.group(1), match.group(2), match.group(3)
        value = env.get(name)
        if op == ":-" and not value:
            return default or ""
        if op == "-" and value is None:
            return default or ""
        return value or ""

    return _VAR.sub(substitute, text)


def _seconds(text: object, default: float) -> float:
    if text is None:
        return default
    match = re.fullmatch(r"(\d+(?:\.\d+)?)(ms|s|m)?", str(text))
    if not match:
        raise ComposeError(f"bad duration {text!r}")
    value, unit = float(match.group(1)), match.group(2) or "s"
    return value * {"ms": 0.001, "s": 1.0, "m": 60.0}[unit]


def _words(value: object, env: Mapping[str, str]) -> tuple[str, ...]:
    if value is None:
        return ()
    if isinstance(value, str):
        return tuple(shlex.split(interpolate(value, env)))
    return tuple(interpolate(str(v), env) for v in value)


def _environment(value: object, env: Mapping[str, str]) -> dict[str, str]:
    if value is None:
        return {}
    if isinstance(value, list):
        pairs = (item.split("=", 1) if "=" in item else (item, env.get(item, "")) for item in value)
        return {k: interpolate(v, env) for k, v in pairs}
    return {k: interpolate("" if v is None else str(v), env) for k, v in value.items()}


def _depends(value: object) -> dict[str, str]:
    if value is None:
        return {}
    if isinstance(value, list):
        return {name: "service_started" for name in value}
    return {name: (spec or {}).get("condition", "service_started") for name, spec in value.items()}


def _healthcheck(value: object, env: Mapping[str, str]) -> list[str]:
    """The healthcheck's argv: `CMD` runs as is, `CMD-SHELL` (or a plain string) as
    `sh -c` in the service's environment (so its `$VAR`s are the service's), `NONE`
    not at all."""
    if isinstance(value, str):
        return ["sh", "-c", interpolate(value, env)]
    test = list(_words(value, env))
    if test[:1] == ["CMD"]:
        return test[1:]
    if test[:1] == ["CMD-SHELL"]:
        return ["sh", "-c", " ".join(test[1:])]
    if test[:1] == ["NONE"]:
        return []
    return test


def load_compose(path: Path, env: Mapping[str, str]) -> dict[str, ServiceDef]:
    data = yaml.safe_load(Path(path).read_text())
    services = (data or {}).get("services")
    if not isinstance(services, dict) or not services:
        raise ComposeError(f"{path}: no services")
    out: dict[str, ServiceDef] = {}
    for name, body in services.items():
        health = body.get("healthcheck") or {}
        test = _healthcheck(health.get("test"), env)
        command = _words(body.get("command"), env)
        if not command:
            raise ComposeError(f"{path}: service {name} has no command")
        out[name] = ServiceDef(
            name=name,
            command=command,
            environment=_environment(body.get("environment"), env),
            depends_on=_depends(body.get("depends_on")),
            profiles=tuple(body.get("profiles", ())),
            healthcheck=tuple(test),
            health_interval_s=_seconds(health.get("interval"), 2.0),
            health_retries=int(health.get("retries", 15)),
            restart=_restart(body.get("restart"), env),
        )
    for service in out.values():
        for dep in service.depends_on:
            if dep not in out:
                raise ComposeError(f"{path}: {service.name} depends on unknown {dep}")
    return out


def start_order(
    services: Mapping[str, ServiceDef], names: list[str], with_deps: bool = True
) -> list[str]:
    """`names` and (with_deps) everything they depend on, dependencies first."""
    order: list[str] = []
    visiting: set[str] = set()

    def visit(name: str) -> None:
        if name not in services:
            raise ComposeError(f"no service {name!r}; known: {', '.join(sorted(services))}")
        if name in order:
            return
        if name in visiting:
            raise ComposeError(f"dependency cycle through {name}")
        visiting.add(name)
        if with_deps:
            for dep in services[name].depends_on:
                visit(dep)
        visiting.discard(name)
        order.append(name)

    for name in names:
        visit(name)
    return order


def default_set(services: Mapping[str, ServiceDef], profiles: tuple[str, ...] = ()) -> list[str]:
    """The services without a profile, and those of `profiles` ('*': every profile, as
    Compose takes it). An unknown profile raises ComposeError."""
    known = {p for s in services.values() for p in s.profiles}
    unknown = sorted(set(profiles) - known - {"*"})
    if unknown:
        raise ComposeError(f"no profile {unknown[0]!r}; known: {', '.join(sorted(known))}")
    every = "*" in profiles
    return [
        n for n, s in services.items() if not s.profiles or every or set(s.profiles) & set(profiles)
    ]

"""Settings shared by every service, and the one place a `zenoh.Config` is built.

Values come from the environment (`ALEX_*`), which `compose.yaml` fills for each
service; the defaults keep every endpoint on loopback.
"""

from __future__ import annotations

import json
import os
import socket
from collections.abc import Iterator, Mapping
from pathlib import Path
from typing import TYPE_CHECKING, Any

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict

if TYPE_CHECKING:
    import zenoh

DEFAULT_ENDPOINT = "tcp/127.0.0.1:7447"


def comma_list(text: str) -> list[str]:
    """`a, b,,c` -> ['a', 'b', 'c']: the form every list-valued ALEX_* setting takes."""
    return [part.strip() for part in text.split(",") if part.strip()]


class BusSettings(BaseSettings):
    """How a service reaches the key space.

    `ALEX_ZENOH_CONNECT` takes one or more comma-separated endpoints (a router on
    another host makes this a distributed system; nothing else changes).
    `ALEX_ZENOH_USER` / `ALEX_ZENOH_PASSWORD` are the session's login (Zenoh's
    user-password authentication) when set: a router given `ALEX_ROUTER_CREDENTIALS`
    takes no session without one, and one without them takes no session with one.
    `ALEX_ZENOH_CONFIG` names a JSON5 file merged first, for TLS or access control.

    A locked system (the default, `services/router/logins.py`) gives each service its
    login: `ALEX_ZENOH_USER`, with the password from `ALEX_ZENOH_PASSWORD` or else from
    the store `ALEX_ZENOH_LOGINS` names. `ALEX_INSECURE=1`: no login at all (an open
    bus). `ALEX_TLS=1`: `tcp/` endpoints are taken as `tls/`, trusting the CA the
    router made in `ALEX_SECRETS_DIR`.
    """

    # an empty variable (compose passes `${ALEX_INSECURE:-}` as "") is an unset one
    model_config = SettingsConfigDict(env_prefix="ALEX_", extra="ignore", env_ignore_empty=True)

    zenoh_connect: str = DEFAULT_ENDPOINT
    prefix: str = Field(default="alex", pattern=r"^[a-z][a-z0-9_-]*$")
    zenoh_user: str | None = None
    zenoh_password: str | None = None
    zenoh_config: str | None = None
    zenoh_logins: str | None = None
    insecure: bool = False
    tls: bool = False
    connect_timeout_ms: int = 10_000

    @property
    def endpoints(self) -> list[str]:
        ends = comma_list(self.zenoh_connect)
        return [f"tls/{e[4:]}" if self.tls and e.startswith("tcp/") else e for e in ends]

    def login(self) -> tuple[str, str] | None:
        """(user, password) this session gives, or None (an open bus, or no login)."""
        if self.insecure or not self.zenoh_user:
            return None
        if self.zenoh_password:
            return self.zenoh_user, self.zenoh_password
        if self.zenoh_logins:
            try:
                entry = json.loads(Path(self.zenoh_logins).read_text())["logins"][self.zenoh_user]
                return self.zenoh_user, str(entry["password"])
            except (OSError, ValueError, KeyError, TypeError):
                return None  # refused by the router, which says so in one line
        return None


def secrets_dir(env: Mapping[str, str] | None = None, root: Path | None = None) -> Path:
    """Where a locked system keeps its logins and certificates: `ALEX_SECRETS_DIR`,
    else `.alex/secrets`, below `root` (default: the working directory)."""
    env = os.environ if env is None else env
    folder = Path(env.get("ALEX_SECRETS_DIR") or ".alex/secrets")
    return folder if folder.is_absolute() else (root or Path.cwd()) / folder


def ca_certificate() -> Path:
    """The CA a TLS client trusts: the one a locked system made on first start."""
    return secrets_dir() / "tls" / "ca.pem"


RECONNECT_MAX_MS = 1000


def zenoh_config_dict(
    settings: BusSettings, *, mode: str = "client", listen: list[str] | None = None
) -> dict[str, Any]:
    """The config as a dict: multicast and gossip scouting off, explicit endpoints."""
    conf: dict[str, Any] = {
        "mode": mode,
        "scouting": {"multicast": {"enabled": False}, "gossip": {"enabled": False}},
        "listen": {"endpoints": list(listen or [])},
    }
    if mode == "client":
        conf["connect"] = {
            "endpoints": settings.endpoints,
            "timeout_ms": settings.connect_timeout_ms,
            # a lost router is tried again every RECONNECT_MAX_MS at most (Zenoh's own
            # default grows to 4 s), so a restarted router has every client back soon
            "retry": {"period_init_ms": 250, "period_max_ms": RECONNECT_MAX_MS},
        }
    if mode == "router":
        conf["adminspace"] = {"enabled": True}
    login = settings.login()
    if login is not None:
        conf["transport"] = {"auth": {"usrpwd": {"user": login[0], "password": login[1]}}}
    if settings.tls and mode == "client":
        ca = str(ca_certificate())
        conf.setdefault("transport", {})["link"] = {"tls": {"root_ca_certificate": ca}}
    return conf


def zenoh_config(
    settings: BusSettings, *, mode: str = "client", listen: list[str] | None = None
) -> zenoh.Config:
    """Build the `zenoh.Config` of a service (imported lazily: unit tests need no zenoh)."""
    import zenoh

    base = zenoh.Config.from_file(settings.zenoh_config) if settings.zenoh_config else None
    conf = base or zenoh.Config()
    for path, value in _flatten(zenoh_config_dict(settings, mode=mode, listen=listen)):
        conf.insert_json5(path, json.dumps(value))
    return conf


WHOLE = {"connect/retry"}  # optional sections Zenoh takes whole, not leaf by leaf


def _flatten(tree: dict[str, Any], prefix: str = "") -> Iterator[tuple[str, Any]]:
    for name, value in tree.items():
        path = f"{prefix}/{name}" if prefix else name
        if isinstance(value, dict) and value and path not in WHOLE:
            yield from _flatten(value, path)
        else:
            yield path, value


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port free on `host` right now (for a private router in tests and runs)."""
    with socket.socket() as sock:
        sock.bind((host, 0))
        return int(sock.getsockname()[1])

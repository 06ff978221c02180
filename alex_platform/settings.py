"""Settings shared by every service, and the one place a `zenoh.Config` is built.

Values come from the environment (`ALEX_*`), which `compose.yaml` fills for each
service; the defaults keep every endpoint on loopback.
"""

from __future__ import annotations

import json
import socket
from collections.abc import Iterator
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
    """

    model_config = SettingsConfigDict(env_prefix="ALEX_", extra="ignore")

    zenoh_connect: str = DEFAULT_ENDPOINT
    prefix: str = Field(default="alex", pattern=r"^[a-z][a-z0-9_-]*$")
    zenoh_user: str | None = None
    zenoh_password: str | None = None
    zenoh_config: str | None = None
    connect_timeout_ms: int = 10_000

    @property
    def endpoints(self) -> list[str]:
        return comma_list(self.zenoh_connect)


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
    if settings.zenoh_user and settings.zenoh_password:
        conf["transport"] = {
            "auth": {"usrpwd": {"user": settings.zenoh_user, "password": settings.zenoh_password}}
        }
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

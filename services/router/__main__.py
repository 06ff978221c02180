"""`python -m services.router`: the Zenoh router every other service is a client of.

Listens on `ALEX_ROUTER_HOST:ALEX_ROUTER_PORT` (default 127.0.0.1:7447) plus any
`ALEX_ROUTER_LISTEN` endpoints (comma-separated); admin space on, scouting off.

Locked by default: it takes only the logins of its store (`services/router/logins.py`:
one per service, made on the first start in `ALEX_SECRETS_DIR`, default
`.alex/secrets`) and applies the access control built from them; when the store
changes (`alex pair`) it opens again with the new logins, and its clients reconnect.
`ALEX_INSECURE=1` opens the bus to any session instead, and says so in its log.
`ALEX_ROUTER_CREDENTIALS` (`user:password`, comma-separated) gives it its logins by
hand instead of the store, with no access control but what `ALEX_ZENOH_CONFIG` holds.
Zenoh reads the logins from a file: the router writes it, readable by its own user
only, and removes it once the session is open. A session refused for its login is
logged, one line each, with the peer's address (`services/router/refusals.py`).
"""

from __future__ import annotations

import json
import logging
import os
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import zenoh
from pydantic import field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from alex_platform.heartbeat import for_service
from alex_platform.lifecycle import setup_logging, stop_event
from alex_platform.settings import BusSettings, comma_list, zenoh_config
from services.router import logins as store
from services.router import refusals as refused
from services.router import tls


class RouterSettings(BaseSettings):
    # a refused login is not echoed in the error (it may hold a good password)
    model_config = SettingsConfigDict(
        env_prefix="ALEX_ROUTER_", extra="ignore", hide_input_in_errors=True
    )
    host: str = "127.0.0.1"
    port: int = 7447
    listen: str = ""
    credentials: str = ""

    @field_validator("credentials")
    @classmethod
    def _user_password_pairs(cls, text: str) -> str:
        for entry in comma_list(text):
            user, sep, password = entry.partition(":")
            if not (sep and user and password) or any(c.isspace() for c in entry):
                raise ValueError(
                    "ALEX_ROUTER_CREDENTIALS: expected user:password[,...] with "
                    f"no spaces, got an entry of {len(entry)} characters"
                )
        return text

    @property
    def endpoints(self) -> list[str]:
        return [f"tcp/{self.host}:{self.port}", *comma_list(self.listen)]

    @property
    def logins(self) -> list[str]:
        return comma_list(self.credentials)


@dataclass
class Plan:
    """How the router opens: its logins (none: any session), its access control, and
    the store it came from (watched for changes)."""

    logins: list[str]
    acl: dict[str, Any] | None = None
    store: Path | None = None
    stamp: float | None = None

    def changed(self) -> bool:
        return self.store is not None and _stamp(self.store) != self.stamp


def _stamp(path: Path) -> float | None:
    try:
        return path.stat().st_mtime_ns
    except OSError:
        return None


def plan(settings: RouterSettings, bus: BusSettings) -> Plan:
    if bus.insecure:
        return Plan([])
    if settings.logins:
        return Plan(settings.logins)
    folder = store.secrets_dir()
    logins = store.ensure_store(folder)
    return Plan(
        [f"{x.name}:{x.password}" for x in logins.values()],
        store.access_control(logins, bus.prefix),
        store.store_path(folder),
        _stamp(store.store_path(folder)),
    )


def open_router(
    settings: RouterSettings, bus: BusSettings | None = None, how: Plan | None = None
) -> zenoh.Session:
    """The router's session: its endpoints, and its logins and ACL when it has any."""
    bus = bus or BusSettings()
    how = how or Plan(settings.logins)
    router_bus = bus.model_copy(update={"zenoh_user": None, "zenoh_password": None})
    endpoints = settings.endpoints
    if bus.tls:
        endpoints = [tls.secure_endpoint(e) for e in endpoints]
    config = zenoh_config(router_bus, mode="router", listen=endpoints)
    if bus.tls:
        for path, value in tls.router_config(store.secrets_dir(), settings.host).items():
            config.insert_json5(path, json.dumps(value))
    if how.acl is not None:
        config.insert_json5("access_control", json.dumps(how.acl))
    if not how.logins:
        return zenoh.open(config)
    with tempfile.TemporaryDirectory(prefix="alex-router-") as folder:  # mode 0700
        path = Path(folder) / "credentials"
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as out:
            out.write("".join(f"{login}\n" for login in how.logins))
        config.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(path)))
        return zenoh.open(config)  # read here, once: the file goes with the folder


def _say_how(log: logging.Logger, how: Plan, bus: BusSettings) -> None:
    if bus.insecure:
        log.warning(
            "ALEX_INSECURE=1: the bus is OPEN: any process that reaches it may drive the "
            "effectors, pose as the tutor and reset the world (for development only)"
        )
    elif how.store is not None:
        log.info(
            "locked: %d logins of %s, each writing only its own keys (access control on)",
            len(how.logins),
            how.store,
        )
    if bus.tls:
        log.info("TLS on: certificates in %s", tls.tls_dir(store.secrets_dir()))


def main() -> None:
    refused.watch(logging.getLogger("router"))  # before the first Zenoh session
    log = setup_logging("router")
    settings = RouterSettings()
    bus = BusSettings()
    stop = stop_event()
    heartbeat = for_service("router")  # its session is the router itself
    while not stop.is_set():
        how = plan(settings, bus)
        with open_router(settings, bus, how) as session:
            token = session.liveliness().declare_token(f"{bus.prefix}/service/router")
            ends = [tls.secure_endpoint(e) if bus.tls else e for e in settings.endpoints]
            log.info(
                "router %s listening on %s%s",
                session.zid(),
                ", ".join(ends),
                f", taking {len(how.logins)} logins" if how.logins else "",
            )
            _say_how(log, how, bus)
            while True:
                heartbeat.beat()
                if stop.wait(heartbeat.interval_s):
                    break
                if how.changed():
                    log.info("the logins changed (a device paired): opening again with them")
                    break
            token.undeclare()
    heartbeat.clear()
    log.info("router stopped")


if __name__ == "__main__":
    main()

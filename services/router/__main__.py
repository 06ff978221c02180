"""`python -m services.router`: the Zenoh router every other service is a client of.

Listens on `ALEX_ROUTER_HOST:ALEX_ROUTER_PORT` (default 127.0.0.1:7447) plus any
`ALEX_ROUTER_LISTEN` endpoints (comma-separated); admin space on (`@/**`), scouting off.

`ALEX_ROUTER_CREDENTIALS` (`user:password`, comma-separated for several) makes it take
only sessions that log in as one of them (Zenoh's user-password authentication; the
clients give `ALEX_ZENOH_USER` and `ALEX_ZENOH_PASSWORD`). Zenoh reads the list from a
file: the router writes it, readable by its own user only, and removes it once the
session is open. A `transport/auth/usrpwd/dictionary_file` in `ALEX_ZENOH_CONFIG` works
too.
"""

from __future__ import annotations

import json
import os
import tempfile
from pathlib import Path

import zenoh
from pydantic import field_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from alex_platform.heartbeat import for_service
from alex_platform.lifecycle import setup_logging, stop_event
from alex_platform.settings import BusSettings, comma_list, zenoh_config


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


def open_router(settings: RouterSettings, bus: BusSettings | None = None) -> zenoh.Session:
    """The router's session: its endpoints, and its logins when it has any."""
    config = zenoh_config(bus or BusSettings(), mode="router", listen=settings.endpoints)
    if not settings.logins:
        return zenoh.open(config)
    with tempfile.TemporaryDirectory(prefix="alex-router-") as folder:  # mode 0700
        path = Path(folder) / "credentials"
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
        with os.fdopen(fd, "w") as out:
            out.write("".join(f"{login}\n" for login in settings.logins))
        config.insert_json5("transport/auth/usrpwd/dictionary_file", json.dumps(str(path)))
        return zenoh.open(config)  # read here, once: the file goes with the folder


def main() -> None:
    log = setup_logging("router")
    settings = RouterSettings()
    stop = stop_event()
    with open_router(settings) as session:
        token = session.liveliness().declare_token(f"{BusSettings().prefix}/service/router")
        log.info(
            "router %s listening on %s%s",
            session.zid(),
            ", ".join(settings.endpoints),
            f", taking {len(settings.logins)} logins" if settings.logins else "",
        )
        for_service("router").pulse(stop.wait)  # its session is the router itself
        token.undeclare()
    log.info("router stopped")


if __name__ == "__main__":
    main()

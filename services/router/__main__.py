"""`python -m services.router`: the Zenoh router every other service is a client of.

Listens on `ALEX_ROUTER_HOST:ALEX_ROUTER_PORT` (default 127.0.0.1:7447) plus any
`ALEX_ROUTER_LISTEN` endpoints (comma-separated); admin space on (`@/**`), scouting off.
"""

from __future__ import annotations

import zenoh
from pydantic_settings import BaseSettings, SettingsConfigDict

from services.common.lifecycle import setup_logging, stop_event
from services.common.settings import BusSettings, zenoh_config


class RouterSettings(BaseSettings):
    model_config = SettingsConfigDict(env_prefix="ALEX_ROUTER_", extra="ignore")
    host: str = "127.0.0.1"
    port: int = 7447
    listen: str = ""

    @property
    def endpoints(self) -> list[str]:
        extra = [e.strip() for e in self.listen.split(",") if e.strip()]
        return [f"tcp/{self.host}:{self.port}", *extra]


def main() -> None:
    log = setup_logging("router")
    settings = RouterSettings()
    config = zenoh_config(BusSettings(), mode="router", listen=settings.endpoints)
    stop = stop_event()
    with zenoh.open(config) as session:
        token = session.liveliness().declare_token(f"{BusSettings().prefix}/service/router")
        log.info("router %s listening on %s", session.zid(), ", ".join(settings.endpoints))
        stop.wait()
        token.undeclare()
    log.info("router stopped")


if __name__ == "__main__":
    main()

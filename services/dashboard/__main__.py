"""`python -m services.dashboard`: the web dashboard on the bus (`alex dashboard`)."""

from __future__ import annotations

from pydantic import Field
from pydantic_settings import SettingsConfigDict

from alex_platform.heartbeat import for_service
from alex_platform.lifecycle import setup_logging, stop_event
from alex_platform.settings import BusSettings, comma_list


class DashboardSettings(BusSettings):
    """`ALEX_DASHBOARD_HOST` (the address to listen on, default 127.0.0.1),
    `ALEX_DASHBOARD_PORT` (8088) and `ALEX_DASHBOARD_HOSTS` (comma-separated names the
    page may be reached by besides the loopback ones and the listening address, e.g.
    the machine's name when it listens on 0.0.0.0)."""

    model_config = SettingsConfigDict(env_prefix="ALEX_", extra="ignore")
    dashboard_host: str = "127.0.0.1"
    dashboard_port: int = Field(default=8088, ge=0, le=65535)
    dashboard_hosts: str = ""

    @property
    def extra_hosts(self) -> tuple[str, ...]:
        return tuple(comma_list(self.dashboard_hosts))


def main(host: str | None = None, port: int | None = None) -> None:
    """Serve until SIGINT/SIGTERM; `host` / `port` override the settings."""
    log = setup_logging("dashboard")
    settings = DashboardSettings()
    if host is not None:
        settings.dashboard_host = host
    if port is not None:
        settings.dashboard_port = port
    stop = stop_event()
    from alex_platform.zenoh_bus import ZenohBus
    from services.dashboard.server import DashboardServer

    with ZenohBus(settings) as bus:
        heartbeat = for_service("dashboard", bus.connected)
        with DashboardServer(
            bus,
            settings.prefix,
            settings.dashboard_host,
            settings.dashboard_port,
            settings.extra_hosts,
            beat=heartbeat.beat,
        ) as server:
            log.info("dashboard on %s", server.url)
            print(f"dashboard: open {server.url}", flush=True)
            stop.wait()
        heartbeat.clear()
    log.info("stopped")


if __name__ == "__main__":
    main()

"""Health checks used by compose healthchecks and the launcher: is X alive on the bus?"""

from __future__ import annotations

from alex_platform.settings import BusSettings

TOKENS = {
    "router": "service/router",
    "device": "device/{name}",
    "learner": "learner/{name}",
    "world": "service/world",
    "tutor": "service/tutor",
    "dashboard": "service/dashboard",  # declared once its HTTP server listens
}


def check(what: str, name: str | None = None, timeout_s: float = 2.0) -> tuple[bool, str]:
    """(alive, detail) for the liveliness token of `what` (and `name`) via the router."""
    import zenoh

    from alex_platform.bus import BusUnreachable
    from alex_platform.zenoh_bus import ZenohBus

    settings = BusSettings(connect_timeout_ms=int(timeout_s * 1000))
    if "{name}" in TOKENS[what] and not name:
        return False, f"health {what} needs a name"
    token = f"{settings.prefix}/{TOKENS[what].format(name=name)}"
    try:
        with ZenohBus(settings) as bus:
            alive = token in bus.alive(token, timeout=timeout_s)
    except BusUnreachable as err:
        return False, str(err)
    except zenoh.ZError as err:  # the session opened, the query did not go through
        return False, f"{token}: no answer from the router at {settings.zenoh_connect}: {err}"
    return alive, f"{token}: {'alive' if alive else 'not alive'}"

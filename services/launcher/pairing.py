"""`alex pair DEVICE`, and the login the `alex` tools give to a locked local system.

Pairing writes the device's login (and any more keys it may write) into the store of
the system (`services/router/logins.py`); the router sees the store change and opens
again with it, so a device that is not in compose.yaml joins in one step. Under
compose: `docker compose exec router alex pair DEVICE`.
"""

from __future__ import annotations

import json
import os
from collections.abc import MutableMapping
from pathlib import Path

from alex_platform.settings import secrets_dir
from services.launcher.compose import ComposeError
from services.router.logins import USER, LoginError, pair, store_path


def _truthy(value: str) -> bool:
    """An environment flag as pydantic's settings read a bool: 1, true, yes, on."""
    return value.strip().lower() in ("1", "true", "yes", "on", "y", "t")


def local_login(root: Path, env: MutableMapping[str, str] | None = None, user: str = USER) -> None:
    """Let the `alex` tools log in as `user` (`alex replay` as `replay`) to the locked
    system of `root` (its store in `ALEX_SECRETS_DIR` or `.alex/secrets`), unless a
    login is given, the bus is open (`ALEX_INSECURE`, or the run directory says `alex
    up` opened it). With no store (yet) the session gives no login."""
    env = os.environ if env is None else env
    if env.get("ALEX_ZENOH_USER") or _truthy(env.get("ALEX_INSECURE", "")):
        return
    run_dir = Path(env.get("ALEX_RUN_DIR") or root / ".alex/run")
    try:
        bus = json.loads((run_dir / "bus-login").read_text())
    except (OSError, ValueError):
        bus = {}
    if bus.get("insecure"):
        return
    # read when the session opens: `alex demo` makes the store after this runs
    env["ALEX_ZENOH_USER"] = user
    env["ALEX_ZENOH_LOGINS"] = str(bus.get("logins") or store_path(secrets_dir(env, root)))


def cmd_pair(root: Path, device: str, keys: list[str], show_password: bool) -> int:
    folder = secrets_dir(root=root)
    try:
        login, new = pair(folder, device, tuple(keys))
    except LoginError as err:
        raise ComposeError(str(err)) from None
    store = store_path(folder)
    what = "paired" if new else "already paired; its keys now"
    print(f"{device}: {what}: {', '.join(('signal/' + device, 'device/' + device, *login.keys))}")
    print("the router takes it within a second (its clients reconnect on their own);")
    print("start the device with its login, e.g.:")
    secret = (
        f"ALEX_ZENOH_PASSWORD={login.password}" if show_password else f"ALEX_ZENOH_LOGINS={store}"
    )
    print(f"  ALEX_ZENOH_USER={device} {secret} python -m devices {device}")
    return 0

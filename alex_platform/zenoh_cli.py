"""`python -m alex_platform.zenoh_cli ARGS...`: the zenoh CLI on the bus, logged in.

The compose `cli` service's entrypoint. It reads ALEX_INSECURE and ALEX_TLS by the
rule every service reads them (`BusSettings`: 1/true/yes/on set, 0/false/no/off or
empty unset), so `ALEX_INSECURE=0` is a locked bus here as it is for the router: the
session logs in as `user` with the config file the router writes next to the logins
(`user.json5` in the secrets folder), and with ALEX_TLS set it trusts the router's CA.
Then it runs `zenoh --mode client --connect <endpoints> ARGS...` in its place.
"""

from __future__ import annotations

import os
import sys
from collections.abc import Sequence

from pydantic import ValidationError

from alex_platform.arguments import refuse
from alex_platform.settings import BusSettings, ca_certificate, secrets_dir

PROG = "python -m alex_platform.zenoh_cli"


def command(settings: BusSettings, args: Sequence[str]) -> list[str]:
    """The zenoh CLI's argv for a client session as `settings` says, then `args`."""
    argv = ["zenoh", "--mode", "client"]
    argv += [x for e in settings.endpoints for x in ("--connect", e)]
    argv += ["--cfg", "scouting/multicast/enabled:false"]
    if not settings.insecure:
        argv += ["--config", str(secrets_dir() / "user.json5")]
    if settings.tls:
        argv += ["--cfg", f'transport/link/tls/root_ca_certificate:"{ca_certificate()}"']
    return [*argv, *args]


def main(argv: Sequence[str] | None = None) -> None:
    try:
        settings = BusSettings()
    except ValidationError as err:
        first = err.errors()[0]
        where = "ALEX_" + str(first["loc"][0]).upper() if first["loc"] else "ALEX_*"
        refuse(PROG, f"{where}: {first['msg']}")
    args = command(settings, sys.argv[1:] if argv is None else argv)
    try:
        os.execvp(args[0], args)
    except OSError as err:
        refuse(PROG, f"cannot run {args[0]}: {err.strerror}")


if __name__ == "__main__":
    main()

"""The logins of a locked system and the access control built from them.

One store, `<secrets>/logins.json` (mode 0600, its folder 0700; default folder
`.alex/secrets`, a named volume under compose), made on the first start: one login
per service of `compose.yaml` (`ROSTER`), each with a random password and a role, plus
the devices paired later (`pair`). The router takes only these logins, and its ACL
(`access_control`) lets each login write only what its role owns:

- a device: its signal, its physics command, its `device/<id>` token and queryables;
- a learner (`alex-<effector>`): its action, its `learner/<effector>` token and queryables;
- the world: its ticks, truths, layout, raw readings and queryables;
- the tutor: the tutor keys, its status and queryables;
- the dashboard and `user` (the person: `alex teleop`, the zenoh CLI): the tutor
  keys, the control queryables (`world/control`, `run/tutor`) and the dashboard's
  `run/dashboard/stats`;
- `replay` (`alex replay`): what a recording holds, the put keys and liveliness tokens
  of the key-space table and the devices' `describe`; no control, no other queryable.

Every login may subscribe to and read (liveliness, queries) the rest of the key
space below the prefix; nothing else is allowed (`default_permission: deny`).
"""

from __future__ import annotations

import fcntl
import json
import os
import re
import secrets
from collections.abc import Iterator, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from alex_platform.settings import secrets_dir

__all__ = ["secrets_dir"]

STORE_NAME = "logins.json"
USER = "user"  # the person's login: CLI tools, teleop, the zenoh CLI
REPLAY = "replay"  # `alex replay`: publishes a recording as the services it holds
CONTROL = ("world/control", "run/tutor")  # queryables that change what the system does
# The shipped devices (kind by id) and the other services of compose.yaml; a unit test
# keeps this in step with the device registry and compose.yaml.
DEVICES = {
    "distance": "sensor",
    "encoders": "sensor",
    "camera": "sensor",
    "left-wheel": "effector",
    "right-wheel": "effector",
    "door": "effector",
    "sine": "sensor",
    "lamp": "effector",
}
SERVICES = ("world", "tutor", "dashboard", USER, REPLAY)
NAME = re.compile(r"^[a-z][a-z0-9_-]{0,62}$")


class LoginError(ValueError):
    pass


@dataclass(frozen=True)
class Login:
    name: str
    password: str
    role: str  # device, learner, world, tutor, dashboard, user
    keys: tuple[str, ...] = ()  # below the prefix: what a device writes besides its own


def roster() -> dict[str, str]:
    """Login -> role of every service of compose.yaml."""
    out = {name: "device" for name in DEVICES}
    out |= {f"alex-{e}": "learner" for e, kind in DEVICES.items() if kind == "effector"}
    out |= {name: name for name in SERVICES}
    return out


def store_path(folder: Path) -> Path:
    return folder / STORE_NAME


def _password() -> str:
    return secrets.token_urlsafe(24)  # no ':' nor ',' nor spaces: Zenoh's file takes it


def read_store(folder: Path) -> dict[str, Login]:
    """The logins in `folder` (none when there is no store yet)."""
    try:
        data = json.loads(store_path(folder).read_text())
    except FileNotFoundError:
        return {}
    except (OSError, ValueError) as err:
        raise LoginError(f"{store_path(folder)}: unreadable ({err})") from None
    return {
        name: Login(name, str(e["password"]), str(e["role"]), tuple(e.get("keys", ())))
        for name, e in dict(data.get("logins", {})).items()
    }


def _write_store(folder: Path, logins: Mapping[str, Login]) -> None:
    body = {
        "logins": {
            n: {
                "password": x.password,
                "role": x.role,
                **({"keys": list(x.keys)} if x.keys else {}),
            }
            for n, x in sorted(logins.items())
        }
    }
    _private_write(store_path(folder), json.dumps(body, indent=1) + "\n")
    user = logins.get(USER)
    if user is not None:  # a config file for the zenoh CLI: `zenoh --config <it>`
        auth = {"transport": {"auth": {"usrpwd": {"user": USER, "password": user.password}}}}
        _private_write(folder / "user.json5", json.dumps(auth) + "\n")


def _private_write(path: Path, text: str) -> None:
    """Write `path` readable by its owner only, atomically (a reader never sees half)."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    with os.fdopen(fd, "w") as out:
        out.write(text)
    os.replace(tmp, path)


@contextmanager
def _locked(folder: Path) -> Iterator[None]:
    folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    os.chmod(folder, 0o700)
    fd = os.open(folder / ".lock", os.O_WRONLY | os.O_CREAT, 0o600)
    try:
        fcntl.flock(fd, fcntl.LOCK_EX)
        yield
    finally:
        os.close(fd)  # and the lock with it


def ensure_store(folder: Path) -> dict[str, Login]:
    """The store, made on the first start with a login for every service of the
    roster; a later start adds the roster's new services and keeps every password."""
    with _locked(folder):
        logins = read_store(folder)
        missing = {n: r for n, r in roster().items() if n not in logins}
        if missing or not store_path(folder).exists():
            for name, role in missing.items():
                logins[name] = Login(name, _password(), role)
            _write_store(folder, logins)
        return logins


def pair(folder: Path, device: str, keys: tuple[str, ...] = ()) -> tuple[Login, bool]:
    """Give `device` a login of its own (a new one, or the one it has, with `keys`
    added) and return it, and whether it is new; the router reloads on the change."""
    if not NAME.match(device):
        raise LoginError(f"bad device id {device!r}: expected lower-case letters, digits, - or _")
    for k in keys:
        if not k or k.startswith("/") or "@" in k or any(c.isspace() for c in k):
            raise LoginError(
                f"bad key expression {k!r}: expected one below the prefix, e.g. signal/{device}"
            )
    with _locked(folder):
        logins = read_store(folder) or {}
        old = logins.get(device)
        if old is not None and old.role != "device":
            raise LoginError(f"{device!r} is the login of the {old.role}, not a device")
        merged = tuple(dict.fromkeys((*(old.keys if old else ()), *keys)))
        login = Login(device, old.password if old else _password(), "device", merged)
        if login != old:
            logins[device] = login
            _write_store(folder, logins)
        return login, old is None


def unpair(folder: Path, device: str) -> bool:
    with _locked(folder):
        logins = read_store(folder)
        if device not in logins or device in roster() or logins[device].role != "device":
            return False
        del logins[device]
        _write_store(folder, logins)
        return True


# access control ------------------------------------------------------------------

WRITES = ("put", "delete")
READS = ("declare_subscriber", "declare_liveliness_subscriber", "liveliness_query")
EVERY = (
    "put",
    "delete",
    "declare_subscriber",
    "query",
    "reply",
    "declare_queryable",
    "liveliness_token",
    "declare_liveliness_subscriber",
    "liveliness_query",
)
READ_QUERIES = (
    "device/**",
    "learner/**",
    "world/layout",
    "world/stats",
    "run/tutor/stats",
    "run/dashboard/stats",
)


def owned(login: Login) -> dict[str, tuple[str, ...]]:
    """What `login` may do beyond reading: 'put', 'queryable' (serve and reply),
    'token' (liveliness) and 'control' (query) key expressions, below the prefix."""
    name, role = login.name, login.role
    if role == "device":
        own = (f"device/{name}", f"device/{name}/**")
        return {
            "put": (f"signal/{name}", f"world/command/{name}", *login.keys),
            "queryable": (f"device/{name}/**", *login.keys),
            "token": (*own, *login.keys),
        }
    if role == "learner":
        effector = name.removeprefix("alex-")
        return {
            "put": (f"action/{effector}",),
            "queryable": (f"learner/{effector}/**",),
            "token": (f"learner/{effector}",),
        }
    if role == "world":
        return {
            "put": ("world/tick", "world/truth", "world/layout", "world/raw/**"),
            "queryable": ("world/control", "world/layout", "world/stats"),
            "token": ("service/world",),
        }
    if role == "tutor":
        return {
            "put": ("tutor/**", "run/tutor/status"),
            "queryable": ("run/tutor", "run/tutor/stats"),
            "token": ("tutor/*", "service/tutor"),
        }
    if role == REPLAY:
        return {
            "put": _table("put"),
            "queryable": ("device/*/describe",),
            "token": _table("liveliness"),
        }
    if role in ("dashboard", USER):  # the person may run a dashboard by hand too
        return {
            "put": ("tutor/**",),
            "queryable": ("run/dashboard/stats",),
            "control": CONTROL,
            "token": ("service/dashboard",),
        }
    raise LoginError(f"login {name!r} has an unknown role {role!r}")


def _table(use: str) -> tuple[str, ...]:
    """The key-space table's keys of one use (put, liveliness), each `{part}` a `*`."""
    from schemas.keyspace import KEYSPACE

    return tuple(sorted({re.sub(r"\{[a-z_]+\}", "*", k.pattern) for k in KEYSPACE if k.use == use}))


def access_control(logins: Mapping[str, Login], prefix: str) -> dict[str, Any]:
    """The router's `access_control` section: default deny, reads for every login,
    each login's own writes."""

    def under(keys: tuple[str, ...]) -> list[str]:
        return [f"{prefix}/{k}" for k in keys]

    everyone = sorted(logins)
    rules: list[dict[str, Any]] = [
        _rule("deliver", ["egress"], EVERY, [f"{prefix}/**"]),
        _rule("read", ["ingress"], READS, [f"{prefix}/**"]),
        _rule("read queries", ["ingress"], ("query",), under(READ_QUERIES)),
    ]
    subjects = [{"id": "every login", "usernames": everyone}]
    policies = [{"rules": ["deliver", "read", "read queries"], "subjects": ["every login"]}]
    for name in everyone:
        own = owned(logins[name])
        mine = []
        for what, messages in (
            ("put", WRITES),
            ("queryable", ("declare_queryable", "reply")),
            ("token", ("liveliness_token",)),
            ("control", ("query",)),
        ):
            if own.get(what):
                rules.append(_rule(f"{name} {what}", ["ingress"], messages, under(own[what])))
                mine.append(f"{name} {what}")
        subjects.append({"id": name, "usernames": [name]})
        policies.append({"rules": mine, "subjects": [name]})
    return {
        "enabled": True,
        "default_permission": "deny",
        "rules": rules,
        "subjects": subjects,
        "policies": policies,
    }


def _rule(rid: str, flows: list[str], messages: tuple[str, ...], keys: list[str]) -> dict[str, Any]:
    return {
        "id": rid,
        "permission": "allow",
        "flows": flows,
        "messages": list(messages),
        "key_exprs": keys,
    }

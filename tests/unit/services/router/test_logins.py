"""The logins store and the ACL built from it (services/router/logins.py), no router."""

from __future__ import annotations

import json
import stat

import pytest

from devices.catalog import load_all
from services.router import logins as store


def test_the_roster_has_every_registered_device_and_a_learner_per_effector():
    registry = load_all()
    kinds = {dev_id: registry.create(dev_id).describe().kind for dev_id in registry.ids()}
    assert kinds == store.DEVICES
    roster = store.roster()
    for dev_id, kind in kinds.items():
        assert roster[dev_id] == "device"
        assert (roster.get(f"alex-{dev_id}") == "learner") == (kind == "effector")


def test_the_store_is_private_made_once_and_keeps_its_passwords(tmp_path):
    folder = tmp_path / "secrets"
    first = store.ensure_store(folder)
    assert set(first) == set(store.roster())
    assert stat.S_IMODE(folder.stat().st_mode) == 0o700
    for name in ("logins.json", "user.json5"):
        assert stat.S_IMODE((folder / name).stat().st_mode) == 0o600
    assert store.ensure_store(folder) == first
    user = json.loads((folder / "user.json5").read_text())["transport"]["auth"]["usrpwd"]
    assert user == {"user": "user", "password": first["user"].password}
    for login in first.values():
        assert ":" not in login.password and "," not in login.password


def test_pairing_adds_a_device_and_its_keys_and_refuses_bad_ones(tmp_path):
    folder = tmp_path / "secrets"
    store.ensure_store(folder)
    login, new = store.pair(folder, "thermo", ("signal/thermo-extra",))
    assert new and login.role == "device"
    again, new = store.pair(folder, "thermo", ("device/thermo-2",))
    assert not new and again.password == login.password
    assert again.keys == ("signal/thermo-extra", "device/thermo-2")
    assert store.read_store(folder)["thermo"] == again
    with pytest.raises(store.LoginError, match="bad device id"):
        store.pair(folder, "Bad Name")
    with pytest.raises(store.LoginError, match="login of the tutor"):
        store.pair(folder, "tutor")
    with pytest.raises(store.LoginError, match="bad key expression"):
        store.pair(folder, "thermo", ("@/admin",))
    assert store.unpair(folder, "thermo") and "thermo" not in store.read_store(folder)
    assert not store.unpair(folder, "distance"), "a service of compose.yaml stays"


def test_the_acl_denies_by_default_and_gives_each_login_only_its_own_writes(tmp_path):
    logins = store.ensure_store(tmp_path / "s")
    acl = store.access_control(logins, "alex")
    assert acl["default_permission"] == "deny"
    rules = {r["id"]: r for r in acl["rules"]}
    assert all(r["permission"] == "allow" for r in rules.values())
    assert rules["left-wheel put"]["key_exprs"] == [
        "alex/signal/left-wheel",
        "alex/world/command/left-wheel",
    ]
    assert rules["alex-left-wheel put"]["key_exprs"] == ["alex/action/left-wheel"]
    tutoring = {r.split()[0] for r, x in rules.items() if "alex/tutor/**" in x["key_exprs"]}
    assert tutoring == {"tutor", "dashboard", "user"}
    control = {
        r.split()[0]
        for r, x in rules.items()
        if "alex/world/control" in x["key_exprs"]
        and "query" in x["messages"]
        and x["id"].endswith("control")
    }
    assert control == {"dashboard", "user"}
    for policy in acl["policies"][1:]:
        (subject,) = policy["subjects"]
        assert all(r.startswith(f"{subject} ") for r in policy["rules"])


def test_the_replay_login_writes_what_a_recording_holds_and_nothing_to_control():
    from services.recorder.record import subscriptions

    own = store.owned(store.Login("replay", "x", "replay"))
    assert "replay" in store.roster()
    recorded = {k.removeprefix("alex/") for k in subscriptions("alex", "alex/**", frames=False)}
    assert recorded <= set(own["put"])  # every put a recording holds by default
    assert "world/raw/camera" in own["put"]  # and its frames, when recorded
    assert own["queryable"] == ("device/*/describe",)
    assert set(own["token"]) == {"device/*", "learner/*", "tutor/*", "service/*"}
    assert "control" not in own

"""Which login a session gives (alex_platform/settings.py): explicit, from the store,
none on an open bus; and TLS by one setting."""

from __future__ import annotations

import json

from alex_platform.settings import BusSettings, zenoh_config_dict


def _store(tmp_path, **passwords: str):
    path = tmp_path / "logins.json"
    path.write_text(
        json.dumps({"logins": {u: {"password": p, "role": "device"} for u, p in passwords.items()}})
    )
    return str(path)


def test_the_password_comes_from_the_store_unless_given(tmp_path, monkeypatch):
    for name in ("ALEX_ZENOH_USER", "ALEX_ZENOH_PASSWORD", "ALEX_INSECURE", "ALEX_TLS"):
        monkeypatch.delenv(name, raising=False)
    store = _store(tmp_path, camera="from-store")
    assert BusSettings(zenoh_user="camera", zenoh_logins=store).login() == ("camera", "from-store")
    given = BusSettings(zenoh_user="camera", zenoh_password="given", zenoh_logins=store)
    assert given.login() == ("camera", "given")
    assert BusSettings(zenoh_user="ghost", zenoh_logins=store).login() is None  # never paired
    assert BusSettings(zenoh_user="camera", zenoh_logins=str(tmp_path / "none")).login() is None
    assert BusSettings(zenoh_logins=store).login() is None
    open_bus = BusSettings(zenoh_user="camera", zenoh_password="given", insecure=True)
    assert open_bus.login() is None and "transport" not in zenoh_config_dict(open_bus)
    auth = zenoh_config_dict(given)["transport"]["auth"]["usrpwd"]
    assert auth == {"user": "camera", "password": "given"}


def test_an_empty_variable_is_an_unset_one(monkeypatch):
    monkeypatch.setenv("ALEX_INSECURE", "")  # compose passes ${ALEX_INSECURE:-} so
    monkeypatch.setenv("ALEX_ZENOH_USER", "")
    settings = BusSettings()
    assert settings.insecure is False and settings.zenoh_user is None
    monkeypatch.setenv("ALEX_INSECURE", "1")
    assert BusSettings().insecure is True


def test_tls_takes_tcp_endpoints_as_tls_and_trusts_the_systems_ca(tmp_path, monkeypatch):
    monkeypatch.setenv("ALEX_SECRETS_DIR", str(tmp_path))
    settings = BusSettings(zenoh_connect="tcp/127.0.0.1:7447,tls/other:7448", tls=True)
    assert settings.endpoints == ["tls/127.0.0.1:7447", "tls/other:7448"]
    conf = zenoh_config_dict(settings)
    assert conf["transport"]["link"]["tls"]["root_ca_certificate"] == str(tmp_path / "tls/ca.pem")
    assert BusSettings(zenoh_connect="tcp/127.0.0.1:7447").endpoints == ["tcp/127.0.0.1:7447"]

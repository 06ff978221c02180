"""The Zenoh config every service's session is opened with."""

from __future__ import annotations

from alex_platform.settings import RECONNECT_MAX_MS, BusSettings, zenoh_config, zenoh_config_dict


def test_a_client_tries_a_lost_router_again_at_least_every_second():
    """A restarted router used to wait for clients whose retry period had grown to 4 s."""
    conf = zenoh_config_dict(BusSettings(zenoh_connect="tcp/127.0.0.1:7447"))
    assert conf["connect"]["retry"]["period_max_ms"] == RECONNECT_MAX_MS <= 1000
    built = zenoh_config(BusSettings(zenoh_connect="tcp/127.0.0.1:7447"))
    assert '"period_max_ms":1000' in built.get_json("connect/retry").replace(" ", "")
    assert "connect" not in zenoh_config_dict(BusSettings(), mode="router")

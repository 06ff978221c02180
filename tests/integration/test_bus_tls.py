"""TLS on the bus, configured as the README says: the router listens on a tls/ endpoint
with a certificate (ALEX_ZENOH_CONFIG), a client that trusts its CA gets in, one that
does not is refused. Certificates made here with openssl, for 127.0.0.1 and localhost."""

from __future__ import annotations

import json
import os
import shutil
import subprocess
import sys

import pytest

from alex_platform.bus import BusUnreachable
from alex_platform.settings import BusSettings, free_port
from alex_platform.zenoh_bus import ZenohBus
from tests.integration.conftest import ROOT, start_router, stop, wait_for_token

pytestmark = pytest.mark.integration


def _openssl(*args: str, cwd) -> None:
    subprocess.run(["openssl", *args], cwd=cwd, check=True, capture_output=True, timeout=60)


@pytest.fixture(scope="module")
def certificates(tmp_path_factory):
    if not shutil.which("openssl"):
        pytest.skip("needs openssl (.ci/run installs it)")
    d = tmp_path_factory.mktemp("tls")
    for name, subject in (("ca", "/CN=alex-test-ca"), ("other-ca", "/CN=not-ours")):
        _openssl(
            "req",
            "-x509",
            "-newkey",
            "rsa:2048",
            "-nodes",
            "-keyout",
            f"{name}.key",
            "-out",
            f"{name}.pem",
            "-days",
            "2",
            "-subj",
            subject,
            cwd=d,
        )
    _openssl(
        "req",
        "-newkey",
        "rsa:2048",
        "-nodes",
        "-keyout",
        "router.key",
        "-out",
        "router.csr",
        "-subj",
        "/CN=localhost",
        cwd=d,
    )
    (d / "san.cnf").write_text("subjectAltName=DNS:localhost,IP:127.0.0.1\n")
    _openssl(
        "x509",
        "-req",
        "-in",
        "router.csr",
        "-CA",
        "ca.pem",
        "-CAkey",
        "ca.key",
        "-CAcreateserial",
        "-out",
        "router.pem",
        "-days",
        "2",
        "-extfile",
        "san.cnf",
        cwd=d,
    )

    def tls(**fields) -> str:  # JSON is JSON5
        return json.dumps({"transport": {"link": {"tls": {k: str(v) for k, v in fields.items()}}}})

    (d / "router.json5").write_text(
        tls(listen_private_key=d / "router.key", listen_certificate=d / "router.pem")
    )
    for name in ("ca", "other-ca"):
        (d / f"trusts-{name}.json5").write_text(tls(root_ca_certificate=d / f"{name}.pem"))
    return d


@pytest.fixture(scope="module")
def tls_router(certificates, tmp_path_factory):
    """Plain TCP on loopback only (for local health checks), TLS on another port."""
    port, tls_port = free_port(), free_port()
    env = {
        **os.environ,
        "ALEX_ROUTER_PORT": str(port),
        "ALEX_ROUTER_LISTEN": f"tls/127.0.0.1:{tls_port}",
        "ALEX_ZENOH_CONFIG": str(certificates / "router.json5"),
    }
    log = tmp_path_factory.mktemp("tls-router") / "router.log"
    endpoint = f"tls/127.0.0.1:{tls_port}"
    process = start_router(env, log, lambda: _session(endpoint, certificates / "trusts-ca.json5"))
    yield endpoint, tls_port
    stop(process)


def _session(endpoint: str, config) -> ZenohBus:
    return ZenohBus(
        BusSettings(zenoh_connect=endpoint, zenoh_config=str(config), connect_timeout_ms=1500)
    )


def test_a_client_that_trusts_the_routers_ca_gets_in_and_others_do_not(tls_router, certificates):
    endpoint, tls_port = tls_router
    for address in (endpoint, f"tls/localhost:{tls_port}"):  # both names are certified
        with _session(address, certificates / "trusts-ca.json5") as bus:
            wait_for_token(bus, "alex/service/router", timeout=10.0)  # a slow machine's first query
    with pytest.raises(BusUnreachable, match="certificate"):
        _session(endpoint, certificates / "trusts-other-ca.json5")


def test_the_health_check_goes_over_tls_as_a_service_would(tls_router, certificates):
    endpoint, _ = tls_router
    env = {
        **os.environ,
        "ALEX_ZENOH_CONNECT": endpoint,
        "ALEX_ZENOH_CONFIG": str(certificates / "trusts-ca.json5"),
    }
    ok = subprocess.run(
        [sys.executable, "-m", "services.cli", "health", "router"],
        cwd=ROOT,
        env=env,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert ok.returncode == 0 and "alive" in ok.stdout, ok.stdout + ok.stderr

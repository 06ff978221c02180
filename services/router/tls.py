"""TLS by one setting (`ALEX_TLS=1`): certificates made on the router's first start.

In `<secrets>/tls/`: a CA of this system (`ca.pem`, its key `ca.key`) and the router's
certificate (`router.pem`, `router.key`) signed by it, for 127.0.0.1, localhost, the
router's host and `ALEX_TLS_HOSTS` (comma-separated names or addresses of the router
seen from other machines). Every client trusts `ca.pem` (`alex_platform/settings.py`).
Made with the `openssl` command (in the image: Debian's ca-certificates needs it).
"""

from __future__ import annotations

import ipaddress
import os
import subprocess
from pathlib import Path

from alex_platform.settings import comma_list


def tls_dir(secrets: Path) -> Path:
    return secrets / "tls"


def secure_endpoint(endpoint: str) -> str:
    return f"tls/{endpoint[4:]}" if endpoint.startswith("tcp/") else endpoint


def _openssl(folder: Path, *args: str) -> None:
    subprocess.run(["openssl", *args], cwd=folder, check=True, capture_output=True, timeout=60)


def ensure_certificates(secrets: Path, host: str = "127.0.0.1") -> Path:
    """Make the CA and the router's certificate once; returns their folder."""
    folder = tls_dir(secrets)
    if (folder / "router.pem").exists() and (folder / "ca.pem").exists():
        return folder
    folder.mkdir(parents=True, exist_ok=True, mode=0o700)
    old = os.umask(0o077)
    try:
        _openssl(
            folder,
            "req",
            "-x509",
            "-newkey",
            "rsa:2048",
            "-nodes",
            "-keyout",
            "ca.key",
            "-out",
            "ca.pem",
            "-days",
            "3650",
            "-subj",
            "/CN=alex-ambient-ca",
        )
        _openssl(
            folder,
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
        )
        names = ["127.0.0.1", "localhost", host, *comma_list(os.environ.get("ALEX_TLS_HOSTS", ""))]
        (folder / "san.cnf").write_text(
            f"subjectAltName={','.join(_san(n) for n in dict.fromkeys(names))}\n"
        )
        _openssl(
            folder,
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
            "3650",
            "-extfile",
            "san.cnf",
        )
    finally:
        os.umask(old)
    return folder


def _san(name: str) -> str:
    try:
        ipaddress.ip_address(name)
    except ValueError:
        return f"DNS:{name}"
    return f"IP:{name}"


def router_config(secrets: Path, host: str) -> dict[str, str]:
    folder = ensure_certificates(secrets, host if host not in ("0.0.0.0", "::") else "127.0.0.1")
    return {
        "transport/link/tls/listen_private_key": str(folder / "router.key"),
        "transport/link/tls/listen_certificate": str(folder / "router.pem"),
    }

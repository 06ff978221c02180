"""Shared by every test: the shell's Zenoh logins stay out of the tests' routers and
sessions (a user who exported them, as the README shows, can still run `make test`)."""

from __future__ import annotations

import os

import pytest

SHELL_LOGINS = (
    "ALEX_ZENOH_USER",
    "ALEX_ZENOH_PASSWORD",
    "ALEX_ZENOH_LOGINS",
    "ALEX_ROUTER_CREDENTIALS",
    "ALEX_INSECURE",
    "ALEX_TLS",
)


@pytest.fixture(scope="session", autouse=True)
def _no_shell_logins(tmp_path_factory):
    """... and no test makes or reads the logins of the checkout's own `.alex/secrets`."""
    saved = {
        name: os.environ.pop(name)
        for name in (*SHELL_LOGINS, "ALEX_SECRETS_DIR")
        if name in os.environ
    }
    os.environ["ALEX_SECRETS_DIR"] = str(tmp_path_factory.mktemp("secrets"))
    yield
    os.environ.pop("ALEX_SECRETS_DIR", None)
    os.environ.update(saved)

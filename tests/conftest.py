"""Shared by every test: the shell's Zenoh logins stay out of the tests' routers and
sessions (a user who exported them, as the README shows, can still run `make test`)."""

from __future__ import annotations

import os

import pytest

SHELL_LOGINS = ("ALEX_ZENOH_USER", "ALEX_ZENOH_PASSWORD", "ALEX_ROUTER_CREDENTIALS")


@pytest.fixture(scope="session", autouse=True)
def _no_shell_logins():
    saved = {name: os.environ.pop(name) for name in SHELL_LOGINS if name in os.environ}
    yield
    os.environ.update(saved)

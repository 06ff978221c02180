"""The router's settings: its endpoints and the logins it takes."""

from __future__ import annotations

import pytest
from pydantic import ValidationError

from services.router.__main__ import RouterSettings


def test_logins_are_user_password_pairs_and_a_password_may_hold_colons():
    settings = RouterSettings(credentials="alice:s3cret, bob:with:colons,")
    assert settings.logins == ["alice:s3cret", "bob:with:colons"]
    assert RouterSettings().logins == []  # none: the router takes any session


@pytest.mark.parametrize(
    "bad", ["alice", "alice:", ":hunter2", "al ice:hunter2", "alice:hunter 2", "bob:ok,eve"]
)
def test_a_malformed_login_is_refused_without_showing_it(bad):
    with pytest.raises(ValidationError) as err:
        RouterSettings(credentials=bad)
    said = str(err.value)
    assert "expected user:password" in said
    assert "hunter" not in said and "bob:ok" not in said  # not echoed: may hold a password

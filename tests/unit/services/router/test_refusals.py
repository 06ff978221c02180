"""Reading Zenoh's log for refused sessions (services/router/refusals.py): the lines
as zenoh 1.x writes them, colours and all."""

from __future__ import annotations

import logging

from services.router.refusals import Refusals

E = "\x1b[2m"  # Zenoh colours its log even into a pipe
ACCEPT = f"{E}2026-12-22T06:44:27Z\x1b[0m \x1b[34mDEBUG\x1b[0m acc-0 ThreadId(05) {E}zenoh_link_tcp::unicast\x1b[0m: Accepted TCP connection on 127.0.0.1:7447: 127.0.0.1:{{port}}\n"  # noqa: E501
CHECK = "2026-12-22T06:44:27Z DEBUG acc-0 ThreadId(05) zenoh_transport::unicast::establishment::accept: UsrPwd extension - Recv {step}. {said}. at usrpwd.rs:418.\n"  # noqa: E501
OPENED = "2026-12-22T06:44:27Z DEBUG acc-0 ThreadId(05) zenoh_transport::unicast::establishment::accept: New transport link accepted from 154f to f95a\n"  # noqa: E501


def test_each_refusal_is_logged_with_its_peer_and_reason(caplog):
    refusals = Refusals(logging.getLogger("router"))
    said = {"InitSyn": "Expected extension", "OpenSyn": "Invalid user"}
    lines = [ACCEPT.format(port=1), CHECK.format(step="InitSyn", said=said["InitSyn"])]
    lines += [ACCEPT.format(port=2), OPENED]  # a session let in
    lines += [ACCEPT.format(port=3), CHECK.format(step="OpenSyn", said=said["OpenSyn"])]
    lines += [CHECK.format(step="OpenSyn", said="Invalid password")]  # its accept not seen
    with caplog.at_level(logging.WARNING):
        found = [r for line in lines if (r := refusals.feed(line))]
    assert found == [
        "refused a session from 127.0.0.1:1: no login",
        "refused a session from 127.0.0.1:3: a login it does not know",
        "refused a session from an address Zenoh did not log: a wrong password",
    ]
    assert refusals.count == 3
    assert [r.getMessage() for r in caplog.records][-1].endswith("(3 so far)")


def test_other_lines_are_no_refusal():
    refusals = Refusals(logging.getLogger("router"))
    for line in ("", "garbage \x1b[", OPENED, "UsrPwd extension - From config. enabled.\n"):
        assert refusals.feed(line) is None
    assert refusals.count == 0

"""benchmarks/link_cut.py's pieces that need no namespace: why it cannot run, and how
it reads the listening sockets."""

from __future__ import annotations

import pytest

from benchmarks import link_cut

TCP = """  sl  local_address rem_address   st tx_queue rx_queue tr tm->when retrnsmt   uid
   0: 0100007F:1D17 00000000:0000 0A 00000000:00000000 00:00000000 00000000     0
   1: 01004D0A:1D17 00000000:0000 0A 00000000:00000000 00:00000000 00000000     0
   2: 0100007F:1D17 0100007F:D431 01 00000000:00000000 00:00000000 00000000     0
   3: 00000000:1F90 00000000:0000 0A 00000000:00000000 00:00000000 00000000     0
   0: 00000000000000000000000001000000:1D17 00000000000000000000000000000000:0000 0A 0
"""


def test_listeners_are_read_with_their_addresses():
    assert link_cut.listeners(TCP) == [
        "0.0.0.0:8080",
        "10.77.0.1:7447",
        "127.0.0.1:7447",
        "[::1]:7447",
    ]


def test_without_root_it_says_so(monkeypatch):
    monkeypatch.setattr(link_cut.os, "geteuid", lambda: 1000)
    assert "needs root" in (link_cut.why_not() or "")


def test_without_ip_it_says_so(monkeypatch):
    monkeypatch.setattr(link_cut.os, "geteuid", lambda: 0)
    monkeypatch.setattr(link_cut.shutil, "which", lambda _name: None)
    assert "no `ip` command" in (link_cut.why_not() or "")


def test_bad_arguments_are_one_line(capsys):
    for argv in (["--cut-s", "0"], ["--runs", "0"]):
        with pytest.raises(SystemExit) as stop:
            link_cut.main(argv)
        assert stop.value.code == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1, err


def test_a_cut_fails_by_each_of_the_two_host_rules():
    good = link_cut.Result(cut_s=10.0, safe_s=1.0, back_s=0.5, world_silences=2)
    assert good.failures() == []
    bad = link_cut.Result(cut_s=10.0, safe_s=2.5, back_s=None, crashed=["rover/world"])
    assert bad.failures() == [
        "a process crashed or was replaced",
        "the effectors were not safe within 2 s",
        "the world held no silent wheel",
        "not back within 5 s of the restore",
    ]
    assert link_cut.Result(
        cut_s=10.0, safe_s=1.0, back_s=1.0, world_silences=1, learner_commands_in_cut=3
    ).failures() == ["a learner's or the tutor's command reached the world"]

"""Every command-line mistake: one line naming the bad value and what is expected, exit
status 2, no traceback, and nothing started or written."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from services.cli import main

ROOT = Path(__file__).resolve().parents[3]

# (arguments, words the one line must hold)
BAD = [
    (["up", "cammera"], "no service 'cammera'"),
    (["up", "--profile", "cammera"], "no profile 'cammera'"),
    (["experiment", "paper", "--trial-seeds", "0-2147483647"], "at most 100000 seeds"),
    (["down", "nosuch"], "no service 'nosuch'"),
    (["experiment", "paper", "--demos", "-3"], "--demos: a whole number >= 1, not '-3'"),
    (["experiment", "paper", "--demos", "0"], "--demos: a whole number >= 1, not '0'"),
    (["experiment", "paper", "--demos", "two"], "--demos: a whole number >= 1, not 'two'"),
    (["experiment", "paper", "--trial-seeds", "abc"], "--trial-seeds: a seed from 0"),
    (["experiment", "paper", "--trial-seeds", "5-2"], "an upward range like 1000-1009, not '5-2'"),
    (["experiment", "paper", "--trial-seeds", ","], "seeds like 1000-1009"),
    (["experiment", "paper", "--trial-seeds", "-1"], "a seed from 0"),
    (["experiment", "paper", "--learner", "nosuch"], "--learner: invalid choice: 'nosuch'"),
    (["experiment", "paper", "--corrections", "1,2"], "N1a,N1b,N2,N3"),
    (["experiment", "paper", "--nudges", "1.5"], "--nudges: a chance per tick in [0, 1)"),
    (["experiment", "paper", "--beam", "20"], "--beam: DEG:RAYS"),
    (["experiment", "paper", "--port", "99999"], "--port: a TCP port from 1 to 65535"),
    (["world", "snapshot", "--seed", "-1"], "--seed: a seed from 0"),
    (["world", "snapshot", "--pose", "1,2"], "--pose: x,y,yaw: three numbers"),
    (["world", "snapshot", "--pose", "1,2,nan"], "--pose: x,y,yaw: three numbers"),
    (["tutor", "run", "--max-time", "-5"], "--max-time: a number of seconds > 0"),
    (["dashboard", "--port", "99999"], "--port: a TCP port from 1 to 65535, not '99999'"),
    (["watch", "--duration", "inf"], "--duration: a number of seconds > 0"),
    (["demo", "--duration", "0"], "--duration: a number of seconds > 0"),
    (["nosuch"], "invalid choice: 'nosuch'"),
    (["echo", "a/b/c"], "a device (distance), a signal (distance/range) or a key under alex/"),
    (["echo", "distance", "--count", "0"], "--count: a whole number >= 1, not '0'"),
    (["hz", "--window", "0"], "--window: a number of seconds > 0, not '0'"),
    (["hz", "Camera"], "a name of lower-case letters, digits, '-' and '_', not 'Camera'"),
    (["describe", "dist/ance"], "device: a name of lower-case letters"),
    (["logs", "nosuch"], "alex logs: no service 'nosuch'; known:"),
    (["restart", "nosuch"], "alex restart: no service 'nosuch'; known:"),
    (["forget", "nosuch"], "no learner for 'nosuch'; learners: door, left-wheel, right-wheel"),
    (["forget"], "name one EFFECTOR or give --all, not both or neither"),
    (["forget", "door", "--all"], "name one EFFECTOR or give --all, not both or neither"),
    (["record", "--out", "x.mcap", "--keys", "alex//x"], "--keys: a key expression like"),
    (["record", "--out", "x.mcap", "--duration", "0"], "--duration: a number of seconds > 0"),
    (["record", "--out", "nofolder/x.mcap"], "no folder nofolder for nofolder/x.mcap"),
    (["record"], "the following arguments are required: --out"),
    (["replay", "x.mcap", "--speed", "-2"], "--speed: a factor > 0 (1: as recorded), or 0"),
    (["replay", "nosuch.mcap", "--info"], "nosuch.mcap: No such file or directory"),
    (["relearn", "x.mcap", "--effector", "Door", "--out", "s"], "--effector: a name of lower"),
    (["relearn", "x.mcap", "--effector", "door", "--learner", "nosuch", "--out", "s"], "a preset"),
    (
        ["relearn", "x.mcap", "--effector", "door", "--learner", '{"nosuch": 1}', "--out", "s"],
        "--learner: ",
    ),
    (["relearn", "nosuch.mcap", "--effector", "door", "--out", "s"], "nosuch.mcap: No such file"),
    (["compare", "a.mcap", "--held-out", "b.mcap", "--learners", "knn3"], "not 'knn3'"),
    (["compare", "a.mcap"], "the following arguments are required: --held-out"),
    (["compare", "nosuch.mcap", "--held-out", "b.mcap"], "nosuch.mcap: No such file"),
    (["compare", "a.mcap", "--held-out", "b.mcap", "--trials", "x"], "--trials: a seed from 0"),
    (["compare", "a.mcap", "--held-out", "b.mcap", "--trials", "1", "--offline"], "not allowed"),
]


@pytest.fixture(autouse=True)
def signals_as_they_were():
    """main() takes SIGTERM and SIGHUP over, and `alex up` the stop event's SIGINT and
    wakeup pipe: give the test process its own back afterwards."""
    import signal

    from alex_platform import lifecycle

    saved = {n: signal.getsignal(n) for n in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    yield
    for number, handler in saved.items():
        signal.signal(number, handler)
    signal.set_wakeup_fd(-1)
    lifecycle._stop = None


@pytest.mark.parametrize(("argv", "words"), BAD, ids=[" ".join(a) for a, _ in BAD])
def test_a_bad_command_line_is_one_line_and_exit_2(argv, words, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # anything written would land here
    monkeypatch.setenv("ALEX_RUN_DIR", str(tmp_path / "run"))
    with pytest.raises(SystemExit) as stopped:
        main(argv)
    assert stopped.value.code == 2
    out, err = capsys.readouterr()
    assert out == ""
    assert len(err.splitlines()) == 1, err
    assert words in err
    assert "Traceback" not in err
    assert list(tmp_path.iterdir()) == []  # no results, no run dir, no snapshot folder


def test_no_traceback_from_the_real_command_either():
    result = subprocess.run(
        [sys.executable, "-m", "services.cli", "experiment", "paper", "--demos", "-3"],
        cwd=ROOT,
        capture_output=True,
        text=True,
        timeout=60,
    )
    assert result.returncode == 2
    assert result.stderr.splitlines() == [
        "alex experiment paper: argument --demos: a whole number >= 1, not '-3' "
        "(see alex experiment paper --help)"
    ]

"""`alex replay --info` and `alex relearn` on bad recordings: one line naming the file
(and the channel), exit status 2, no traceback, and what could be read reported."""

from __future__ import annotations

import pytest
from mcap.writer import Writer

from services.cli import main
from tests.unit.services.recorder.test_record_replay_relearn import EFFECTOR, teach
from tests.unit.services.test_cli_errors import signals_as_they_were  # noqa: F401


def run(argv, capsys):
    with pytest.raises(SystemExit) as stopped:
        main(argv)
    out, err = capsys.readouterr()
    assert "Traceback" not in out + err
    return stopped.value.code, out, err


@pytest.fixture(scope="module")
def recording(tmp_path_factory):
    path, live, _ = teach(tmp_path_factory.mktemp("session"))
    return path, live


@pytest.fixture
def cut(recording, tmp_path):
    data = recording[0].read_bytes()
    path = tmp_path / "cut.mcap"
    path.write_bytes(data[: len(data) * 2 // 3])
    return path


def wrong_channel(path):
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        schema = writer.register_schema("alex.world_tick", "jsonschema", b"{}")
        channel = writer.register_channel("alex/tutor/door", "json", schema)
        writer.add_message(channel, 1, b"{}", 1)
        writer.finish()
    return path


@pytest.mark.parametrize("command", ["info", "relearn"])
def test_a_file_that_is_not_mcap(command, tmp_path, capsys):
    path = tmp_path / "notes.mcap"
    path.write_text("a shopping list\n")
    argv = (
        ["replay", str(path), "--info"]
        if command == "info"
        else ["relearn", str(path), "--effector", EFFECTOR, "--out", str(tmp_path / "s")]
    )
    code, out, err = run(argv, capsys)
    assert code == 2 and out == ""
    assert err.splitlines() == [
        f"alex {argv[0]}: {path}: not an MCAP file (no MCAP magic and header) "
        "(0 messages could be read before it)"
    ]
    assert not (tmp_path / "s").exists()


@pytest.mark.parametrize("command", ["info", "relearn"])
def test_a_channel_whose_schema_is_not_its_keys(command, tmp_path, capsys):
    path = wrong_channel(tmp_path / "wrong.mcap")
    argv = (
        ["replay", str(path), "--info"]
        if command == "info"
        else ["relearn", str(path), "--effector", "door", "--out", str(tmp_path / "s")]
    )
    code, _, err = run(argv, capsys)
    assert code == 2
    assert len(err.splitlines()) == 1
    assert f"{path}: channel alex/tutor/door: schema 'alex.world_tick' is not 'alex.tutor'" in err


def test_info_on_a_cut_file_reports_what_it_read_then_fails(cut, capsys):
    code, out, err = run(["replay", str(cut), "--info"], capsys)
    assert code == 2
    assert "messages:" in out and "alex/signal/distance" in out
    assert err.startswith(f"alex replay: {cut}: cut short after ")
    assert len(err.splitlines()) == 1


def test_relearn_of_a_cut_file_learns_what_it_holds_then_fails(cut, tmp_path, capsys):
    out_store = tmp_path / "partial.sqlite"
    code, out, err = run(
        ["relearn", str(cut), "--effector", EFFECTOR, "--out", str(out_store)], capsys
    )
    assert code == 2
    assert f"relearnt {EFFECTOR} into {out_store}" in out
    assert err.startswith(f"alex relearn: {cut}: cut short after ")


def test_relearn_compares_with_the_live_store(recording, tmp_path, capsys):
    path, live = recording
    out_store = tmp_path / "again.sqlite"
    code, out, _ = run(
        [
            "relearn",
            str(path),
            "--effector",
            EFFECTOR,
            "--out",
            str(out_store),
            "--compare",
            str(live),
        ],
        capsys,
    )
    assert code == 0
    assert f"{out_store} equals {live}: every agent, every bound" in out


def test_relearn_refuses_an_existing_store(recording, capsys):
    path, live = recording
    code, _, err = run(["relearn", str(path), "--effector", EFFECTOR, "--out", str(live)], capsys)
    assert code == 2 and "exists: remove it, or give another --out" in err

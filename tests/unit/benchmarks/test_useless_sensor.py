"""A useless sensor hot-plugged into the in-process run (`paper_inprocess --plug`), and
benchmarks/useless_sensor.py's reading of where its signals rank."""

from __future__ import annotations

import json

import pytest

from benchmarks import useless_sensor
from benchmarks.paper_inprocess import main as inprocess_main
from benchmarks.paper_inprocess import parse_plug
from devices.demo import SineSensor
from services.runner.inprocess_backend import InProcessBackend
from services.runner.schedule import PaperConfig


def test_the_sine_reads_the_clock_it_is_given_and_the_wall_clock_without():
    sine = SineSensor()
    assert sine.read(1.25) == pytest.approx({"value": 1.0, "phase": 0.25})
    assert sine.read(1.25) == sine.read(6.25)  # a period of 5 s
    assert 0.0 <= sine.read(None)["phase"] < 0.05  # just started


def test_a_plugged_sensor_joins_at_its_stage_and_the_learners_see_its_signals(world):
    cfg = PaperConfig(trial_max_s=1.0, demo_max_s=1.0)
    backend = InProcessBackend(cfg, world=world, plugged={1: ["sine"]})
    backend.start_stage(0)
    assert "sine" not in backend.devices()
    backend.start_stage(1)
    assert "sine" in backend.devices()
    assert {"sine/value", "sine/phase"} <= {s.id for s in backend.alex["left-wheel"].signals}
    backend.run_episode(3, "demonstrate", 1)
    # read each tick at the run's clock: values differ between ticks, as a sine does
    first = backend.observe(world.state(), 0)
    later = backend.observe(world.state(), 7)
    assert first["sine/phase"] == 0.0 and later["sine/phase"] == pytest.approx(0.07)


def test_only_self_timed_sensors_plug_in(world):
    with pytest.raises(ValueError, match="self-timed"):
        InProcessBackend(PaperConfig(), world=world, plugged={2: ["camera"]})
    assert parse_plug("sine@2") == (2, "sine")
    assert parse_plug("sine@1b") == (1, "sine")


@pytest.mark.parametrize("bad", ["sine", "sine@5", "@2", "nope@2", "camera@2"])
def test_a_bad_plug_is_one_line_and_exit_2(bad, capsys):
    with pytest.raises(SystemExit) as exit_:
        inprocess_main(["--plug", bad, "--stages", "1"])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "--plug" in err, err


def _results(relevance_by_learner: dict[str, dict[str, float]]) -> dict:
    learners = [{"effector": e, "relevance": r} for e, r in relevance_by_learner.items()]
    return {"stages": [{"stage": "2", "learners": learners}]}


def test_ranks_say_last_only_below_every_other_signal_that_reads_above_0():
    low = _results({"left-wheel": {"a": 0.4, "b": 0.1, "sine/value": 0.02, "c": 0.0}})
    (row,) = useless_sensor.ranks(low, "sine").rows
    assert row["ranks"] == {"sine/value": 3} and row["of"] == 4 and row["last"]
    high = _results({"left-wheel": {"a": 0.4, "sine/value": 0.2, "b": 0.1}})
    assert not any(r["last"] for r in useless_sensor.ranks(high, "sine").rows)
    assert useless_sensor.ranks(_results({"door": {"a": 0.1}}), "sine").rows == []


def _summary(completions: dict[int, int]) -> dict:
    reps = {
        str(o): {"stage3_complete": k, "n3": 20, "stage2_door": 20, "n2": 20}
        for o, k in completions.items()
    }
    return {"set": "validation", "replicates": reps}


def test_the_benchmark_prints_the_loss_and_fails_a_check_over_3_points(tmp_path, capsys):
    base, plugged = tmp_path / "base", tmp_path / "plugged"
    for folder, summary in (
        (base, _summary({0: 18, 500: 19})),
        (plugged, _summary({0: 16, 500: 18})),
    ):
        folder.mkdir()
        (folder / "summary.json").write_text(json.dumps(summary))
    (plugged / "replicate-0.json").write_text(
        json.dumps(_results({"left-wheel": {"a": 0.3, "sine/phase": 0.01}}))
    )
    assert useless_sensor.main([str(base), str(plugged)]) == 1
    out = capsys.readouterr().out
    assert "stage 3 complete: 37/40 -> 34/40" in out
    assert "FAIL stage 3 loses at most 3 points: 7.5 points lost" in out
    assert "ok   sine ranks last" in out


def test_a_folder_without_a_summary_is_one_line_and_exit_2(tmp_path, capsys):
    with pytest.raises(SystemExit) as exit_:
        useless_sensor.main([str(tmp_path), str(tmp_path)])
    assert exit_.value.code == 2
    assert "no summary.json" in capsys.readouterr().err


@pytest.mark.parametrize(
    ("summary", "replicate", "said"),
    [
        ("{not json", None, "summary.json: not JSON"),
        (
            json.dumps({"set": "validation", "replicates": {"0": {"n3": 20}, "500": {"n3": 20}}}),
            None,
            "stage3_complete",
        ),
        (None, "[1, 2]", "replicate-0.json: not a JSON object"),
        (None, json.dumps({"stages": [{"stage": "2"}]}), "learners"),
    ],
)
def test_unreadable_results_are_one_line_and_exit_2(tmp_path, capsys, summary, replicate, said):
    base, plugged = tmp_path / "base", tmp_path / "plugged"
    for folder in (base, plugged):
        folder.mkdir()
        (folder / "summary.json").write_text(summary or json.dumps(_summary({0: 18, 500: 19})))
    if replicate is not None:
        (plugged / "replicate-0.json").write_text(replicate)
    with pytest.raises(SystemExit) as exit_:
        useless_sensor.main([str(base), str(plugged)])
    assert exit_.value.code == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and said in err, err

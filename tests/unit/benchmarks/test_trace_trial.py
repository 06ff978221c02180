"""benchmarks/trace_trial.py: a traced trial is the trial of the full in-process run, and
every decision in it is traced to the taught tick that made its agent (real PyBullet,
stage 1a)."""

from __future__ import annotations

import pytest

from services.runner.schedule import PaperConfig
from tests.unit.benchmarks.inprocess_runs import comparable, inprocess_results

TEACHING = ["--stages", "1", "--demos", "1", "--corrections", "1"]


@pytest.fixture(scope="module")
def traced():
    from benchmarks import trace_trial

    # seed 1001 alone: no trial on 1000 before it, as the full run below has
    return trace_trial.run_trace(list(TEACHING), (1001,), stage=0)


def full(path, observers=()):
    return inprocess_results([*TEACHING, "--trial-seeds", "1000,1001"], path, observers)


def steps(trial) -> int:
    return round(trial.sim_time * PaperConfig().control_hz)


@pytest.fixture(scope="module")
def full_run(tmp_path_factory):
    return full(tmp_path_factory.mktemp("inprocess") / "run.json")


def test_the_traced_trial_is_the_full_runs_trial_on_its_seed(traced, full_run):
    from services.world.arena import generate_layout
    from services.world.grid import path_length

    trial = next(t for t in full_run.stages[0].trials if t.seed == 1001)
    (ticks,) = traced.trials[1001]
    final = ticks[-1].truth
    assert len(ticks) == steps(trial) + 1  # the learners also act on the final state
    assert [r.applied for r in ticks] == [True] * steps(trial) + [False]
    assert generate_layout(1001).place(final.x, final.y) == trial.end_place
    assert (final.collisions, final.complete, final.door_reached) == (
        trial.collisions,
        trial.complete,
        trial.door_reached,
    )
    assert round(path_length([(r.truth.x, r.truth.y) for r in ticks]), 3) == trial.path_length
    valid = [
        r.steps[e].decision.from_valid_agent
        for r in ticks
        if r.applied
        for e in ("left-wheel", "right-wheel")
        if r.steps[e].value is not None
    ]
    assert round(sum(valid) / len(valid), 3) == trial.valid_rate


def test_observers_change_nothing_in_the_run(full_run, tmp_path):
    ticks = []
    observed = full(tmp_path / "observed.json", observers=[ticks.append])
    assert comparable(observed) == comparable(full_run)
    assert len(ticks) > sum(steps(t) for t in full_run.stages[0].trials)


def test_the_runs_arguments_keep_what_the_user_gave():
    from benchmarks.trace_trial import run_args

    assert run_args(["--demo-offset", "7"], (3504, 3509), stage=3) == [
        "--demo-offset",
        "7",
        "--trial-seeds",
        "3504,3509",
        "--stage-trials",
        "none",
        "--stages",
        "4",
        "--quiet",
    ]
    assert run_args([], (5,), stage=1) == [
        "--trial-seeds",
        "5",
        "--stage-trials",
        "5",
        "--stages",
        "2",
        "--quiet",
    ]
    given = ["--trial-seeds=1,2", "--stage-trials", "3", "--stages=4", "--quiet"]
    assert run_args(given, (5,), stage=2) == given


def test_agents_are_born_only_on_taught_ticks_and_every_decision_has_a_birth(traced):
    births = traced.births
    assert births, "one demonstration and one corrected run make agents"
    assert all(
        b.mode in ("demonstrate", "corrective") and b.action is not None for b in births.values()
    )
    assert {b.mode for b in births.values()} == {"demonstrate", "corrective"}
    (ticks,) = traced.trials[1001]
    for r in ticks:
        assert r.mode == "silent" and not r.taught
        for effector in ("left-wheel", "right-wheel"):
            step = r.steps[effector]
            assert not step.born  # no agent is made in a trial
            assert step.decision.agent_id is not None
            birth = traced.birth(effector, r)
            assert birth is not None and birth.stage == 0
            assert step.value == birth.action  # an agent keeps the action it was taught


def test_the_report_writes_one_line_per_tick_and_the_map(traced, tmp_path):
    from benchmarks import trace_trial

    summary = trace_trial.report_trial(traced, 1001, tmp_path)
    (ticks,) = traced.trials[1001]
    lines = (tmp_path / "trace-1a-1001.txt").read_text().splitlines()
    assert len(lines) == len(ticks)
    first = traced.birth("left-wheel", ticks[0])
    assert first.words() in lines[0]
    png = (tmp_path / "trace-1a-1001.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    assert lines[-1].endswith("| the end: acted on, not applied")
    assert not any("the end" in text for text in lines[:-1])
    head = "deciding agents over the trial, made in (the 6 most frequent):"
    assert head in summary and first.origin in summary
    counts = trace_trial.origins(traced, ticks)
    assert sum(counts.values()) == 2 * (len(ticks) - 1)  # both wheels, every applied tick
    assert (
        trace_trial.report_trial(traced, 4242, tmp_path) == "seed 4242: no stage-1a trial ran on it"
    )


def test_contact_onsets_are_the_first_tick_of_each_contact(traced):
    from benchmarks import trace_trial

    (ticks,) = traced.trials[1001]
    onsets = trace_trial.contact_onsets(ticks)
    touching = [r.truth.in_collision for r in ticks]
    assert onsets == [i for i, c in enumerate(touching) if c and (i == 0 or not touching[i - 1])]
    assert len(onsets) == ticks[-1].truth.collisions  # the world counts the same onsets


@pytest.mark.parametrize(
    "argv, words",
    [
        (["--seeds", "1000", "--", "--baseline", "knn:1"], "no agents to trace"),
        (["--seeds", "1000", "--stage", "3", "--", "--stages", "2"], "has only 2 stages"),
        (["--seeds", "1000", "--before", "-1"], "--before: ticks >= 0"),
        (["--seeds", "1000", "--", "--obstacles", "pink"], "--obstacles: one of"),
    ],
)
def test_the_command_line_refuses_what_it_cannot_trace(argv, words, capsys):
    from benchmarks import trace_trial

    with pytest.raises(SystemExit) as exit_:
        trace_trial.main(argv)
    assert exit_.value.code == 2
    assert words in capsys.readouterr().err


def test_observers_are_refused_with_a_baseline_policy():
    from services.runner.inprocess_backend import InProcessBackend

    with pytest.raises(ValueError, match="not with a baseline policy"):
        InProcessBackend(PaperConfig(), observers=[print], policy=lambda _e, alex: alex)

"""`alex compare`'s closed loop: learners fitted on a recording drive the stage-3 rover
through the in-process back end on the given trial seeds.

The recording is one stage-3 demonstration of the in-process back end (no nudges),
written as `alex record` writes the system's messages: the devices' and the tutor's
and the learners' liveliness, each device's description, and per tick the world's
tick, each sensor's sample and each tutor's action. On the demonstration's own seed,
a 1-NN or a tree fitted on it answers the tutor's action at every tick, so it drives
the tutor's path again and completes; a learner that holds still never does."""

from __future__ import annotations

from collections.abc import Mapping

import pytest

from schemas.actions import TutorAction
from schemas.keyspace import encode
from schemas.signals import DeviceSample
from schemas.world import WorldTick
from services.recorder.compare import compare, table
from services.recorder.mcap_file import LIVELINESS, LivelinessChange, RecordingWriter, stamp
from services.recorder.relearn import tape
from services.runner.closed_loop import closed_loop, fit
from services.runner.inprocess_backend import InProcessBackend, TickRecord
from services.runner.schedule import EFFECTORS, STAGES, PaperConfig

pytest.importorskip("sklearn")

SEED = 402  # a stage-3 demonstration seed of the paper (the tutor never stops 4 s on it)


def record_demonstration(path, seed: int = SEED, demonstrated=EFFECTORS) -> int:
    """One in-process stage-3 demonstration on `seed`, written to `path` with the tutor's
    actions of the `demonstrated` effectors only; its ticks."""
    cfg = PaperConfig(demos=1, corrections=0, nudges=0.0, trial_seeds=(seed,))
    ticks: list[TickRecord] = []
    backend = InProcessBackend(cfg, observers=[ticks.append])
    try:
        for stage in range(len(STAGES)):
            backend.start_stage(stage)
        devices = {**backend.sensors, **backend.effectors}
        backend.run_episode(seed, "demonstrate", len(STAGES) - 1)
    finally:
        backend.close()
    writer = RecordingWriter(path, "alex", "alex/**", frames=False)
    clock = iter(range(1, 10**9))

    def put(topic: str, data: bytes, at: float) -> None:
        writer.write(stamp(topic, data, int(at * 1e9) + next(clock)))

    def token(key: str) -> None:
        put(LIVELINESS, LivelinessChange(key=key, alive=True).model_dump_json().encode(), 0.0)

    for name, device in devices.items():
        token(f"alex/device/{name}")
        put(f"alex/device/{name}/describe", encode(device.describe()), 0.0)
    for effector in EFFECTORS:
        token(f"alex/tutor/{effector}")
        token(f"alex/learner/{effector}")
    for i, tick in enumerate(ticks):
        at = 0.1 + i * 0.05
        sim = i / cfg.control_hz
        world = WorldTick(tick=i, sim_time=sim, episode=0, clock="lockstep")
        put("alex/world/tick", encode(world), at)
        by_device: dict[str, dict[str, float]] = {}
        for signal, value in tick.obs.items():
            device, name = signal.split("/", 1)
            by_device.setdefault(device, {})[name] = value
        for device, values in by_device.items():
            sample = DeviceSample(device=device, tick=i, sim_time=sim, seq=i, values=values)
            put(f"alex/signal/{device}", encode(sample), at)
        for effector, step in tick.steps.items():
            if effector not in demonstrated:
                continue
            put(f"alex/tutor/{effector}", encode(TutorAction(value=step.tutor_action, tick=i)), at)
    writer.close()
    return len(ticks)


class Still:
    """A learner that never moves anything."""

    def step(self, observation: Mapping[str, float], tutor_action: float | None = None) -> float:
        return 0.0


@pytest.fixture(scope="module")
def tapes(tmp_path_factory):
    path = tmp_path_factory.mktemp("loop") / "demo.mcap"
    ticks = record_demonstration(path)
    assert ticks > 100
    return path, {e: tape([path], e) for e in EFFECTORS}


def test_a_learner_fitted_on_the_demonstration_drives_it_again(tapes):
    _, taped = tapes
    assert all(sum(v is not None for _, v, _ in t.ticks) > 100 for t in taped.values())
    scores = {
        name: closed_loop(name, fit(name, taped), seeds=(SEED, 1000)) for name in ("knn1", "tree")
    }
    still = closed_loop("still", dict.fromkeys(EFFECTORS, Still()), seeds=(SEED, 1000))
    for score in (*scores.values(), still):
        assert score.seeds == (SEED, 1000)
        assert all(t > 1 for t in score.ticks)  # the trials really ran
        assert len(score.ends) == 2
    for score in scores.values():
        assert score.complete[0], score  # the demonstration's own seed: the tutor's path
    assert still.complete == (False, False)
    assert still.ends == ("stuck", "stuck")
    assert still.success < scores["knn1"].success


def test_a_fitted_alex_runs_a_trial_and_the_table_has_the_column(tapes):
    path, taped = tapes
    fitted = fit("consistent", taped)
    assert all(learner.n_agents > 0 for learner in fitted.values())
    score = closed_loop("consistent", fitted, seeds=(1000,))
    assert score.seeds == (1000,) and score.ticks[0] > 1
    assert score.ends[0] in ("complete", "stuck", "timeout")
    assert score.success == float(score.ends[0] == "complete")
    scores = compare([path], [path], ["door"], ["consistent"], tapes=dict(taped))
    lines = table(scores, [path], {"consistent": score.cell()})
    assert lines[0].endswith("| stage 3 success |")
    assert lines[2].startswith("| consistent | door |")
    assert lines[2].endswith(f"| {score.cell()} |")


def _run(argv: list[str]) -> int:
    from services.cli import main

    with pytest.raises(SystemExit) as stopped:
        main(argv)
    return int(stopped.value.code or 0)


def test_the_command_prints_the_column_and_how_each_trial_ended(tapes, capsys):
    path, _ = tapes
    argv = ["compare", str(path), "--held-out", str(path), "--learners", "tree,knn1"]
    assert _run([*argv, "--trials", str(SEED)]) == 0
    out, err = capsys.readouterr()
    assert "| learner | effector | size | fit s | agreement | demo.mcap | stage 3 success |" in out
    assert "| tree | door |" in out and "| 100% (1/1) |" in out
    assert f"| learner | seed {SEED} |" in out
    assert "closed loop tree: 1/1 complete" in err
    assert _run([*argv, "--offline"]) == 0
    assert "stage 3 success" not in capsys.readouterr().out


def test_a_closed_loop_needs_every_effector_demonstrated(tmp_path, capsys):
    from tests.unit.services.recorder.test_record_replay_relearn import teach

    path, _, _ = teach(tmp_path, ticks=40)  # the left wheel only
    assert _run(["compare", str(path), "--held-out", str(path), "--learners", "knn1"]) == 2
    err = capsys.readouterr().err
    assert "describe no right-wheel, door (--offline compares agreement only)" in err
    assert (
        _run(["compare", str(path), "--held-out", str(path), "--learners", "knn1", "--offline"])
        == 0
    )


def test_a_closed_loop_needs_every_effector_taught_not_only_described(tmp_path, capsys):
    path = tmp_path / "left-only.mcap"
    record_demonstration(path, demonstrated=("left-wheel",))
    argv = ["compare", str(path), "--held-out", str(path), "--effectors", "left-wheel"]
    assert _run([*argv, "--learners", "knn1", "--trials", "1000"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1, err
    assert "hold no demonstration of right-wheel, door (--offline" in err


def test_the_default_trial_seeds_are_the_papers_first_five():
    from services.runner import closed_loop as loop
    from services.runner.compare_command import TRIAL_SEEDS

    assert TRIAL_SEEDS == loop.TRIAL_SEEDS == PaperConfig().trial_seeds[:5]

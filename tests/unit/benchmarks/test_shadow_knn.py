"""benchmarks/shadow_knn.py: the 1-NN shadow is the in-process run's 1-NN baseline, its
counts are those of the run's own ticks, and it changes nothing in the run (real PyBullet,
stages 1a and 1b)."""

from __future__ import annotations

from collections import Counter

import pytest

from alex_agent import Alex, AlexConfig
from tests.unit.benchmarks.inprocess_runs import comparable, inprocess_results

TEACHING = ["--stages", "2", "--demos", "1", "--corrections", "1", "--trial-seeds", "1000"]
WHEELS = ("left-wheel", "right-wheel")


@pytest.fixture(scope="module")
def shadowed():
    from benchmarks import shadow_knn

    records = []
    shadow = shadow_knn.Shadow()

    def observe(record):
        shadow(record)
        actions = {}
        if record.mode == "silent" and record.applied:
            for wheel in WHEELS:
                nearest = shadow.knn[wheel].nearest_demonstration(record.obs)
                actions[wheel] = None if nearest is None else nearest[1]
        records.append((record, actions))

    from benchmarks import paper_inprocess

    paper_inprocess.main([*TEACHING, "--quiet"], observers=[observe])
    return shadow, records


def replayed_baseline_actions(records, wheel):
    """The in-process run's 1-NN baseline, declared stage by stage the sensors' signals (the
    device classes') and taught the run's taught ticks: its action on each silent tick."""
    from benchmarks.knn_baseline import KnnPolicy
    from devices.catalog import load_all
    from services.runner.inprocess_backend import SENSORS_BY_STAGE

    registry = load_all()
    effector = registry.create(wheel)
    baseline = KnnPolicy(Alex((effector.action_min, effector.action_max), AlexConfig()), k=1)
    stage, actions = None, []
    for r, _ in records:
        if r.stage != stage:
            stage = r.stage
            for name in SENSORS_BY_STAGE[stage]:
                for spec in registry.create(name).signals:
                    baseline.declare_signal(f"{name}/{spec.name}", spec.min, spec.max)
        if r.taught:
            baseline.step(r.obs, r.steps[wheel].tutor_action)
        elif r.mode == "silent" and r.applied:
            actions.append(baseline.step(r.obs))
    return actions


@pytest.mark.parametrize("wheel", WHEELS)
def test_the_shadow_acts_as_the_runs_baseline_on_every_silent_tick(shadowed, wheel):
    _, records = shadowed
    expected = replayed_baseline_actions(records, wheel)
    shadow_actions = [a[wheel] for r, a in records if a]
    assert len(expected) > 50 and None not in expected
    assert shadow_actions == expected
    assert len(set(expected)) > 1  # not one action throughout


def test_the_counts_are_the_runs_own_ticks(shadowed):
    """Recounted from the records: the agents' proposals and the tutor's commands, and the
    replayed baseline's actions; per stage and decision path."""
    from services.runner.schedule import STAGE_NAMES

    shadow, records = shadowed
    knn = {w: iter(replayed_baseline_actions(records, w)) for w in WHEELS}
    expected: dict[tuple[str, str], Counter] = {}
    for r, actions in records:
        if not actions:
            continue
        tutor = {"left-wheel": r.command.left, "right-wheel": r.command.right}
        for wheel in WHEELS:
            d, k = r.steps[wheel].decision, next(knn[wheel])
            path = "valid agent" if d.from_valid_agent else "fallback"
            c = expected.setdefault((STAGE_NAMES[r.stage], path), Counter())
            ok_a, ok_k = abs(d.proposal - tutor[wheel]) <= 10, abs(k - tutor[wheel]) <= 10
            c.update(
                ticks=1,
                agents_right=ok_a,
                knn_right=ok_k,
                differ=abs(d.proposal - k) > 10,
                only_agents_right=ok_a and not ok_k,
                only_knn_right=ok_k and not ok_a,
            )
    got = {
        key: Counter({n: v for n, v in c.items() if n != "only_knn_right_kept" and v})
        for key, c in shadow.counts.items()
    }
    assert got == {key: +c for key, c in expected.items()}
    assert {s for s, _ in got} == {"1a", "1b"}
    assert all(c["only_knn_right_kept"] <= c["only_knn_right"] for c in shadow.counts.values())


def test_the_shadow_changes_nothing_in_the_run(tmp_path):
    from benchmarks import shadow_knn

    observed = inprocess_results(TEACHING, tmp_path / "with.json", [shadow_knn.Shadow()])
    assert comparable(observed) == comparable(
        inprocess_results(TEACHING, tmp_path / "without.json")
    )


def test_a_demonstration_is_kept_when_a_deciding_agent_of_its_action_holds_it():
    from benchmarks.shadow_knn import kept_by_a_decider

    alex = Alex((-1, 1), AlexConfig(creation_radius=0.05, deciders="most-bounded"))
    alex.declare_signal("a", 0, 1)
    assert not kept_by_a_decider(alex, {"a": 0.5}, 1.0)  # no agent yet
    alex.step({"a": 0.5}, 1.0)
    assert kept_by_a_decider(alex, {"a": 0.5}, 1.0)
    assert not kept_by_a_decider(alex, {"a": 0.5}, -1.0)  # another action
    assert not kept_by_a_decider(alex, {"a": 0.9}, 1.0)  # outside its box
    alex.declare_signal("b", 0, 1)
    alex.step({"a": 0.1, "b": 0.5}, -1.0)  # an agent bounding b: agent 0 no longer decides
    assert not kept_by_a_decider(alex, {"a": 0.5, "b": 0.5}, 1.0)
    assert kept_by_a_decider(alex, {"a": 0.1, "b": 0.5}, -1.0)


def test_the_command_line_refuses_what_the_shadow_cannot_follow():
    from benchmarks import shadow_knn

    with pytest.raises(SystemExit, match="the shadow is the 1-NN"):
        shadow_knn.run_shadow(["--baseline", "knn:1"])

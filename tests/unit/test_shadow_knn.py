"""benchmarks/shadow_knn.py: the 1-NN shadow is the replica's 1-NN baseline, it changes
nothing in the run, and its counts add up (real PyBullet, stages 1a and 1b)."""

from __future__ import annotations

import pytest

from alex_agent import Alex, AlexConfig

TEACHING = ["--stages", "2", "--demos", "1", "--corrections", "1", "--trial-seeds", "1000"]


@pytest.fixture(scope="module")
def shadowed():
    from benchmarks import paper_offline, shadow_knn

    records, actions = [], []
    shadow = shadow_knn.Shadow()

    def observe(record):
        shadow(record)
        records.append(record)
        if record.mode == "silent" and record.applied:
            nearest = shadow.knn["left-wheel"].nearest_demonstration(record.obs)
            actions.append(None if nearest is None else nearest[1])

    paper_offline.main([*TEACHING, "--quiet"], observers=[observe])
    return shadow, records, actions


def test_the_shadow_acts_as_the_replicas_baseline_on_every_silent_tick(shadowed):
    """The same taught ticks replayed into the 1-NN baseline, declared as the replica
    declares it stage by stage, propose the shadow's action on every silent tick."""
    from benchmarks.knn_baseline import KnnPolicy
    from benchmarks.paper_offline import RANGES, sensor_specs

    shadow, records, actions = shadowed
    baseline = KnnPolicy(Alex(RANGES["left-wheel"], AlexConfig()), k=1)
    stage, expected = None, []
    for r in records:
        if r.stage != stage:
            stage = r.stage
            for sid, (lo, hi) in sensor_specs(stage).items():
                baseline.declare_signal(sid, lo, hi)
        if r.taught:
            baseline.step(r.obs, r.steps["left-wheel"].tutor_action)
        elif r.mode == "silent" and r.applied:
            expected.append(baseline.step(r.obs))
    assert len(expected) > 50 and None not in expected
    assert actions == expected
    assert len(set(expected)) > 1  # not one action throughout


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


def test_counts_add_up_over_the_silent_ticks(shadowed):
    from benchmarks.paper_offline import STAGE_NAMES

    shadow, records, _ = shadowed
    silent = [r for r in records if r.mode == "silent" and r.applied and not r.taught]
    per_stage = {}
    for r in silent:
        per_stage[STAGE_NAMES[r.stage]] = per_stage.get(STAGE_NAMES[r.stage], 0) + 2
    counted = {}
    for (stage, _path), c in shadow.counts.items():
        counted[stage] = counted.get(stage, 0) + c["ticks"]
        assert c["only_knn_right"] <= c["knn_right"] and c["only_agents_right"] <= \
            c["agents_right"]
        assert c["only_knn_right"] + c["only_agents_right"] <= c["differ"]
        assert c["only_knn_right_kept"] <= c["only_knn_right"]
    assert counted == per_stage and set(counted) == {"1a", "1b"}
    valid = sum(r.steps[w].decision.from_valid_agent for r in silent
                for w in ("left-wheel", "right-wheel"))
    assert sum(c["ticks"] for (s, p), c in shadow.counts.items() if p == "valid agent") == valid

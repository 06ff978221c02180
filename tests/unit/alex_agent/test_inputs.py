"""Observations as they come from a bus: bad values, vanished and hot-plugged signals."""

import dataclasses
import json
import math

import numpy as np
import pytest

from alex_agent import Alex


def taught() -> Alex:
    alex = Alex(action_range=(-100.0, 100.0))
    alex.declare_signal("distance/range", min=0.0, max=2.0)
    rng = np.random.default_rng(0)
    for _ in range(200):
        d, e = rng.uniform(0, 2), rng.uniform(-100, 100)
        alex.step({"distance/range": d, "encoders/left": e}, 100.0 if d > 1 else -100.0)
    return alex


@pytest.mark.parametrize("bad", [math.nan, math.inf, -math.inf, "1.0", None, True, [1.0]])
def test_bad_values_raise_and_change_nothing(bad):
    alex = taught()
    snap, last = alex.snapshot(), alex.last_decision
    with pytest.raises(ValueError):
        alex.step({"distance/range": 0.5, "brand/new": 1.0, "encoders/left": bad}, 100.0)
    with pytest.raises(ValueError):
        alex.step({"distance/range": 0.5}, tutor_action=bad if bad is not None else "x")
    assert alex.snapshot() == snap and alex.last_decision == last
    assert [s.id for s in alex.signals] == ["distance/range", "encoders/left"]


def test_numpy_scalars_are_accepted():
    alex = taught()
    assert alex.step({"distance/range": np.float32(1.5), "encoders/left": np.int64(3)}) == 100.0


def test_tutor_action_is_clipped_to_the_range():
    alex = Alex(action_range=(0.0, 1.0))
    assert alex.step({"a": 0.0}, tutor_action=3.0) == 1.0


def test_vanished_signal_is_ignored():
    alex = taught()
    assert alex.step({"distance/range": 1.5}) == 100.0
    assert alex.step({"distance/range": 0.3}) == -100.0


def test_a_demonstration_without_any_signal_is_applied_and_not_learnt():
    alex = taught()
    before = alex.snapshot()
    assert alex.step({}, tutor_action=-100.0) == -100.0
    after = alex.snapshot()
    assert after.agents == before.agents
    assert after.stats.demonstrations == before.stats.demonstrations
    assert alex.step({"distance/range": 1.5}) == 100.0


def test_hot_plugged_signal_keeps_agents_and_behaviour():
    rng = np.random.default_rng(1)
    alex = Alex(action_range=(-1.0, 1.0))

    def teacher(a, b):
        return 1.0 if a + b > 1.0 else -1.0

    for _ in range(400):
        a, b = rng.random(2)
        alex.step({"a": a, "b": b}, teacher(a, b))
    probe = [tuple(rng.random(2)) for _ in range(200)]
    before = [alex.step({"a": a, "b": b}) for a, b in probe]
    n_before = alex.n_agents
    alex.declare_signal("c", min=0.0, max=1.0)  # a camera appears
    assert alex.n_agents == n_before
    assert all(a.bounds["c"].lo is None for a in alex.snapshot().agents)
    after = [alex.step({"a": a, "b": b, "c": float(rng.random())}) for a, b in probe]
    assert after == before
    for _ in range(100):  # learning goes on over three signals; old region kept
        a, b, c = rng.random(3)
        alex.step({"a": a, "b": b, "c": c}, teacher(a, b))
    assert alex.n_agents >= n_before * 0.5
    truth = [teacher(a, b) for a, b in probe]
    agree_before = np.mean([p == t for p, t in zip(before, truth, strict=True)])
    agree = np.mean(
        [alex.step({"a": a, "b": b, "c": 0.5}) == t for (a, b), t in zip(probe, truth, strict=True)]
    )
    assert agree >= agree_before - 0.03


def test_declare_signal_validates_its_range():
    alex = Alex()
    with pytest.raises(ValueError):
        alex.declare_signal("a", min=1.0)
    with pytest.raises(ValueError):
        alex.declare_signal("a", min=2.0, max=1.0)
    with pytest.raises(ValueError):
        Alex(action_range=(1.0, 1.0))


def test_snapshot_and_ambiguities_are_json_with_nulls_for_unbounded():
    alex = taught()
    alex.declare_signal("late", min=0.0, max=1.0)
    text = json.dumps(
        dataclasses.asdict(alex.snapshot()), separators=(",", ":"), allow_nan=False
    )  # raises on a non-finite float
    assert '"lo":null' in text
    json.dumps(dataclasses.asdict(alex.ambiguities()), allow_nan=False)
    st = alex.stats()
    assert st.n_agents == alex.n_agents and st.n_signals == 3

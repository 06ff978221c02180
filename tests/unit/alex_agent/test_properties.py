"""Hypothesis invariants over random observation / demonstration streams."""

import dataclasses
import math

import numpy as np
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from alex_agent import Alex
from alex_agent.presets import LEARNERS

SIGNALS = ("a", "b", "c")
value = st.floats(-5.0, 5.0, allow_nan=False)
observation = st.dictionaries(st.sampled_from(SIGNALS), value, min_size=1)
tick = st.tuples(observation, st.one_of(st.none(), st.sampled_from([-1.0, 0.0, 1.0])))
stream = st.lists(tick, min_size=1, max_size=60)
FAST = settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])


def contains(agent, x) -> bool:
    return all(b.lo is None or s not in x or b.lo <= x[s] <= b.hi for s, b in agent.bounds.items())


@FAST
@given(stream)
def test_living_agents_have_lo_le_hi(ticks):
    alex = Alex()
    for x, t in ticks:
        alex.step(x, t)
        for a in alex.snapshot().agents:
            for b in a.bounds.values():
                assert (b.lo is None) == (b.hi is None)
                assert b.lo is None or (math.isfinite(b.lo) and b.lo <= b.hi)


@FAST
@given(stream, st.sampled_from(sorted(LEARNERS)))
def test_the_kept_bounded_counts_follow_every_change_of_the_bounds(ticks, learner):
    """The table's per-row bounded signals and their count (what the deciders read) equal
    what the bounds say after creations, expansions, reductions, removals and new
    signals."""
    alex = Alex(config=LEARNERS[learner])
    for x, t in ticks:
        alex.step(x, t)
        table = alex.agent_table
        finite = np.isfinite(table.lo) | np.isfinite(table.hi)
        assert np.array_equal(table.bounded, finite)
        assert np.array_equal(table.n_bounded, finite.sum(axis=0))


@FAST
@given(stream)
def test_after_reduction_the_wrong_agent_no_longer_covers_x(ticks):
    alex = Alex()
    for x, t in ticks:
        before = alex.snapshot().agents
        alex.step(x, t)
        if t is None:
            continue
        after = {a.id: a for a in alex.snapshot().agents}
        for a in before:
            if contains(a, x) and abs(a.action - t) > alex.tolerance and a.id in after:
                assert not contains(after[a.id], x)


@FAST
@given(stream, st.lists(observation, min_size=1, max_size=20))
def test_no_tutor_changes_no_agent(ticks, probes):
    alex = Alex()
    for x, t in ticks:
        alex.step(x, t)
    before = alex.snapshot().agents
    for x in probes:
        alex.step(x)
    after = alex.snapshot().agents
    assert len(after) == len(before)
    for a, b in zip(before, after, strict=True):  # a hot-plugged signal adds a null bound
        assert dataclasses.replace(b, bounds={}) == dataclasses.replace(a, bounds={})
        assert {s: v for s, v in b.bounds.items() if s in a.bounds} == a.bounds
        assert all(v.lo is None for s, v in b.bounds.items() if s not in a.bounds)


@settings(max_examples=15, deadline=None)
@given(stream, st.lists(tick, min_size=1, max_size=20))
def test_save_load_round_trip_is_exact(tmp_path_factory, ticks, more):
    path = tmp_path_factory.mktemp("rt") / "alex.sqlite"
    alex = Alex()
    for x, t in ticks:
        alex.step(x, t)
    alex.save(path)
    clone = Alex.load(path)
    assert clone.snapshot() == alex.snapshot()
    assert clone.last_decision == alex.last_decision
    for x, t in more:
        assert clone.step(x, t) == alex.step(x, t)
    assert clone.snapshot() == alex.snapshot()

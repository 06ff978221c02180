"""The default learner's behaviour, pinned: a fixed teaching through the public API with
``LEARNERS[DEFAULT_LEARNER]``. The figures were computed once from the code; a change of the
default preset (its creation radius or AVT step, say) or of a rule it uses makes this test
fail, and a deliberate change updates them here."""

import numpy as np
import pytest

from alex_agent import Alex
from alex_agent.presets import DEFAULT_LEARNER, LEARNERS

POINTS = [
    (0.2, 0.2, 0.5),
    (0.8, 0.2, 0.5),
    (0.2, 0.9, 0.5),
    (0.8, 0.9, 0.5),
    (0.5, 0.5, 0.1),
    (0.05, 0.95, 0.9),
]


def taught() -> Alex:
    """120 demonstrations of the action 1 where a > 0.5 xor b > 0.6 (else -1), signal c
    joining half-way, from a seeded generator."""
    rng = np.random.default_rng(29)
    alex = Alex((-1.0, 1.0), LEARNERS[DEFAULT_LEARNER])
    alex.declare_signal("a", 0.0, 1.0)
    alex.declare_signal("b", 0.0, 1.0)
    for i in range(120):
        obs = {"a": float(rng.random()), "b": float(rng.random())}
        if i >= 60:
            obs["c"] = float(rng.random())
        alex.step(obs, 1.0 if (obs["a"] > 0.5) != (obs["b"] > 0.6) else -1.0)
    return alex


def test_the_default_learner_learns_this_teaching_as_it_did():
    alex = taught()
    snap = alex.snapshot()
    assert (snap.stats.n_agents, snap.stats.agents_created, snap.stats.agents_destroyed) == (
        6,
        6,
        0,
    )
    first, last = snap.agents[0], snap.agents[-1]
    assert (first.id, first.action) == (0, -1.0)
    assert (first.bounds["a"].lo, first.bounds["a"].hi) == pytest.approx(
        (-0.1999530296459311, 0.5000469703540689)
    )
    assert (first.bounds["b"].lo, first.bounds["b"].hi) == pytest.approx(
        (0.05632229857144938, 0.5874973154075537)
    )
    assert first.bounds["a"].step_hi == pytest.approx(0.2)
    assert first.bounds["c"].lo is None  # born before c joined
    assert (last.id, last.action) == (5, 1.0)
    # no demonstration after c joined was unknown to the agents, which tell the actions
    # apart without it, so no agent bounds c
    assert last.bounds["c"].lo is None
    assert [alex.step({"a": a, "b": b, "c": c}) for a, b, c in POINTS] == [
        -1.0,
        1.0,
        1.0,
        -1.0,
        1.0,
        1.0,
    ]

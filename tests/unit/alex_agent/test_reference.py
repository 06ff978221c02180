"""The vectorised learner against the object-per-agent reference (tests/oracle/)."""

import math

import numpy as np
import pytest

from alex_agent import Alex
from tests.oracle import reference_alex


@pytest.mark.parametrize(("seed", "short_circuit"), [(0, False), (1, True), (2, False)])
def test_same_outputs_and_same_agents_as_the_reference(seed, short_circuit):
    rng = np.random.default_rng(seed)
    alex = Alex((-100.0, 100.0))
    ref = reference_alex.RefAlex((-100.0, 100.0), short_circuit=short_circuit)
    for i in range(1500):
        x = {"a": float(rng.random()), "b": float(rng.random() * 10), "c": float(rng.normal())}
        if i > 500:
            x["d"] = float(rng.random())
        if rng.random() < 0.1:
            del x["b"]
        t = None
        if rng.random() < 0.6:
            t = 100.0 if x["a"] + x.get("b", 0) / 10 > 1 else (-100.0 if x["c"] > 0 else 0.0)
        assert alex.step(x, t) == ref.step(x, t), f"tick {i}"
    views = {a.id: a for a in alex.snapshot().agents}
    assert sorted(views) == sorted(a.id for a in ref.agents)
    for a in ref.agents:
        v = views[a.id]
        assert (v.action, v.utility, v.times_valid) == (a.action, a.utility, a.n_valid)
        for s, b in v.bounds.items():
            assert (b.lo, b.hi) == (a.lo.get(s), a.hi.get(s))


def test_reference_built_from_a_populated_learner_agrees():
    from alex_agent.synthetic import point_inside, populate_random

    rng = np.random.default_rng(7)
    alex = Alex((-100.0, 100.0))
    ids = populate_random(alex, 400, 8, rng)  # > 192 agents: the float32 prefilter path
    ref = reference_alex.RefAlex.from_alex(alex)
    for _ in range(200):
        x = dict(zip(ids, point_inside(alex, rng)[0].tolist(), strict=True))
        t = float(rng.choice([-100.0, 0.0, 100.0])) if rng.random() < 0.5 else None
        assert alex.step(x, t) == ref.step(x, t)
    assert alex.n_agents == len(ref.agents)
    assert all(math.isfinite(a.utility) for a in ref.agents)

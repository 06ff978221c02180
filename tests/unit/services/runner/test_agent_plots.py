"""The agent figures are written as PNG files, from a learner or a snapshot (the library's
or the wire model)."""

import dataclasses

import numpy as np

from alex_agent import Alex
from schemas.learner import Snapshot
from services.runner import agent_plots as plots


def test_the_three_figures_are_pngs(tmp_path):
    rng = np.random.default_rng(0)
    alex = Alex(action_range=(-100.0, 100.0))
    alex.declare_signal("x", min=0.0, max=1.0)
    for _ in range(200):
        x, y, z = rng.random(3)
        alex.step({"x": x, "y": y, "noise": z}, 100.0 if x > 0.5 else -100.0)
    alex.declare_signal("late", min=0.0, max=1.0)  # unbounded everywhere
    out = [
        plots.plot_agent_bounds(alex, tmp_path / "bounds.png"),
        plots.plot_agent_bounds(alex.snapshot(), tmp_path / "one.png", agent_ids=[0]),
        plots.plot_agents_2d(
            Snapshot.model_validate(dataclasses.asdict(alex.snapshot())),
            tmp_path / "wire.png",
            "x",
            "y",
        ),
        plots.plot_agents_2d(alex, tmp_path / "agents.png", "x", "late"),
        plots.plot_relevance(alex, tmp_path / "relevance.png"),
        plots.plot_relevance({"a": 0.2}, tmp_path / "rel2.png"),
    ]
    for p in out:
        assert p.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"

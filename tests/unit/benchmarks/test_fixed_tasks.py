"""The default learner on fixed tasks, through the public API: one pass of demonstrations,
then exploitation (benchmarks/fixed_tasks, which also prints the issue's targets; the
agent bounds here are what the default reaches, a little above those targets)."""

import pytest

pytest.importorskip("sklearn")

from alex_agent.presets import DEFAULT_LEARNER, LEARNERS  # noqa: E402
from benchmarks import fixed_tasks  # noqa: E402

DEFAULT = LEARNERS[DEFAULT_LEARNER]


def test_iris_is_learnt_with_few_agents():
    r = fixed_tasks.run(fixed_tasks.iris(), DEFAULT)
    assert r.accuracy >= 0.97 and r.agents <= 12
    top = sorted(r.relevance, key=lambda s: -r.relevance[s])[:2]
    assert set(top) == {"petal_length", "petal_width"}  # the petals tell the species apart


def test_noise_signals_neither_hurt_nor_look_relevant():
    task = fixed_tasks.regions_noise()
    r = fixed_tasks.run(task, DEFAULT)
    assert r.accuracy >= 0.97 and r.agents <= 40
    noise = max(v for s, v in r.relevance.items() if s.startswith("noise"))
    assert min(r.relevance["x"], r.relevance["y"]) > 5 * noise
    assert r.accuracy > fixed_tasks.knn_accuracy(task, 1) + 0.05  # better than a memory


def test_moons_as_accurate_as_five_nearest_neighbours():
    task = fixed_tasks.moons()
    r = fixed_tasks.run(task, DEFAULT)
    assert r.accuracy >= fixed_tasks.knn_accuracy(task, 5)

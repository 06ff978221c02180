"""Learning on synthetic tasks: accuracy, relevance, and the ambiguity report."""

import numpy as np
import pytest

from alex_agent import Alex


def teach(alex: Alex, rng, sample, teacher, n: int) -> None:
    for _ in range(n):
        x = sample(rng)
        alex.step(x, teacher(x))


def agreement(alex: Alex, rng, sample, teacher, n: int = 500) -> float:
    return float(np.mean([alex.step(x) == teacher(x) for x in (sample(rng) for _ in range(n))]))


def threshold(x):
    return 100.0 if x["distance"] > 0.6 else -100.0


def regions(x):
    if x["x"] < 0.4:
        return -100.0
    return 100.0 if x["y"] > 0.5 else 0.0


def test_one_dimensional_threshold():
    rng = np.random.default_rng(0)
    alex = Alex(action_range=(-100.0, 100.0))
    alex.declare_signal("distance", min=0.0, max=2.0)
    sample = lambda r: {"distance": float(r.uniform(0, 2))}  # noqa: E731
    teach(alex, rng, sample, threshold, 500)
    assert agreement(alex, rng, sample, threshold) >= 0.95
    assert alex.stats().agents_per_demonstration < 0.1


def test_two_dimensional_regions():
    rng = np.random.default_rng(1)
    alex = Alex(action_range=(-100.0, 100.0))
    sample = lambda r: {"x": float(r.random()), "y": float(r.random())}  # noqa: E731
    teach(alex, rng, sample, regions, 800)
    assert agreement(alex, rng, sample, regions) >= 0.95


def test_useless_noisy_signal_gets_the_lowest_relevance():
    rng = np.random.default_rng(2)
    alex = Alex(action_range=(-100.0, 100.0))

    def sample(r):
        return {"x": float(r.random()), "y": float(r.random()), "noise": float(r.normal(0, 3))}

    teach(alex, rng, sample, regions, 800)
    assert agreement(alex, rng, sample, regions) >= 0.95
    rel = alex.relevance()
    assert min(rel, key=rel.get) == "noise"
    assert rel["noise"] < 0.1 < min(rel["x"], rel["y"])


def hidden_task(rng, n: int, with_h: bool):
    """The action depends on a hidden bit h; the signal a (distance only, the paper's
    experiment 1) says nothing about it."""
    alex = Alex(action_range=(-1.0, 1.0))
    for _ in range(n):
        h = float(rng.integers(0, 2))
        x = {"a": float(rng.random())}
        if with_h:
            x["h"] = h
        alex.step(x, 1.0 if h else -1.0)
    return alex


@pytest.mark.parametrize("seed", [3, 4])
def test_missing_signal_shows_as_ambiguity_and_adding_it_clears_it(seed):
    blind = hidden_task(np.random.default_rng(seed), 600, with_h=False)
    seeing = hidden_task(np.random.default_rng(seed), 600, with_h=True)
    amb_blind, amb_seeing = blind.ambiguities(), seeing.ambiguities()
    assert amb_blind.inconsistent_rate > 0.8
    assert amb_blind.n_overlaps > 0 and amb_blind.overlaps[0].demonstrations_inside > 0
    assert amb_seeing.inconsistent_rate < 0.2
    assert amb_seeing.n_overlaps < amb_blind.n_overlaps
    assert max(seeing.relevance(), key=seeing.relevance().get) == "h"


def test_hot_plugging_the_missing_signal_lowers_the_inconsistency():
    rng = np.random.default_rng(5)
    alex = hidden_task(rng, 400, with_h=False)
    high = alex.ambiguities().inconsistent_rate
    for _ in range(600):
        h = float(rng.integers(0, 2))
        alex.step({"a": float(rng.random()), "h": h}, 1.0 if h else -1.0)
    assert alex.ambiguities().inconsistent_rate < min(0.2, high / 3)

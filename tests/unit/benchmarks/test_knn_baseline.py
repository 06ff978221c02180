"""The in-process run's k-nearest-neighbour baseline (benchmarks/knn_baseline.py)."""

import pytest

from alex_agent import Alex
from benchmarks import knn_baseline


def policy(k: int) -> "knn_baseline.KnnPolicy":
    p = knn_baseline.KnnPolicy(Alex((-100.0, 100.0)), k=k)
    p.declare_signal("a", 0.0, 1.0)
    p.declare_signal("b", 0.0, 100.0)  # spans differ: distances are in span units
    return p


def test_tutor_is_obeyed_and_alex_still_learns():
    p = policy(3)
    assert p.step({"a": 0.1, "b": 10.0}) is None  # nothing demonstrated yet
    assert p.step({"a": 0.1, "b": 10.0}, tutor_action=50.0) == 50.0
    assert p.n_demonstrations == 1 and p.n_agents == 1


def test_majority_of_the_k_nearest_in_span_units():
    p = policy(3)
    for a, b, act in [
        (0.10, 50.0, 100.0),
        (0.12, 52.0, 100.0),
        (0.14, 48.0, -50.0),
        (0.90, 50.0, -50.0),
        (0.92, 50.0, -50.0),
    ]:
        p.step({"a": a, "b": b}, tutor_action=act)
    assert p.step({"a": 0.11, "b": 50.0}) == 100.0  # two of the three nearest say 100
    assert p.step({"a": 0.6, "b": 50.0}) == -50.0  # the two at a = 0.9 and the one at 0.14


def test_distances_are_in_units_of_each_signal_span():
    p = policy(1)
    p.step({"a": 0.5, "b": 50.0}, tutor_action=100.0)
    p.step({"a": 0.95, "b": 10.0}, tutor_action=-50.0)
    # raw: 40 against 0.45, the second is nearer; in spans: 0.4 against 0.45, the first
    assert p.step({"a": 0.5, "b": 10.0}) == 100.0


def test_a_tie_goes_to_the_nearest_and_k1_is_the_nearest():
    p = policy(2)
    p.step({"a": 0.2, "b": 0.0}, tutor_action=100.0)
    p.step({"a": 0.4, "b": 0.0}, tutor_action=-50.0)
    assert p.step({"a": 0.35, "b": 0.0}) == -50.0
    assert p.step({"a": 0.25, "b": 0.0}) == 100.0


def test_a_signal_that_joins_later_leaves_the_older_demonstrations_out():
    p = policy(1)
    p.step({"a": 0.5, "b": 50.0}, tutor_action=100.0)  # before "c" joined
    p.declare_signal("c", 0.0, 1.0)
    p.step({"a": 0.0, "b": 0.0, "c": 1.0}, tutor_action=-50.0)
    # nearest on (a, b) would be the first demonstration; only the second saw "c"
    assert p.step({"a": 0.5, "b": 50.0, "c": 0.0}) == -50.0


def test_k_must_be_positive():
    with pytest.raises(ValueError, match="at least 1"):
        knn_baseline.KnnPolicy(Alex((-100.0, 100.0)), k=0)

"""The SQLite store: per-step commits, exact reopen, identical continuation."""

import sqlite3

import numpy as np
import pytest

from alex_agent import Alex, AlexConfig


def stream(seed: int, n: int):
    rng = np.random.default_rng(seed)
    for i in range(n):
        x = {"a": float(rng.random()), "b": float(rng.random())}
        if i > n // 2:
            x["late"] = float(rng.normal())  # hot-plugged mid-stream
        if rng.random() < 0.1:
            del x["b"]
        t = None if rng.random() < 0.3 else (1.0 if x["a"] > 0.5 else -1.0)
        yield x, t


def test_store_reopens_equal_to_the_last_step_and_continues_identically(tmp_path):
    path = tmp_path / "alex.sqlite"
    live = Alex(action_range=(-1.0, 1.0), store=path)
    twin = Alex(action_range=(-1.0, 1.0))
    ticks = list(stream(0, 400))
    for x, t in ticks[:250]:
        assert live.step(x, t) == twin.step(x, t)
    live.close()
    reopened = Alex(action_range=(-1.0, 1.0), store=path)
    assert reopened.snapshot() == twin.snapshot()
    assert Alex.load(path).snapshot() == twin.snapshot()
    for x, t in ticks[250:]:
        assert reopened.step(x, t) == twin.step(x, t)
    assert reopened.snapshot() == twin.snapshot()
    assert reopened.relevance() == pytest.approx(twin.relevance())
    assert reopened.ambiguities() == twin.ambiguities()


def test_each_step_is_committed_before_step_returns(tmp_path):
    path = tmp_path / "alex.sqlite"
    live = Alex(store=path)
    for i, (x, t) in enumerate(stream(1, 30)):
        live.step(x, t)
        other = sqlite3.connect(path)  # another connection sees the committed step
        (n,) = other.execute("SELECT COUNT(*) FROM agents").fetchone()
        other.close()
        assert n == live.n_agents
        assert Alex.load(path).stats().ticks == i + 1


def test_propose_then_settle_is_step_and_commits_only_once_settled(tmp_path):
    path = tmp_path / "alex.sqlite"
    split = Alex(action_range=(-1.0, 1.0), store=path)
    whole = Alex(action_range=(-1.0, 1.0))
    for i, (x, t) in enumerate(stream(2, 120)):
        assert split.propose(x, t) == whole.step(x, t)
        assert split.last_decision == whole.last_decision
        assert Alex.load(path).stats().ticks == i  # the store still holds the tick before
        split.settle()
        split.settle()  # nothing proposed: nothing more to do
        assert Alex.load(path).stats().ticks == i + 1
        assert split.snapshot() == whole.snapshot()


def test_an_unsettled_demonstration_is_learnt_before_anything_that_follows(tmp_path):
    ticks = list(stream(3, 60))
    whole = Alex(action_range=(-1.0, 1.0))
    for x, t in ticks:
        whole.step(x, t)
    lazy = Alex(action_range=(-1.0, 1.0), store=tmp_path / "alex.sqlite")
    for x, t in ticks:
        lazy.propose(x, t)  # the next propose settles the one before
    lazy.close()  # and closing settles the last
    assert Alex.load(tmp_path / "alex.sqlite").snapshot() == whole.snapshot()
    before = Alex(action_range=(-1.0, 1.0))
    before.propose({"a": 0.2}, 1.0)
    before.declare_signal("c", 0.0, 10.0)  # learnt before the new column
    after = Alex(action_range=(-1.0, 1.0))
    after.step({"a": 0.2}, 1.0)
    after.declare_signal("c", 0.0, 10.0)
    assert before.snapshot() == after.snapshot() and before.n_agents == 1
    looked = Alex(action_range=(-1.0, 1.0))
    looked.propose({"a": 0.2}, 1.0)
    assert looked.stats().demonstrations == 1  # inspection shows no tick half done
    assert looked.n_agents == 1


def test_store_refuses_another_action_range_or_config(tmp_path):
    path = tmp_path / "alex.sqlite"
    Alex(action_range=(0.0, 1.0), store=path).close()
    with pytest.raises(ValueError):
        Alex(action_range=(0.0, 2.0), store=path)
    with pytest.raises(ValueError):
        Alex(action_range=(0.0, 1.0), config=AlexConfig(creation_radius=0.1), store=path)


def test_save_then_load_keeps_config_and_counters(tmp_path):
    alex = Alex(action_range=(-5.0, 5.0), config=AlexConfig(creation_radius=0.3))
    for x, t in stream(2, 100):
        alex.step(x, None if t is None else 5.0 * t)
    alex.save(tmp_path / "a.sqlite")
    alex.save(tmp_path / "a.sqlite")  # overwriting is fine
    clone = Alex.load(tmp_path / "a.sqlite")
    assert clone.config == alex.config and clone.stats() == alex.stats()
    assert clone.signals == alex.signals
    with pytest.raises(FileNotFoundError):
        Alex.load(tmp_path / "missing.sqlite")

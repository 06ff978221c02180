"""Two learner stores compared agent for agent and bound for bound."""

from __future__ import annotations

import shutil
import sqlite3

import numpy as np

from alex_agent import Alex
from services.recorder.stores import compare_stores


def taught(path, order=("a/x", "b/y")):
    alex = Alex(action_range=(-1.0, 1.0), store=path)
    for signal_id in order:
        alex.declare_signal(signal_id, 0.0, 1.0)
    for i in range(30):
        x, y = (i % 10) / 10, (i % 7) / 7
        alex.step({"a/x": x, "b/y": y}, 0.5 if x < 0.5 else -0.5)
    alex.close()
    return path


def test_equal_stores_are_equal_whatever_the_order_signals_were_declared_in(tmp_path):
    a = taught(tmp_path / "a.sqlite")
    b = taught(tmp_path / "b.sqlite", order=("b/y", "a/x"))
    assert compare_stores(a, b) == []


def test_one_bound_changed_is_named_by_agent_and_signal(tmp_path):
    a = taught(tmp_path / "a.sqlite")
    b = tmp_path / "b.sqlite"
    shutil.copy(a, b)
    conn = sqlite3.connect(b)
    agent, blob = conn.execute("SELECT id, bounds FROM agents ORDER BY id LIMIT 1").fetchone()
    bounds = np.frombuffer(blob, dtype=np.float64).reshape(6, -1).copy()
    bounds[1, 0] += 1e-12  # the hi of its first column, a hair wider
    conn.execute("UPDATE agents SET bounds=? WHERE id=?", (bounds.tobytes(), agent))
    conn.commit()
    conn.close()
    differences = compare_stores(a, b)
    assert len(differences) == 1
    assert differences[0].startswith(f"agent {agent}, signal a/x: ")

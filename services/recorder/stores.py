"""Two learner stores compared agent for agent and bound for bound (`alex relearn
--compare`): the check that a relearnt learner is the live one."""

from __future__ import annotations

import json
import math
import sqlite3
from pathlib import Path

import numpy as np


def _rows(path: Path) -> tuple[dict, dict, dict]:
    conn = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        meta = {k: json.loads(v) for k, v in conn.execute("SELECT key, value FROM meta")}
        columns = {
            col: sid for col, sid in conn.execute("SELECT col, id FROM signals ORDER BY col")
        }
        signals = {
            sid: (dmin, dmax, lo, hi)
            for sid, dmin, dmax, lo, hi in conn.execute(
                "SELECT id, declared_min, declared_max, lo, hi FROM signals"
            )
        }
        agents = {}
        for aid, action, utility, n_valid, n_right, n_wrong, blob in conn.execute(
            "SELECT id, action, utility, n_valid, n_right, n_wrong, bounds FROM agents"
        ):
            bounds = np.frombuffer(blob, dtype=np.float64).reshape(6, -1)
            per_signal = {
                columns[c]: tuple(float(v) for v in bounds[:, c]) for c in range(bounds.shape[1])
            }
            agents[aid] = ((action, utility, n_valid, n_right, n_wrong), per_signal)
    finally:
        conn.close()
    return meta, signals, agents


def _same(a: object, b: object) -> bool:
    if isinstance(a, float) and isinstance(b, float):
        return a == b or (math.isnan(a) and math.isnan(b))
    if isinstance(a, tuple | list) and isinstance(b, tuple | list):
        return len(a) == len(b) and all(_same(x, y) for x, y in zip(a, b, strict=True))
    return a == b


def compare_stores(a: Path, b: Path, at_most: int = 10) -> list[str]:
    """Where two learner stores differ (empty: equal): the setup (action range and
    config), the counters, the signals, and every agent: its action, utility, counts and,
    per signal id, its six bounds (lo, hi and their steps and feedbacks). Signals are
    matched by id, not column, so the order they were declared in does not matter."""
    meta_a, signals_a, agents_a = _rows(a)
    meta_b, signals_b, agents_b = _rows(b)
    out: list[str] = []
    if meta_a.get("setup") != meta_b.get("setup"):
        out.append(f"setup differs: {meta_a.get('setup')} vs {meta_b.get('setup')}")
    state_a, state_b = meta_a.get("state", {}), meta_b.get("state", {})
    for name in ("counters", "next_id"):
        if state_a.get(name) != state_b.get(name):
            out.append(f"{name} differ: {state_a.get(name)} vs {state_b.get(name)}")
    if signals_a.keys() != signals_b.keys():
        out.append(f"signals differ: {sorted(signals_a)} vs {sorted(signals_b)}")
    for sid in sorted(signals_a.keys() & signals_b.keys()):
        if not _same(signals_a[sid], signals_b[sid]):
            out.append(f"signal {sid} differs: {signals_a[sid]} vs {signals_b[sid]}")
    if agents_a.keys() != agents_b.keys():
        only_a, only_b = agents_a.keys() - agents_b.keys(), agents_b.keys() - agents_a.keys()
        out.append(
            f"agents differ: {len(agents_a)} vs {len(agents_b)} "
            f"(only in the first: {sorted(only_a)[:5]}, only in the second: {sorted(only_b)[:5]})"
        )
    for aid in sorted(agents_a.keys() & agents_b.keys()):
        (scalars_a, bounds_a), (scalars_b, bounds_b) = agents_a[aid], agents_b[aid]
        if not _same(scalars_a, scalars_b):
            out.append(f"agent {aid}: action, utility, counts {scalars_a} vs {scalars_b}")
        for sid in sorted(bounds_a.keys() | bounds_b.keys()):
            if not _same(bounds_a.get(sid), bounds_b.get(sid)):
                out.append(f"agent {aid}, signal {sid}: {bounds_a.get(sid)} vs {bounds_b.get(sid)}")
        if len(out) >= at_most:
            break
    return out[:at_most]

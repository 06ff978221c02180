"""Durable learner state in SQLite (standard library, WAL journal).

Tables: ``meta`` (setup: action range + config; state: counters, next agent id, window
position, last decision), ``signals`` (one row per column), ``agents`` (one row per living
agent: scalars + one float64 blob of its lo, hi, step_lo, step_hi, feedback_lo,
feedback_hi over the signals known when it was written; later columns are unbounded) and
``demos`` (the demonstration window's slots). Each :meth:`SqliteStore.commit` writes, in one
transaction, only what the step changed: the touched agent rows, deleted agents, changed
signal rows, the window slot and the state row. ``synchronous=NORMAL`` in WAL mode: a
committed step survives the process being killed (SIGKILL); an OS crash or power loss may
lose the last steps (FULL would add an fsync per step).
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from .config import AlexConfig

if TYPE_CHECKING:
    from .learner import Alex

FORMAT = "alex-store/1"
_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS signals (col INTEGER PRIMARY KEY, id TEXT NOT NULL UNIQUE,
    declared_min REAL, declared_max REAL, lo REAL, hi REAL);
CREATE TABLE IF NOT EXISTS agents (id INTEGER PRIMARY KEY, row INTEGER NOT NULL,
    action REAL NOT NULL, utility REAL NOT NULL, n_valid INTEGER NOT NULL,
    n_right INTEGER NOT NULL, n_wrong INTEGER NOT NULL, bounds BLOB NOT NULL);
CREATE TABLE IF NOT EXISTS demos (slot INTEGER PRIMARY KEY, action REAL NOT NULL,
    x BLOB NOT NULL, present BLOB NOT NULL);
"""


def _opt(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def _connect(path: Path, wal: bool) -> sqlite3.Connection:
    conn = sqlite3.connect(str(path), isolation_level=None, check_same_thread=False)
    if wal:
        conn.execute("PRAGMA journal_mode=WAL")
        conn.execute("PRAGMA synchronous=NORMAL")
    conn.executescript(_SCHEMA)
    return conn


def _setup_json(alex: Alex) -> str:
    return json.dumps({"format": FORMAT, "action_range": list(alex.action_range),
                       "config": alex.config.model_dump()})


def _state_json(alex: Alex) -> str:
    d = alex.last_decision
    return json.dumps({
        "counters": asdict(alex.counters), "next_id": alex._agents.next_id,
        "window_seq": alex._window.seq, "last_decision": None if d is None else asdict(d),
    })


def _write(conn: sqlite3.Connection, alex: Alex, signals, agent_ids, removed, slots) -> None:
    sig, ag, win = alex._sig, alex._agents, alex._window
    conn.executemany("INSERT OR REPLACE INTO signals VALUES (?,?,?,?,?,?)", [
        (i, sig.ids[i], sig.declared_min[i], sig.declared_max[i], _opt(sig.lo[i]),
         _opt(sig.hi[i])) for i in sorted(signals)])
    conn.executemany("DELETE FROM agents WHERE id=?", [(a,) for a in removed])
    rows = []
    for aid in agent_ids:
        r = ag.row_of[aid]
        blob = np.stack([ag.lo[:, r], ag.hi[:, r], ag.dlo[:, r], ag.dhi[:, r],
                         ag.flo[:, r], ag.fhi[:, r]]).astype(np.float64).tobytes()
        rows.append((aid, r, float(ag.action[r]), float(ag.utility[r]), int(ag.n_valid[r]),
                     int(ag.n_right[r]), int(ag.n_wrong[r]), blob))
    conn.executemany("INSERT OR REPLACE INTO agents VALUES (?,?,?,?,?,?,?,?)", rows)
    conn.executemany("INSERT OR REPLACE INTO demos VALUES (?,?,?,?)", [
        (s, float(win.action[s]), win.x[s].tobytes(), win.present[s].tobytes())
        for s in sorted(slots)])
    conn.execute("INSERT OR REPLACE INTO meta VALUES ('state', ?)", (_state_json(alex),))


def _write_all(conn: sqlite3.Connection, alex: Alex) -> None:
    conn.execute("BEGIN IMMEDIATE")
    conn.execute("DELETE FROM agents")
    conn.execute("DELETE FROM demos")
    conn.execute("INSERT OR REPLACE INTO meta VALUES ('setup', ?)", (_setup_json(alex),))
    ag = alex._agents
    _write(conn, alex, range(alex._sig.m), ag.ids[: ag.n].tolist(), (),
           range(alex._window.count))
    conn.execute("COMMIT")


def _restore(conn: sqlite3.Connection, alex: Alex) -> None:
    """Load every table of ``conn`` into a fresh ``alex``."""
    sig, ag, win = alex._sig, alex._agents, alex._window
    for col, sid, dmin, dmax, lo, hi in conn.execute("SELECT * FROM signals ORDER BY col"):
        assert col == sig.m, "signal columns must be contiguous"
        alex._add_signal(sid)
        sig.declared_min[col], sig.declared_max[col] = dmin, dmax
        sig.lo[col] = math.inf if lo is None else lo
        sig.hi[col] = -math.inf if hi is None else hi
        sig._refresh_span(col)
    m = sig.m
    for aid, row, action, utility, nv, nr, nw, blob in conn.execute(
            "SELECT * FROM agents ORDER BY row"):
        b = np.frombuffer(blob, dtype=np.float64).reshape(6, -1)
        k = b.shape[1]
        full = np.zeros((6, m))
        full[0], full[1] = -np.inf, np.inf
        full[:, :k] = b
        r = ag.add(action, utility, full[0], full[1], full[2], full[3], agent_id=aid)
        assert r == row, "agent rows must be contiguous"
        ag.flo[:, r], ag.fhi[:, r] = full[4], full[5]
        ag.n_valid[r], ag.n_right[r], ag.n_wrong[r] = nv, nr, nw
    for slot, action, x, present in conn.execute("SELECT * FROM demos"):
        xs = np.frombuffer(x, dtype=np.float64)
        win.x[slot, : xs.size] = xs
        win.present[slot, : xs.size] = np.frombuffer(present, dtype=bool)
        win.action[slot] = action
    state = json.loads(conn.execute("SELECT value FROM meta WHERE key='state'").fetchone()[0])
    for k, v in state["counters"].items():
        setattr(alex.counters, k, v)
    ag.next_id, win.seq = state["next_id"], state["window_seq"]
    if state["last_decision"] is not None:
        from .learner import Decision

        alex.last_decision = Decision(**state["last_decision"])
    ag.changed.clear()
    ag.removed.clear()
    sig.changed.clear()
    win.changed.clear()


def _read_setup(conn: sqlite3.Connection):
    row = conn.execute("SELECT value FROM meta WHERE key='setup'").fetchone()
    if row is None:
        return None
    setup = json.loads(row[0])
    if setup.get("format") != FORMAT:
        raise ValueError(f"unknown store format {setup.get('format')!r}")
    return tuple(setup["action_range"]), AlexConfig(**setup["config"])


def stored_config(path) -> AlexConfig | None:
    """The config the store at `path` was written with; None when it holds no learner yet."""
    path = Path(path)
    if not path.exists():
        return None
    conn = _connect(path, wal=True)
    try:
        setup = _read_setup(conn)
    finally:
        conn.close()
    return None if setup is None else setup[1]


class SqliteStore:
    """The store attached to a live learner (``Alex(..., store=path)``)."""

    def __init__(self, path: Path) -> None:
        self.path = path
        self.conn = _connect(path, wal=True)

    def attach(self, alex: Alex, explicit_config: AlexConfig | None) -> None:
        """Restore ``alex`` from the store when it holds a learner, else initialise it."""
        setup = _read_setup(self.conn)
        if setup is None:
            _write_all(self.conn, alex)
            return
        action_range, config = setup
        if action_range != alex.action_range:
            raise ValueError(f"store {self.path} has action range {action_range}")
        if explicit_config is not None and explicit_config != config:
            raise ValueError(f"store {self.path} was written with another config")
        alex.config = config
        alex.tolerance = config.action_tolerance * (action_range[1] - action_range[0])
        alex._new_tables()  # the window's size and the span floor are the stored config's
        _restore(self.conn, alex)

    def commit(self, alex: Alex) -> None:
        """Write this step's changes in one transaction (returns once committed)."""
        ag = alex._agents
        self.conn.execute("BEGIN")
        try:
            _write(self.conn, alex, alex._sig.changed, ag.changed, ag.removed,
                   alex._window.changed)
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise

    def close(self) -> None:
        self.conn.close()


def save_to(alex: Alex, path: Path) -> None:
    """Write ``alex`` whole to ``path`` (a temporary file, then an atomic rename)."""
    if alex._store is not None and alex._store.path.resolve() == path.resolve():
        return  # the live store already holds every returned step
    tmp = path.with_name(path.name + ".tmp")
    for p in (tmp, Path(str(path) + "-wal"), Path(str(path) + "-shm")):
        p.unlink(missing_ok=True)
    conn = _connect(tmp, wal=False)
    try:
        _write_all(conn, alex)
    finally:
        conn.close()
    os.replace(tmp, path)


def load_from(cls, path: Path) -> Alex:
    """A learner restored from ``path`` (a store or a saved file), not attached to it."""
    if not path.exists():
        raise FileNotFoundError(path)
    conn = sqlite3.connect(str(path), isolation_level=None)
    try:
        setup = _read_setup(conn)
        if setup is None:
            raise ValueError(f"{path} holds no learner")
        alex = cls(action_range=setup[0], config=setup[1])
        _restore(conn, alex)
    finally:
        conn.close()
    return alex

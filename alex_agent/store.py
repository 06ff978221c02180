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

The store reads the learner through its read-only views (``Alex.signal_table``,
``agent_table``, ``demo_window``) and restores it through ``Alex._restore``.

The setup records ``config_version`` (3: the fields and values of today's AlexConfig). A
config written before is read with :func:`legacy_config`. Version 2 and older called
``boxes='exclusive'`` 'consistent'. Version 1 (no ``config_version``) also had fields since
removed: one is accepted when its stored value is the behaviour that remains (``winner``:
'utility'; ``consistency_demos``: 'seen', or any value when ``boxes`` is not 'exclusive',
where it had no effect; ``fallback_k``: any value, as it only sized the removed 'vote'
fallback), and refused otherwise with a ValueError naming the field. A stored config
written before ``consistency_demos`` existed meant 'all', so one with exclusive boxes is
refused.
"""

from __future__ import annotations

import json
import math
import os
import sqlite3
from collections.abc import Iterable
from dataclasses import asdict
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .config import AlexConfig

if TYPE_CHECKING:
    from .learner import Alex

FORMAT = "alex-store/1"
# 1 (unrecorded): with winner, fallback_k, consistency_demos; 2: boxes "consistent"
CONFIG_VERSION = 3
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
    return json.dumps(
        {
            "format": FORMAT,
            "action_range": list(alex.action_range),
            "config_version": CONFIG_VERSION,
            "config": alex.config.to_dict(),
        }
    )


def _state_json(alex: Alex) -> str:
    d = alex.last_decision
    return json.dumps(
        {
            "counters": asdict(alex.counters),
            "next_id": alex.agent_table.next_id,
            "window_seq": alex.demo_window.seq,
            "last_decision": None if d is None else asdict(d),
        }
    )


def _write(
    conn: sqlite3.Connection,
    alex: Alex,
    signals: Iterable[int],
    agent_ids: Iterable[int],
    removed: Iterable[int],
    slots: Iterable[int],
) -> None:
    sig, ag, win = alex.signal_table, alex.agent_table, alex.demo_window
    conn.executemany(
        "INSERT OR REPLACE INTO signals VALUES (?,?,?,?,?,?)",
        [
            (
                i,
                sig.ids[i],
                sig.declared_min[i],
                sig.declared_max[i],
                _opt(sig.lo[i]),
                _opt(sig.hi[i]),
            )
            for i in sorted(signals)
        ],
    )
    conn.executemany("DELETE FROM agents WHERE id=?", [(a,) for a in removed])
    rows = []
    for aid in agent_ids:
        r = ag.row_of[aid]
        blob = (
            np.stack(
                [ag.lo[:, r], ag.hi[:, r], ag.dlo[:, r], ag.dhi[:, r], ag.flo[:, r], ag.fhi[:, r]]
            )
            .astype(np.float64)
            .tobytes()
        )
        rows.append(
            (
                aid,
                r,
                float(ag.action[r]),
                float(ag.utility[r]),
                int(ag.n_valid[r]),
                int(ag.n_right[r]),
                int(ag.n_wrong[r]),
                blob,
            )
        )
    conn.executemany("INSERT OR REPLACE INTO agents VALUES (?,?,?,?,?,?,?,?)", rows)
    conn.executemany(
        "INSERT OR REPLACE INTO demos VALUES (?,?,?,?)",
        [
            (s, float(win.action[s]), win.x[s].tobytes(), win.present[s].tobytes())
            for s in sorted(slots)
        ],
    )
    conn.execute("INSERT OR REPLACE INTO meta VALUES ('state', ?)", (_state_json(alex),))


def _write_all(conn: sqlite3.Connection, alex: Alex) -> None:
    conn.execute("BEGIN IMMEDIATE")
    conn.execute("DELETE FROM agents")
    conn.execute("DELETE FROM demos")
    conn.execute("INSERT OR REPLACE INTO meta VALUES ('setup', ?)", (_setup_json(alex),))
    ag = alex.agent_table
    _write(
        conn, alex, range(alex.signal_table.m), ag.ids.tolist(), (), range(alex.demo_window.count)
    )
    conn.execute("COMMIT")


def _restore(conn: sqlite3.Connection, alex: Alex, config: AlexConfig) -> None:
    """Load every table of ``conn`` into ``alex`` (its state is replaced)."""
    signals = conn.execute("SELECT * FROM signals ORDER BY col").fetchall()
    agents = [
        (
            aid,
            row,
            action,
            utility,
            nv,
            nr,
            nw,
            np.frombuffer(blob, dtype=np.float64).reshape(6, -1),
        )
        for aid, row, action, utility, nv, nr, nw, blob in conn.execute(
            "SELECT * FROM agents ORDER BY row"
        )
    ]
    demos = [
        (slot, action, np.frombuffer(x, dtype=np.float64), np.frombuffer(present, dtype=bool))
        for slot, action, x, present in conn.execute("SELECT * FROM demos")
    ]
    state = json.loads(conn.execute("SELECT value FROM meta WHERE key='state'").fetchone()[0])
    alex._restore(config, signals, agents, demos, state)


def legacy_config(d: dict[str, Any], version: int = 1) -> AlexConfig:
    """The AlexConfig of a config dict stored at an older ``config_version``, fields and
    values renamed or removed since mapped, accepted or refused as the module docstring
    says."""
    d = dict(d)
    if d.get("boxes") == "consistent":
        d["boxes"] = "exclusive"
    if version >= 2:
        return AlexConfig.from_dict(d)
    winner = d.pop("winner", "utility")
    if winner != "utility":
        raise ValueError(
            f"the stored config has winner={winner!r}, a removed variant "
            "(only the highest-utility winner remains)"
        )
    d.pop("fallback_k", None)
    demos = d.pop("consistency_demos", "all")
    if demos != "seen" and d.get("boxes") == "exclusive":
        raise ValueError(
            f"the stored config has consistency_demos={demos!r} with "
            "exclusive boxes, a removed variant (only 'seen' remains)"
        )
    if d.get("fallback") in ("vote", "hold"):
        raise ValueError(
            f"the stored config has fallback={d['fallback']!r}, a removed "
            "variant (only 'nearest' and 'nearest-all' remain)"
        )
    return AlexConfig.from_dict(d)


def _read_setup(conn: sqlite3.Connection) -> tuple[tuple[float, float], AlexConfig] | None:
    row = conn.execute("SELECT value FROM meta WHERE key='setup'").fetchone()
    if row is None:
        return None
    setup = json.loads(row[0])
    if setup.get("format") != FORMAT:
        raise ValueError(f"unknown store format {setup.get('format')!r}")
    version = setup.get("config_version", 1)
    if version == CONFIG_VERSION:
        config = AlexConfig.from_dict(setup["config"])
    elif version in (1, 2):
        config = legacy_config(setup["config"], version)
    else:
        raise ValueError(f"unknown stored config version {version!r}")
    return tuple(setup["action_range"]), config


def stored_config(path: str | os.PathLike[str]) -> AlexConfig | None:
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
        _restore(self.conn, alex, config)  # the window's size, span floor: the stored ones

    def commit(
        self,
        alex: Alex,
        signals: Iterable[int],
        agents: Iterable[int],
        removed: Iterable[int],
        slots: Iterable[int],
    ) -> None:
        """Write one step's changes in one transaction (returns once committed): the
        changed signal columns, changed and removed agent ids, written window slots."""
        self.conn.execute("BEGIN")
        try:
            _write(self.conn, alex, signals, agents, removed, slots)
            self.conn.execute("COMMIT")
        except BaseException:
            self.conn.execute("ROLLBACK")
            raise

    def close(self) -> None:
        self.conn.close()


def save_to(alex: Alex, path: Path) -> None:
    """Write ``alex`` whole to ``path`` (a temporary file, then an atomic rename)."""
    if alex.store_path is not None and alex.store_path.resolve() == path.resolve():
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


def load_from(cls: type[Alex], path: Path) -> Alex:
    """A learner restored from ``path`` (a store or a saved file), not attached to it."""
    if not path.exists():
        raise FileNotFoundError(path)
    conn = sqlite3.connect(str(path), isolation_level=None)
    try:
        setup = _read_setup(conn)
        if setup is None:
            raise ValueError(f"{path} holds no learner")
        alex = cls(action_range=setup[0], config=setup[1])
        _restore(conn, alex, setup[1])
    finally:
        conn.close()
    return alex

"""Choosing the acting agent: the best valid agent, or the nearest one when none is valid."""

from __future__ import annotations

import numpy as np

from .agents import AgentTable
from .signals import SignalTable


def log_volume(agents: AgentTable, rows: np.ndarray, sig: SignalTable) -> np.ndarray:
    """Sum over signals of log(normalised width) per row; unbounded sides clipped to the span."""
    lo = np.maximum(agents.lo[:, rows], sig.lo[:, None])
    hi = np.minimum(agents.hi[:, rows], sig.hi[:, None])
    width = np.clip((hi - lo) / sig.span[:, None], 1e-12, None)
    volume: np.ndarray = np.log(width).sum(axis=0)
    return volume


def oldest(agents: AgentTable, rows: np.ndarray) -> int:
    """The row of the oldest agent (smallest id) among ``rows``."""
    return int(rows[np.argmin(agents.ids[rows])])


def n_bounded(agents: AgentTable, rows: np.ndarray | None, sig: SignalTable) -> np.ndarray:
    """Per row, how many of the present signals the agent bounds (its specificity).
    ``rows=None``: every agent. From the table's own per-row counts, less the absent
    signals' (usually none), so the deciders cost no pass over the bounds."""
    n = agents.n
    count: np.ndarray = agents.n_bounded[:n] if rows is None else agents.n_bounded[rows]
    if not sig.present.all():
        absent = np.flatnonzero(~sig.present)
        b = agents.bounded[absent, :n] if rows is None else agents.bounded[np.ix_(absent, rows)]
        count = count - b.sum(axis=0)
    return count


def restrict(rows: np.ndarray, among: np.ndarray, n: int) -> np.ndarray:
    """The ``rows`` that are also in ``among`` (both ascending rows of a table of ``n``), as
    ``np.intersect1d`` gives them, with one mask instead of a sort: the deciders' per-tick
    cost."""
    keep = np.zeros(n, bool)
    keep[among] = True
    kept: np.ndarray = rows[keep[rows]]
    return kept


def best_valid(agents: AgentTable, rows: np.ndarray, sig: SignalTable) -> int | None:
    """Row of the valid agent with the highest utility; ties: smallest normalised volume,
    then the oldest. ``rows`` are the valid rows; None when empty."""
    if rows.size == 0:
        return None
    if rows.size == 1:
        return int(rows[0])
    u = agents.utility[rows]
    rows = rows[u == u.max()]
    if rows.size > 1:
        vol = log_volume(agents, rows, sig)
        rows = rows[vol == vol.min()]
    return oldest(agents, rows)


def most_bounded(agents: AgentTable, sig: SignalTable) -> np.ndarray:
    """Rows of the agents that bound the most present signals (AlexConfig.deciders).

    Right after a sensor joins no agent bounds it and every agent qualifies as before; once
    demonstrations have created agents that bound it, the older ones no longer decide
    (they are kept, learn, and decide again if the sensor leaves). With a small creation
    radius, this and the nearest of these agents as the fallback act like a
    nearest-neighbour memory of the demonstrations that saw every signal."""
    if agents.n == 0:
        return np.arange(0)
    nb = n_bounded(agents, None, sig)
    return np.flatnonzero(nb == nb.max())


def deciders(agents: AgentTable, sig: SignalTable, mode: str) -> np.ndarray | None:
    """Rows of the agents that may decide under ``AlexConfig.deciders`` = ``mode``; None when
    every agent may ('all'). The rows of 'most-bounded' are kept until the table or the
    present signals change (a tick without a tutor changes neither)."""
    if mode != "most-bounded":
        return None
    cache: dict[str, tuple[object, np.ndarray]] | None = getattr(agents, "cache", None)
    if cache is None:  # a read-only view of the table has none
        return most_bounded(agents, sig)
    key = (agents.version, sig.present.tobytes())
    cached = cache.get("most_bounded")
    if cached is not None and cached[0] == key:
        return cached[1]
    rows = most_bounded(agents, sig)
    rows.flags.writeable = False
    cache["most_bounded"] = (key, rows)
    return rows


def nearest(agents: AgentTable, sig: SignalTable, rows: np.ndarray | None = None) -> int | None:
    """Row of the agent whose box is nearest to x (normalised distance; ties: oldest).

    Without ``rows``: the extensible agents first, then every agent (the no-valid fallback).
    """
    if agents.n == 0:
        return None
    if rows is None:
        ext = agents.extensible(sig.xa, sig.xb)
        if ext.size:
            rows = ext
    if rows is None:
        d = agents.distance(sig.x0, sig.weight)
        best = np.flatnonzero(d == d.min())
    else:
        if rows.size == 0:
            return None
        d = agents.distance(sig.x0, sig.weight, rows)
        best = rows[d == d.min()]
    return oldest(agents, best)


def fallback(
    agents: AgentTable, sig: SignalTable, mode: str = "nearest", among: np.ndarray | None = None
) -> int | None:
    """Row whose action to output when no agent is valid (AlexConfig.fallback).

    ``nearest``: :func:`nearest` (extensible agents first; the spec). ``nearest-all``: the
    nearest of every agent. ``among``: only these rows are candidates
    (AlexConfig.deciders); None: every agent."""
    if agents.n == 0:
        return None
    if among is not None and among.size == 0:
        return None
    if mode == "nearest":
        if among is None:
            return nearest(agents, sig)
        ext = restrict(agents.extensible(sig.xa, sig.xb), among, agents.n)
        return nearest(agents, sig, ext if ext.size else among)
    return nearest(agents, sig, np.arange(agents.n) if among is None else among)

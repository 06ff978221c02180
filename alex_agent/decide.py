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
    return np.log(width).sum(axis=0)


def oldest(agents: AgentTable, rows: np.ndarray) -> int:
    """The row of the oldest agent (smallest id) among ``rows``."""
    return int(rows[np.argmin(agents.ids[rows])])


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

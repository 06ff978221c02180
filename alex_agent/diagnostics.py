"""What a designer must see: snapshot, relevance (contrast), overlaps, inconsistency."""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .views import AgentView, Ambiguities, Bound, Overlap, SignalView, Snapshot, Stats

if TYPE_CHECKING:
    from .learner import Alex
    from .signals import SignalTable
    from .state import AgentTableView, SignalTableView

_CHUNK = 128


def _num(v: float) -> float | None:
    return float(v) if math.isfinite(v) else None


def signal_views(sig: SignalTable | SignalTableView) -> list[SignalView]:
    return [
        SignalView(
            id=sid,
            declared_min=sig.declared_min[i],
            declared_max=sig.declared_max[i],
            min=_num(sig.lo[i]),
            max=_num(sig.hi[i]),
            span=float(sig.span[i]),
        )
        for i, sid in enumerate(sig.ids)
    ]


def stats(alex: Alex) -> Stats:
    c, n = alex.counters, alex.n_agents
    return Stats(
        ticks=c.ticks,
        demonstrations=c.demonstrations,
        agreements=c.agreements,
        agents_created=c.agents_created,
        agents_destroyed=c.agents_destroyed,
        n_agents=n,
        n_signals=alex.signal_table.m,
        agreement_rate=c.agreements / c.demonstrations if c.demonstrations else None,
        agents_per_demonstration=n / c.demonstrations if c.demonstrations else None,
    )


def snapshot(alex: Alex) -> Snapshot:
    ag, sig = alex.agent_table, alex.signal_table
    ids, n = sig.ids, ag.n
    lo, hi, dlo, dhi = (a[:, :n].T.tolist() for a in (ag.lo, ag.hi, ag.dlo, ag.dhi))
    views = []
    for r in np.argsort(ag.ids[:n], kind="stable").tolist():
        bounds = {}
        for s, sid in enumerate(ids):
            lo_v, hi_v = _num(lo[r][s]), _num(hi[r][s])
            bounds[sid] = Bound(
                lo=lo_v,
                hi=hi_v,
                step_lo=None if lo_v is None else dlo[r][s],
                step_hi=None if hi_v is None else dhi[r][s],
            )
        views.append(
            AgentView(
                id=int(ag.ids[r]),
                action=float(ag.action[r]),
                utility=float(ag.utility[r]),
                times_valid=int(ag.n_valid[r]),
                times_right=int(ag.n_right[r]),
                times_wrong=int(ag.n_wrong[r]),
                bounds=bounds,
            )
        )
    return Snapshot(
        action_range=alex.action_range,
        action_tolerance=alex.tolerance,
        signals=signal_views(sig),
        agents=views,
        stats=stats(alex),
    )


def _recent(alex: Alex) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The demonstrations the diagnostics use: the last ``demo_window`` (an exclusive
    learner remembers more, for its boxes only)."""
    return alex.demo_window.recent(alex.config.demo_window)


def _membership(ag: AgentTableView, wx: np.ndarray, wp: np.ndarray, rows: slice) -> np.ndarray:
    """``excl[c, k, m]``: demo k lies outside agent c's interval on signal m (and has it)."""
    lo, hi = ag.lo[:, rows].T[:, None, :], ag.hi[:, rows].T[:, None, :]
    excl: np.ndarray = ((wx[None] < lo) | (wx[None] > hi)) & wp[None]
    return excl


def relevance_array(alex: Alex) -> np.ndarray:
    """Contrast relevance per signal column, in [0, 1] (see :func:`relevance`)."""
    ag, m = alex.agent_table, alex.signal_table.m
    wx, wp, wa = _recent(alex)
    n = ag.n
    if n == 0 or wa.size == 0 or m == 0:
        return np.zeros(m)
    w = ag.utility[:n] * (1.0 + ag.n_valid[:n])
    total = np.zeros(m)
    wpf = wp.astype(float)
    for start in range(0, n, _CHUNK):
        rows = slice(start, min(n, start + _CHUNK))
        excl = _membership(ag, wx, wp, rows).astype(float)
        own = (np.abs(ag.action[rows][:, None] - wa[None]) <= alex.tolerance).astype(float)
        other = 1.0 - own
        frac = []
        for grp in (other, own):
            cnt = grp @ wpf
            hit = np.einsum("ck,ckm->cm", grp, excl)
            frac.append(np.divide(hit, cnt, out=np.zeros_like(hit), where=cnt > 0))
        bounded = np.isfinite(ag.lo[:, rows].T) | np.isfinite(ag.hi[:, rows].T)
        contrast = np.where(bounded, frac[0] - frac[1], 0.0)
        total += w[rows] @ contrast
    wsum = w.sum()
    return np.clip(total / wsum, 0.0, 1.0) if wsum > 0 else np.zeros(m)


def relevance(alex: Alex) -> dict[str, float]:
    """``relevance(s) = sum_a w_a c(a, s) / sum_a w_a`` clipped to [0, 1], where ``c(a, s)``
    is the fraction of the window's other-action demonstrations that a's interval on s
    excludes minus that fraction among a's own-action ones (an empty group counts 0, an
    unbounded signal gives 0) and ``w_a = utility (1 + times valid)``."""
    return dict(zip(alex.signal_table.ids, relevance_array(alex).tolist(), strict=True))


def inconsistent_rate(alex: Alex, weights: np.ndarray) -> float:
    """Fraction of window demos with a differently-demonstrated neighbour: weighted distance
    ``sqrt(sum_s w_s ((x_s - y_s) / span_s)^2)`` over the signals both have, below radius."""
    wx, wp, wa = _recent(alex)
    k = wa.size
    if k == 0:
        return 0.0
    z = np.where(wp, wx, 0.0) / alex.signal_table.span
    d2 = np.zeros((k, k))
    shared = np.zeros((k, k), bool)
    for s in np.flatnonzero(weights > 0):
        both = wp[:, s][:, None] & wp[:, s][None]
        diff = z[:, s][:, None] - z[:, s][None]
        d2 += np.where(both, weights[s] * diff * diff, 0.0)
        shared |= both
    differ = np.abs(wa[:, None] - wa[None]) > alex.tolerance
    close = shared & differ & (d2 < alex.config.inconsistency_radius**2)
    return float(close.any(axis=1).mean())


def ambiguities(alex: Alex, max_pairs: int = 100) -> Ambiguities:
    """Overlaps between agents of different actions (sorted by demonstrations inside the
    intersection, which is inside both boxes) and the relevance-weighted inconsistency rate
    (weights = relevance / max relevance; all 1 while nothing is relevant yet).
    Cost O(n^2 m) for n agents: an on-demand inspection, not a per-tick call."""
    ag, ids = alex.agent_table, alex.signal_table.ids
    n = ag.n
    wx, wp, _ = _recent(alex)
    inside = np.zeros((n, wx.shape[0]))
    for start in range(0, n, _CHUNK):
        rows = slice(start, min(n, start + _CHUNK))
        inside[rows] = ~_membership(ag, wx, wp, rows).any(axis=2)
    lo, hi, act = ag.lo[:, :n], ag.hi[:, :n], ag.action[:n]
    pairs: list[tuple[int, int, int]] = []  # (-demonstrations inside, row a, row b)
    for i in range(n - 1):
        j = np.arange(i + 1, n)
        meet = np.maximum(lo[:, i, None], lo[:, j]) <= np.minimum(hi[:, i, None], hi[:, j])
        hit = j[meet.all(axis=0) & (np.abs(act[j] - act[i]) > alex.tolerance)]
        together = inside[hit] @ inside[i]  # demonstrations inside both = inside the overlap
        pairs.extend((-int(c), i, int(b)) for c, b in zip(together, hit, strict=True))
    pairs.sort(key=lambda p: (p[0], min(ag.ids[p[1]], ag.ids[p[2]])))
    overlaps = []
    for neg, a, b in pairs[:max_pairs]:
        box = {}
        for s, sid in enumerate(ids):
            olo, ohi = max(lo[s, a], lo[s, b]), min(hi[s, a], hi[s, b])
            if math.isfinite(olo) or math.isfinite(ohi):
                box[sid] = Bound(lo=_num(olo), hi=_num(ohi))
        overlaps.append(
            Overlap(
                agent_a=int(ag.ids[a]),
                agent_b=int(ag.ids[b]),
                action_a=float(act[a]),
                action_b=float(act[b]),
                box=box,
                demonstrations_inside=-neg,
            )
        )
    rel = relevance_array(alex)
    weights = rel / rel.max() if rel.size and rel.max() > 0 else np.ones(len(ids))
    return Ambiguities(
        overlaps=overlaps,
        n_overlaps=len(pairs),
        inconsistent_rate=inconsistent_rate(alex, weights),
        window=min(alex.demo_window.count, alex.config.demo_window),
        radius=alex.config.inconsistency_radius,
    )

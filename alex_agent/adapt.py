"""The four adaptation processes of a learning tick: reduction, suppression, expansion, creation.

Each function works on one agent row of an :class:`AgentTable` given the current observation
held by the :class:`SignalTable` (``sig.x``, ``sig.present``, spans).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from .agents import AgentTable
from .avt import DOWN, NONE, UP, track
from .config import AlexConfig
from .signals import SignalTable
from .window import DemoWindow, inside, rows_inside, rows_within


def _move(
    agents: AgentTable,
    cfg: AlexConfig,
    span: float,
    s: int | np.integer[Any],
    r: int,
    side: str,
    fb: int,
) -> float:
    """Send AVT feedback ``fb`` to bound ``side`` ('lo'/'hi') of signal ``s`` on row ``r``."""
    val, step = getattr(agents, side), getattr(agents, "d" + side)
    last = getattr(agents, "f" + side)
    v, d = track(
        float(val[s, r]),
        float(step[s, r]),
        int(last[s, r]),
        fb,
        cfg.avt_min_step * span,
        cfg.avt_max_step * span,
        cfg.avt_increase,
        cfg.avt_decrease,
    )
    val[s, r], step[s, r], last[s, r] = v, d, fb
    return v


def reduction_cuts(
    agents: AgentTable, sig: SignalTable, cfg: AlexConfig, r: int
) -> tuple[np.ndarray, np.ndarray]:
    """``(present, cut)`` of wrong agent ``r``: the present signals' columns and where
    reduction would set each of their bounds, just past x (by d_min): every hi first,
    then every lo."""
    present = np.flatnonzero(sig.present)
    x, eps = sig.x[present], cfg.avt_min_step * sig.span[present]
    return present, np.concatenate([x - eps, x + eps])


def pick_reduction(
    agents: AgentTable,
    sig: SignalTable,
    r: int,
    present: np.ndarray,
    cut: np.ndarray,
    count: np.ndarray,
) -> tuple[int, str]:
    """The bound of :func:`reduction_cuts`' order with the largest evidence ``count``;
    ties: smallest fraction of width lost (zero width or degenerate span costs 1), then
    hi before lo, then signal order. An unbounded side is costed on the observed span."""
    p = present.size
    best = np.flatnonzero(count == count.max())
    if best.size > 1:
        lo, hi = agents.lo[present, r], agents.hi[present, r]
        elo = np.where(np.isfinite(lo), lo, sig.lo[present])
        ehi = np.where(np.isfinite(hi), hi, sig.hi[present])
        width = ehi - elo
        ok = (width > 0) & ~sig.degenerate()[present]
        lost = np.concatenate([ehi - cut[:p], cut[p:] - elo]) / np.tile(np.where(ok, width, 1), 2)
        loss = np.where(np.tile(ok, 2), np.clip(lost, 0.0, 1.0), 1.0)[best]
        best = best[loss == loss.min()]
    b = int(best[0])  # [hi of each signal..., lo of each signal...]: hi first, then order
    return int(present[b % p]), ("hi" if b < p else "lo")


def choose_reduction(
    agents: AgentTable, sig: SignalTable, window: DemoWindow, cfg: AlexConfig, r: int, tol: float
) -> tuple[int, str]:
    """The ONE bound ``(signal, 'lo'|'hi')`` to move on wrong agent ``r``, by evidence.

    Count the window's demonstrations (its last ``demo_window``) of the agent's own action
    inside its box that would stay inside if that bound were set just past x; take the
    largest count (ties: :func:`pick_reduction`).
    """
    present, cut = reduction_cuts(agents, sig, cfg, r)
    p = present.size
    slots = window.recent_slots(cfg.demo_window)
    own = slots[np.abs(window.action[slots] - agents.action[r]) <= tol]
    count = np.zeros(2 * p, np.intp)
    if own.size:
        bounded = np.flatnonzero(agents.bounded[:, r])
        own = rows_inside(window.x, own, agents.lo[:, r], agents.hi[:, r], bounded)
        if own.size:
            dx = window.x[own][:, present]  # NaN where absent: kept by either cut
            count[:p] = (~(dx > cut[:p])).sum(axis=0)
            count[p:] = (~(dx < cut[p:])).sum(axis=0)
    return pick_reduction(agents, sig, r, present, cut, count)


def reduce(
    agents: AgentTable, sig: SignalTable, window: DemoWindow, cfg: AlexConfig, r: int, tol: float
) -> bool:
    """Reduction then suppression of wrong agent ``r``: move the chosen bound inward (AVT
    ``down`` for hi, ``up`` for lo) and clamp it just past x (by d_min) if x is still inside.
    Returns True when the agent's box became empty and it was destroyed."""
    s, side = choose_reduction(agents, sig, window, cfg, r, tol)
    span, xs = float(sig.span[s]), float(sig.x[s])
    if not np.isfinite(agents.lo[s, r]):  # first bound on this signal: its full span
        agents.lo[s, r], agents.hi[s, r] = sig.lo[s], sig.hi[s]
        agents.dlo[s, r] = agents.dhi[s, r] = cfg.avt_initial_step * span
        agents.flo[s, r] = agents.fhi[s, r] = NONE
    eps = cfg.avt_min_step * span
    if side == "hi":
        if _move(agents, cfg, span, s, r, "hi", DOWN) >= xs:
            agents.hi[s, r] = xs - eps
    elif _move(agents, cfg, span, s, r, "lo", UP) <= xs:
        agents.lo[s, r] = xs + eps
    if agents.hi[s, r] < agents.lo[s, r]:
        agents.remove(r)
        return True
    agents.refresh(r)
    return False


def expand(agents: AgentTable, sig: SignalTable, cfg: AlexConfig, r: int) -> None:
    """Expansion: every bound of row ``r`` that x lies outside of moves outward by its AVT
    step (after the step update), and at least up to x_s, so the agent now contains x."""
    for s in np.flatnonzero(sig.present):
        xs, span = float(sig.x[s]), float(sig.span[s])
        if xs > agents.hi[s, r]:
            agents.hi[s, r] = max(_move(agents, cfg, span, s, r, "hi", UP), xs)
        elif xs < agents.lo[s, r]:
            agents.lo[s, r] = min(_move(agents, cfg, span, s, r, "lo", DOWN), xs)
    agents.refresh(r)


def _box(sig: SignalTable, radius: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``(lo, hi, bounded)`` of a creation: x_s +/- radius x span on every present signal
    whose span is above the floor; the other signals unbounded."""
    bounded = sig.present & ~sig.degenerate()
    half = radius * sig.span
    return (
        np.where(bounded, sig.x - half, -np.inf),
        np.where(bounded, sig.x + half, np.inf),
        bounded,
    )


def create(agents: AgentTable, sig: SignalTable, cfg: AlexConfig, action: float) -> int:
    """Creation: bounds x_s +/- radius x span on every present signal whose span is above the
    floor (other signals stay unbounded); steps at their initial value; returns the row."""
    lo, hi, bounded = _box(sig, cfg.creation_radius)
    step = np.where(bounded, cfg.avt_initial_step * sig.span, 0.0)
    return agents.add(action, cfg.initial_utility, lo, hi, step, step)


def covers_other(
    agents: AgentTable, window: DemoWindow, cfg: AlexConfig, r: int, tol: float
) -> bool:
    """Whether row ``r``'s box holds one of the last ``consistency_window`` demonstrations
    of another action that saw every signal the box bounds (teaching given before a sensor
    joined does not shrink the boxes that bound it)."""
    wx, wp, wa = window.recent(cfg.consistency_window)
    other = np.abs(wa - agents.action[r]) > tol
    bounded = np.isfinite(agents.lo[:, r]) | np.isfinite(agents.hi[:, r])
    other &= wp[:, bounded].all(axis=1)
    if not other.any():
        return False
    return bool(inside(wx[other], wp[other], agents.lo[:, r], agents.hi[:, r]).any())


def exclusive_expand(
    agents: AgentTable, sig: SignalTable, window: DemoWindow, cfg: AlexConfig, r: int, tol: float
) -> bool:
    """:func:`expand` of row ``r``, undone (returning False) when the grown box would hold a
    remembered demonstration of another action (AlexConfig.boxes='exclusive')."""
    saved = agents.row_bounds(r)
    expand(agents, sig, cfg, r)
    if not covers_other(agents, window, cfg, r, tol):
        return True
    agents.set_row_bounds(r, saved)
    return False


def exclusive_create(
    agents: AgentTable,
    sig: SignalTable,
    window: DemoWindow,
    cfg: AlexConfig,
    action: float,
    tol: float,
) -> int:
    """:func:`create`, its radius halved (not below the AVT step floor) until the box holds
    no remembered demonstration of another action; returns the row."""
    r = create(agents, sig, cfg, action)
    radius = cfg.creation_radius
    while radius / 2 >= cfg.avt_min_step and covers_other(agents, window, cfg, r, tol):
        radius /= 2
        agents.lo[:, r], agents.hi[:, r], _ = _box(sig, radius)
        agents.refresh(r)
    return r


def separate(
    agents: AgentTable,
    sig: SignalTable,
    window: DemoWindow,
    cfg: AlexConfig,
    r: int,
    tol: float,
    keep_lo: np.ndarray,
    keep_hi: np.ndarray,
) -> bool:
    """Cut row ``r``'s box until it holds no remembered demonstration of another action
    (AlexConfig.boxes='separating'), keeping ``[keep_lo, keep_hi]`` inside; False (box
    unchanged) when a conflict lies inside what must be kept.

    Conflicts are cut one at a time, nearest to the kept box first. Each is cut on one
    signal where it lies outside the kept box, the bound set halfway between the two (a
    margin on either side, as a person would draw the line). The signal is chosen by
    evidence, as in reduction: the cut that keeps the most of the window's demonstrations
    of the agent's own action inside the box; ties: the smallest fraction of width lost.
    So a signal that does not separate the actions is seldom cut and stays wide.
    """
    wx, _, wa = window.recent(cfg.consistency_window)
    if wa.size == 0:
        return True
    same = np.abs(wa - agents.action[r]) <= tol
    lo, hi = agents.lo[:, r], agents.hi[:, r]  # views: cuts below write the table
    span = sig.span
    bounded = np.flatnonzero(agents.bounded[:, r])
    width = (np.fmin(hi, sig.hi) - np.fmax(lo, sig.lo))[bounded] / span[bounded]
    bounded = bounded[np.argsort(width, kind="stable")]  # the narrowest sides filter most
    # the conflicts: demonstrations of another action that saw every signal the box bounds
    # and lie inside it; each cut below moves one bound, so only these can stay held
    held = rows_within(wx, np.flatnonzero(~same), lo, hi, bounded)
    if held.size == 0:
        return True
    saved = agents.row_bounds(r)
    own = rows_inside(wx, np.flatnonzero(same), lo, hi, bounded)  # own action, inside
    while held.size:
        s = cut_nearest_conflict(agents, sig, cfg, r, wx[held], wx[own], keep_lo, keep_hi)
        if s is None:  # a conflict inside the kept box: cannot be cut away
            agents.set_row_bounds(r, saved)
            return False
        cut = np.array([s])
        held = rows_inside(wx, held, lo, hi, cut)
        own = rows_inside(wx, own, lo, hi, cut)
    agents.refresh(r)
    return True


def cut_nearest_conflict(
    agents: AgentTable,
    sig: SignalTable,
    cfg: AlexConfig,
    r: int,
    conflicts: np.ndarray,
    own: np.ndarray,
    keep_lo: np.ndarray,
    keep_hi: np.ndarray,
) -> int | None:
    """One cut of :func:`separate`: the bound of row ``r`` that leaves out the conflict
    (a row of ``conflicts``, NaN where absent) nearest to the kept box, halfway, on the
    signal that keeps the most of ``own`` (the own action's demonstrations still inside);
    returns the signal cut (the table's row is written, not refreshed), or None, cutting
    nothing, when a conflict lies inside the kept box."""
    lo, hi = agents.lo[:, r], agents.hi[:, r]  # views: the cut writes the table
    span = sig.span
    # distance of each conflict from the kept box, normalised (L-inf over its signals)
    gap = np.maximum(keep_lo - conflicts, conflicts - keep_hi) / span
    gap = np.where(np.isfinite(gap), gap, -np.inf)  # NaN: absent, or no kept bound
    far = gap.max(axis=1)
    if far.max() <= 0:
        return None
    d = conflicts[int(np.argmin(np.where(far > 0, far, np.inf)))]
    dp = ~np.isnan(d)
    # halfway, unless d is so near that halfway rounds to d itself (neighbouring
    # floats): then at the kept box's edge, so that every cut leaves d out
    up, down = (d + keep_hi) / 2, (d + keep_lo) / 2
    up, down = np.where(up < d, up, keep_hi), np.where(down > d, down, keep_lo)
    new_hi = np.where(dp & (d > keep_hi), up, np.nan)
    new_lo = np.where(dp & (d < keep_lo), down, np.nan)
    cand = [(s, "hi", v) for s, v in enumerate(new_hi) if not np.isnan(v)]
    cand += [(s, "lo", v) for s, v in enumerate(new_lo) if not np.isnan(v)]
    best: tuple[int, float] | None = None
    pick = cand[0]
    for s, side, v in cand:  # NaN (absent) stays inside either cut
        if side == "hi":
            kept = int((~(own[:, s] > v)).sum())
            width_lost = (min(hi[s], sig.hi[s]) - v) / span[s]
        else:
            kept = int((~(own[:, s] < v)).sum())
            width_lost = (v - max(lo[s], sig.lo[s])) / span[s]
        key = (kept, -float(width_lost))
        if best is None or key > best:
            best, pick = key, (s, side, v)
    s, side, v = pick
    if not (np.isfinite(lo[s]) or np.isfinite(hi[s])):
        agents.dlo[s, r] = agents.dhi[s, r] = cfg.avt_initial_step * span[s]
        agents.flo[s, r] = agents.fhi[s, r] = NONE
    if side == "hi":
        hi[s] = v
    else:
        lo[s] = v
    return s


def separating_create(
    agents: AgentTable,
    sig: SignalTable,
    window: DemoWindow,
    cfg: AlexConfig,
    action: float,
    tol: float,
) -> int:
    """:func:`create`, then :func:`separate` with only x kept; returns the row."""
    r = create(agents, sig, cfg, action)
    x = np.where(sig.present, sig.x, np.nan)
    separate(agents, sig, window, cfg, r, tol, x, x)
    return r


def separating_expand(
    agents: AgentTable, sig: SignalTable, window: DemoWindow, cfg: AlexConfig, r: int, tol: float
) -> bool:
    """:func:`expand` of row ``r``, then :func:`separate` keeping the old box and x; undone
    (returning False) when that cannot hold no other action's demonstration."""
    saved = agents.row_bounds(r)
    x = np.where(sig.present, sig.x, np.nan)
    keep_lo = np.fmin(agents.lo[:, r], x)
    keep_hi = np.fmax(agents.hi[:, r], x)
    expand(agents, sig, cfg, r)
    if separate(agents, sig, window, cfg, r, tol, keep_lo, keep_hi):
        return True
    agents.set_row_bounds(r, saved)
    return False

"""The learner's row-wise reads of the window (``adapt.separate``, ``adapt.choose_reduction``)
and the fallback's distances give exactly what their whole-window and whole-buffer
definitions give: the definitions are kept here as references and both run on the same
random tables, windows with absent signals (NaN) and tied values included."""

import copy

import numpy as np
import pytest

from alex_agent import adapt
from alex_agent.agents import AgentTable
from alex_agent.avt import NONE
from alex_agent.config import AlexConfig
from alex_agent.signals import SignalTable
from alex_agent.window import DemoWindow, inside


# -- the definitions, over whole copies of the window -------------------------------------
def _choose_reduction_reference(
    agents: AgentTable, sig: SignalTable, window: DemoWindow, cfg: AlexConfig, r: int, tol: float
) -> tuple[int, str]:
    present = np.flatnonzero(sig.present)
    p = present.size
    x, span = sig.x[present], sig.span[present]
    lo, hi = agents.lo[present, r], agents.hi[present, r]
    eps = cfg.avt_min_step * span
    cut = np.concatenate([x - eps, x + eps])  # new hi, new lo
    wx, wp, wa = window.recent(cfg.demo_window)
    own = np.flatnonzero(np.abs(wa - agents.action[r]) <= tol)
    count = np.zeros(2 * p, np.intp)
    if own.size:
        own = own[inside(wx[own], wp[own], agents.lo[:, r], agents.hi[:, r])]
        if own.size:
            dx, dp = wx[np.ix_(own, present)], wp[np.ix_(own, present)]
            count[:p] = ((dx <= cut[:p]) | ~dp).sum(axis=0)
            count[p:] = ((dx >= cut[p:]) | ~dp).sum(axis=0)
    best = np.flatnonzero(count == count.max())
    if best.size > 1:
        elo = np.where(np.isfinite(lo), lo, sig.lo[present])
        ehi = np.where(np.isfinite(hi), hi, sig.hi[present])
        width = ehi - elo
        ok = (width > 0) & ~sig.degenerate()[present]
        lost = np.concatenate([ehi - cut[:p], cut[p:] - elo]) / np.tile(np.where(ok, width, 1), 2)
        loss = np.where(np.tile(ok, 2), np.clip(lost, 0.0, 1.0), 1.0)[best]
        best = best[loss == loss.min()]
    b = int(best[0])  # [hi of each signal..., lo of each signal...]: hi first, then order
    return int(present[b % p]), ("hi" if b < p else "lo")


def _separate_reference(
    agents: AgentTable,
    sig: SignalTable,
    window: DemoWindow,
    cfg: AlexConfig,
    r: int,
    tol: float,
    keep_lo: np.ndarray,
    keep_hi: np.ndarray,
) -> bool:
    wx, wp, wa = window.recent(cfg.consistency_window)
    if wa.size == 0:
        return True
    same = np.abs(wa - agents.action[r]) <= tol
    saved = agents.row_bounds(r)
    lo, hi = agents.lo[:, r], agents.hi[:, r]  # views: cuts below write the table
    bounded = np.isfinite(lo) | np.isfinite(hi)
    other = ~same & wp[:, bounded].all(axis=1)
    if not other.any():
        return True
    ox, op = wx[other], wp[other]
    own = np.flatnonzero(same)
    ex, ep = wx[own], wp[own]
    span = sig.span
    changed = False
    while True:
        held = inside(ox, op, lo, hi)
        if not held.any():
            break
        cx, cp = ox[held], op[held]
        # distance of each conflict from the kept box, normalised (L-inf over its signals)
        gap = np.maximum(keep_lo - cx, cx - keep_hi) / span
        gap = np.where(cp & np.isfinite(gap), gap, -np.inf)
        far = gap.max(axis=1)
        if far.max() <= 0:  # a conflict inside the kept box: cannot be cut away
            agents.set_row_bounds(r, saved)
            return False
        c = int(np.argmin(np.where(far > 0, far, np.inf)))
        d, dp = cx[c], cp[c]
        # halfway, unless d is so near that halfway rounds to d itself (neighbouring
        # floats): then at the kept box's edge, so that every cut leaves d out
        up, down = (d + keep_hi) / 2, (d + keep_lo) / 2
        up, down = np.where(up < d, up, keep_hi), np.where(down > d, down, keep_lo)
        new_hi = np.where(dp & (d > keep_hi), up, np.nan)
        new_lo = np.where(dp & (d < keep_lo), down, np.nan)
        cand = [(s, "hi", v) for s, v in enumerate(new_hi) if not np.isnan(v)]
        cand += [(s, "lo", v) for s, v in enumerate(new_lo) if not np.isnan(v)]
        held_own = inside(ex, ep, lo, hi)
        kx, kp = ex[held_own], ep[held_own]
        best: tuple[int, float] | None = None
        pick = cand[0]
        for s, side, v in cand:
            if side == "hi":
                kept = int(((kx[:, s] <= v) | ~kp[:, s]).sum())
                width_lost = (min(hi[s], sig.hi[s]) - v) / span[s]
            else:
                kept = int(((kx[:, s] >= v) | ~kp[:, s]).sum())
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
        changed = True
    if changed:
        agents.refresh(r)
    return True


# -- random cases ---------------------------------------------------------------------------
def _case(rng: np.random.Generator):
    m = int(rng.integers(1, 7))
    grid = rng.random() < 0.5  # tied values

    def val(shape):
        v = rng.random(shape)
        return np.round(v * 4) / 4 if grid else v

    size = int(rng.choice([3, 40, 400]))
    window = DemoWindow(size, m)
    for _ in range(int(rng.integers(0, 2 * size))):
        present = rng.random(m) > 0.2
        window.push(val(m), present, float(rng.integers(0, 3)))
    sig = SignalTable(AlexConfig().span_floor)
    for i in range(m):
        sig.add(f"s{i}")
    sig.read(
        [(f"s{i}", float(v)) for i, v in enumerate(val(m)) if rng.random() > 0.2] or [("s0", 0.5)]
    )
    sig.read([(f"s{i}", float(v)) for i, v in enumerate(val(m))])
    sig.read(
        [(f"s{i}", float(v)) for i, v in enumerate(val(m)) if rng.random() > 0.2] or [("s0", 0.5)]
    )
    table = AgentTable(m, 4)
    for _ in range(int(rng.integers(0, 3))):
        table.add(1.0, 0.5, np.full(m, -np.inf), np.full(m, np.inf), np.zeros(m), np.zeros(m))
    centre = rng.random(m)
    lo = np.where(rng.random(m) < 0.3, -np.inf, centre - rng.random(m) * 0.6)
    hi = np.where(rng.random(m) < 0.3, np.inf, np.maximum(centre + rng.random(m) * 0.6, lo))
    r = table.add(float(rng.integers(0, 3)), 0.5, lo, hi, np.full(m, 0.05), np.full(m, 0.05))
    cfg = AlexConfig(
        boxes="separating",
        consistency_window=int(rng.integers(1, 2 * size)),
        demo_window=int(rng.integers(1, 2 * size)),
    )
    return table, sig, window, cfg, r


def _bounds(table: AgentTable, r: int) -> list[np.ndarray]:
    return table.row_bounds(r)


@pytest.mark.parametrize("seed", range(6))
def test_separate_cuts_as_its_whole_window_definition_does(seed):
    rng = np.random.default_rng(seed)
    cuts = 0
    for _ in range(150):
        table, sig, window, cfg, r = _case(rng)
        x = np.where(sig.present, sig.x, np.nan)
        if rng.random() < 0.5:  # a creation keeps x; a growth keeps the old box and x
            keep_lo, keep_hi = x, x
        else:
            keep_lo, keep_hi = np.fmin(table.lo[:, r], x), np.fmax(table.hi[:, r], x)
        mine, theirs = copy.deepcopy(table), copy.deepcopy(table)
        kept = adapt.separate(mine, sig, window, cfg, r, 0.1, keep_lo, keep_hi)
        assert kept == _separate_reference(theirs, sig, window, cfg, r, 0.1, keep_lo, keep_hi)
        for a, b in zip(_bounds(mine, r), _bounds(theirs, r), strict=True):
            assert np.array_equal(a, b)
        cuts += not np.array_equal(mine.lo[:, r], table.lo[:, r]) or not np.array_equal(
            mine.hi[:, r], table.hi[:, r]
        )
    assert cuts > 10  # the cases do make cuts


@pytest.mark.parametrize("seed", range(6))
def test_reduction_chooses_as_its_whole_window_definition_does(seed):
    rng = np.random.default_rng(100 + seed)
    for _ in range(150):
        table, sig, window, cfg, r = _case(rng)
        assert adapt.choose_reduction(table, sig, window, cfg, r, 0.1) == (
            _choose_reduction_reference(table, sig, window, cfg, r, 0.1)
        )


@pytest.mark.parametrize("capacity", [1, 96, 2000])
def test_the_distances_over_the_live_rows_equal_the_whole_buffers(capacity):
    rng = np.random.default_rng(capacity)
    m = 12
    table = AgentTable(m, capacity)
    for n in range(1, 300):
        centre = rng.random(m)
        table.add(0.0, 0.5, centre - 0.1, centre + 0.1, np.zeros(m), np.zeros(m))
        if n % 37:
            continue
        x0, weight = rng.random(m), rng.random(m)
        whole = (
            weight
            * weight
            @ np.maximum(np.maximum(table.lo - x0[:, None], x0[:, None] - table.hi), 0.0) ** 2
        )
        assert np.array_equal(table.distance(x0, weight), whole[:n])

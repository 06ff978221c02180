"""The learner's row-wise reads of the window (``adapt.separate``, ``adapt.choose_reduction``)
and the fallback's distances give exactly what their whole-window and whole-buffer
definitions give: the definitions are kept here as references and both run on the same
random tables, windows with absent signals (NaN) and tied values included."""

import copy

import numpy as np
import pytest

from alex_agent import adapt
from alex_agent.agents import AgentTable
from alex_agent.config import AlexConfig
from alex_agent.signals import SignalTable
from alex_agent.window import DemoWindow, inside


# -- the definitions, over whole copies of the window (the evidence counted and the
# conflicts found afresh; the choice among them is the learner's own) --------------------
def _choose_reduction_reference(
    agents: AgentTable, sig: SignalTable, window: DemoWindow, cfg: AlexConfig, r: int, tol: float
) -> tuple[int, str]:
    present, cut = adapt.reduction_cuts(agents, sig, cfg, r)
    p = present.size
    wx, wp, wa = window.recent(cfg.demo_window)
    own = np.flatnonzero(np.abs(wa - agents.action[r]) <= tol)
    count = np.zeros(2 * p, np.intp)
    if own.size:
        own = own[inside(wx[own], wp[own], agents.lo[:, r], agents.hi[:, r])]
        if own.size:
            dx, dp = wx[np.ix_(own, present)], wp[np.ix_(own, present)]
            count[:p] = ((dx <= cut[:p]) | ~dp).sum(axis=0)
            count[p:] = ((dx >= cut[p:]) | ~dp).sum(axis=0)
    return adapt.pick_reduction(agents, sig, r, present, cut, count)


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
    """Every cut tests the whole window again, through ``inside``."""
    wx, wp, wa = window.recent(cfg.consistency_window)
    if wa.size == 0:
        return True
    same = np.abs(wa - agents.action[r]) <= tol
    saved = agents.row_bounds(r)
    lo, hi = agents.lo[:, r], agents.hi[:, r]  # views: the cuts write the table
    bounded = np.isfinite(lo) | np.isfinite(hi)
    other = ~same & wp[:, bounded].all(axis=1)
    ox, op = wx[other], wp[other]
    ex, ep = wx[same], wp[same]
    changed = False
    while (held := inside(ox, op, lo, hi)).any():
        kept = inside(ex, ep, lo, hi)
        if (
            adapt.cut_nearest_conflict(agents, sig, cfg, r, ox[held], ex[kept], keep_lo, keep_hi)
            is None
        ):
            agents.set_row_bounds(r, saved)
            return False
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

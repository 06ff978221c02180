"""The window's row filters give what the whole-window definition gives."""

import numpy as np
import pytest

from alex_agent.window import DemoWindow, inside, rows_inside, rows_within


def _window(rng: np.random.Generator, k: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    present = rng.random((k, m)) > 0.1
    x = np.where(present, rng.random((k, m)), np.nan)  # NaN exactly where absent
    return x, present


@pytest.mark.parametrize(("k", "m"), [(5, 3), (300, 8), (3000, 6), (2000, 32)])
def test_the_row_filters_equal_their_definitions(k, m):
    """Small cases check all signals at once; large ones go signal by signal first."""
    rng = np.random.default_rng(k + m)
    x, present = _window(rng, k, m)
    found = 0
    for _ in range(20):
        centre, half = rng.random(m), rng.uniform(0.3, 0.9, m)
        lo = np.where(rng.random(m) < 0.2, -np.inf, centre - half)
        hi = np.where(rng.random(m) < 0.2, np.inf, centre + half)
        signals = rng.permutation(np.flatnonzero(np.isfinite(lo) | np.isfinite(hi)))
        rows = np.flatnonzero(rng.random(k) < 0.7)
        box = inside(x[rows], present[rows], lo, hi)
        assert np.array_equal(rows_inside(x, rows, lo, hi, signals), rows[box])
        saw = present[rows][:, signals].all(axis=1)  # absent on a bounded signal: out
        within = rows_within(x, rows, lo, hi, signals)
        assert np.array_equal(within, rows[box & saw])
        found += within.size
    assert found > 0  # some rows are within: the filters are not checked on empty results


def test_the_window_keeps_nan_exactly_where_a_signal_was_absent():
    """The row filters read an absent signal as NaN, so the window stores NaN there,
    whatever value came with it."""
    window = DemoWindow(4, 2)
    window.push(np.array([0.5, 0.6]), np.array([True, False]), -1.0)
    x, present, _ = window.view()
    assert x[0, 0] == 0.5 and np.isnan(x[0, 1]) and present[0].tolist() == [True, False]

"""The window's row filters give what the whole-window definition gives."""

import numpy as np
import pytest

from alex_agent.window import inside, rows_inside, rows_within


def _window(rng: np.random.Generator, k: int, m: int) -> tuple[np.ndarray, np.ndarray]:
    present = rng.random((k, m)) > 0.1
    x = np.where(present, rng.random((k, m)), np.nan)  # NaN exactly where absent
    return x, present


@pytest.mark.parametrize(("k", "m"), [(5, 3), (300, 8), (2000, 32)])
def test_the_row_filters_equal_their_definitions(k, m):
    rng = np.random.default_rng(k + m)
    x, present = _window(rng, k, m)
    for _ in range(20):
        centre, half = rng.random(m), rng.uniform(0.2, 0.6, m)
        lo = np.where(rng.random(m) < 0.2, -np.inf, centre - half)
        hi = np.where(rng.random(m) < 0.2, np.inf, centre + half)
        signals = rng.permutation(np.flatnonzero(np.isfinite(lo) | np.isfinite(hi)))
        rows = np.flatnonzero(rng.random(k) < 0.7)
        box = inside(x[rows], present[rows], lo, hi)
        assert np.array_equal(rows_inside(x, rows, lo, hi, signals), rows[box])
        saw = present[rows][:, signals].all(axis=1)  # absent on a bounded signal: out
        assert np.array_equal(rows_within(x, rows, lo, hi, signals), rows[box & saw])

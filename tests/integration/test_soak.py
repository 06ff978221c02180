"""The soak at CI length (`python -m benchmarks.soak` runs 10 minutes): 50 signals at
100 Hz into three lock-step learners for 60 s."""

from __future__ import annotations

import pytest

from benchmarks import soak

pytestmark = pytest.mark.integration


def test_three_learners_hold_their_memory_and_their_ticks_under_50_signals_at_100_hz():
    report = soak.run(seconds=60, signals=50, hz=100.0)
    assert not any(report.checks.values()), report.checks
    first, last = report.readings[0], report.readings[-1]
    assert all(last.ticks[e] > first.ticks[e] + 1000 for e in soak.EFFECTORS)  # it ran
    assert all(last.agents[e] > 0 for e in soak.EFFECTORS)  # and they learnt

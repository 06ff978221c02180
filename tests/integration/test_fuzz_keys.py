"""Garbage on every key a real system listens on, and on the dashboard's API, at CI
size (`python -m benchmarks.fuzz_keys --per-key 10000` is the full run)."""

from __future__ import annotations

import pytest

from benchmarks import fuzz_keys

pytestmark = pytest.mark.integration


def test_every_key_survives_garbage_counts_it_and_keeps_it_from_the_learners():
    report = fuzz_keys.run(per_key=300, seed=33)
    failed = [fuzz_keys.row(k) for k in report.keys if not k.ok]
    assert not failed, "\n".join(failed)
    assert not any(report.checks.values()), report.checks
    assert len(report.keys) >= 30 and report.http["sent"] == 300
    # the rules were put to work: each kind of listener had rejections to count
    counted = {name for k in report.keys for name, (_lo, _hi, got) in k.counted.items() if got}
    assert {"alex-left-wheel", "left-wheel", "world", "tutor", "camera", "dashboard"} <= counted

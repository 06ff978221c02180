"""A short subset of the fault matrix (`make faults` is the whole one): a learner
killed, an effector frozen, the router restarted, in a real-time system."""

from __future__ import annotations

import pytest

from benchmarks import fault_matrix

pytestmark = pytest.mark.integration


def test_killed_frozen_and_restarted_services_come_back_by_themselves():
    faults = [("alex-left-wheel", "SIGKILL"), ("left-wheel", "SIGSTOP"), ("router", "restart")]
    trials = fault_matrix.run(faults, stop_s=4.0, recover_s=30.0)
    table = "\n".join(fault_matrix.row(t) for t in trials)
    assert [(t.service, t.fault) for t in trials] == faults, table
    for t in trials:
        assert t.back_s is not None and t.back_s < 15, table  # back, by itself
        assert not t.hand and t.steps_lost == 0, table
    killed, frozen, router = trials
    assert killed.noticed_s < 2 and killed.safe_s < 2, table  # the device let go of it
    assert frozen.world_silences >= 1, table  # the world held it at its safe default
    assert router.back_s < 10, table

"""The replica (benchmarks/paper_offline.py) nudges the episodes the config says, as the
runner does: demonstrations, the corrected runs of the stages given a rate, no trial."""

from __future__ import annotations

import pytest

from alex_agent.presets import DEFAULT_LEARNER, LEARNERS
from services.runner.paper import PaperConfig


@pytest.fixture(scope="module")
def replica():
    from benchmarks import paper_offline

    return paper_offline


def nudged_ticks(replica, world, cfg: PaperConfig, mode: str, stage: int) -> int:
    exp = replica.Experiment(cfg, LEARNERS[DEFAULT_LEARNER], {}, world=world,
                             progress=lambda *_: None)
    for s in range(stage + 1):
        exp.plug(s)
    log = exp.episode(3, mode, stage)
    assert log.ticks > 0
    return sum(t.nudging for t in log.truths)


def test_corrected_runs_are_nudged_in_the_stages_given_a_rate_and_trials_never(replica, world):
    cfg = PaperConfig(nudges=0.0, correction_nudges=(0.5, 0.0, 0.0, 0.0), trial_max_s=1.5,
                      demo_max_s=1.5)
    assert nudged_ticks(replica, world, cfg, "corrective", 0) > 0
    assert nudged_ticks(replica, world, cfg, "corrective", 1) == 0
    assert nudged_ticks(replica, world, cfg, "silent", 0) == 0
    assert nudged_ticks(replica, world, cfg, "demonstrate", 0) == 0
    both = PaperConfig(nudges=0.5, correction_nudges=0.0, trial_max_s=1.5, demo_max_s=1.5)
    assert nudged_ticks(replica, world, both, "demonstrate", 1) > 0
    assert nudged_ticks(replica, world, both, "corrective", 1) == 0

"""The in-process back end nudges the episodes the config says, as the bus run does:
demonstrations, the corrected runs of the stages given a rate, no trial."""

from __future__ import annotations

from services.runner.inprocess_backend import InProcessBackend
from services.runner.schedule import PaperConfig


def nudged_ticks(world, cfg: PaperConfig, mode: str, stage: int) -> int:
    backend = InProcessBackend(cfg, world=world)
    for s in range(stage + 1):
        backend.start_stage(s)
    episode = backend.run_episode(3, mode, stage)
    assert len(episode.truths) > 1
    return sum(t.nudging for t in episode.truths)


def test_corrected_runs_are_nudged_in_the_stages_given_a_rate_and_trials_never(world):
    cfg = PaperConfig(
        nudges=0.0, correction_nudges=(0.5, 0.0, 0.0, 0.0), trial_max_s=1.5, demo_max_s=1.5
    )
    assert nudged_ticks(world, cfg, "corrective", 0) > 0
    assert nudged_ticks(world, cfg, "corrective", 1) == 0
    assert nudged_ticks(world, cfg, "silent", 0) == 0
    assert nudged_ticks(world, cfg, "demonstrate", 0) == 0
    both = PaperConfig(nudges=0.5, correction_nudges=0.0, trial_max_s=1.5, demo_max_s=1.5)
    assert nudged_ticks(world, both, "demonstrate", 1) > 0
    assert nudged_ticks(world, both, "corrective", 1) == 0

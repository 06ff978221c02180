"""A reduced paper experiment over the bus, asserting the paper's qualitative pattern."""

from __future__ import annotations

import dataclasses
import math

import pytest

from alex_agent.config import AlexConfig
from alex_agent.learner import Alex
from alex_agent.presets import DEFAULT_LEARNER, LEARNERS
from alex_platform.settings import free_port
from services.runner.bus_backend import run_paper
from services.runner.report import deadline_line
from services.runner.results import PaperResults, clean_drive
from services.runner.schedule import PaperConfig
from services.world.layout import PLACES

pytestmark = pytest.mark.e2e
LEARNER = dataclasses.replace(LEARNERS[DEFAULT_LEARNER], initial_capacity=96)


@pytest.fixture(scope="module")
def outcome(tmp_path_factory):
    out = tmp_path_factory.mktemp("paper")
    # the default learner but for its preallocation (no behaviour), so the test can check
    # that the experiment's config reached the ALEX services
    cfg = PaperConfig(demos=3, corrections=2, trial_seeds=(1000, 1001, 1002, 1003), learner=LEARNER)
    results = run_paper(cfg, out, free_port(), progress=print)
    return results, out


def test_four_stages_in_one_continuous_system(outcome):
    results, _ = outcome
    assert [s.stage for s in results.stages] == ["1a", "1b", "2", "3"]
    assert all(s.pids_unchanged for s in results.stages)
    assert "encoders" not in results.stages[0].devices
    assert {"camera", "door"} <= set(results.stages[3].devices)
    assert set(results.stages[3].agents) == {"left-wheel", "right-wheel", "door"}
    for earlier, later in zip(results.stages, results.stages[1:], strict=False):
        for effector, count in earlier.agents.items():
            assert later.agents[effector] > 0 and count > 0  # agents kept, never reset to 0


def test_the_paper_pattern(outcome):
    results, _ = outcome
    one_a, one_b, two, three = results.stages
    assert one_a.overlapping_pairs > 0, "stage 1a must show overlapping agents"
    # distance alone cannot tell situations apart; adding sensors resolves some of it. With
    # so few demonstrations 1b and 2 overlap, so only the drop from 1a is asserted (the
    # rates measured: docs/experiment-log.md)
    assert one_a.inconsistent_rate >= 0.9
    assert one_a.inconsistent_rate > max(one_b.inconsistent_rate, two.inconsistent_rate)
    assert one_a.success_rate == one_b.success_rate == two.success_rate == 0.0  # door shut
    # the door motor makes the task possible: the tutor, relayed through the learners,
    # completes every stage-3 demonstration and none before. (How often the learners
    # complete it alone is what the experiment measures; 4 trials are too few to assert.)
    assert [s.demonstrations_complete for s in results.stages] == [0, 0, 0, three.demonstrations]
    assert three.door_reached_rate >= three.success_rate


def test_outputs_are_written(outcome):
    results, out = outcome
    loaded = PaperResults.model_validate_json((out / "results.json").read_text())
    assert loaded.model_dump() == results.model_dump()
    report = (out / "report.md").read_text()
    assert "| 1a |" in report and "| 3 |" in report
    # whether any learner acted at a deadline, from the learners' own stats
    assert {r.effector for r in results.stages[-1].learners} == {
        "left-wheel",
        "right-wheel",
        "door",
    }
    assert deadline_line(results) in report
    # every trial carries the tutor's own detour on its seed, and the report splits by it
    assert all(t.tutor_detour_s is not None for s in results.stages for t in s.trials)
    assert "## Where the tutor detours" in report
    assert "- **3**: " in report
    # and the run against the pattern the paper's stages should show (4 trials: stage 3's
    # check of at least 10 trial seeds is never shown)
    assert "## Against the expected pattern" in report
    assert (
        "| 3 | the task completed (rover in B, door closed) in at least 80% of at least 10 "
        "trial seeds |"
        in report
        and "stage 3 at " in report
    )
    # and where each trial ended: a complete one in B, the locked door shut before stage 3;
    # the report lists where the trials that missed stage 3's task ended
    trials = [t for s in results.stages for t in s.trials]
    assert all(t.end_place in PLACES for t in trials)
    assert all(t.end_place == "area B" for t in trials if t.complete)
    assert all(t.door_max_opening < 0.01 for s in results.stages[:3] for t in s.trials)
    # how far each trial drove: at least the straight line from its start to its end
    assert all(t.path_length >= math.dist(t.trajectory[0], t.trajectory[-1]) - 1e-3 for t in trials)
    for s in results.stages:  # the stage's rate is its trials' (4 trials: exact quarters)
        assert (
            s.clean_drive_rate
            == sum(clean_drive(t.collisions, t.path_length) for t in s.trials) / 4
        )
        assert s.clean_drive_rate <= s.collision_free_rate
    assert ("## How far the collision-free trials drove" in report) == any(
        t.collisions == 0 for t in trials
    )
    failed = sum(not t.complete for t in results.stages[3].trials)
    assert (f"- **3**: {failed} of 4 trials failed: " in report) == (failed > 0)
    # the experiment's learner config reached every ALEX service (their stores keep it)
    for effector in ("left-wheel", "right-wheel", "door"):
        config = Alex.load(out / "stores" / f"{effector}.sqlite").config
        assert config == LEARNER
    assert loaded.learner == "separating with initial_capacity=96"
    assert AlexConfig.from_dict(loaded.learner_config) == LEARNER
    assert "Learners: separating with initial_capacity=96." in report
    for name in (
        "trajectories-1a.png",
        "trajectories-3.png",
        "fig8-overlap-1a.png",
        "relevance-left-wheel.png",
    ):
        assert (out / name).stat().st_size > 1000, name

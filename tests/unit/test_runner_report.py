"""The report's split of trials by what the tutor alone does on the same seed."""

from __future__ import annotations

from services.runner.report import by_detour, detour_line
from services.runner.results import Stage, Trial
from services.tutor.offline import DETOUR_S


def trial(seed: int, detour_s: float | None, complete: bool, door: bool) -> Trial:
    return Trial(seed=seed, complete=complete, door_reached=door, collisions=0, sim_time=9.0,
                 tutor_time=8.0, tutor_detour_s=detour_s, valid_rate=0.8,
                 end="complete" if complete else "stuck")


TRIALS = [trial(1, 0.0, True, True), trial(2, DETOUR_S - 0.05, False, True),
          trial(3, DETOUR_S, False, False), trial(4, 6.0, True, True),
          trial(5, None, True, True)]


def test_seeds_split_at_the_detour_threshold_and_unknown_ones_are_left_out():
    straight, detour = by_detour(TRIALS)
    assert [t.seed for t in straight] == [1, 2]
    assert [t.seed for t in detour] == [3, 4]


def test_the_report_line_counts_each_group():
    line = detour_line(Stage.model_construct(stage="3", trials=TRIALS))
    assert line == ("- **3**: the tutor heads straight for the door on 2 seeds: success 1/2, "
                    "door reached 2/2; it needs 2 s or more of A* detour on 2 seeds: "
                    "success 1/2, door reached 1/2.")


def test_no_line_without_a_reference():
    assert detour_line(Stage.model_construct(stage="2", trials=[TRIALS[-1]])) is None

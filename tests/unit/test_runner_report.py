"""The report's lines on what limits a stage: the split of trials by what the tutor alone
does on the same seed, and where the failed trials ended."""

from __future__ import annotations

from services.runner.report import by_detour, detour_line, ending_line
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


def ended(seed: int, place: str | None, door_max: float | None, complete: bool = False) -> Trial:
    return trial(seed, 0.0, complete, True).model_copy(
        update={"end_place": place, "door_max_angle": door_max})


ENDED = [ended(1, "at a jamb", 1.5), ended(2, "in the doorway", 1.57),
         ended(3, "at a jamb", 0.3), ended(4, "area A", 0.0), ended(5, "area B", 1.5, True),
         ended(6, None, None)]


def test_failed_trials_counted_by_place_in_the_arena_order_with_the_door():
    stage = Stage.model_construct(stage="3", trials=ENDED, agents={"door": 4})
    assert ending_line(stage) == ("- **3**: 4 of 5 trials failed: 1 area A, 2 at a jamb, "
                                  "1 in the doorway; the door had opened at least halfway "
                                  "in 2 of them.")


def test_without_a_door_learner_the_goal_is_the_door_and_no_line_when_all_reach_it():
    missed = ended(7, "area A", 0.0).model_copy(update={"door_reached": False})
    stage = Stage.model_construct(stage="2", trials=[*ENDED[:2], missed],
                                  agents={"left-wheel": 3})
    assert ending_line(stage) == "- **2**: 1 of 3 trials did not reach the door: 1 area A."
    assert ending_line(Stage.model_construct(stage="2", trials=ENDED[:2], agents={})) is None
    done = Stage.model_construct(stage="3", trials=[ENDED[4]], agents={"door": 1})
    assert ending_line(done) is None

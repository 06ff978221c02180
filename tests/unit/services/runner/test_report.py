"""The report's lines on what limits a stage: the split of trials by what the tutor alone
does on the same seed, where the failed trials ended and how far the collision-free ones
drove; and the table's collision-free driving column."""

from __future__ import annotations

import pytest

from services.runner.failure_analysis import by_detour, detour_line, driving_line, ending_line
from services.runner.report import deadline_line, header, table
from services.runner.results import (
    CLEAN_DRIVE_M,
    LearnerReport,
    PaperResults,
    Stage,
    Trial,
    clean_drive,
)
from services.tutor.reference_run import DETOUR_S


def trial(seed: int, detour_s: float | None, complete: bool, door: bool) -> Trial:
    return Trial(
        seed=seed,
        complete=complete,
        door_reached=door,
        collisions=0,
        sim_time=9.0,
        tutor_time=8.0,
        tutor_detour_s=detour_s,
        valid_rate=0.8,
        end="complete" if complete else "stuck",
    )


TRIALS = [
    trial(1, 0.0, True, True),
    trial(2, DETOUR_S - 0.05, False, True),
    trial(3, DETOUR_S, False, False),
    trial(4, 6.0, True, True),
    trial(5, None, True, True),
]


def test_seeds_split_at_the_detour_threshold_and_unknown_ones_are_left_out():
    straight, detour = by_detour(TRIALS)
    assert [t.seed for t in straight] == [1, 2]
    assert [t.seed for t in detour] == [3, 4]


def test_the_report_line_counts_each_group():
    line = detour_line(Stage.model_construct(stage="3", trials=TRIALS))
    assert line == (
        "- **3**: the tutor heads straight for the door on 2 seeds: success 1/2, "
        "door reached 2/2; it needs 2 s or more of A* detour on 2 seeds: "
        "success 1/2, door reached 1/2."
    )


def test_no_line_without_a_reference():
    assert detour_line(Stage.model_construct(stage="2", trials=[TRIALS[-1]])) is None


def ended(seed: int, place: str | None, door_max: float | None, complete: bool = False) -> Trial:
    return trial(seed, 0.0, complete, True).model_copy(
        update={"end_place": place, "door_max_opening": door_max}
    )


ENDED = [
    ended(1, "at a jamb", 0.6),
    ended(2, "in the doorway", 0.62),
    ended(3, "at a jamb", 0.1),
    ended(4, "area A", 0.0),
    ended(5, "area B", 0.6, True),
    ended(6, None, None),
]


def test_failed_trials_counted_by_place_in_the_arena_order_with_the_door():
    stage = Stage.model_construct(stage="3", trials=ENDED, agents={"door": 4})
    assert ending_line(stage) == (
        "- **3**: 4 of 5 trials failed: 1 area A, 2 at a jamb, "
        "1 in the doorway; the door had opened at least halfway "
        "in 2 of them."
    )


def test_without_a_door_learner_the_goal_is_the_door_and_no_line_when_all_reach_it():
    missed = ended(7, "area A", 0.0).model_copy(update={"door_reached": False})
    stage = Stage.model_construct(stage="2", trials=[*ENDED[:2], missed], agents={"left-wheel": 3})
    assert ending_line(stage) == "- **2**: 1 of 3 trials did not reach the door: 1 area A."
    assert ending_line(Stage.model_construct(stage="2", trials=ENDED[:2], agents={})) is None
    done = Stage.model_construct(stage="3", trials=[ENDED[4]], agents={"door": 1})
    assert ending_line(done) is None


def test_collision_free_driving_needs_a_metre_driven_without_touching_anything():
    still = trial(1, 0.0, False, False).model_copy(update={"path_length": 0.02})
    drove = still.model_copy(update={"path_length": CLEAN_DRIVE_M})
    hit = drove.model_copy(update={"collisions": 1})
    unknown = trial(2, 0.0, False, False)
    assert [clean_drive(t.collisions, t.path_length) for t in (still, drove, hit, unknown)] == [
        False,
        True,
        False,
        False,
    ]


def test_the_table_shows_collision_free_driving_beside_collision_free():
    def stage(driving):
        return Stage.model_construct(
            stage="1b",
            added=["encoders"],
            agents={"left-wheel": 3, "right-wheel": 2},
            success_rate=0.0,
            door_reached_rate=0.0,
            collision_free_rate=0.9,
            clean_drive_rate=driving,
            time_vs_tutor=None,
            inconsistent_rate=0.5,
            overlapping_pairs=4,
            most_relevant=[("distance/range", 0.4)],
        )

    rows = table(PaperResults.model_construct(stages=[stage(0.1), stage(None)])).splitlines()
    columns = [c.strip() for c in rows[0].split("|")]
    at = columns.index("drove 1 m collision-free")
    assert columns[at - 1] == "collision-free"
    assert [r.split("|")[at].strip() for r in rows[2:]] == ["10%", "-"]
    assert [r.split("|")[at - 1].strip() for r in rows[2:]] == ["90%", "90%"]


def test_the_driving_line_counts_collision_free_trials_and_how_far_they_drove():
    def run(seed, path, hits=0):
        return trial(seed, 0.0, False, False).model_copy(
            update={"path_length": path, "collisions": hits}
        )

    trials = [
        run(1, 0.2),
        run(2, 0.9),
        run(3, 2.5),
        run(4, 3.0, hits=1),
        trial(5, 0.0, False, False),
    ]  # no recorded length: left out
    line = driving_line(Stage.model_construct(stage="1b", trials=trials))
    assert line == (
        "- **1b**: 3 of 4 trials touched nothing; 1 of them drove 1 m or more "
        "(the others 0.20-0.90 m)."
    )
    every = driving_line(Stage.model_construct(stage="2", trials=[run(1, 1.5)]))
    assert every == "- **2**: 1 of 1 trials touched nothing; 1 of them drove 1 m or more."
    alike = driving_line(Stage.model_construct(stage="3", trials=[run(1, 0.221), run(2, 0.224)]))
    assert alike.endswith("0 of them drove 1 m or more (the others 0.22 m).")
    # just short of the threshold never reads as if it had reached it
    short = driving_line(Stage.model_construct(stage="1b", trials=[run(1, CLEAN_DRIVE_M - 0.001)]))
    assert short.endswith("0 of them drove 1 m or more (the others 0.99 m).")
    assert driving_line(Stage.model_construct(stage="1a", trials=[run(1, 2.0, hits=2)])) is None


def test_the_report_names_the_sensor_and_the_nudges_and_old_results_read_as_before_them():
    record = {
        "code_version": "abc",
        "demo_seeds": [],
        "correction_seeds": [],
        "trial_seeds": [1000],
        "stages": [],
        "ticks_per_s": 100.0,
        "wall_s": 10.0,
    }
    old = PaperResults.model_validate(record)  # written before the beam existed
    assert old.distance_beam == (0.0, 1)
    assert header(old).endswith(
        "Distance sensor: one thin ray. Obstacles: grey, which the "
        "camera does not see. Demonstrations without nudges. "
        "Corrected runs without nudges."
    )
    # (grey: before yellow became the default; no nudges: before they existed)
    beam = PaperResults.model_validate(
        {
            **record,
            "distance_beam": [20.0, 5],
            "obstacles": "yellow",
            "nudges": 0.05,
            "correction_nudges": [0.1, 0.2, 0.0, 0.0],
        }
    )
    assert header(beam).endswith(
        "Distance sensor: the nearest of 5 rays over +-20 degrees. "
        "Obstacles: yellow, seen by the camera. Demonstrations "
        "nudged: a nudge starts at a chance of 0.05 per tick. "
        "Corrected runs nudged: stage 1a at 0.1, stage 1b at 0.2."
    )
    every = PaperResults.model_validate({**record, "correction_nudges": [0.05] * 4})
    assert header(every).endswith("Corrected runs nudged in every stage at 0.05.")
    late = PaperResults.model_validate({**record, "correction_nudges": [0.0, 0.0, 0.0, 0.1]})
    assert header(late).endswith("Corrected runs nudged: stage 3 at 0.1.")


def test_a_trial_of_the_hinged_door_is_refused_saying_why():
    from pydantic import ValidationError

    record = {
        "seed": 1,
        "complete": False,
        "door_reached": True,
        "collisions": 0,
        "sim_time": 4.0,
        "tutor_time": None,
        "valid_rate": None,
        "end": "stuck",
    }
    assert Trial.model_validate({**record, "door_max_opening": 0.6}).door_max_opening == 0.6
    with pytest.raises(ValidationError, match="when the door was hinged"):
        Trial.model_validate({**record, "door_max_angle": 1.5})


def learner(effector: str, late: int) -> LearnerReport:
    return LearnerReport(
        effector=effector,
        agents=3,
        demonstrations=9,
        agreements=4,
        agents_per_demonstration=0.33,
        overlapping_pairs=0,
        inconsistent_rate=0.5,
        most_relevant=[],
        least_relevant=[],
        late_ticks=late,
    )


def test_the_report_says_when_a_learner_acted_at_its_deadline():
    on_time = [learner("left-wheel", 0), learner("right-wheel", 0)]
    late = [learner("door", 2), learner("left-wheel", 0), learner("right-wheel", 5)]
    first = Stage.model_construct(stage="1a", learners=on_time)
    line = deadline_line(
        PaperResults.model_construct(
            stages=[first, Stage.model_construct(stage="3", learners=late)]
        )
    )
    assert line.startswith(
        "Ticks a learner acted on at its deadline, without every input: door 2, right-wheel 5."
    )
    assert "may not repeat figure for figure" in line
    # the last stage's counts are the run's (the learners persist from stage to stage)
    assert deadline_line(PaperResults.model_construct(stages=[first])).startswith(
        "Every learner acted on every tick with all its inputs"
    )


def test_results_written_before_late_ticks_were_recorded_read_as_none():
    old = learner("left-wheel", 0).model_dump()
    del old["late_ticks"]
    assert LearnerReport.model_validate(old).late_ticks == 0

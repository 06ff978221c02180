"""The report's check of a run against the pattern the paper's stages should show."""

from __future__ import annotations

from services.runner.expected_pattern import SHUT, pattern_checks, pattern_section, pattern_summary
from services.runner.results import PaperResults, Stage, Trial


def trials(n: int, opened: float | None = 0.0) -> list[Trial]:
    return [
        Trial(
            seed=1000 + k,
            complete=False,
            door_reached=False,
            collisions=0,
            sim_time=9.0,
            tutor_time=8.0,
            valid_rate=0.5,
            end="stuck",
            door_max_opening=opened,
        )
        for k in range(n)
    ]


def stage(
    name: str,
    n: int = 10,
    *,
    success=0.0,
    door=0.0,
    clean=0.0,
    driving=0.0,
    inconsistent=0.5,
    overlaps=0,
    opened=0.0,
) -> Stage:
    return Stage.model_construct(
        stage=name,
        trials=trials(n, opened),
        success_rate=success,
        door_reached_rate=door,
        collision_free_rate=clean,
        clean_drive_rate=driving,
        inconsistent_rate=inconsistent,
        overlapping_pairs=overlaps,
    )


def run(*stages: Stage) -> PaperResults:
    return PaperResults.model_construct(stages=list(stages))


def met(*stages: Stage) -> list[bool]:
    return [c.met for c in pattern_checks(run(*stages))]


THE_PAPER = run(
    stage("1a", inconsistent=0.9, overlaps=12),
    stage("1b", inconsistent=0.6, clean=0.7, driving=0.6, door=0.1),
    stage("2", door=0.8),
    stage("3", success=0.8, door=0.9),
)


def test_a_run_showing_the_paper_meets_every_check():
    checks = pattern_checks(THE_PAPER)
    assert [c.stage for c in checks] == ["1a", "1b", "1b", "2", "2", "3"]
    assert all(c.met for c in checks)
    assert checks[-1].measured == "8/10 (80%)"
    assert checks[-1].note == "the door reached in 9/10 (90%)"
    assert checks[1].measured == "6/10 (60%)"
    assert pattern_summary(THE_PAPER) == "expected pattern: 6 of 6 shown"
    section = pattern_section(THE_PAPER)
    assert section[1] == "## Against the expected pattern"
    assert "| 6/10 (60%); touched nothing in 7/10 (70%) | yes |" in section[8]
    assert sum(line.endswith("| yes |") for line in section) == 6
    assert not any(line.startswith("Not shown") for line in section)


def test_each_check_fails_on_its_own_shortfall():
    short = run(
        stage("1a", inconsistent=0.6, overlaps=12),  # not above 1b's
        stage("1b", inconsistent=0.6, clean=0.9, driving=0.5, door=0.3),
        stage("2", door=0.7, success=0.1),
        stage("3", success=0.7, door=1.0),
    )
    assert [c.met for c in pattern_checks(short)] == [False] * 6
    summary = pattern_summary(short)
    assert summary.startswith(
        "expected pattern: 0 of 6 shown; not shown: stage 1a at 0.60 "
        "against 0.60, 12 overlapping pairs; stage 1b at 5/10 (50%); "
        "stage 1b at 3/10 (30%)"
    )
    assert summary.endswith("stage 3 at 7/10 (70%)")  # the task, not the door (10/10)
    section = pattern_section(short)
    assert sum(line.endswith("| no |") for line in section) == 6
    assert section[-1].startswith("Not shown by this run: stage 1a at 0.60 against 0.60")


def test_the_thresholds_are_inclusive_where_the_issue_says_at_least_or_at_most():
    assert met(stage("1b", driving=0.5))[0] is False  # most: more than half
    assert met(stage("1b", driving=0.6))[0] is True
    assert met(stage("1b", door=0.2))[1] is True and met(stage("1b", door=0.3))[1] is False
    assert met(stage("2", door=0.8))[0] is True and met(stage("2", door=0.7))[0] is False
    assert met(stage("3", success=0.8)) == [True]
    assert met(stage("3", n=9, success=1.0)) == [False]  # at least 10 trial seeds


def test_a_clear_ambiguity_needs_overlapping_agents_and_a_rate_well_above_stage_1bs():
    flat = run(stage("1a", inconsistent=0.9, overlaps=0), stage("1b", inconsistent=0.5))
    assert not pattern_checks(flat)[0].met
    assert "stage 1a at 0.90 against 0.50, 0 overlapping pairs" in pattern_summary(flat)
    assert (
        met(stage("1a", inconsistent=0.9, overlaps=5), stage("1b", inconsistent=0.87))[0] is False
    )  # above, but not well above
    assert met(stage("1a", inconsistent=0.9, overlaps=5), stage("1b", inconsistent=0.8))[0]
    assert met(stage("1a", inconsistent=None, overlaps=5), stage("1b"))[0] is False


def test_stage_two_shows_a_shut_door_only_when_every_trial_kept_it_shut():
    assert met(stage("2", door=0.9, opened=SHUT)) == [True, True]
    opened = pattern_checks(run(stage("2", door=0.9, opened=0.3)))[1]
    assert opened.measured == "30.0 cm at most" and not opened.met
    unknown = pattern_checks(run(stage("2", door=0.9, opened=None)))[1]
    assert unknown.measured == "not recorded" and not unknown.met


def test_a_stage_without_trials_shows_nothing_and_a_partial_run_checks_what_it_has():
    assert met(stage("1b", n=0), stage("2", n=0), stage("3", n=0)) == [False] * 5
    few = run(stage("3", n=4, success=1.0))
    (check,) = pattern_checks(few)
    assert check.measured == "4/4 (100%)" and not check.met
    assert pattern_checks(run(stage("1a", inconsistent=0.9, overlaps=3))) == []
    assert pattern_section(run()) == []
    assert pattern_summary(run()) == "expected pattern: 0 of 0 shown"


def test_results_without_the_driving_rate_read_as_not_recorded_and_not_shown():
    check = pattern_checks(run(stage("1b", clean=0.9, driving=None)))[0]
    assert check.measured == "not recorded" and not check.met

"""The report's check of a run against the pattern the paper's stages should show."""

from __future__ import annotations

from services.runner.results import PaperResults, Stage, Trial
from services.runner.targets import pattern_checks, pattern_section, pattern_summary


def trials(n: int) -> list[Trial]:
    return [Trial(seed=1000 + k, complete=False, door_reached=False, collisions=0,
                  sim_time=9.0, tutor_time=8.0, valid_rate=0.5, end="stuck") for k in range(n)]


def stage(name: str, n: int = 10, *, success=0.0, door=0.0, clean=0.0, driving=0.0,
          inconsistent=0.5, overlaps=0) -> Stage:
    return Stage.model_construct(
        stage=name, trials=trials(n), success_rate=success, door_reached_rate=door,
        collision_free_rate=clean, collision_free_driving_rate=driving,
        inconsistent_rate=inconsistent, overlapping_pairs=overlaps)


def run(*stages: Stage) -> PaperResults:
    return PaperResults.model_construct(stages=list(stages))


THE_PAPER = run(stage("1a", inconsistent=0.9, overlaps=12),
                stage("1b", inconsistent=0.6, clean=0.7, driving=0.6, door=0.1),
                stage("2", door=0.8), stage("3", success=0.8, door=0.9))


def test_a_run_showing_the_paper_meets_every_check_at_its_threshold():
    checks = pattern_checks(THE_PAPER)
    assert [c.stage for c in checks] == ["1a", "1b", "1b", "2", "2", "3"]
    assert all(c.met for c in checks)
    assert checks[-1].measured == "8/10 (80%)"
    assert checks[1].measured == "6/10 (60%); touched nothing in 7/10 (70%)"
    assert pattern_summary(THE_PAPER) == "expected pattern: 6 of 6 shown"
    section = pattern_section(THE_PAPER)
    assert section[1] == "## Against the expected pattern"
    assert sum(line.endswith("| yes |") for line in section) == 6
    assert not any(line.startswith("Not shown") for line in section)


def test_each_check_fails_on_its_own_shortfall():
    short = run(stage("1a", inconsistent=0.6, overlaps=12),  # not above 1b's
                stage("1b", inconsistent=0.6, clean=0.9, driving=0.5, door=0.3),
                stage("2", door=0.7, success=0.1), stage("3", success=0.7))
    assert [c.met for c in pattern_checks(short)] == [False] * 6
    summary = pattern_summary(short)
    assert summary.startswith("expected pattern: 0 of 6 shown; not shown: stage 1a at 0.60 "
                              "against 0.60, stage 1b at 5/10 (50%), stage 1b at 3/10 (30%)")
    assert summary.endswith("stage 3 at 7/10 (70%)")
    section = pattern_section(short)
    assert sum(line.endswith("| no |") for line in section) == 6
    assert section[-1].startswith("Not shown by this run: stage 1a at 0.60 against 0.60")


def test_a_clear_ambiguity_needs_overlapping_agents_and_a_rate_well_above_stage_1bs():
    flat = run(stage("1a", inconsistent=0.9, overlaps=0), stage("1b", inconsistent=0.5))
    assert not pattern_checks(flat)[0].met
    close = run(stage("1a", inconsistent=0.9, overlaps=5), stage("1b", inconsistent=0.87))
    assert not pattern_checks(close)[0].met  # above, but not well above
    clear = run(stage("1a", inconsistent=0.9, overlaps=5), stage("1b", inconsistent=0.8))
    assert pattern_checks(clear)[0].met


def test_stage_three_needs_ten_trial_seeds_and_a_partial_run_checks_what_it_has():
    few = run(stage("3", n=4, success=1.0))
    (check,) = pattern_checks(few)
    assert check.measured == "4/4 (100%)" and not check.met
    assert pattern_checks(run(stage("1a", inconsistent=0.9, overlaps=3))) == []
    assert pattern_section(run()) == []
    assert pattern_summary(run()) == "expected pattern: 0 of 0 shown"


def test_results_without_the_driving_rate_read_as_not_recorded_and_not_shown():
    old = run(stage("1b", clean=0.9, driving=None))
    check = pattern_checks(old)[0]
    assert check.measured.startswith("not recorded") and not check.met

"""What the issue expects each stage to show (the paper's outcome, with its figures), and
whether a run shows it: the report's "Against the expected pattern" and the last line
`alex experiment paper` prints.

The issue gives 80 % and 10 trial seeds; "well above", "most" and "rarely" are its words,
read here as WELL_ABOVE, more than half and RARELY. One run is one teaching and its
trial seeds; a check it misses says what this run measured, not what the learner does
on average (`make validate`, README, Results)."""

from __future__ import annotations

from dataclasses import dataclass

from services.runner.results import CLEAN_DRIVE_M, PaperResults, Stage

AT_LEAST = 0.8  # stages 2 (the door reached) and 3 (the task): the share of trials
MIN_TRIALS = 10  # stage 3's share counts over at least this many trial seeds
RARELY = 0.2  # stage 1b: the door reached in at most this share of trials
WELL_ABOVE = 0.1  # stage 1a's inconsistent rate at least this much above stage 1b's
SHUT = 0.01  # m: a door that never opened further than this did not open


@dataclass(frozen=True)
class Check:
    stage: str
    expected: str
    measured: str  # the figure the check decides on
    met: bool
    note: str = ""  # more of what was measured, for the report's table


def _count(stage: Stage, rate: float | None) -> str:
    if rate is None:
        return "not recorded"
    n = len(stage.trials)
    return f"{round(rate * n)}/{n} ({rate:.0%})"


def _ambiguity(a: Stage, b: Stage) -> Check:
    expected = (
        f"a clear ambiguity: inconsistent-demonstration rate at least {WELL_ABOVE:g} "
        "above stage 1b's, and agents of different actions that overlap"
    )
    if a.inconsistent_rate is None or b.inconsistent_rate is None:
        return Check("1a", expected, "not recorded", False)
    return Check(
        "1a",
        expected,
        f"{a.inconsistent_rate:.2f} against {b.inconsistent_rate:.2f}, "
        f"{a.overlapping_pairs} overlapping pairs",
        a.inconsistent_rate >= b.inconsistent_rate + WELL_ABOVE - 1e-9 and a.overlapping_pairs > 0,
    )


def _door_shut(stage: Stage) -> Check:
    opened = [t.door_max_opening for t in stage.trials]
    expected = f"the door does not open (no trial opens it over {SHUT * 100:g} cm)"
    if not opened or any(o is None for o in opened):
        return Check(stage.stage, expected, "not recorded", False)
    return Check(
        stage.stage,
        expected,
        f"{max(opened) * 100:.1f} cm at most",
        max(opened) <= SHUT and stage.success_rate == 0.0,
        f"the task completed in {_count(stage, stage.success_rate)}",
    )


def pattern_checks(results: PaperResults) -> list[Check]:
    """One check per expectation of a stage the run has (a stage it lacks is left out;
    stage 1a's is checked only with stage 1b to compare against). A stage without trials
    shows none of its expectations."""
    by = {s.stage: s for s in results.stages}
    checks = []
    if "1a" in by and "1b" in by:
        checks.append(_ambiguity(by["1a"], by["1b"]))
    if "1b" in by:
        b = by["1b"]
        checks.append(
            Check(
                "1b",
                f"collision-free driving (at least {CLEAN_DRIVE_M:g} m touching nothing) in "
                "most trials",
                _count(b, b.clean_drive_rate),
                len(b.trials) > 0 and (b.clean_drive_rate or 0.0) > 0.5,
                f"touched nothing in {_count(b, b.collision_free_rate)}",
            )
        )
        checks.append(
            Check(
                "1b",
                f"the door rarely reached (in at most {RARELY:.0%} of trials)",
                _count(b, b.door_reached_rate),
                len(b.trials) > 0 and b.door_reached_rate <= RARELY,
            )
        )
    if "2" in by:
        two = by["2"]
        checks.append(
            Check(
                "2",
                f"the door reached in at least {AT_LEAST:.0%} of trials",
                _count(two, two.door_reached_rate),
                len(two.trials) > 0 and two.door_reached_rate >= AT_LEAST,
            )
        )
        checks.append(_door_shut(two))
    if "3" in by:
        three = by["3"]
        checks.append(
            Check(
                "3",
                f"the task completed (rover in B, door closed) in at least {AT_LEAST:.0%} "
                f"of at least {MIN_TRIALS} trial seeds",
                _count(three, three.success_rate),
                three.success_rate >= AT_LEAST and len(three.trials) >= MIN_TRIALS,
                f"the door reached in {_count(three, three.door_reached_rate)}",
            )
        )
    return checks


def pattern_section(results: PaperResults) -> list[str]:
    """The report's section: a table of the checks, and what a missed one means."""
    checks = pattern_checks(results)
    if not checks:
        return []
    lines = [
        "",
        "## Against the expected pattern",
        "",
        "What the paper's stages should show, with the issue's figures (80 %, 10 trial "
        f"seeds) and this project's reading of its words (well above: by {WELL_ABOVE:g}; "
        f"most: more than half; rarely: at most {RARELY:.0%}), against this run:",
        "",
        "| stage | expected | measured | shown |",
        "|---|---|---|---|",
    ]
    lines += [
        f"| {c.stage} | {c.expected} | {c.measured}{'; ' + c.note if c.note else ''} "
        f"| {'yes' if c.met else 'no'} |"
        for c in checks
    ]
    missed = [c for c in checks if not c.met]
    if missed:
        lines += [
            "",
            f"Not shown by this run: {'; '.join(_names(missed))}. One run is one "
            "teaching and its trial seeds; `make validate` runs 8 or 16 teachings "
            "(README, Results), and the sections below say where the trials fell short.",
        ]
    return lines


def pattern_summary(results: PaperResults) -> str:
    """One line for the end of a run's printout: which expectations it showed."""
    checks = pattern_checks(results)
    missed = [c for c in checks if not c.met]
    shown = len(checks) - len(missed)
    line = f"expected pattern: {shown} of {len(checks)} shown"
    return line + (f"; not shown: {'; '.join(_names(missed))}" if missed else "")


def _names(checks: list[Check]) -> list[str]:
    return [f"stage {c.stage} at {c.measured}" for c in checks]

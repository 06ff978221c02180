"""The report's sections on what limits a stage: how far its collision-free trials drove,
its trials split by what the tutor alone does on the same seed, and where the trials that
missed the stage's goal ended."""

from __future__ import annotations

import math
from collections import Counter
from collections.abc import Callable

from services.runner.results import CLEAN_DRIVE_M, PaperResults, Stage, Trial, clean_drive
from services.tutor.reference_run import DETOUR_S
from services.world.layout import DOOR_AXIS_OFF, DOOR_OPEN, JAMB_OFF, NEAR_WALL, PLACES


def by_detour(trials: list[Trial], threshold: float = DETOUR_S) -> tuple[list, list]:
    """Trials whose seed the tutor alone drives straight to the door (less than `threshold`
    s on its A* path), and those where it must detour; trials without a reference go in
    neither."""
    known = [t for t in trials if t.tutor_detour_s is not None]
    return (
        [t for t in known if t.tutor_detour_s < threshold],
        [t for t in known if t.tutor_detour_s >= threshold],
    )


def detour_line(stage: Stage) -> str | None:
    """One report line: the stage's outcome on straight-way seeds against detour seeds."""
    parts = []
    for group, label in zip(
        by_detour(stage.trials),
        (
            "the tutor heads straight for the door",
            f"it needs {DETOUR_S:.0f} s or more of A* detour",
        ),
        strict=True,
    ):
        if group:
            parts.append(
                f"{label} on {len(group)} seeds: success "
                f"{sum(t.complete for t in group)}/{len(group)}, door reached "
                f"{sum(t.door_reached for t in group)}/{len(group)}"
            )
    return f"- **{stage.stage}**: " + "; ".join(parts) + "." if parts else None


def ending_line(stage: Stage) -> str | None:
    """One report line: where the stage's trials that missed its goal ended (Layout.place).
    With a door learner the goal is the task (and the line says in how many of those the
    door had opened at least halfway); without one it is reaching the door, since those
    trials end there. Trials without a recorded place are left out."""
    with_door = "door" in stage.agents
    known = [t for t in stage.trials if t.end_place is not None]
    missed = [t for t in known if not (t.complete if with_door else t.door_reached)]
    if not missed:
        return None
    counts = Counter(t.end_place for t in missed)
    where = ", ".join(
        f"{counts[p]} {p}" for p in (*PLACES, *sorted(set(counts) - set(PLACES))) if counts[p]
    )
    what = "failed" if with_door else "did not reach the door"
    line = f"- **{stage.stage}**: {len(missed)} of {len(known)} trials {what}: {where}"
    if with_door:
        opened = sum((t.door_max_opening or 0.0) >= DOOR_OPEN / 2 for t in missed)
        line += f"; the door had opened at least halfway in {opened} of them"
    return line + "."


def driving_line(stage: Stage) -> str | None:
    """One report line: how many trials touched nothing, and how many of those drove at
    least CLEAN_DRIVE_M (the others turned on the spot or stood). Trials without a recorded
    length are left out; None when no trial was collision-free."""
    known = [t for t in stage.trials if t.path_length is not None]
    clean = [t for t in known if t.collisions == 0]
    if not clean:
        return None
    short = sorted(t.path_length for t in clean if not clean_drive(t.collisions, t.path_length))
    line = (
        f"- **{stage.stage}**: {len(clean)} of {len(known)} trials touched nothing; "
        f"{len(clean) - len(short)} of them drove {CLEAN_DRIVE_M:g} m or more"
    )
    if short:
        # rounded down: a length just short of CLEAN_DRIVE_M never prints as reaching it
        lo, hi = (f"{math.floor(v * 100) / 100:.2f}" for v in (short[0], short[-1]))
        line += f" (the others {lo} m)" if lo == hi else f" (the others {lo}-{hi} m)"
    return line + "."


def limits_section(
    results: PaperResults,
    line_of: Callable[[Stage], str | None],
    title: str,
    intro: str,
    stages: tuple[str, ...] = ("2", "3"),
) -> list[str]:
    """A report section of one line per stage in `stages` (`line_of`), or nothing when no
    stage has a line."""
    found = [line for s in results.stages if s.stage in stages if (line := line_of(s)) is not None]
    return ["", f"## {title}", "", intro, "", *found] if found else []


def limit_sections(results: PaperResults) -> list[str]:
    """The report's lines of the three sections above (a section without a line is left
    out)."""
    return [
        *limits_section(
            results,
            driving_line,
            "How far the collision-free trials drove",
            "A trial that touches nothing counts as collision-free, also when the rover turns "
            "on the spot or stands until the stuck rule ends it; the paper's stage 1b drives "
            f"without hitting obstacles. Collision-free driving is at least {CLEAN_DRIVE_M:g} m "
            "driven without a collision:",
            stages=("1a", "1b", "2", "3"),
        ),
        *limits_section(
            results,
            detour_line,
            "Where the tutor detours",
            "Where an obstacle blocks the straight way to the door (or the rover would meet "
            "the wall far off its centre line), the tutor follows its A* path on the obstacle "
            "map. The learners do not have the map: they see the obstacles only as the "
            "camera's largest yellow blob (grey obstacles not at all), and the tutor's "
            "detours are where they do worst. The trials, by what the tutor alone does on "
            "the same seed:",
        ),
        *limits_section(
            results,
            ending_line,
            "Where the trials that missed the stage's goal end",
            "Stage 2's goal is the door, stage 3's the task. Where each trial that missed it "
            f"left the rover (its centre): in area A, within {NEAR_WALL} m before the "
            f"dividing wall (before the door, at a jamb: {DOOR_AXIS_OFF}-{JAMB_OFF} m off "
            "the door's centre line, or along the wall), in the doorway, or in area B with "
            "the door not closed:",
        ),
    ]

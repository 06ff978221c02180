"""The experiment's outputs: results.json, report.md and the paper's figures as PNG."""

from __future__ import annotations

import json
import math
from collections import Counter
from collections.abc import Callable
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402

from alex_agent.models import Snapshot  # noqa: E402
from alex_agent.plots import plot_agent_bounds  # noqa: E402
from services.runner.paper import Inspection  # noqa: E402
from services.runner.results import (  # noqa: E402
    DRIVING_M,
    PaperResults,
    Stage,
    Trial,
    drove_clean,
)
from services.tutor.offline import DETOUR_S  # noqa: E402
from services.world.arena import generate_layout  # noqa: E402
from services.world.layout import (  # noqa: E402
    DOOR_AXIS_OFF,
    DOOR_OPEN,
    JAMB_OFF,
    NEAR_WALL,
    PLACES,
)
from services.world.topdown import draw_arena, draw_path  # noqa: E402

PAPER = {
    "1a": "fails; context agents of different actions overlap",
    "1b": "navigates without hitting obstacles, cannot find the door",
    "2": "reaches the door, cannot open it",
    "3": "success: rover in B, door closed behind it",
}
WHITE = ("camera/white_x", "camera/white_y")
OTHERS = ("camera/blue_x", "camera/blue_y", "camera/green_x", "camera/green_y")


def plot_trajectories(stage: Stage, path: Path) -> Path:
    n = len(stage.trials)
    cols = min(5, max(n, 1))
    rows = math.ceil(n / cols)
    fig, axes = plt.subplots(rows, cols, figsize=(3.2 * cols, 2.4 * rows + 0.5), squeeze=False)
    for ax in axes.flat:
        ax.set_axis_off()
    for ax, trial in zip(axes.flat, stage.trials, strict=False):
        draw_arena(ax, generate_layout(trial.seed))
        colour = "tab:green" if trial.complete else "tab:orange" if trial.door_reached else \
            "tab:red"
        draw_path(ax, trial.trajectory, colour, lw=1.6)
        detour = trial.tutor_detour_s is not None and trial.tutor_detour_s >= DETOUR_S
        drove = "" if trial.path_length is None else \
            f"\ndrove {trial.path_length:.1f} m, {trial.collisions} collisions"
        ax.set_title(f"seed {trial.seed}: {trial.end}" + (" (tutor detours)" if detour else "")
                     + drove, fontsize=8)
    fig.suptitle(f"stage {stage.stage}: autonomous trials (green complete, orange door "
                 f"reached, red neither); success {stage.success_rate:.0%}\n\"tutor "
                 f"detours\": the tutor alone follows its A* path for {DETOUR_S:.0f} s or more")
    fig.tight_layout()
    fig.savefig(path, dpi=90)
    plt.close(fig)
    return path


def plot_relevance_by_stage(results: PaperResults, inspections: dict[str, dict[str, Inspection]],
                            effector: str, path: Path) -> Path:
    stages = [s.stage for s in results.stages if effector in inspections.get(s.stage, {})]
    signals = sorted({k for s in stages for k in inspections[s][effector].relevance.scores})
    fig, ax = plt.subplots(figsize=(max(6, 0.6 * len(signals) + 2), 3.6))
    width = 0.8 / max(len(stages), 1)
    for k, name in enumerate(stages):
        scores = inspections[name][effector].relevance.scores
        xs = [i + k * width for i in range(len(signals))]
        ax.bar(xs, [scores.get(s, 0.0) for s in signals], width, label=f"stage {name}")
    ax.set_xticks([i + 0.4 - width / 2 for i in range(len(signals))], signals, rotation=45,
                  ha="right", fontsize=8)
    ax.set_ylim(0, 1)
    ax.set_ylabel("relevance")
    ax.set_title(f"{effector}: relevance of each signal, stage by stage")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def overlapping_pair(inspection: Inspection) -> tuple[int, int] | None:
    overlaps = inspection.ambiguities.ambiguities.overlaps
    return (overlaps[0].agent_a, overlaps[0].agent_b) if overlaps else None


def tight_white_agent(snapshot: Snapshot) -> int | None:
    """The most used agent bounding white_x and white_y most tightly (relative to span)."""
    spans = {s.id: s.span for s in snapshot.signals}
    best, best_key = None, None
    for agent in snapshot.agents:
        widths = []
        for sid in WHITE:
            bound = agent.bounds.get(sid)
            if bound is None or bound.lo is None or bound.hi is None or sid not in spans:
                break
            widths.append((bound.hi - bound.lo) / spans[sid])
        else:
            key = (sum(widths), -agent.times_valid)
            if agent.times_valid > 0 and (best_key is None or key < best_key):
                best, best_key = agent.id, key
    return best


def write_figures(results: PaperResults, inspections: dict[str, dict[str, Inspection]],
                  out: Path) -> list[Path]:
    figures = [plot_trajectories(s, out / f"trajectories-{s.stage}.png") for s in results.stages]
    for effector in ("left-wheel", "right-wheel"):  # the first wheel learner with an overlap
        first = inspections.get("1a", {}).get(effector)
        pair = overlapping_pair(first) if first else None
        if pair:
            figures.append(plot_agent_bounds(first.contexts.snapshot,
                                             out / "fig8-overlap-1a.png", agent_ids=list(pair)))
            break
    for stage in ("3", "2"):
        inspection = inspections.get(stage, {}).get("left-wheel")
        agent = tight_white_agent(inspection.contexts.snapshot) if inspection else None
        if agent is not None:
            figures.append(plot_agent_bounds(
                inspection.contexts.snapshot, out / f"fig11-camera-agent-{stage}.png",
                agent_ids=[agent], signals=[*WHITE, *OTHERS]))
            break
    for effector in ("left-wheel", "right-wheel"):
        figures.append(plot_relevance_by_stage(results, inspections, effector,
                                               out / f"relevance-{effector}.png"))
    return figures


def table(results: PaperResults) -> str:
    head = ("| stage | devices added | the paper | success | door reached | collision-free "
            "| drove 1 m collision-free | time vs tutor | agents L/R/door | inconsistent "
            "| overlaps | most relevant |\n"
            "|---|---|---|---|---|---|---|---|---|---|---|---|\n")
    rows = []
    for s in results.stages:
        agents = "/".join(str(s.agents.get(e, "-")) for e in ("left-wheel", "right-wheel",
                                                              "door"))
        ratio = f"{s.time_vs_tutor:.2f}x" if s.time_vs_tutor else "-"
        driving = "-" if s.collision_free_driving_rate is None \
            else f"{s.collision_free_driving_rate:.0%}"
        top = ", ".join(f"{n} {v:.2f}" for n, v in s.most_relevant[:2])
        rows.append(f"| {s.stage} | {', '.join(s.added)} | {PAPER[s.stage]} | "
                    f"{s.success_rate:.0%} | {s.door_reached_rate:.0%} | "
                    f"{s.collision_free_rate:.0%} | {driving} | {ratio} | {agents} | "
                    f"{s.inconsistent_rate:.2f} | {s.overlapping_pairs} | {top} |")
    return head + "\n".join(rows) + "\n"


def by_detour(trials: list[Trial], threshold: float = DETOUR_S) -> tuple[list, list]:
    """Trials whose seed the tutor alone drives straight to the door (less than `threshold`
    s on its A* path), and those where it must detour; trials without a reference go in
    neither."""
    known = [t for t in trials if t.tutor_detour_s is not None]
    return ([t for t in known if t.tutor_detour_s < threshold],
            [t for t in known if t.tutor_detour_s >= threshold])


def detour_line(stage: Stage) -> str | None:
    """One report line: the stage's outcome on straight-way seeds against detour seeds."""
    parts = []
    for group, label in zip(by_detour(stage.trials), (
            "the tutor heads straight for the door", f"it needs {DETOUR_S:.0f} s or more "
            "of A* detour"), strict=True):
        if group:
            parts.append(f"{label} on {len(group)} seeds: success "
                         f"{sum(t.complete for t in group)}/{len(group)}, door reached "
                         f"{sum(t.door_reached for t in group)}/{len(group)}")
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
    where = ", ".join(f"{counts[p]} {p}" for p in (*PLACES, *sorted(set(counts) - set(PLACES)))
                      if counts[p])
    what = "failed" if with_door else "did not reach the door"
    line = f"- **{stage.stage}**: {len(missed)} of {len(known)} trials {what}: {where}"
    if with_door:
        opened = sum((t.door_max_angle or 0.0) >= DOOR_OPEN / 2 for t in missed)
        line += f"; the door had opened at least halfway in {opened} of them"
    return line + "."


def driving_line(stage: Stage) -> str | None:
    """One report line: how many trials touched nothing, and how many of those drove at
    least DRIVING_M (the others turned on the spot or stood). Trials without a recorded
    length are left out; None when no trial was collision-free."""
    known = [t for t in stage.trials if t.path_length is not None]
    clean = [t for t in known if t.collisions == 0]
    if not clean:
        return None
    short = sorted(t.path_length for t in clean if not drove_clean(t))
    line = (f"- **{stage.stage}**: {len(clean)} of {len(known)} trials touched nothing; "
            f"{len(clean) - len(short)} of them drove {DRIVING_M:g} m or more")
    if short:
        lo, hi = f"{short[0]:.1f}", f"{short[-1]:.1f}"
        line += f" (the others {lo} m)" if lo == hi else f" (the others {lo}-{hi} m)"
    return line + "."


def limits_section(results: PaperResults, line_of: Callable[[Stage], str | None],
                   title: str, intro: str, stages: tuple[str, ...] = ("2", "3")) -> list[str]:
    """A report section of one line per stage in `stages` (`line_of`), or nothing when no
    stage has a line."""
    found = [line for s in results.stages if s.stage in stages
             if (line := line_of(s)) is not None]
    return ["", f"## {title}", "", intro, "", *found] if found else []


def write_outputs(results: PaperResults, inspections: dict[str, dict[str, Inspection]],
                  out: Path) -> None:
    (out / "results.json").write_text(results.model_dump_json(indent=2) + "\n")
    for stage, by_learner in inspections.items():
        for effector, inspection in by_learner.items():
            path = out / "inspection" / f"{stage}-{effector}-contexts.json"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(inspection.contexts.model_dump_json() + "\n")
    figures = write_figures(results, inspections, out)
    lines = [
        "# The paper's experiment, reproduced", "",
        f"Code {results.code_version}; {len(results.trial_seeds)} hold-out trial seeds "
        f"{results.trial_seeds}; {results.wall_s:.0f} s wall, {results.ticks_per_s:.0f} "
        "lock-step ticks/s.", "",
        table(results),
        "Success: rover in area B and the door closed. Trials run with the tutor silent, on "
        "seeds never used for demonstrations or corrections.", "",
        "## Stages", "",
    ]
    for s in results.stages:
        lines.append(f"- **{s.stage}** ({', '.join(s.devices)}): {s.demonstrations} "
                     f"demonstrations, {s.corrected_runs} corrected runs ({s.takeovers} "
                     f"takeovers), {s.demonstrated_ticks} demonstrated ticks; trial ends: "
                     + ", ".join(f"{t.seed} {t.end}" for t in s.trials)
                     + f"; least relevant: {', '.join(n for n, _ in s.least_relevant)}; "
                     f"PIDs of earlier services unchanged: {s.pids_unchanged}.")
    lines += limits_section(
        results, driving_line, "How far the collision-free trials drove",
        "A trial that touches nothing counts as collision-free, also when the rover turns on "
        "the spot or stands until the stuck rule ends it; the paper's stage 1b drives "
        f"without hitting obstacles. Collision-free driving is at least {DRIVING_M:g} m "
        "driven without a collision:", stages=("1a", "1b", "2", "3"))
    lines += limits_section(
        results, detour_line, "Where the tutor's way is hidden from the learners",
        "Where an obstacle blocks the straight way to the door (or the rover would meet the "
        "wall far off its centre line), the tutor follows its A* path on the obstacle map, "
        "which the learners do not sense: nothing they perceive tells that detour apart "
        "from searching for the door. The trials, by what the tutor alone does on the same "
        "seed:")
    lines += limits_section(
        results, ending_line, "Where the trials that missed the stage's goal end",
        "Stage 2's goal is the door, stage 3's the task. Where each trial that missed it "
        f"left the rover (its centre): in area A, within {NEAR_WALL} m before the dividing "
        f"wall (before the door, at a jamb: {DOOR_AXIS_OFF}-{JAMB_OFF} m off the door's "
        "centre line, or along the wall), in the doorway, or in area B with the door not "
        "closed:")
    lines += ["", "## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    json.loads((out / "results.json").read_text())  # what we wrote must read back

"""The experiment's outputs: results.json, report.md and the paper's figures as PNG."""

from __future__ import annotations

import json
import math
from pathlib import Path

from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure

from schemas.learner import Snapshot
from services.runner.agent_plots import plot_agent_bounds
from services.runner.engine import Inspection
from services.runner.expected_pattern import pattern_section
from services.runner.failure_analysis import limit_sections
from services.runner.results import CLEAN_DRIVE_M, PaperResults, Stage
from services.runner.schedule import STAGES
from services.tutor.reference_run import DETOUR_S
from services.world.arena import generate_layout
from services.world.topdown import draw_arena, draw_path

PAPER = {
    "1a": "fails; context agents of different actions overlap",
    "1b": "navigates without hitting obstacles, cannot find the door",
    "2": "reaches the door, cannot open it",
    "3": "success: rover in B, door closed behind it",
}
WHITE = ("camera/white_x", "camera/white_y")
OTHERS = ("camera/blue_x", "camera/blue_y", "camera/green_x", "camera/green_y")


def plot_trajectories(stage: Stage, path: Path, obstacles: str) -> Path:
    n = len(stage.trials)
    cols = min(5, max(n, 1))
    rows = math.ceil(n / cols)
    fig = Figure(figsize=(3.2 * cols, 2.6 * rows + 0.6), layout="constrained")
    FigureCanvasAgg(fig)
    axes = fig.subplots(rows, cols, squeeze=False)
    for ax in axes.flat:
        ax.set_axis_off()
    for ax, trial in zip(axes.flat, stage.trials, strict=False):
        draw_arena(ax, generate_layout(trial.seed), obstacles=obstacles)
        colour = (
            "tab:green" if trial.complete else "tab:orange" if trial.door_reached else "tab:red"
        )
        draw_path(ax, trial.trajectory, colour, lw=1.6)
        detour = trial.tutor_detour_s is not None and trial.tutor_detour_s >= DETOUR_S
        hits = f"{trial.collisions} collision" + ("" if trial.collisions == 1 else "s")
        drove = (
            ""
            if trial.path_length is None
            else f"\ndrove {math.floor(trial.path_length * 100) / 100:.2f} m, {hits}"
        )
        ax.set_title(
            f"seed {trial.seed}: {trial.end}" + (" (tutor detours)" if detour else "") + drove,
            fontsize=8,
        )
    fig.suptitle(
        f"stage {stage.stage}: autonomous trials (green complete, orange door "
        f'reached, red neither); success {stage.success_rate:.0%}\n"tutor '
        f'detours": the tutor alone follows its A* path for {DETOUR_S:.0f} s or more'
    )
    fig.savefig(path, dpi=90)
    return path


def plot_relevance_by_stage(
    results: PaperResults, inspections: dict[str, dict[str, Inspection]], effector: str, path: Path
) -> Path:
    stages = [s.stage for s in results.stages if effector in inspections.get(s.stage, {})]
    signals = sorted({k for s in stages for k in inspections[s][effector].relevance.scores})
    fig = Figure(figsize=(max(6, 0.6 * len(signals) + 2), 3.6))
    FigureCanvasAgg(fig)
    ax = fig.subplots()
    width = 0.8 / max(len(stages), 1)
    for k, name in enumerate(stages):
        scores = inspections[name][effector].relevance.scores
        xs = [i + k * width for i in range(len(signals))]
        ax.bar(xs, [scores.get(s, 0.0) for s in signals], width, label=f"stage {name}")
    ax.set_xticks(
        [i + 0.4 - width / 2 for i in range(len(signals))],
        signals,
        rotation=45,
        ha="right",
        fontsize=8,
    )
    ax.set_ylim(0, 1)
    ax.set_ylabel("relevance")
    ax.set_title(f"{effector}: relevance of each signal, stage by stage")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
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


def write_figures(
    results: PaperResults, inspections: dict[str, dict[str, Inspection]], out: Path
) -> list[Path]:
    figures = [
        plot_trajectories(s, out / f"trajectories-{s.stage}.png", results.obstacles)
        for s in results.stages
    ]
    for effector in ("left-wheel", "right-wheel"):  # the first wheel learner with an overlap
        first = inspections.get("1a", {}).get(effector)
        pair = overlapping_pair(first) if first else None
        if pair:
            figures.append(
                plot_agent_bounds(
                    first.contexts.snapshot, out / "fig8-overlap-1a.png", agent_ids=list(pair)
                )
            )
            break
    for stage in ("3", "2"):
        inspection = inspections.get(stage, {}).get("left-wheel")
        agent = tight_white_agent(inspection.contexts.snapshot) if inspection else None
        if agent is not None:
            figures.append(
                plot_agent_bounds(
                    inspection.contexts.snapshot,
                    out / f"fig11-camera-agent-{stage}.png",
                    agent_ids=[agent],
                    signals=[*WHITE, *OTHERS],
                )
            )
            break
    for effector in ("left-wheel", "right-wheel"):
        figures.append(
            plot_relevance_by_stage(
                results, inspections, effector, out / f"relevance-{effector}.png"
            )
        )
    return figures


def table(results: PaperResults) -> str:
    head = (
        "| stage | devices added | the paper | success | door reached | collision-free "
        f"| drove {CLEAN_DRIVE_M:g} m collision-free | time vs tutor | agents L/R/door "
        "| inconsistent | overlaps | most relevant |\n"
        "|---|---|---|---|---|---|---|---|---|---|---|---|\n"
    )
    rows = []
    for s in results.stages:
        agents = "/".join(str(s.agents.get(e, "-")) for e in ("left-wheel", "right-wheel", "door"))
        ratio = f"{s.time_vs_tutor:.2f}x" if s.time_vs_tutor else "-"
        driving = "-" if s.clean_drive_rate is None else f"{s.clean_drive_rate:.0%}"
        top = ", ".join(f"{n} {v:.2f}" for n, v in s.most_relevant[:2])
        rows.append(
            f"| {s.stage} | {', '.join(s.added)} | {PAPER[s.stage]} | "
            f"{s.success_rate:.0%} | {s.door_reached_rate:.0%} | "
            f"{s.collision_free_rate:.0%} | {driving} | {ratio} | {agents} | "
            f"{s.inconsistent_rate:.2f} | {s.overlapping_pairs} | {top} |"
        )
    return head + "\n".join(rows) + "\n"


def beam_words(beam: tuple[float, int]) -> str:
    """The distance sensor in words, as the report and the benchmarks print it."""
    deg, rays = beam
    return "one thin ray" if rays == 1 else f"the nearest of {rays} rays over +-{deg:g} degrees"


def header(results: PaperResults) -> str:
    return (
        f"Code {results.code_version}; {len(results.trial_seeds)} hold-out trial seeds "
        f"{results.trial_seeds}; {results.wall_s:.0f} s wall, {results.ticks_per_s:.0f} "
        f"lock-step ticks/s. Learners: {results.learner}. Distance sensor: "
        f"{beam_words(results.distance_beam)}. Obstacles: {results.obstacles}, "
        + (
            "seen by the camera. "
            if results.obstacles == "yellow"
            else "which the camera does not see. "
        )
        + nudge_words(results.nudges)
        + ". "
        + correction_nudge_words(results.correction_nudges)
        + "."
    )


def nudge_words(rate: float) -> str:
    """The demonstrations' nudges in words (services/world/nudge.py)."""
    return (
        "Demonstrations without nudges"
        if rate == 0
        else f"Demonstrations nudged: a nudge starts at a chance of {rate:g} per tick"
    )


def correction_nudge_words(rates: tuple[float, ...]) -> str:
    """The corrected runs' nudges per stage in words."""
    nudged = [(name, r) for (name, _), r in zip(STAGES, rates, strict=True) if r > 0]
    if not nudged:
        return "Corrected runs without nudges"
    if len(nudged) == len(STAGES) and len(set(rates)) == 1:
        return f"Corrected runs nudged in every stage at {rates[0]:g}"
    return "Corrected runs nudged: " + ", ".join(f"stage {n} at {r:g}" for n, r in nudged)


def deadline_line(results: PaperResults) -> str:
    """Whether any learner acted on a tick at its deadline, without every input: then the
    bus ran behind, and the run may not repeat figure for figure (the learners persist
    through the stages, so the last stage's counts are the whole run's)."""
    late = (
        {r.effector: r.late_ticks for r in results.stages[-1].learners if r.late_ticks}
        if results.stages
        else {}
    )
    if not late:
        return (
            "Every learner acted on every tick with all its inputs (none at a deadline), "
            "as a run that repeats figure for figure must."
        )
    return (
        "Ticks a learner acted on at its deadline, without every input: "
        + ", ".join(f"{e} {n}" for e, n in sorted(late.items()))
        + ". The bus ran behind (a loaded machine?), so this run may not repeat figure "
        "for figure."
    )


def write_outputs(
    results: PaperResults, inspections: dict[str, dict[str, Inspection]], out: Path
) -> None:
    (out / "results.json").write_text(results.model_dump_json(indent=2) + "\n")
    for stage, by_learner in inspections.items():
        for effector, inspection in by_learner.items():
            path = out / "inspection" / f"{stage}-{effector}-contexts.json"
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(inspection.contexts.model_dump_json() + "\n")
    figures = write_figures(results, inspections, out)
    lines = [
        "# The paper's experiment, reproduced",
        "",
        header(results),
        "",
        table(results),
        "Success: rover in area B and the door closed. Trials run with the tutor silent, on "
        "seeds never used for demonstrations or corrections.",
        "",
        "## Stages",
        "",
    ]
    for s in results.stages:
        lines.append(
            f"- **{s.stage}** ({', '.join(s.devices)}): {s.demonstrations} "
            f"demonstrations, {s.corrected_runs} corrected runs ({s.takeovers} "
            f"takeovers), {s.demonstrated_ticks} demonstrated ticks; trial ends: "
            + ", ".join(f"{t.seed} {t.end}" for t in s.trials)
            + f"; least relevant: {', '.join(n for n, _ in s.least_relevant)}; "
            f"PIDs of earlier services unchanged: {s.pids_unchanged}."
        )
    lines += ["", deadline_line(results)]
    lines += pattern_section(results)
    lines += limit_sections(results)
    lines += ["", "## Figures", ""] + [f"![{p.stem}]({p.name})" for p in figures]
    (out / "report.md").write_text("\n".join(lines) + "\n")
    json.loads((out / "results.json").read_text())  # what we wrote must read back

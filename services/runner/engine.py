"""The experiment engine: one stage loop over the schedule (services/runner/schedule.py)
and one summary, on either back end.

A back end runs episodes: the bus back end (services/runner/bus_backend.py: the real
services as processes, lock-step over Zenoh; `alex experiment paper`, `make demo`) or
the in-process back end (services/runner/inprocess_backend.py: the same World, tutor,
device classes and learners in one process, for replicate runs). The engine asks it to
hot-plug each stage's devices, runs the stage's episodes in order, and turns what they
recorded into the `Trial` and `Stage` records of services/runner/results.py.
"""

from __future__ import annotations

import statistics
import subprocess
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Protocol

from alex_agent.presets import preset_name
from schemas.learner import AmbiguitiesReply, ContextsReply, LearnerStats, RelevanceReply
from schemas.world import WorldTruth
from services.launcher.compose import PACKAGE_ROOT
from services.runner.results import LearnerReport, PaperResults, Stage, Trial, clean_drive
from services.runner.schedule import (
    EFFECTORS,
    STAGES,
    WHEELS,
    PaperConfig,
    end_rule,
    has_door_motor,
)
from services.world.arena import generate_layout
from services.world.grid import path_length

Progress = Callable[[str], None]


@dataclass
class Episode:
    """What one episode recorded, as either back end records it."""

    seed: int
    truths: list[WorldTruth] = field(default_factory=list)  # one per tick, the first state's
    demonstrated_ticks: int = 0  # ticks the tutor taught
    takeovers: int = 0  # the tutor's takeovers in a corrected run
    demo_finished: bool = False  # the tutor finished its demonstration
    # the wheel learners' autonomous decisions: True when a valid agent decided
    valid_flags: list[bool] = field(default_factory=list)
    stale_action_ticks: int = 0  # ticks the tutor compared with an older action (bus only)
    wall_s: float = 0.0

    @property
    def final(self) -> WorldTruth:
        return self.truths[-1]


@dataclass(frozen=True)
class Inspection:
    """What a designer sees of one learner at the end of a stage."""

    stats: LearnerStats
    contexts: ContextsReply
    ambiguities: AmbiguitiesReply
    relevance: RelevanceReply


class Backend(Protocol):
    """Where the episodes run. `start_stage` hot-plugs a stage's devices (and learners)
    and returns once every learner sees every sensor; `run_episode` resets the world to
    `seed` and runs one episode in a tutor mode (demonstrate, corrective, silent) with the
    schedule's length, nudges and end rule for the stage."""

    def start_stage(self, index: int) -> None: ...

    def run_episode(self, seed: int, mode: str, stage: int) -> Episode: ...

    def learners(self) -> list[str]: ...

    def inspect(self, effector: str) -> Inspection: ...

    def devices(self) -> list[str]: ...

    def processes_kept(self) -> bool: ...

    def tutor_alone(self, seed: int) -> dict: ...

    def close(self) -> None: ...


@dataclass
class StageRun:
    """Running totals of one stage, filled while its episodes run."""

    demonstrated_ticks: int = 0
    takeovers: int = 0
    ticks: int = 0
    demos_complete: int = 0
    trials: list[Trial] = field(default_factory=list)


def code_version() -> str:
    """`git describe` of the checkout, or the installed package's version (in an image)."""
    try:
        out = subprocess.run(
            ["git", "describe", "--always", "--dirty"],
            cwd=PACKAGE_ROOT,
            capture_output=True,
            text=True,
            timeout=10,
        )
        if out.returncode == 0 and out.stdout.strip():
            return out.stdout.strip()
    except OSError:
        pass
    from importlib.metadata import PackageNotFoundError, version

    try:
        return f"alex-ambient {version('alex-ambient')}"
    except PackageNotFoundError:
        return "unknown"


def trial_end(episode: Episode, cfg: PaperConfig, door_motor: bool) -> str:
    if episode.final.complete:
        return "complete"
    return end_rule(cfg, door_motor).reason(episode.truths) or "timeout"


def valid_rate(episode: Episode) -> float | None:
    flags = episode.valid_flags
    return round(sum(flags) / len(flags), 3) if flags else None


def make_trial(episode: Episode, cfg: PaperConfig, stage: int, reference: dict) -> Trial:
    """The record of one silent trial; `reference` is the tutor's own run on its seed."""
    final = episode.final
    points = [(t.x, t.y) for t in episode.truths]
    return Trial(
        seed=episode.seed,
        complete=final.complete,
        door_reached=final.door_reached,
        collisions=final.collisions,
        sim_time=final.sim_time,
        tutor_time=reference.get("sim_time"),
        tutor_detour_s=reference.get("detour_s"),
        valid_rate=valid_rate(episode),
        end=trial_end(episode, cfg, has_door_motor(stage)),
        end_place=generate_layout(episode.seed).place(final.x, final.y),
        door_max_opening=round(max(t.door_opening for t in episode.truths), 3),
        path_length=round(path_length(points), 3),
        trajectory=points,
    )


def learner_report(inspection: Inspection) -> LearnerReport:
    stats, amb = inspection.stats, inspection.ambiguities.ambiguities
    ranked = sorted(inspection.relevance.scores.items(), key=lambda kv: (-kv[1], kv[0]))
    return LearnerReport(
        effector=stats.effector,
        agents=stats.agents,
        demonstrations=stats.demonstrations,
        agreements=stats.agreements,
        agents_per_demonstration=round(stats.agents / stats.demonstrations, 4)
        if stats.demonstrations
        else None,
        overlapping_pairs=amb.n_overlaps,
        inconsistent_rate=round(amb.inconsistent_rate, 4),
        most_relevant=[(k, round(v, 4)) for k, v in ranked[:3]],
        least_relevant=[(k, round(v, 4)) for k, v in ranked[-3:]],
        relevance={k: round(v, 4) for k, v in ranked},
        late_ticks=stats.late_signal_ticks + stats.late_tutor_ticks,
    )


def run_episode(
    backend: Backend, seed: int, mode: str, stage: int, progress: Progress, label: str
) -> Episode:
    """One episode of a stage (0 for 1a .. 3 for 3) in a tutor mode, with a progress line."""
    episode = backend.run_episode(seed, mode, stage)
    final = episode.final
    rate = len(episode.truths) / max(episode.wall_s, 1e-9)
    stale = episode.stale_action_ticks
    nudged = sum(t.nudging for t in episode.truths)
    progress(
        f"  {label:<11} seed {seed:<5} {len(episode.truths):>4} ticks {rate:5.0f}/s  "
        f"{'complete' if final.complete else 'door' if final.door_reached else '-':<8} "
        f"collisions {final.collisions}"
        + (f"  nudged {nudged} ticks" if nudged else "")
        + (f"  tutor checked {stale} ticks on late learner actions" if stale else "")
    )
    return episode


def run_stage(
    backend: Backend, cfg: PaperConfig, index: int, reference: dict[int, dict], progress: Progress
) -> StageRun:
    """Demonstrations, corrected runs and trials of one stage, in that order; `reference`
    holds the tutor's own run per trial seed (`services.tutor.reference_run.run_reference`)."""
    run = StageRun()
    for i, seed in enumerate(cfg.demo_seeds(index)):
        episode = run_episode(
            backend, seed, "demonstrate", index, progress, f"demo {i + 1}/{cfg.demos}"
        )
        run.demonstrated_ticks += episode.demonstrated_ticks
        run.ticks += len(episode.truths)
        run.demos_complete += episode.final.complete
    for i, seed in enumerate(cfg.correction_seeds(index)):
        episode = run_episode(
            backend,
            seed,
            "corrective",
            index,
            progress,
            f"correct {i + 1}/{cfg.corrections_in(index)}",
        )
        run.demonstrated_ticks += episode.demonstrated_ticks
        run.takeovers += episode.takeovers
        run.ticks += len(episode.truths)
    seeds = cfg.trial_seeds_in(index)
    for i, seed in enumerate(seeds):
        episode = run_episode(
            backend, seed, "silent", index, progress, f"trial {i + 1}/{len(seeds)}"
        )
        run.ticks += len(episode.truths)
        run.trials.append(make_trial(episode, cfg, index, reference.get(seed, {})))
    return run


def _rate(flags: list[bool]) -> float:
    return round(sum(flags) / len(flags), 3) if flags else 0.0


def summarise(
    run: StageRun,
    index: int,
    devices: list[str],
    inspections: dict[str, Inspection],
    pids_unchanged: bool,
    wall_s: float,
    cfg: PaperConfig,
) -> Stage:
    """The one summary of a stage, whichever back end ran it."""
    name, added = STAGES[index]
    reports = [learner_report(i) for i in inspections.values()]
    wheels = [r for r in reports if r.effector in WHEELS]
    relevance: dict[str, list[float]] = {}
    for report in wheels:
        for signal, score in report.most_relevant + report.least_relevant:
            relevance.setdefault(signal, []).append(score)
    ranked = sorted(
        ((n, round(statistics.mean(v), 4)) for n, v in relevance.items()),
        key=lambda kv: (-kv[1], kv[0]),
    )
    trials = run.trials
    ratios = [t.sim_time / t.tutor_time for t in trials if t.complete and t.tutor_time]
    return Stage(
        stage=name,
        devices=devices,
        added=list(added),
        ticks=run.ticks,
        demonstrations=cfg.demos,
        demonstrations_complete=run.demos_complete,
        corrected_runs=cfg.corrections_in(index),
        demonstrated_ticks=run.demonstrated_ticks,
        takeovers=run.takeovers,
        agents={r.effector: r.agents for r in reports},
        trials=trials,
        success_rate=_rate([t.complete for t in trials]),
        door_reached_rate=_rate([t.door_reached for t in trials]),
        collision_free_rate=_rate([t.collisions == 0 for t in trials]),
        clean_drive_rate=_rate([clean_drive(t.collisions, t.path_length) for t in trials]),
        time_vs_tutor=round(statistics.mean(ratios), 3) if ratios else None,
        inconsistent_rate=round(statistics.mean(r.inconsistent_rate for r in wheels), 4),
        overlapping_pairs=sum(r.overlapping_pairs for r in wheels),
        most_relevant=ranked[:3],
        least_relevant=ranked[-3:],
        learners=reports,
        pids_unchanged=pids_unchanged,
        wall_s=round(wall_s, 1),
    )


def paper_results(cfg: PaperConfig, stages: list[Stage], ticks: int, wall: float) -> PaperResults:
    """The run's record: code version, seeds, the distance sensor, stages, rate."""
    return PaperResults(
        code_version=code_version(),
        demo_seeds=[s for i in range(len(STAGES)) for s in cfg.demo_seeds(i)],
        correction_seeds=[s for i in range(len(STAGES)) for s in cfg.correction_seeds(i)],
        trial_seeds=list(cfg.trial_seeds),
        distance_beam=cfg.beam,
        obstacles=cfg.obstacles,
        nudges=cfg.nudges,
        correction_nudges=cfg.correction_nudges,
        learner=preset_name(cfg.learner),
        learner_config=cfg.learner.to_dict(),
        stages=stages,
        ticks_per_s=round(ticks / max(wall, 1e-9), 1),
        wall_s=round(wall, 1),
    )


def run_experiment(
    cfg: PaperConfig, backend: Backend, progress: Progress = print, stages: int = len(STAGES)
) -> tuple[PaperResults, dict[str, dict[str, Inspection]]]:
    """Every stage (or the first `stages`) on `backend`, in order: the run's results and
    each stage's inspection of every learner. The back end stays open (the caller closes
    it)."""
    started = time.monotonic()
    seeds = dict.fromkeys(s for i in range(stages) for s in cfg.trial_seeds_in(i))
    reference = {s: backend.tutor_alone(s) for s in seeds}  # the tutor alone, per seed
    done: list[Stage] = []
    inspections: dict[str, dict[str, Inspection]] = {}
    ticks = 0
    for index, (name, added) in enumerate(STAGES[:stages]):
        stage_start = time.monotonic()
        progress(f"stage {name}: hot-plugging {', '.join(added)}")
        backend.start_stage(index)
        run = run_stage(backend, cfg, index, reference, progress)
        # every earlier process survived the hot-plug and the whole stage
        pids_unchanged = backend.processes_kept()
        inspections[name] = {e: backend.inspect(e) for e in backend.learners()}
        stage = summarise(
            run,
            index,
            backend.devices(),
            inspections[name],
            pids_unchanged,
            time.monotonic() - stage_start,
            cfg,
        )
        ticks += run.ticks
        done.append(stage)
        progress(
            f"stage {name}: success {stage.success_rate:.0%}, door reached "
            f"{stage.door_reached_rate:.0%}, collision-free "
            f"{stage.collision_free_rate:.0%}, agents {stage.agents}, "
            f"inconsistent {stage.inconsistent_rate:.2f}, "
            f"PIDs kept: {stage.pids_unchanged}"
        )
    return paper_results(cfg, done, ticks, time.monotonic() - started), inspections


__all__ = ["EFFECTORS", "Backend", "Episode", "Inspection", "run_experiment"]

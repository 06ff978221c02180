"""The paper's experiment (ERTS 2016, section 6), stage by stage, in one running system.

Stage 1a starts router, world, distance sensor, wheels, their ALEX instances and the
virtual tutor; 1b hot-plugs the encoders, 2 the camera, 3 the door motor and its
ALEX instance, each with the launcher while everything else keeps running (PIDs are
checked). Each stage: tutor demonstrations, runs with corrective takeover, then
autonomous trials with the tutor silent on hold-out seeds. Agents are kept from
stage to stage.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field

from alex_agent.config import AlexConfig
from alex_agent.presets import DEFAULT_LEARNER, LEARNERS  # noqa: F401 (re-exported)
from schemas.learner import AmbiguitiesReply, ContextsReply, LearnerStats, RelevanceReply
from services.runner.practice import practice_start
from services.runner.results import LearnerReport, Trial
from services.runner.system import Episode, System
from services.world.grid import path_length
from services.world.arena import generate_layout
from services.world.ending import EndRule
from services.world.layout import DEFAULT_OBSTACLES, check_obstacles
from services.world.nudge import check_rate
from services.world.rover import check_beam

STAGES: tuple[tuple[str, tuple[str, ...]], ...] = (
    ("1a", ("router", "world", "distance", "left-wheel", "right-wheel", "alex-left-wheel",
            "alex-right-wheel", "tutor")),
    ("1b", ("encoders",)),
    ("2", ("camera",)),
    ("3", ("door", "alex-door")),
)
SENSORS = ("distance", "encoders", "camera")
EFFECTORS = ("left-wheel", "right-wheel", "door")


# Demonstrations per stage, and corrected runs per stage (1a, 1b, 2, 3). The schedule's
# shape (more corrections in 1b and 2) was chosen for the specification's learner before
# the camera fix (c5d0398): 2,4,6,2 against 2 everywhere, stage 3 77/160 against 55/160
# over 8 teaching replicates x 20 trial seeds (3000-3019). Doubled, with 4
# demonstrations instead of 2 (the consistent learner, the sliding door and yellow
# obstacles, benchmarks/paper_replicates.py): tuning stage 3 50/80 against 42/80, stage 2
# door 54/80 against 45/80; validation-16 as it was then (offsets 0-42 and 500-542 in
# steps of 6, whose neighbours share corrections of stages 1b and 2 under this schedule)
# stage 3 255/320 against 237/320, 9 replicates gained and 7 lost, the worst 12/20
# against 10/20. More teaching in stage 3 alone did not help (tuning: 4 corrected runs
# 41/80, 3 demonstrations 36/80). Today's validation-16 figures: README, Results.
DEMOS = 4
CORRECTIONS = (4, 8, 12, 4)
# Door practice runs in stage 3 (services/runner/practice.py), off by default. Measured
# for the consistent learner on validation (8 replicates x 20 seeds): 4 runs, 119/160
# against 122/160 without (6 replicates gained 1-3 trials, one lost 1, one fell from 15
# to 4 of 20, 11 of its 16 failures against the open panel); 10 runs, 121/160; 4 runs
# demonstrated instead of corrected, 121/160. A first version that did not redraw a start
# too near an obstacle and used the same practice seeds in every replicate: 129/160.
DOOR_PRACTICE = 0
# Nudges in the demonstrations (services/world/nudge.py): the chance per control tick that
# the world drives the wheels with a random key for 4 to 12 ticks while the tutor goes on
# teaching its own. Measured against none (benchmarks/paper_replicates.py --compare):
# validation-16 stage 3 275/320 against 257/320 (+5.6 points, paired interval -0.9 to
# +12.2), its failures at a jamb 9 against 23; confirmation, checked once with the rule
# fixed before (keep unless stage 3 comes out lower there), 231/320 against 228/320
# (+0.9, -5.9 to +8.1). It costs stage 1b: drove 1 m clean 26/160 and 10/160 against
# 34/160 and 24/160. At 0.1 the first 9 replicates of validation-16 completed 131/180
# against 153/180 at 0.05 (stopped there). Scratch runs whose nudges the replica alone drew
# (from the seed and the stage): 0.02, 266/320; 0.05, 281/320.
NUDGES = 0.05
# Nudges in the corrected runs, per stage (1a, 1b, 2, 3): 0.1 in stage 1b since the
# learners' consistency_demos='seen' (b929d72), which keeps stage 1's teaching from
# bounding the boxes of stages 2 and 3. Measured against none on top of it
# (benchmarks/paper_replicates.py --compare, the rule fixed before the runs): stage 1b drove
# 1 m collision-free in 74/160 trials of validation-16 against 27/160 and 63/160 of
# confirmation against 9/160 (touched nothing 83/160 and 84/160), while stage 3 completed
# 276/320 against 276/320 and 242/320 against 241/320, the same in 16 and 15 of the 16
# replicates, and stage 2's doors were the same in every replicate. 0.1 in stages 1a and
# 1b too (adopted first, by its own rule) touched nothing in 123/160 and 118/160 of stage
# 1b's trials, but drove 1 m clean in 67/160 and 56/160, and it blurred stage 1a's
# ambiguity: its inconsistent rate 0.89 and 0.87 on average against 0.93 and 0.95, below
# stage 1b's in make demo. Before 'seen' nudged corrections in 1a and 1b changed stage 3
# (validation-16 264/320 against 275/320, confirmation 225/320 against 231/320; with
# covers='deciders' 277/320 against 269/320 and 236/320 against 246/320).
CORRECTION_NUDGES = (0.0, 0.1, 0.0, 0.0)


@dataclass(frozen=True)
class PaperConfig:
    demos: int = DEMOS
    corrections: int | tuple[int, ...] = CORRECTIONS  # one count for every stage, or per stage
    trial_seeds: tuple[int, ...] = tuple(range(1000, 1010))
    demo_max_s: float = 60.0  # a demonstration ends when the tutor is done (36 s at most, nudged)
    trial_max_s: float = 40.0
    stuck_s: float = 4.0
    control_hz: int = 20
    learner: AlexConfig = LEARNERS[DEFAULT_LEARNER]  # every ALEX instance's (ALEX_LEARNER_CONFIG)
    beam: tuple[float, int] = (0.0, 1)  # the distance sensor: degrees each side, rays
    door_practice: int = DOOR_PRACTICE  # corrected runs from in front of the door, stage 3
    obstacles: str = DEFAULT_OBSTACLES  # their colour; the camera reports yellow, so sees them
    nudges: float = NUDGES  # in the demonstrations: the chance per tick that a nudge starts
    # in the corrected runs: one rate for every stage, or one per stage
    correction_nudges: float | tuple[float, ...] = CORRECTION_NUDGES

    def __post_init__(self) -> None:
        c = self.corrections
        counts = (c,) * len(STAGES) if isinstance(c, int) else tuple(c) \
            if isinstance(c, tuple | list) else ()
        if len(counts) != len(STAGES) or any(
                isinstance(n, bool) or not isinstance(n, int) or n < 0 for n in counts):
            raise ValueError(f"corrections: one count, or {len(STAGES)} (1a, 1b, 2, 3), "
                             f"each an int >= 0; got {c!r}")
        if not isinstance(c, int):
            object.__setattr__(self, "corrections", counts)  # a list becomes a tuple
        check_beam(*self.beam)  # refused here, not when the world service starts
        if isinstance(self.door_practice, bool) or not isinstance(self.door_practice, int) \
                or self.door_practice < 0:
            raise ValueError(f"door_practice: an int >= 0, got {self.door_practice!r}")
        check_obstacles(self.obstacles)  # refused here too, as the beam is
        object.__setattr__(self, "nudges", check_rate(self.nudges))
        r = self.correction_nudges
        rates = (r,) * len(STAGES) if not isinstance(r, tuple | list) else tuple(r)
        if len(rates) != len(STAGES):
            raise ValueError(f"correction_nudges: one rate, or {len(STAGES)} (1a, 1b, 2, 3); "
                             f"got {r!r}")
        checked = []
        for (name, _), rate in zip(STAGES, rates, strict=True):
            try:
                checked.append(check_rate(rate))
            except ValueError:
                raise ValueError(f"correction_nudges: stage {name}'s rate is a chance per "
                                 f"tick in [0, 1), got {rate!r}") from None
        object.__setattr__(self, "correction_nudges", tuple(checked))

    @property
    def camera_colours(self) -> tuple[str, ...]:
        """What the camera reports: the default colours, without yellow when the obstacles
        are grey (the measurements before yellow became the default)."""
        from devices.vision import COLOURS  # OpenCV: not at the CLI's start

        return tuple(c for c in COLOURS if self.obstacles == "yellow" or c != "yellow")

    def nudges_in(self, mode: str, stage: int) -> float:
        """The nudge rate of an episode in a tutor mode and a stage (0 for 1a .. 3 for 3):
        demonstrations at `nudges`, corrected runs at the stage's `correction_nudges`,
        trials never (the runner's and the replica's rule)."""
        if not 0 <= stage < len(STAGES):
            raise ValueError(f"stage: 0 to {len(STAGES) - 1} (1a to 3), got {stage!r}")
        if mode == "demonstrate":
            return self.nudges
        return self.correction_nudges[stage] if mode == "corrective" else 0.0

    def demo_seeds(self, stage: int) -> list[int]:
        return [100 * (stage + 1) + i for i in range(self.demos)]

    @property
    def corrections_per_stage(self) -> tuple[int, ...]:
        c = self.corrections
        return (c,) * len(STAGES) if isinstance(c, int) else tuple(c)

    def corrections_in(self, stage: int) -> int:
        return self.corrections_per_stage[stage]

    def correction_seeds(self, stage: int) -> list[int]:
        return [100 * (stage + 1) + 50 + i for i in range(self.corrections_in(stage))]

    def practice_seeds(self, stage: int) -> list[int]:
        """Stage 3's door practice runs (none before: the door opens only there)."""
        return [100 * (stage + 1) + 90 + i for i in range(self.door_practice)] \
            if stage == len(STAGES) - 1 else []


@dataclass
class StageRun:
    """Running totals of one stage, filled while its episodes run."""

    demonstrated_ticks: int = 0
    takeovers: int = 0
    ticks: int = 0
    demos_complete: int = 0
    trials: list[Trial] = field(default_factory=list)


def alive_devices(system: System) -> list[str]:
    prefix = f"{system.prefix}/device/"
    return sorted(k.removeprefix(prefix) for k in system.bus.alive(f"{prefix}*"))


def has_door_motor(stage: int) -> bool:
    """The door motor (and its learner) is plugged in the last stage only."""
    return stage == len(STAGES) - 1


def end_rule(cfg: PaperConfig, door_motor: bool) -> EndRule:
    """Corrected runs and trials end at the door when there is no motor, or when the
    rover has moved less than 3 cm in `stuck_s` (the world stops on that very tick)."""
    return EndRule(at_door=not door_motor, stuck_ticks=int(cfg.stuck_s * cfg.control_hz),
                   stuck_m=0.03)


def trial_end(episode: Episode, cfg: PaperConfig, door_motor: bool) -> str:
    if episode.final.complete:
        return "complete"
    return end_rule(cfg, door_motor).reason(episode.truths) or "timeout"


def valid_rate(episode: Episode) -> float | None:
    flags = [a.from_valid for acts in (episode.actions.get(e, []) for e in EFFECTORS[:2])
             for a in acts if a.origin == "alex" and a.from_valid is not None]
    return round(sum(flags) / len(flags), 3) if flags else None


@dataclass(frozen=True)
class Inspection:
    """What a designer sees of one learner at the end of a stage."""

    stats: LearnerStats
    contexts: ContextsReply
    ambiguities: AmbiguitiesReply
    relevance: RelevanceReply


def inspect_learner(system: System, effector: str) -> Inspection:
    return Inspection(*(system.query(f"learner/{effector}/{topic}", timeout=30.0)
                        for topic in ("stats", "contexts", "ambiguities", "relevance")))


def learner_report(inspection: Inspection) -> LearnerReport:
    stats, amb = inspection.stats, inspection.ambiguities.ambiguities
    ranked = sorted(inspection.relevance.scores.items(), key=lambda kv: (-kv[1], kv[0]))
    return LearnerReport(
        effector=stats.effector, agents=stats.agents, demonstrations=stats.demonstrations,
        agreements=stats.agreements,
        agents_per_demonstration=round(stats.agents / stats.demonstrations, 4)
        if stats.demonstrations else None,
        overlapping_pairs=amb.n_overlaps, inconsistent_rate=round(amb.inconsistent_rate, 4),
        most_relevant=[(k, round(v, 4)) for k, v in ranked[:3]],
        least_relevant=[(k, round(v, 4)) for k, v in ranked[-3:]],
        late_ticks=stats.late_signal_ticks + stats.late_tutor_ticks)


def wait_learners_see(system: System, learners: list[str], sensors: set[str],
                      timeout: float = 30.0) -> None:
    """Block until every learner has declared the signals of every live sensor."""
    deadline = time.monotonic() + timeout
    for effector in learners:
        while True:
            try:
                stats = system.query(f"learner/{effector}/stats", timeout=5.0)
            except TimeoutError:
                stats = None
            devices = {s.split("/")[0] for s in stats.signals} if stats else set()
            if sensors <= devices:
                break
            if time.monotonic() > deadline:
                raise TimeoutError(f"{effector} sees only {sorted(devices)}")
            time.sleep(0.1)


Progress = Callable[[str], None]


def run_episode(system: System, cfg: PaperConfig, seed: int, mode: str, stage: int,
                progress: Progress, label: str,
                start: tuple[float, float, float] | None = None) -> Episode:
    """One episode of a stage (0 for 1a .. 3 for 3) in a tutor mode (from `start` instead
    of the seed's start pose, when given); demonstrations end when the tutor is finished,
    autonomous and corrected runs when the rover is stuck or (no door motor) at the door."""
    door_motor = has_door_motor(stage)
    system.tutor(mode)
    if mode == "demonstrate":
        ticks = int(cfg.demo_max_s * cfg.control_hz)

        def stop(e: Episode) -> bool:
            # the tutor's status and the world's truth come by different routes: wait
            # for the truth of the tick the tutor finished on, or a completed demo
            # would be recorded one tick short of complete
            return bool(e.tutor and e.truths) and e.tutor[-1].finished \
                and e.tutor[-1].episode == e.truths[-1].episode \
                and e.truths[-1].tick >= e.tutor[-1].tick
        end = None
    else:
        ticks = int(cfg.trial_max_s * cfg.control_hz)
        stop, end = None, end_rule(cfg, door_motor)
    episode = system.run_episode(seed, ticks, stop_when=stop, end=end, start=start,
                                 nudges=cfg.nudges_in(mode, stage))
    final = episode.final
    rate = len(episode.truths) / max(episode.wall_s, 1e-9)
    stale = episode.tutor[-1].stale_action_ticks - episode.tutor[0].stale_action_ticks \
        if episode.tutor else 0
    nudged = sum(t.nudging for t in episode.truths)
    progress(f"  {label:<11} seed {seed:<5} {len(episode.truths):>4} ticks {rate:5.0f}/s  "
             f"{'complete' if final.complete else 'door' if final.door_reached else '-':<8} "
             f"collisions {final.collisions}"
             + (f"  nudged {nudged} ticks" if nudged else "")
             + (f"  tutor checked {stale} ticks on late learner actions" if stale else ""))
    return episode


def run_stage(system: System, cfg: PaperConfig, index: int, reference: dict[int, dict],
              progress: Progress) -> tuple[StageRun, dict]:
    """Demonstrations, corrected runs and trials of one stage; `reference` holds the tutor's
    own run per trial seed (`services.tutor.offline.run_offline`)."""
    name, added = STAGES[index]
    door_motor = has_door_motor(index)
    run = StageRun()
    for i, seed in enumerate(cfg.demo_seeds(index)):
        episode = run_episode(system, cfg, seed, "demonstrate", index, progress,
                              f"demo {i + 1}/{cfg.demos}")
        run.demonstrated_ticks += sum(s.demonstrating for s in episode.tutor)
        run.ticks += len(episode.truths)
        run.demos_complete += episode.final.complete
    corrected = [(seed, f"correct {i + 1}/{cfg.corrections_in(index)}", None)
                 for i, seed in enumerate(cfg.correction_seeds(index))]
    practice = cfg.practice_seeds(index)
    corrected += [(seed, f"practice {i + 1}/{len(practice)}", practice_start(seed))
                  for i, seed in enumerate(practice)]
    for seed, label, start in corrected:
        episode = run_episode(system, cfg, seed, "corrective", index, progress, label, start)
        run.demonstrated_ticks += sum(s.demonstrating for s in episode.tutor)
        run.takeovers += episode.tutor[-1].takeovers - episode.tutor[0].takeovers \
            if episode.tutor else 0
        run.ticks += len(episode.truths)
    for i, seed in enumerate(cfg.trial_seeds):
        episode = run_episode(system, cfg, seed, "silent", index, progress,
                              f"trial {i + 1}/{len(cfg.trial_seeds)}")
        final, ref = episode.final, reference.get(seed, {})
        points = [(t.x, t.y) for t in episode.truths]
        run.ticks += len(episode.truths)
        run.trials.append(Trial(
            seed=seed, complete=final.complete, door_reached=final.door_reached,
            collisions=final.collisions, sim_time=final.sim_time,
            tutor_time=ref.get("sim_time"), tutor_detour_s=ref.get("detour_s"),
            valid_rate=valid_rate(episode),
            end=trial_end(episode, cfg, door_motor),
            end_place=generate_layout(seed).place(final.x, final.y),
            door_max_opening=round(max(t.door_opening for t in episode.truths), 3),
            path_length=round(path_length(points), 3), trajectory=points))
    return run, {"name": name, "index": index, "added": list(added), "door_motor": door_motor}

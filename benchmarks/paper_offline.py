"""The paper's experiment (services/runner/paper.py) in one process: no bus, no processes.

World + VirtualTutor + Coach + one `Alex` per effector, with the bus version's
semantics tick by tick:

- the observation of tick N is the sensor readings of state N: `distance/range`
  (0..2), `encoders/left`, `encoders/right` (-100..100, clamped) from stage 1b, and
  `camera/{blue,white,green,red,yellow}_{x,y}` (no `yellow_*` with `--obstacles grey`;
  detect_colours on world.render_camera(), only
  rendered in stages 2-3) from stage 2; each signal is declared with its range when its
  sensor joins (a learner created later, the door's in stage 3, declares all at once);
- the tutor's command of tick N is `planner.act(truth N)`; the Coach decides from the
  learners' actions of tick N-1 whether it is given (`tutor_action`) or None;
- each learner's returned action is the command applied for the step (None -> the
  effector's safe default 0); the door motor is plugged only in stage 3;
- demonstrations are nudged, and so are the corrected runs of the stages the config says
  (`cfg.nudges_in(mode, stage)`: the world drives the wheels for a moment at that chance
  per tick, services/world/nudge.py); trials are not;
- demonstrations end when the planner is finished, corrected runs and trials when
  stuck (moved < 3 cm in `stuck_s`) or, without a motor, at the door (the runner's
  `end_rule`); all at the episode length or on completion. As on the bus, where the
  world publishes the tick it ends on, the learners act on a corrected run's or a
  trial's final state (taught it in a takeover), and the world steps no further.

It prints per stage the figures the real runner reports. Usage:

    .venv/bin/python benchmarks/paper_offline.py [--demos 4] [--corrections 4,8,12,4] \
        [--door-practice 0] --trial-seeds 1000-1009 --extra-seeds 2000-2009 [--takeover-after 5] \
        [--takeover-ticks 20] [--stuck-takeover 0] [--creation-radius 0.25] [--json out.json]

`--extra-seeds` runs more silent trials after stages 2 and 3 (no learning happens in
silent trials, so they do not change what later stages see); `--stage-trials none` skips
the 1a/1b trials (same reason: the learners end up identical). Not so with
`fallback=hold`, whose last valid winner carries over from one episode to the next.
`--save DIR` writes the learners after each stage and `--resume DIR:3` starts at stage 3
from them, to iterate on one stage. `--open-at M` moves the planner's door-opening
distance (OPEN_AT). Each trial in `--json` has its end, final (x, y) and where that is
(`Layout.place`), valid-agent rate, final and widest door opening (m). `--baseline knn:K`
applies, whenever the tutor is silent, the majority action of the K nearest demonstrations
instead of ALEX's proposal (`benchmarks/knn_baseline.py`; ALEX still learns, so agents and
ambiguities are its own):
is it the learner, or what is demonstrated and sensed, that limits a stage?
Deterministic: the same arguments give the same numbers. `main(argv, observers=[f])` calls
each `f` with every tick's `TickRecord` (the state the learners acted on, the tutor's
command, each learner's decision and the agents its step made): benchmarks/trace_trial.py
traces trials with it.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from dataclasses import dataclass, field
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

import services.tutor.planner as planner  # noqa: E402
from alex_agent.config import AlexConfig  # noqa: E402
from alex_agent.learner import Alex  # noqa: E402
from benchmarks.knn_baseline import KnnPolicy  # noqa: E402
from devices.vision import COLOURS, detect_colours  # noqa: E402
from services.runner.cli import parse_beam, parse_counts, parse_rate, parse_rates, parse_seeds  # noqa: E402
from services.runner.paper import (  # noqa: E402
    DEFAULT_LEARNER,
    LEARNERS,
    PaperConfig,
    end_rule,
    has_door_motor,
)
from services.runner.practice import practice_start  # noqa: E402
from services.runner.report import beam_words  # noqa: E402
from services.runner.results import DRIVING_M, is_clean_drive  # noqa: E402
from services.tutor.coach import Coach  # noqa: E402
from services.world.grid import path_length  # noqa: E402
from services.tutor.offline import DETOUR_S, run_offline  # noqa: E402
from services.tutor.planner import VirtualTutor  # noqa: E402
from services.world.core import World, WorldConfig  # noqa: E402
from services.world.ending import EndRule  # noqa: E402
from services.world.layout import OBSTACLE_COLOURS  # noqa: E402

STAGE_NAMES = ("1a", "1b", "2", "3")
RANGES = {"left-wheel": (-100.0, 100.0), "right-wheel": (-100.0, 100.0), "door": (0.0, 1.0)}
WHEELS = ("left-wheel", "right-wheel")


def sensor_specs(stage: int, colours: tuple[str, ...] = COLOURS, width: int = 160,
                 height: int = 120) -> dict[str, tuple]:
    specs = {"distance/range": (0.0, 2.0)}
    if stage >= 1:
        specs.update({"encoders/left": (-100.0, 100.0), "encoders/right": (-100.0, 100.0)})
    if stage >= 2:
        for c in colours:
            specs[f"camera/{c}_x"] = (-1.0, float(width))
            specs[f"camera/{c}_y"] = (-1.0, float(height))
    return specs


def clamp(v: float, lo: float, hi: float) -> float:
    return float(min(max(v, lo), hi))


def observe(world: World, state, stage: int, colours: tuple[str, ...] = COLOURS,
            hide_open_door: bool = False) -> dict[str, float]:
    r = state.readings
    obs = {"distance/range": clamp(r.distance, 0.0, 2.0)}
    if stage >= 1:
        obs["encoders/left"] = clamp(r.wheel_left, -100.0, 100.0)
        obs["encoders/right"] = clamp(r.wheel_right, -100.0, 100.0)
    if stage >= 2:
        if hide_open_door:  # diagnostic only: an open door stops reading as white
            from services.world.layout import DOOR_OPEN, GREY, WHITE
            open_ = world.p.getJointState(world.bodies.door, 0)[0] > 0.2 * DOOR_OPEN
            world.p.changeVisualShape(world.bodies.door, 0, rgbaColor=GREY if open_ else WHITE)
        for c, (x, y) in detect_colours(world.render_camera(), colours=colours).items():
            obs[f"camera/{c}_x"], obs[f"camera/{c}_y"] = float(x), float(y)
    return obs


@dataclass
class EpisodeLog:
    seed: int
    mode: str
    truths: list = field(default_factory=list)
    taught: int = 0
    takeovers: int = 0
    valid_flags: list = field(default_factory=list)  # wheels, alex-origin ticks
    ticks: int = 0


@dataclass(frozen=True)
class LearnerStep:
    """One learner's part of a tick: the action it returned, the tutor's action it was given
    (None when silent), its decision, and the ids of the agents the step created."""

    value: float | None
    tutor_action: float | None
    decision: object  # alex_agent.learner.Decision
    born: range


@dataclass(frozen=True)
class TickRecord:
    """What an observer of `Experiment` sees each tick (benchmarks/trace_trial.py): the
    episode, the state the learners acted on, the tutor's command and whether it was
    taught, and each learner's step; `learners` are the Experiment's learners themselves
    (to read, not to change)."""

    stage: int
    mode: str
    seed: int
    tick: int
    truth: object  # services.world.core.Truth
    obs: dict
    command: object  # services.tutor.planner.TutorCommand
    taught: bool
    steps: dict
    applied: bool = True  # False on the tick an episode ends on: acted on, never stepped
    learners: dict = field(default_factory=dict)


class StuckCoach(Coach):
    """The Coach, plus (optionally) a takeover when the rover has barely moved for
    `stuck_after` ticks (moved < `stuck_dist` m) while the learners drive."""

    def __init__(self, *a, stuck_after: int = 0, stuck_dist: float = 0.03, **k):
        super().__init__(*a, **k)
        self.stuck_after, self.stuck_dist = stuck_after, stuck_dist
        self.history: list = []

    def new_episode(self) -> None:
        super().new_episode()
        self.history = []

    def observe_truth(self, truth) -> None:
        self.history.append(truth)

    def _decide(self, previous, finished, in_collision, learned):
        if (self.mode == "corrective" and not finished and self.stuck_after
                and self.takeover_left <= 0 and len(self.history) > self.stuck_after
                and EndRule(stuck_ticks=self.stuck_after + 1).moved(self.history)
                < self.stuck_dist):
            self.takeovers += 1
            self.takeover_left, self.disagreements = self.takeover_ticks - 1, 0
            self.history = self.history[-1:]
            return True
        return super()._decide(previous, finished, in_collision, learned)


class Experiment:
    def __init__(self, cfg: PaperConfig, alex_cfg: AlexConfig, coach_kw: dict,
                 stuck_after: int = 0, door_cfg: AlexConfig | None = None,
                 progress=print, world: World | None = None, knn: int = 0,
                 hide_open_door: bool = False, observers=()):
        self.cfg, self.alex_cfg, self.door_cfg = cfg, alex_cfg, door_cfg or alex_cfg
        self.coach = StuckCoach(**coach_kw, stuck_after=stuck_after)
        self.world = world or World(WorldConfig(control_hz=cfg.control_hz))
        self.learners: dict[str, Alex] = {}
        self.progress = progress
        self.references: dict[int, dict] = {}
        self.knn = knn  # > 0: every learner acts as a k-nearest-neighbour baseline
        self.hide_open_door = hide_open_door  # diagnostic (--hide-open-door)
        self.colours = cfg.camera_colours  # what the camera reports, once
        self.observers = list(observers)  # each called with a TickRecord every tick
        if self.observers and knn:
            raise ValueError("observers trace ALEX's decisions: not with a k-NN baseline")

    def reference(self, seed: int) -> dict:
        """The tutor alone on `seed` (its time and its A* detour), as the bus runner has it."""
        if seed not in self.references:
            self.references[seed] = run_offline(seed, world=self.world)
        return self.references[seed]

    def plug(self, stage: int) -> None:
        specs = sensor_specs(stage, self.colours)
        effectors = ["left-wheel", "right-wheel"] + (["door"] if has_door_motor(stage) else [])
        for e in effectors:
            if e not in self.learners:
                self.learners[e] = Alex(RANGES[e], config=self.door_cfg if e == "door"
                                        else self.alex_cfg)
                if self.knn:
                    self.learners[e] = KnnPolicy(self.learners[e], k=self.knn)
            for sid, (lo, hi) in specs.items():
                self.learners[e].declare_signal(sid, lo, hi)

    def episode(self, seed: int, mode: str, stage: int, start=None) -> EpisodeLog:
        cfg, world, coach = self.cfg, self.world, self.coach
        motor = has_door_motor(stage)
        world.set_door_motor(motor)
        state = world.reset(seed, start, cfg.nudges_in(mode, stage))
        planner = VirtualTutor(world.layout, control_hz=cfg.control_hz)
        coach.mode = mode
        coach.new_episode()
        takeovers0 = coach.takeovers
        log = EpisodeLog(seed, mode, truths=[state.truth])
        max_ticks = int((cfg.demo_max_s if mode == "demonstrate" else cfg.trial_max_s)
                        * cfg.control_hz)
        end = end_rule(cfg, motor)
        learned: dict[str, float | None] = {}
        ended = False  # past the end: one more tick, acted on (as on the bus), not stepped
        while True:
            truth = state.truth
            coach.observe_truth(truth)
            command = planner.act(truth)
            teach = coach.decide(command, planner.finished, truth.in_collision, learned)
            if mode == "demonstrate" and planner.finished:
                break  # the runner stops a demonstration when the tutor is finished
            obs = observe(world, state, stage, self.colours, self.hide_open_door)
            wanted = {"left-wheel": command.left, "right-wheel": command.right,
                      "door": command.door}
            applied: dict[str, float] = {}
            steps: dict[str, LearnerStep] = {}
            for e, alex in self.learners.items():
                t = wanted[e] if teach else None
                first = alex.next_agent_id if self.observers else 0
                value = alex.step(obs, tutor_action=t)
                learned[e] = value
                if t is None and e in WHEELS and value is not None and not ended:
                    log.valid_flags.append(alex.last_decision.from_valid_agent)
                applied[e] = 0.0 if value is None else value
                if self.observers:
                    steps[e] = LearnerStep(value, t, alex.last_decision,
                                           range(first, alex.next_agent_id))
            log.taught += teach
            if self.observers:
                record = TickRecord(stage, mode, seed, world.tick, truth, obs, command,
                                    bool(teach), steps, applied=not ended,
                                    learners=self.learners)
                for observe_tick in self.observers:
                    observe_tick(record)
            if ended:
                break
            state = world.step(applied)
            log.truths.append(state.truth)
            last = state.truth
            if last.complete or world.tick >= max_ticks or (
                    mode != "demonstrate" and end.reason(log.truths) is not None):
                if mode == "demonstrate":
                    break
                # on the bus the world publishes the tick it ends on: the learners act
                # on it and, in a takeover, the tutor teaches it
                ended = True
        log.takeovers = coach.takeovers - takeovers0
        log.ticks = len(log.truths) - 1
        return log

    def trial(self, seed: int, stage: int) -> dict:
        log = self.episode(seed, "silent", stage)
        final = log.truths[-1]
        motor = has_door_motor(stage)
        end = ("complete" if final.complete
               else end_rule(self.cfg, motor).reason(log.truths) or "timeout")
        flags = log.valid_flags
        ref = self.reference(seed)
        return {"seed": seed, "complete": final.complete, "door_reached": final.door_reached,
                "collisions": final.collisions, "sim_time": log.ticks / self.cfg.control_hz,
                "tutor_time": ref["sim_time"], "tutor_detour_s": ref["detour_s"], "end": end,
                "ticks": log.ticks,
                "valid_rate": round(sum(flags) / len(flags), 3) if flags else None,
                "final": (round(final.x, 2), round(final.y, 2)),
                "place": self.world.layout.place(final.x, final.y),
                "door_opening": round(final.door_opening, 2),
                "door_max": round(max(t.door_opening for t in log.truths), 2),
                "path_length": round(path_length([(t.x, t.y) for t in log.truths]), 3)}

    def summarise_trials(self, trials: list[dict], motor: bool) -> dict:
        """The stage's figures over `trials`; `failed_at` counts where the trials that missed
        the stage's goal ended (the task with the door motor, else reaching the door)."""
        n = max(len(trials), 1)
        ratios = [t["sim_time"] / t["tutor_time"] for t in trials
                  if t["complete"] and t["tutor_time"]]
        ends: dict[str, int] = {}
        for t in trials:
            ends[t["end"]] = ends.get(t["end"], 0) + 1
        vr = [t["valid_rate"] for t in trials if t["valid_rate"] is not None]
        detour = [t for t in trials if t["tutor_detour_s"] >= DETOUR_S]
        straight = [t for t in trials if t["tutor_detour_s"] < DETOUR_S]
        places: dict[str, int] = {}
        for t in trials:
            if not (t["complete"] if motor else t["door_reached"]):
                places[t["place"]] = places.get(t["place"], 0) + 1
        return {"by_detour": {name: f"{sum(t['complete'] for t in g)}/"
                              f"{sum(t['door_reached'] for t in g)}/{len(g)}"
                              for name, g in (("straight", straight), ("detour", detour))},
                "n": n, "success": sum(t["complete"] for t in trials) / n,
                "door": sum(t["door_reached"] for t in trials) / n,
                "collision_free": sum(t["collisions"] == 0 for t in trials) / n,
                "driving": sum(is_clean_drive(t["collisions"], t["path_length"])
                               for t in trials) / n,
                "time_vs_tutor": round(statistics.mean(ratios), 2) if ratios else None,
                "valid_rate": round(statistics.mean(vr), 3) if vr else None,
                "ends": ends, "failed_at": places}

    def stage(self, index: int, demo_seeds, corr_seeds, trial_seeds, extra_seeds=(),
              practice_seeds=()) -> dict:
        t0 = time.monotonic()
        self.plug(index)
        ticks = taught = takeovers = 0
        for seed in demo_seeds:
            log = self.episode(seed, "demonstrate", index)
            ticks += log.ticks
            taught += log.taught
        corr = []
        runs = [(seed, None) for seed in corr_seeds] + [
            (seed, practice_start(seed)) for seed in practice_seeds]
        for seed, start in runs:
            log = self.episode(seed, "corrective", index, start)
            ticks += log.ticks
            taught += log.taught
            takeovers += log.takeovers
            f = log.truths[-1]
            corr.append("C" if f.complete else "D" if f.door_reached else "-")
        learn_ticks = ticks
        trials = [self.trial(s, index) for s in trial_seeds]
        ticks += sum(t["ticks"] for t in trials)
        extra = [self.trial(s, index) for s in extra_seeds] if extra_seeds else []
        wheels = [self.learners[e] for e in WHEELS]
        ambs = {e: a.ambiguities() for e, a in self.learners.items()}
        rel: dict[str, list[float]] = {}
        for e in WHEELS:
            for k, v in self.learners[e].relevance().items():
                rel.setdefault(k, []).append(v)
        ranked = sorted(((k, round(statistics.mean(v), 3)) for k, v in rel.items()),
                        key=lambda kv: -kv[1])
        out = {
            "stage": STAGE_NAMES[index], "ticks": ticks, "learn_ticks": learn_ticks,
            "demonstrated_ticks": taught, "takeovers": takeovers, "corrected": "".join(corr),
            "agents": {e: a.n_agents for e, a in self.learners.items()},
            "inconsistent": round(statistics.mean(ambs[e].inconsistent_rate for e in WHEELS), 3),
            "overlaps": sum(ambs[e].n_overlaps for e in WHEELS),
            "relevance_top": ranked[:3], "trials": trials,
            **self.summarise_trials(trials, index == 3), "wall_s": round(time.monotonic() - t0, 1),
        }
        if "door" in self.learners:
            out["door_inconsistent"] = round(ambs["door"].inconsistent_rate, 3)
        if extra:
            out["extra"] = {**self.summarise_trials(extra, index == 3), "trials": extra}
        del wheels
        return out


def fmt_stage(s: dict) -> str:
    line = (f"stage {s['stage']:<2}: success {s['success']:.0%}, door reached {s['door']:.0%}, "
            f"collision-free {s['collision_free']:.0%} (drove {DRIVING_M:g} m "
            f"{s['driving']:.0%}), agents {s['agents']}, "
            f"inconsistent {s['inconsistent']:.2f}, overlaps {s['overlaps']}, "
            f"valid {s['valid_rate']}, ends {s['ends']}, time/tutor {s['time_vs_tutor']}, "
            f"ticks {s['ticks']} (learn {s['learn_ticks']}, taught {s['demonstrated_ticks']}, "
            f"takeovers {s['takeovers']}, corrected {s['corrected']}), {s['wall_s']} s, "
            f"complete/door/n straight {s['by_detour']['straight']} "
            f"detour {s['by_detour']['detour']}, missed the goal at {s['failed_at']}")
    if "extra" in s:
        x = s["extra"]
        line += (f"\n          extra seeds: success {x['success']:.0%}, door {x['door']:.0%}, "
                 f"collision-free {x['collision_free']:.0%} (drove {DRIVING_M:g} m "
                 f"{x['driving']:.0%}), valid {x['valid_rate']}, "
                 f"ends {x['ends']}, complete/door/n straight {x['by_detour']['straight']} "
                 f"detour {x['by_detour']['detour']}, missed the goal at {x['failed_at']}")
    return line


def seeds_for(spec: str | None, default: list[int]) -> list[int]:
    return list(parse_seeds(spec)) if spec else default


def main(argv=None, observers=()) -> int:
    """The command line; `observers` are called with every tick's `TickRecord`."""
    # no abbreviations: benchmarks/trace_trial.py adds options the user did not give
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0], allow_abbrev=False)
    ap.add_argument("--demos", type=str, default=None,
                    help="demos per stage: N or N1a,N1b,N2,N3 (default: PaperConfig's)")
    ap.add_argument("--corrections", type=str, default=None, help="as --demos")
    ap.add_argument("--trial-seeds", default="1000-1009")
    ap.add_argument("--extra-seeds", default="", help="more silent trials after stages 2, 3")
    ap.add_argument("--stage-trials", default="",
                    help="trial seeds for 1a/1b (default: same; 'none' skips them)")
    ap.add_argument("--door-practice", type=int, default=PaperConfig().door_practice,
                    metavar="N", help="stage 3's corrected runs from in front of the door "
                    "(services/runner/practice.py; default 0)")
    ap.add_argument("--nudges", type=parse_rate, default=PaperConfig().nudges, metavar="RATE",
                    help="in the demonstrations, the chance per tick of a nudge "
                    "(services/world/nudge.py)")
    ap.add_argument("--correction-nudges", type=parse_rates,
                    default=PaperConfig().correction_nudges, metavar="RATES",
                    help="in the corrected runs: one rate, or R1a,R1b,R2,R3")
    ap.add_argument("--takeover-after", type=int, default=None)
    ap.add_argument("--takeover-ticks", type=int, default=None)
    ap.add_argument("--stuck-takeover", type=int, default=None,
                    help="corrective: also take over after this many ticks without moving")
    ap.add_argument("--creation-radius", type=float, default=None)
    ap.add_argument("--action-tolerance", type=float, default=None)
    ap.add_argument("--avt-initial", type=float, default=None)
    ap.add_argument("--alex-set", action="append", default=[], metavar="FIELD=VALUE",
                    help="any AlexConfig field for every learner, e.g. winner=specific "
                    "fallback=vote utility_rate=0.5 (repeatable)")
    ap.add_argument("--door-set", action="append", default=[], metavar="FIELD=VALUE",
                    help="AlexConfig fields for the door learner only (on top of --alex-set)")
    ap.add_argument("--demo-offset", type=int, default=0,
                    help="add this to every demonstration/correction seed: an independent "
                    "replicate of the learning phase (the trial seeds stay)")
    ap.add_argument("--stages", type=int, default=4, help="run only the first N stages")
    ap.add_argument("--open-at", type=float, default=None,
                    help="planner: command the door open this far (m) from its centre")
    ap.add_argument("--save", default="", help="save the learners after each stage here")
    ap.add_argument("--resume", default="", help="DIR:STAGE - start at STAGE (1a..3) with the "
                    "learners --save wrote before it")
    ap.add_argument("--planner-set", action="append", default=[], metavar="NAME=VALUE",
                    help="set a float or bool constant of services/tutor/planner.py, "
                    "e.g. WAIT_AT=0.3")
    ap.add_argument("--hide-open-door", action="store_true",
                    help="diagnostic: render the door grey once open (is the open panel's "
                    "white blob what misleads the learners?)")
    ap.add_argument("--pursuit", action="store_true",
                    help="the tutor pure-pursues its A* path everywhere (planner.REACTIVE off)")
    ap.add_argument("--learner", choices=tuple(LEARNERS), default=DEFAULT_LEARNER,
                    help="the learners' config, as `alex experiment paper --learner`; "
                    "--alex-set applies on top")
    ap.add_argument("--baseline", default="", metavar="knn:K",
                    help="act by the K nearest demonstrations instead of ALEX's proposal "
                    "(benchmarks/knn_baseline.py; ALEX still learns, for the figures)")
    ap.add_argument("--beam", type=parse_beam, default=(0.0, 1), metavar="DEG:RAYS",
                    help="the distance sensor as a beam: the nearest of RAYS rays over +-DEG "
                    "(WorldConfig.beam_deg/beam_rays; default one thin ray)")
    ap.add_argument("--obstacles", choices=tuple(OBSTACLE_COLOURS),
                    default=PaperConfig().obstacles,
                    help="the obstacles' colour: yellow, which the camera reports, or grey, "
                    f"which it does not see (default {PaperConfig().obstacles})")
    ap.add_argument("--json", default="")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    open_at = [] if args.open_at is None else [f"OPEN_AT={args.open_at}"]
    for pair in args.planner_set + open_at:
        name, value = pair.split("=", 1)
        current = getattr(planner, name, None)
        if isinstance(current, bool) and value in ("True", "False"):
            setattr(planner, name, value == "True")
        elif isinstance(current, float):
            setattr(planner, name, float(value))
        else:
            ap.error(f"--planner-set: {name} is not a float or bool constant of the planner")
    if args.pursuit:
        planner.REACTIVE = False

    base = PaperConfig()

    def per_stage(text, default):
        if text is None:
            return list(default)
        try:
            counts = parse_counts(text)
        except argparse.ArgumentTypeError as err:
            ap.error(str(err))
        return [counts] * 4 if isinstance(counts, int) else list(counts)

    demos = per_stage(args.demos, [base.demos] * 4)
    corrections = per_stage(args.corrections, base.corrections_per_stage)
    cfg = PaperConfig(trial_seeds=parse_seeds(args.trial_seeds), beam=args.beam,
                      obstacles=args.obstacles, nudges=args.nudges,
                      correction_nudges=args.correction_nudges, **{
        k: getattr(base, k) for k in ("demo_max_s", "trial_max_s", "stuck_s", "control_hz")})
    akw = {k: v for k, v in (("creation_radius", args.creation_radius),
                             ("action_tolerance", args.action_tolerance),
                             ("avt_initial_step", args.avt_initial)) if v is not None}

    def fields(pairs):
        out = {}
        for pair in pairs:
            k, v = pair.split("=", 1)
            ann = AlexConfig.model_fields[k].annotation
            out[k] = v if ann not in (int, float) else ann(v)
        return out

    akw.update(fields(args.alex_set))
    learner = LEARNERS[args.learner].model_dump()
    alex_cfg = AlexConfig(**{**learner, **akw})
    door_cfg = (AlexConfig(**{**learner, **akw, **fields(args.door_set)}) if args.door_set
                else None)
    coach_kw = {}
    defaults = getattr(base, "coach", None)
    for name in ("takeover_after", "takeover_ticks"):
        v = getattr(args, name)
        if v is None and defaults is not None:
            v = getattr(defaults, name, None)
        if v is not None:
            coach_kw[name] = v
    stuck = args.stuck_takeover if args.stuck_takeover is not None else getattr(
        base, "stuck_takeover_ticks", 0)
    knn = 0
    if args.baseline:
        kind, _, k = args.baseline.partition(":")
        if kind != "knn" or not k.isdigit() or int(k) < 1:
            ap.error(f"--baseline takes knn:K with K >= 1, not {args.baseline!r}")
        knn = int(k)
        if args.resume:
            ap.error("--baseline cannot --resume: its demonstrations are not saved")
    deg, rays = cfg.beam
    world = World(WorldConfig(control_hz=cfg.control_hz, beam_deg=deg, beam_rays=rays,
                              obstacles=cfg.obstacles))
    exp = Experiment(cfg, alex_cfg, coach_kw, stuck_after=stuck, door_cfg=door_cfg, knn=knn,
                     world=world, hide_open_door=args.hide_open_door, observers=observers)
    first = 0
    if args.resume:
        folder, name = args.resume.rsplit(":", 1)
        first = STAGE_NAMES.index(name)
        for e in (*WHEELS, "door"):
            path = Path(folder) / f"{STAGE_NAMES[first - 1]}-{e}.alex"
            if path.exists():
                exp.learners[e] = Alex.load(path)
    extra = list(parse_seeds(args.extra_seeds)) if args.extra_seeds else []
    early = (list(cfg.trial_seeds) if not args.stage_trials else [] if args.stage_trials == "none"
             else list(parse_seeds(args.stage_trials)))
    print(f"demos {demos} corrections {corrections} door practice {args.door_practice} "
          f"coach {coach_kw} stuck {stuck} "
          f"alex {alex_cfg.model_dump(exclude_defaults=True)} door {args.door_set} "
          f"distance {beam_words(cfg.beam)} nudges {cfg.nudges:g} corrections nudged "
          f"{','.join(f'{r:g}' for r in cfg.correction_nudges)}", flush=True)
    t0 = time.monotonic()
    stages = []
    total = 0
    for i in range(first, args.stages):
        dseeds = [100 * (i + 1) + args.demo_offset + k for k in range(demos[i])]
        cseeds = [100 * (i + 1) + 50 + args.demo_offset + k for k in range(corrections[i])]
        pseeds = [100 * (i + 1) + 90 + args.demo_offset + k
                  for k in range(args.door_practice)] if i == 3 else []
        s = exp.stage(i, dseeds, cseeds, early if i < 2 else list(cfg.trial_seeds),
                      extra if i >= 2 else (), pseeds)
        total += s["ticks"]
        stages.append(s)
        if args.save:
            Path(args.save).mkdir(parents=True, exist_ok=True)
            for e, alex in exp.learners.items():
                alex.save(Path(args.save) / f"{STAGE_NAMES[i]}-{e}.alex")
        print(fmt_stage(s), flush=True)
        if not args.quiet:
            def tag(t):
                vr = "" if t["valid_rate"] is None else int(100 * t["valid_rate"])
                return f"{t['seed']}:{t['end'][0]}{vr}"

            print("          trials: " + " ".join(tag(t) for t in s["trials"]), flush=True)
    wall = time.monotonic() - t0
    print(f"total ticks {total} (bus-equivalent, excl. extra seeds), wall {wall:.0f} s", flush=True)
    if args.json:
        Path(args.json).write_text(json.dumps({"args": vars(args), "stages": stages,
                                               "ticks": total}, indent=1, default=str))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

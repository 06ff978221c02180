"""`alex compare`'s closed loop: learners fitted on recordings drive the stage-3 rover.

Each learner is fitted, per effector, on the training recordings' tape of it
(services/recorder/compare.py: an ALEX preset taught the ticks as the live learner was,
a scikit-learn baseline fitted on the tutor ticks at once) and then drives every
effector of stage 3 (both wheels and the door) through the engine's in-process back end
(services/runner/inprocess_backend.py): the same World, sensors, `Effector.apply` and
end rule as `alex experiment paper`'s silent trials, on the same trial seeds for every
learner. The back end drives what acts for an effector through its `step(observation,
tutor_action)`, so a baseline goes in behind `BaselineLearner`, that interface; ALEX
is the fitted `Alex` itself. The trials of one learner run one after the other, as a
stage's trials do; a silent trial teaches nothing.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Protocol

from alex_agent.learner import Alex
from alex_agent.presets import DEFAULT_LEARNER, LEARNERS
from services.recorder.compare import BASELINES, Baseline, fit_alex, one_thread
from services.recorder.relearn import Tape
from services.runner.engine import trial_end
from services.runner.inprocess_backend import InProcessBackend
from services.runner.schedule import EFFECTORS, STAGES, PaperConfig

STAGE = len(STAGES) - 1  # stage 3: every sensor, both wheels and the door
TRIAL_SEEDS = PaperConfig().trial_seeds[:5]  # the paper's first five trial seeds


class Learner(Protocol):
    """What the in-process back end drives an effector with."""

    def step(
        self, observation: Mapping[str, float], tutor_action: float | None = None
    ) -> float | None: ...


class BaselineLearner:
    """A fitted baseline behind the learner interface: the tutor's action when it gives
    one (as ALEX applies it), else the baseline's answer. It learns nothing more."""

    def __init__(self, baseline: Baseline) -> None:
        self.baseline = baseline

    def step(
        self, observation: Mapping[str, float], tutor_action: float | None = None
    ) -> float | None:
        if tutor_action is not None:
            return float(tutor_action)
        return self.baseline.answer(observation)


@dataclass(frozen=True)
class LoopScore:
    """One learner's closed-loop trials: per seed, whether it completed, its ticks and
    how it ended (complete, stuck, timeout: `engine.trial_end`)."""

    learner: str
    seeds: tuple[int, ...]
    complete: tuple[bool, ...]
    ticks: tuple[int, ...]
    ends: tuple[str, ...]
    wall_s: float

    @property
    def success(self) -> float:
        return sum(self.complete) / len(self.complete) if self.complete else 0.0

    def cell(self) -> str:
        return f"{self.success:.0%} ({sum(self.complete)}/{len(self.complete)})"


def fit(name: str, tapes: Mapping[str, Tape]) -> dict[str, Learner]:
    """Learner `name` fitted on each effector's tape."""
    missing = [e for e in EFFECTORS if e not in tapes]
    if missing:
        raise ValueError(f"a closed-loop trial needs a tape of every effector: {missing}")
    if name in BASELINES:
        return {e: BaselineLearner(Baseline(name, tapes[e])) for e in EFFECTORS}
    return {e: fit_alex(name, tapes[e]) for e in EFFECTORS}


def closed_loop(
    name: str,
    learners: Mapping[str, Learner],
    seeds: Iterable[int] = TRIAL_SEEDS,
    progress: Callable[[str], None] | None = None,
) -> LoopScore:
    """Silent stage-3 trials on `seeds` with `learners` (one per effector) acting."""
    seeds = tuple(seeds)
    config = LEARNERS.get(name, LEARNERS[DEFAULT_LEARNER])  # for the back end's own learners
    cfg = PaperConfig(demos=0, corrections=0, trial_seeds=seeds, learner=config)
    began = time.monotonic()
    backend = InProcessBackend(cfg, policy=lambda effector, _alex: learners[effector])
    complete, ticks, ends = [], [], []
    try:
        for stage in range(STAGE + 1):
            backend.start_stage(stage)
        for learner in learners.values():
            if isinstance(learner, Alex):  # told of every device, as a hot-plug tells it
                _declare_missing(learner, backend)
        for seed in seeds:
            with one_thread():
                episode = backend.run_episode(seed, "silent", STAGE)
            complete.append(episode.final.complete)
            ticks.append(len(episode.truths))
            ends.append(trial_end(episode, cfg, door_motor=True))
            if progress is not None:
                progress(f"  {name:<10} seed {seed:<5} {ticks[-1]:>4} ticks  {ends[-1]}")
    finally:
        backend.close()
    return LoopScore(
        name, seeds, tuple(complete), tuple(ticks), tuple(ends), time.monotonic() - began
    )


def _declare_missing(alex: Alex, backend: InProcessBackend) -> None:
    """Declare the stage's signals the recordings did not tell the learner of."""
    known = {s.id for s in alex.signals}
    for sensor in backend.sensors.values():
        for spec in sensor.signals:
            signal = f"{sensor.id}/{spec.name}"
            if signal not in known:
                alex.declare_signal(signal, spec.min, spec.max)


__all__ = ["TRIAL_SEEDS", "BaselineLearner", "LoopScore", "closed_loop", "fit"]

"""`alex compare`: learners fitted on the demonstrations of some recordings, judged on
the demonstrations of others.

Each effector's ticks are read from the recordings through the learner service's own
barrier (`relearn.tape`): the observation a live learner would have had at each tick
and the tutor's value. A learner is fitted on the training recordings' ticks in order
(ALEX learns from each tutor tick as it does live; a baseline is fitted on the tutor
ticks at once) and asked, on every tutor tick of each held-out recording, what it would
do with the tutor silent. It agrees when its answer is within the learner's action
tolerance of the tutor's (`AlexConfig.action_tolerance` of the range, as ALEX counts
its own agreements). The baselines are scikit-learn's k-nearest-neighbours regressor
(k = 1, 5, on standardised signals) and a regression tree; an absent signal is 0 with a
presence column beside it. Fitting and asking are timed; a learner's size is its agents
(ALEX), its training samples (k-NN) or its nodes (tree).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from contextlib import AbstractContextManager, nullcontext
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from alex_agent.learner import Alex
from alex_agent.presets import DEFAULT_LEARNER, LEARNERS
from services.recorder.relearn import Tape, tape

BASELINES = ("knn1", "knn5", "tree")
DEFAULT_LEARNERS = (DEFAULT_LEARNER, "spec", *BASELINES)
TOLERANCE = LEARNERS[DEFAULT_LEARNER].action_tolerance  # the baselines' agreement


@dataclass(frozen=True)
class Score:
    learner: str
    effector: str
    size: int
    fit_s: float
    agreement: tuple[float | None, ...]  # per held-out recording (None: no tutor tick)
    tutor_ticks: tuple[int, ...]

    @property
    def overall(self) -> float | None:
        n = sum(self.tutor_ticks)
        if not n:
            return None
        pairs = zip(self.agreement, self.tutor_ticks, strict=True)
        return sum((a or 0.0) * t for a, t in pairs) / n


def taught(t: Tape) -> list[tuple[dict[str, float], float, int]]:
    return [(obs, value, f) for obs, value, f in t.ticks if value is not None]


Fitted = tuple[Callable[[dict[str, float]], float | None], int, float]
"""How to ask a fitted learner, its size, and the tolerance it is judged with."""


def fit_alex(name: str, train: Tape) -> Alex:
    """An ALEX learner of preset `name` taught the training ticks as the live one was."""
    alex = Alex(action_range=train.action_range, config=LEARNERS[name])
    train.replay(alex)  # the ticks and the signals' ranges, as the live learner had them
    return alex


def _alex(name: str, train: Tape) -> Fitted:
    alex = fit_alex(name, train)

    def ask(observation: dict[str, float]) -> float | None:
        value = alex.propose(observation)
        alex.settle()  # no tutor: nothing is learnt
        return value

    lo, hi = train.action_range
    return ask, alex.n_agents, LEARNERS[name].action_tolerance * (hi - lo)


class Baseline:
    """A scikit-learn baseline fitted on the training recordings' tutor ticks at once:
    `answer` is its action for an observation, `size` its training samples (k-NN) or
    nodes (tree)."""

    def __init__(self, name: str, train: Tape) -> None:
        from sklearn.neighbors import KNeighborsRegressor
        from sklearn.pipeline import make_pipeline
        from sklearn.preprocessing import StandardScaler
        from sklearn.tree import DecisionTreeRegressor

        ticks = taught(train)
        self.name, self.signals = name, sorted({s for obs, _, _ in ticks for s in obs})
        x = np.array([self._features(obs) for obs, _, _ in ticks], dtype=float)
        y = np.array([value for _, value, _ in ticks], dtype=float)
        self.model: Any
        if name == "tree":
            self.model = DecisionTreeRegressor(random_state=0).fit(x, y)
            self.size = int(self.model.tree_.node_count)
        else:
            k = min(int(name.removeprefix("knn")), len(y))
            self.model = make_pipeline(StandardScaler(), KNeighborsRegressor(n_neighbors=k))
            self.model.fit(x, y)
            self.size = len(y)

    def _features(self, observation: Mapping[str, float]) -> list[float]:
        present = [float(s in observation) for s in self.signals]
        return [observation.get(s, 0.0) for s in self.signals] + present

    def answer(self, observation: Mapping[str, float]) -> float:
        return float(self.model.predict(np.array([self._features(observation)]))[0])


def _baseline(name: str, train: Tape) -> Fitted:
    model = Baseline(name, train)
    lo, hi = train.action_range
    return model.answer, model.size, TOLERANCE * (hi - lo)


def one_thread() -> AbstractContextManager[object]:
    """Native thread pools at one thread: scikit-learn's k-NN asked one observation at a
    time spends far longer starting threads than computing on a loaded machine."""
    try:
        from threadpoolctl import threadpool_limits
    except ImportError:  # scikit-learn brings it; ALEX alone does not need it
        return nullcontext()
    limits: AbstractContextManager[object] = threadpool_limits(1)
    return limits


def score(name: str, effector: str, train: Tape, held_out: Tape, files: int) -> Score:
    fit = _baseline if name in BASELINES else _alex
    began = time.process_time()
    ask, size, tolerance = fit(name, train)
    fit_s = time.process_time() - began
    agree, count = [0] * files, [0] * files
    with one_thread():
        answers = [(ask(obs), value, f) for obs, value, f in taught(held_out)]
    for answer, value, f in answers:
        count[f] += 1
        agree[f] += answer is not None and abs(answer - value) <= tolerance
    return Score(
        name,
        effector,
        size,
        fit_s,
        tuple(a / n if n else None for a, n in zip(agree, count, strict=True)),
        tuple(count),
    )


def compare(
    train: list[Path],
    held_out: list[Path],
    effectors: list[str],
    learners: list[str],
    tapes: dict[str, Tape] | None = None,
) -> list[Score]:
    """Each learner fitted on `train` and judged on `held_out`, per effector. `tapes`
    keeps the training recordings' tape of each effector (read when absent), for a
    closed-loop run to fit on without reading the files again."""
    tapes = {} if tapes is None else tapes
    out: list[Score] = []
    for effector in effectors:
        if effector not in tapes:
            tapes[effector] = tape(train, effector)
        fitted, judged = tapes[effector], tape(held_out, effector)
        if not taught(fitted):
            raise ValueError(f"the training recordings hold no demonstration of {effector}")
        out.extend(score(n, effector, fitted, judged, len(held_out)) for n in learners)
    return out


def table(
    scores: list[Score], held_out: list[Path], success: Mapping[str, str] | None = None
) -> list[str]:
    """The comparison as a Markdown table; `success` adds a column of each learner's
    closed-loop stage-3 success (one for all its effectors, so on each of its rows)."""
    names = [p.name for p in held_out]
    head = ["learner", "effector", "size", "fit s", "agreement", *names]
    if success is not None:
        head.append("stage 3 success")
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    for s in scores:
        cells = [
            s.learner,
            s.effector,
            str(s.size),
            f"{s.fit_s:.2f}",
            "-" if s.overall is None else f"{s.overall:.0%}",
            *(
                "-" if a is None else f"{a:.0%} of {n}"
                for a, n in zip(s.agreement, s.tutor_ticks, strict=True)
            ),
        ]
        if success is not None:
            cells.append(success.get(s.learner, "-"))
        lines.append("| " + " | ".join(cells) + " |")
    return lines

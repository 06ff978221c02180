"""Fixed classification tasks through the learner's public API: one pass of demonstrations,
then exploitation without a tutor.

Each task gives train and test points over named signals and a class per point; the class
is the action (0, 1, 2, ...) and the learner's action range is (0, number of classes - 1).
The learner sees the training points one by one with the tutor's class (``Alex.step(x, c)``),
then answers the test points without a tutor; its answer counts as right when it is the
nearest class to the true one.

- ``iris``: scikit-learn's iris, a stratified 75/25 split (random_state 0).
- ``regions-noise``: a 2-D task of three regions (x < 0.5; x >= 0.5 and y < 0.5; the rest)
  with four uniform noise signals beside x and y.
- ``moons``: ``make_moons(600, noise=0.25, random_state=0)``, a 75/25 split, min-max scaled
  on the training points; 5-NN on the same scaled inputs is the bar.

    python -m benchmarks.fixed_tasks [--learner NAME]
"""

from __future__ import annotations

import argparse
import time
from dataclasses import dataclass

import numpy as np

from alex_agent import Alex, AlexConfig
from alex_agent.presets import DEFAULT_LEARNER, LEARNERS


@dataclass(frozen=True)
class Task:
    name: str
    signals: tuple[str, ...]
    x_train: np.ndarray
    y_train: np.ndarray
    x_test: np.ndarray
    y_test: np.ndarray
    deciding: tuple[str, ...]  # the signals the class depends on


def iris() -> Task:
    from sklearn.datasets import load_iris
    from sklearn.model_selection import train_test_split

    data = load_iris()
    xa, xb, ya, yb = train_test_split(
        data.data, data.target, test_size=0.25, stratify=data.target, random_state=0
    )
    names = ("sepal_length", "sepal_width", "petal_length", "petal_width")
    return Task("iris", names, xa, ya, xb, yb, ("petal_length", "petal_width"))


def _regions(n: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    x = rng.random((n, 6))
    y = np.where(x[:, 0] < 0.5, 0, np.where(x[:, 1] < 0.5, 1, 2))
    return x, y


def regions_noise(seed: int = 0) -> Task:
    rng = np.random.default_rng(seed)
    xa, ya = _regions(400, rng)
    xb, yb = _regions(1000, rng)
    names = ("x", "y", "noise_1", "noise_2", "noise_3", "noise_4")
    return Task("regions-noise", names, xa, ya, xb, yb, ("x", "y"))


def moons() -> Task:
    from sklearn.datasets import make_moons
    from sklearn.model_selection import train_test_split

    x, y = make_moons(600, noise=0.25, random_state=0)
    xa, xb, ya, yb = train_test_split(x, y, test_size=0.25, random_state=0)
    lo, hi = xa.min(axis=0), xa.max(axis=0)
    return Task(
        "moons", ("u", "v"), (xa - lo) / (hi - lo), ya, (xb - lo) / (hi - lo), yb, ("u", "v")
    )


TASKS = {"iris": iris, "regions-noise": regions_noise, "moons": moons}


@dataclass(frozen=True)
class Result:
    task: str
    accuracy: float
    agents: int
    from_valid: float  # share of test answers given by a valid agent
    relevance: dict[str, float]
    fit_s: float


def run(task: Task, config: AlexConfig) -> Result:
    n_classes = int(max(task.y_train.max(), task.y_test.max())) + 1
    alex = Alex(action_range=(0.0, float(n_classes - 1)), config=config)
    for s, lo, hi in zip(
        task.signals, task.x_train.min(axis=0), task.x_train.max(axis=0), strict=True
    ):
        alex.declare_signal(s, float(lo), float(hi))  # as a device declares its range
    t0 = time.perf_counter()
    for x, c in zip(task.x_train, task.y_train, strict=True):
        alex.step(dict(zip(task.signals, x.tolist(), strict=True)), float(c))
    fit_s = time.perf_counter() - t0
    right = valid = 0
    for x, c in zip(task.x_test, task.y_test, strict=True):
        a = alex.step(dict(zip(task.signals, x.tolist(), strict=True)))
        right += a is not None and round(a) == int(c)
        d = alex.last_decision
        valid += d is not None and d.from_valid_agent
    n = len(task.y_test)
    return Result(task.name, right / n, alex.n_agents, valid / n, alex.relevance(), fit_s)


def knn_accuracy(task: Task, k: int) -> float:
    from sklearn.neighbors import KNeighborsClassifier

    model = KNeighborsClassifier(n_neighbors=k).fit(task.x_train, task.y_train)
    return float((model.predict(task.x_test) == task.y_test).mean())


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument(
        "--learner",
        choices=sorted(LEARNERS),
        default=None,
        help="one preset (default: every preset)",
    )
    a = p.parse_args(argv)
    names = [a.learner] if a.learner else sorted(LEARNERS, key=lambda n: n != DEFAULT_LEARNER)
    print(
        f"{'task':14} {'learner':11} {'accuracy':>8} {'agents':>6} {'valid':>6} "
        f"{'1-NN':>6} {'5-NN':>6}  most relevant"
    )
    for make in TASKS.values():
        task = make()
        k1, k5 = knn_accuracy(task, 1), knn_accuracy(task, 5)
        for name in names:
            r = run(task, LEARNERS[name])
            top = sorted(r.relevance, key=lambda s: -r.relevance[s])[:3]
            rel = ", ".join(f"{s} {r.relevance[s]:.2f}" for s in top)
            print(
                f"{task.name:14} {name:11} {r.accuracy:8.3f} {r.agents:6d} "
                f"{r.from_valid:6.2f} {k1:6.3f} {k5:6.3f}  {rel}"
            )
    if DEFAULT_LEARNER in names:
        print("targets (default learner):", targets(LEARNERS[DEFAULT_LEARNER]))
    return 0


def targets(config: AlexConfig) -> dict[str, bool]:
    """The learner that generalises: iris >= 0.97 with <= 10 agents, the noisy regions
    >= 0.97 with <= 30, moons at least as accurate as 5-NN."""
    iris_r, noise_r = run(iris(), config), run(regions_noise(), config)
    moons_task = moons()
    return {
        "iris_ge_0.97_le_10_agents": iris_r.accuracy >= 0.97 and iris_r.agents <= 10,
        "regions_noise_ge_0.97_le_30_agents": noise_r.accuracy >= 0.97 and noise_r.agents <= 30,
        "moons_ge_5nn": run(moons_task, config).accuracy >= knn_accuracy(moons_task, 5),
    }


if __name__ == "__main__":
    raise SystemExit(main())

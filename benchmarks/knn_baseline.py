"""A baseline for the in-process run: k-nearest-neighbour behavioural cloning.

`KnnPolicy` wraps an `Alex` learner: the learner still learns every tick (so the
run's agents, ambiguities and relevance stay ALEX's), but the action applied when
the tutor is silent is the majority action of the k demonstrations nearest to the
observation, not ALEX's proposal. Distances are Euclidean over the signals in units
of their declared span; only demonstrations that saw every signal known now take part
while any exist (an earlier stage's demonstrations, recorded before a sensor joined,
cannot be compared on it). Ties in the vote go to the action of the nearest among the
tied. It answers one question: is the learner, or what is demonstrated and sensed, the
limit? (`python -m benchmarks.paper_inprocess --baseline knn:5`.)
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np


class KnnPolicy:
    def __init__(self, alex, k: int = 5, tolerance: float | None = None) -> None:
        if k < 1:
            raise ValueError(f"k must be at least 1, not {k}")
        self.alex, self.k = alex, k
        self.tolerance = alex.tolerance if tolerance is None else tolerance
        self.keys: list[str] = []
        self.span: dict[str, float] = {}
        self._rows: list[np.ndarray] = []
        self._actions: list[float] = []
        self._observations: list[dict[str, float]] = []  # as given, for nearest_demonstration
        self._table: np.ndarray | None = None  # the rows as one array, rebuilt when stale

    # what the in-process back end reads from what acts
    def declare_signal(self, signal_id: str, lo: float, hi: float) -> None:
        self.alex.declare_signal(signal_id, lo, hi)
        if signal_id not in self.span:
            self.keys.append(signal_id)
        self.span[signal_id] = max(float(hi) - float(lo), 1e-6)

    @property
    def n_agents(self) -> int:
        return self.alex.n_agents

    @property
    def last_decision(self):
        return self.alex.last_decision

    def relevance(self) -> dict[str, float]:
        return self.alex.relevance()

    def ambiguities(self):
        return self.alex.ambiguities()

    def save(self, path) -> None:
        """Saves the ALEX learner (its agents), not the demonstrations."""
        self.alex.save(path)

    @property
    def n_demonstrations(self) -> int:
        return len(self._actions)

    def step(self, observation: Mapping[str, float], tutor_action: float | None = None):
        self.alex.step(observation, tutor_action=tutor_action)
        x = self._vector(observation)
        if tutor_action is not None:
            self._rows.append(x)
            self._actions.append(float(tutor_action))
            self._observations.append(
                {k: float(observation[k]) for k in self.keys if k in observation}
            )
            self._table = None
            return float(tutor_action)
        return self.propose(x)

    def _vector(self, observation: Mapping[str, float]) -> np.ndarray:
        return np.array([observation.get(k, np.nan) / self.span[k] for k in self.keys])

    def _nearest_rows(self, x: np.ndarray) -> np.ndarray:
        """The k demonstrations nearest to x, nearest first (ties: the earlier)."""
        if self._table is None or self._table.shape[1] != x.size:
            self._table = np.full((len(self._rows), x.size), np.nan)
            for i, row in enumerate(self._rows):
                self._table[i, : row.size] = row
        table = self._table
        full = ~np.isnan(table).any(axis=1)
        rows = np.flatnonzero(full) if full.any() else np.arange(len(table))
        d = np.nansum((table[rows] - x) ** 2, axis=1)
        return rows[np.argsort(d, kind="stable")[: self.k]]

    def propose(self, x: np.ndarray) -> float | None:
        if not self._rows:
            return None
        acts = np.asarray(self._actions)[self._nearest_rows(x)]
        votes = np.array([np.sum(np.abs(acts - a) <= self.tolerance) for a in acts])
        return float(acts[int(np.flatnonzero(votes == votes.max())[0])])

    def nearest_demonstration(self, observation: Mapping[str, float]):
        """``(values, action)`` of the demonstration nearest to ``observation`` as this
        baseline sees it (``values``: the declared signals it had, as they were read);
        None before any. Learns nothing."""
        if not self._rows:
            return None
        i = int(self._nearest_rows(self._vector(observation))[0])
        return dict(self._observations[i]), self._actions[i]

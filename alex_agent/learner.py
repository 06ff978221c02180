"""``Alex``: one ALEX learner for one effector (docs/algorithm.md, rule by rule)."""

from __future__ import annotations

import math
import os
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
import numpy.typing as npt

from . import adapt, decide, diagnostics
from .agents import AgentTable
from .config import AlexConfig
from .signals import SignalTable
from .state import AgentTableView, DemoWindowView, SignalTableView
from .views import Ambiguities, SignalView, Snapshot, Stats
from .window import DemoWindow

if TYPE_CHECKING:
    from .store import SqliteStore

# the stored rows ``Alex._restore`` takes (see its docstring)
SignalRow = tuple[int, str, float | None, float | None, float | None, float | None]
AgentRow = tuple[int, int, float, float, int, int, int, np.ndarray]
DemoRow = tuple[int, float, np.ndarray, np.ndarray]

# AlexConfig.boxes kept clear of the other actions' demonstrations: (expand, create)
KEPT_CLEAR = {
    "exclusive": (adapt.exclusive_expand, adapt.exclusive_create),
    "separating": (adapt.separating_expand, adapt.separating_create),
}


@dataclass(frozen=True, slots=True)
class Decision:
    """What the last step did. ``proposal`` is what ALEX would output without a tutor (best
    valid agent, else the nearest); ``action`` what was applied (T when the tutor spoke)."""

    tick: int
    tutor_present: bool
    action: float | None
    proposal: float | None
    agent_id: int | None
    utility: float | None
    from_valid_agent: bool
    n_valid: int


@dataclass(slots=True)
class Counters:
    """Ticks, demonstrations, agreements (proposal == tutor), agents created / destroyed."""

    ticks: int = 0
    demonstrations: int = 0
    agreements: int = 0
    agents_created: int = 0
    agents_destroyed: int = 0


class Alex:
    """Learns one effector's behaviour from a tutor's demonstrations.

    ``Alex(action_range=(lo, hi), config=AlexConfig(), store=None)``. With ``store`` (a
    path), every step's adaptations are committed to SQLite before ``step`` returns, and an
    existing store is reopened with its full learner state (its config and action range
    must match the arguments, when given).

    ``step(observation, tutor_action=None)``: with a tutor action, learn (utility update,
    reduction, suppression, expansion, creation) and return the tutor's action (clipped to
    the range); without, return the proposal (None with no agent). Unknown signal ids are
    added as columns (existing agents stay unbounded on them); a signal missing from the
    observation is ignored, and a demonstration with no signal at all is applied but not
    learnt (it has no context); NaN, inf or non-numeric values raise ValueError and change
    nothing.

    Read-only state (each settles a proposed tick first; see ``alex_agent.state``):
    ``signal_table`` (signal ids, declared ranges, observed extent, spans, the last
    observation), ``agent_table`` (every living agent's action, utility, counters, bounds,
    AVT steps and feedback, ``next_id``), ``demo_window`` (the remembered demonstrations);
    their arrays are non-writeable views, valid until the learner next changes. Also
    ``signals`` (``SignalView`` per signal), ``n_agents``, ``next_agent_id``, ``counters``,
    ``last_decision`` and the inspections ``stats()``, ``snapshot()``, ``relevance()``,
    ``ambiguities()``.
    """

    def __init__(
        self,
        action_range: tuple[float, float] = (-1.0, 1.0),
        config: AlexConfig | None = None,
        store: str | os.PathLike[str] | None = None,
    ) -> None:
        lo, hi = (float(v) for v in action_range)
        if not (math.isfinite(lo) and math.isfinite(hi) and lo < hi):
            raise ValueError(f"action_range must be finite with lo < hi, got {action_range!r}")
        self.action_range = (lo, hi)
        self.config = config or AlexConfig()
        self.tolerance = self.config.action_tolerance * (hi - lo)
        self._new_tables()
        self.counters = Counters()
        self.last_decision: Decision | None = None
        self._proposed = False  # a tick proposed and not yet settled (learnt, committed)
        # that tick's demonstration: rows, action, deciders
        self._demo: tuple[np.ndarray, float, np.ndarray | None] | None = None
        self._store: SqliteStore | None = None
        if store is not None:
            from .store import SqliteStore

            self._store = SqliteStore(Path(store))
            self._store.attach(self, explicit_config=config)

    def _new_tables(self) -> None:
        """Empty signal, agent and demonstration tables, sized by ``self.config`` (a store
        calls it again once it has read the config it was written with)."""
        self._sig = SignalTable(self.config.span_floor)
        self._agents = AgentTable(0, self.config.initial_capacity)
        self._window = DemoWindow(self.config.window_capacity)

    # -- signals ---------------------------------------------------------------------------
    def declare_signal(
        self, signal_id: str, min: float | None = None, max: float | None = None
    ) -> None:
        """Declare a signal (optionally its range, metadata used only to normalise)."""
        self.settle()
        bounds = [v for v in (min, max) if v is not None]
        if any(not math.isfinite(float(v)) for v in bounds) or (len(bounds) == 1):
            raise ValueError("declare both min and max, finite, or neither")
        if bounds and float(bounds[0]) > float(bounds[1]):  # here bounds == [min, max]
            raise ValueError(f"min {min} > max {max}")
        i = self._sig.index.get(signal_id)
        if i is None:
            self._add_signal(signal_id)
            i = self._sig.index[signal_id]
        if bounds:
            self._sig.declare(i, float(bounds[0]), float(bounds[1]))
        self._flush()

    def _add_signal(self, signal_id: str) -> None:
        self._sig.add(signal_id)
        self._agents.add_column()
        self._window.add_column()

    @property
    def signal_table(self) -> SignalTableView:
        """The signals, read-only (see ``alex_agent.state.SignalTableView``)."""
        self.settle()
        return SignalTableView.of(self._sig)

    @property
    def agent_table(self) -> AgentTableView:
        """The living agents, read-only (see ``alex_agent.state.AgentTableView``)."""
        self.settle()
        return AgentTableView.of(self._agents)

    @property
    def demo_window(self) -> DemoWindowView:
        """The remembered demonstrations, read-only (``alex_agent.state.DemoWindowView``)."""
        self.settle()
        return DemoWindowView.of(self._window)

    @property
    def store_path(self) -> Path | None:
        """The path of the attached store, None when the learner lives in memory only."""
        return None if self._store is None else self._store.path

    @property
    def signals(self) -> list[SignalView]:
        """Known signals in column order, with declared range, observed extent and span."""
        return diagnostics.signal_views(self._sig)

    @property
    def n_agents(self) -> int:
        return self._agents.n

    @property
    def next_agent_id(self) -> int:
        """The id the next new agent gets. Ids are never reused, so the agents a step
        created are those from this value before it up to this value after it."""
        return self._agents.next_id

    # -- the tick ---------------------------------------------------------------------------
    def step(
        self, observation: Mapping[str, float], tutor_action: float | None = None
    ) -> float | None:
        """One tick; see the class docstring. Returns the applied action or None."""
        applied = self.propose(observation, tutor_action)
        self.settle()
        return applied

    def propose(
        self, observation: Mapping[str, float], tutor_action: float | None = None
    ) -> float | None:
        """The first half of `step`: decide and return the applied action, as `step` does.
        Learning the demonstration and committing the step wait for `settle()` (or for the
        next call that changes the learner), so a caller can act before paying for them."""
        self.settle()
        if tutor_action is not None:
            tutor_action = self._check_action(tutor_action)
        sig, agents = self._sig, self._agents
        for _ in sig.load(observation):  # hot-plugged signals: a new column everywhere
            agents.add_column()
            self._window.add_column()
        valid_rows = agents.valid(sig.xa, sig.xb)
        cfg = self.config
        among = decide.deciders(agents, sig, cfg.deciders)
        candidates = valid_rows if among is None else decide.restrict(valid_rows, among, agents.n)
        row = decide.best_valid(agents, candidates, sig)
        from_valid = row is not None
        if row is None:
            row = decide.fallback(agents, sig, cfg.fallback, among)
        proposal = None if row is None else float(agents.action[row])
        agent_id = None if row is None else int(agents.ids[row])
        utility = None if row is None else float(agents.utility[row])
        self.counters.ticks += 1
        if tutor_action is not None and sig.present.any():
            self._demo = (valid_rows, tutor_action, among)
            if proposal is not None and abs(proposal - tutor_action) <= self.tolerance:
                self.counters.agreements += 1
        applied = tutor_action if tutor_action is not None else proposal
        self.last_decision = Decision(
            self.counters.ticks,
            tutor_action is not None,
            applied,
            proposal,
            agent_id,
            utility,
            from_valid,
            int(valid_rows.size),
        )
        self._proposed = True
        return applied

    def settle(self) -> None:
        """The second half of `step`: learn the proposed tick's demonstration, if it had
        one, and commit the tick to the store. Does nothing when nothing is proposed."""
        if not self._proposed:
            return
        demo, self._demo, self._proposed = self._demo, None, False
        if demo is not None:
            self._learn(*demo)
        self._flush()

    def _check_action(self, value: object) -> float:
        if isinstance(value, bool) or not isinstance(value, int | float | np.number):
            raise ValueError(f"tutor action {value!r} is not a number")
        value = float(value)
        if not math.isfinite(value):
            raise ValueError(f"tutor action {value!r} is not finite")
        return min(max(value, self.action_range[0]), self.action_range[1])

    def _learn(self, valid_rows: np.ndarray, t: float, among: np.ndarray | None) -> None:
        """Feedback, reduction + suppression, expansion, creation; then remember the demo.
        ``among``: the deciders' rows (None: every agent); with ``covers='deciders'`` only a
        decider that agrees makes the demonstration known, and only deciders expand."""
        agents, sig, cfg, tol = self._agents, self._sig, self.config, self.tolerance
        same = np.abs(agents.action[valid_rows] - t) <= tol
        rate = cfg.utility_rate
        agents.utility[valid_rows] = agents.utility[valid_rows] * (1.0 - rate) + same * rate
        agents.n_valid[valid_rows] += 1
        agents.n_right[valid_rows[same]] += 1
        agents.n_wrong[valid_rows[~same]] += 1
        agents.changed.update(agents.ids[valid_rows].tolist())
        deciders = None  # by id (rows shift when reduction removes an agent): is a decider
        if cfg.covers == "deciders" and among is not None:
            deciders = np.zeros(agents.next_id, bool)
            deciders[agents.ids[among]] = True
            known = bool(deciders[agents.ids[valid_rows[same]]].any())
        else:
            known = bool(same.any())
        for aid in agents.ids[valid_rows[~same]].tolist():
            if adapt.reduce(agents, sig, self._window, cfg, agents.row_of[aid], tol):
                self.counters.agents_destroyed += 1
        if not known:
            rows = agents.extensible(sig.xa, sig.xb)
            rows = rows[np.abs(agents.action[rows] - t) <= tol]
            if deciders is not None:
                rows = rows[deciders[agents.ids[rows]]]
            target = decide.nearest(agents, sig, rows) if rows.size else None
            if cfg.boxes in KEPT_CLEAR:
                grow, make = KEPT_CLEAR[cfg.boxes]
                window = self._window
                if target is None or not grow(agents, sig, window, cfg, target, tol):
                    make(agents, sig, window, cfg, t, tol)
                    self.counters.agents_created += 1
            elif target is not None:
                adapt.expand(agents, sig, cfg, target)
            else:
                adapt.create(agents, sig, cfg, t)
                self.counters.agents_created += 1
        self._window.push(sig.x, sig.present, t)
        self.counters.demonstrations += 1

    def _flush(self) -> None:
        """Commit this step's changes to the store (if any), then forget the change sets."""
        if self._store is not None:
            self._store.commit(
                self,
                self._sig.changed,
                self._agents.changed,
                self._agents.removed,
                self._window.changed,
            )
        self._agents.changed.clear()
        self._agents.removed.clear()
        self._sig.changed.clear()
        self._window.changed.clear()

    # -- state writers: the store's restore and alex_agent.synthetic only -----------------
    def _restore(
        self,
        config: AlexConfig,
        signals: Iterable[SignalRow],
        agents: Iterable[AgentRow],
        demos: Iterable[DemoRow],
        state: dict[str, Any],
    ) -> None:
        """Replace the whole state by a stored one: ``signals`` rows ``(col, id,
        declared_min, declared_max, lo, hi)`` in column order, ``agents`` rows ``(id, row,
        action, utility, n_valid, n_right, n_wrong, bounds)`` in row order (``bounds``:
        ``[6, k]`` lo, hi, step_lo, step_hi, feedback_lo, feedback_hi over the first k
        signals; later ones unbounded), ``demos`` rows ``(slot, action, x, present)`` and
        ``state`` (counters, next_id, window_seq, last_decision as dicts)."""
        self.config = config
        lo, hi = self.action_range
        self.tolerance = config.action_tolerance * (hi - lo)
        self._new_tables()
        sig, ag, win = self._sig, self._agents, self._window
        for col, sid, dmin, dmax, slo, shi in signals:
            if col != sig.m:
                raise ValueError("stored signal columns are not contiguous")
            self._add_signal(sid)
            sig.declared_min[col], sig.declared_max[col] = dmin, dmax
            sig.lo[col] = math.inf if slo is None else slo
            sig.hi[col] = -math.inf if shi is None else shi
            sig._refresh_span(col)
        m = sig.m
        for aid, row, action, utility, nv, nr, nw, b in agents:
            k = b.shape[1]
            full = np.zeros((6, m))
            full[0], full[1] = -np.inf, np.inf
            full[:, :k] = b
            r = ag.add(action, utility, full[0], full[1], full[2], full[3], agent_id=aid)
            if r != row:
                raise ValueError("stored agent rows are not contiguous")
            ag.flo[:, r], ag.fhi[:, r] = full[4], full[5]
            ag.n_valid[r], ag.n_right[r], ag.n_wrong[r] = nv, nr, nw
        for slot, action, x, present in demos:
            win.x[slot, : x.size] = np.where(present, x, np.nan)  # NaN exactly where absent
            win.present[slot, : x.size] = present
            win.action[slot] = action
        for k, v in state["counters"].items():
            setattr(self.counters, k, v)
        ag.next_id, win.seq = state["next_id"], state["window_seq"]
        d = state["last_decision"]
        self.last_decision = None if d is None else Decision(**d)
        for changes in (ag.changed, ag.removed, sig.changed, win.changed):
            changes.clear()

    def _insert_agent(
        self,
        action: float,
        utility: float,
        lo: npt.ArrayLike,
        hi: npt.ArrayLike,
        dlo: npt.ArrayLike,
        dhi: npt.ArrayLike,
        n_valid: int = 0,
    ) -> int:
        """Add an agent with these bounds and AVT steps (length-m vectors); returns its id.
        Not a learning step: for building exact states (``alex_agent.synthetic``)."""
        self.settle()
        ag = self._agents
        r = ag.add(float(action), float(utility), lo, hi, dlo, dhi)
        ag.n_valid[r] = n_valid
        return int(ag.ids[r])

    def _remember(self, x: npt.ArrayLike, present: npt.ArrayLike, action: float) -> None:
        """Push a demonstration into the window without learning it (``synthetic``)."""
        self.settle()
        self._window.push(np.asarray(x, float), np.asarray(present, bool), float(action))

    def _reserve(self, n_agents: int) -> None:
        """Preallocate agent rows for ``n_agents`` (``synthetic``)."""
        self._agents.reserve(n_agents)

    # -- inspection -------------------------------------------------------------------------
    # each settles a proposed tick first, so it never shows a tick half done
    def stats(self) -> Stats:
        """Counters, agent and signal counts, agreement rate, agents per demonstration."""
        self.settle()
        return diagnostics.stats(self)

    def snapshot(self) -> Snapshot:
        """Every context agent (ids in creation order) with bounds and AVT steps."""
        self.settle()
        return diagnostics.snapshot(self)

    def relevance(self) -> dict[str, float]:
        """Per signal, how much the agents' bounds discriminate (contrast, see the spec)."""
        self.settle()
        return diagnostics.relevance(self)

    def ambiguities(self, max_pairs: int = 100) -> Ambiguities:
        """Overlapping agents of different actions and the inconsistent-demonstration rate."""
        self.settle()
        return diagnostics.ambiguities(self, max_pairs)

    # -- persistence ------------------------------------------------------------------------
    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the full learner state to a fresh SQLite file at ``path`` (atomic replace)."""
        from .store import save_to

        self.settle()
        save_to(self, Path(path))

    @classmethod
    def load(cls, path: str | os.PathLike[str]) -> Alex:
        """A learner restored from a store or a saved file (not attached to it)."""
        from .store import load_from

        return load_from(cls, Path(path))

    def close(self) -> None:
        """Close the attached store, if any (the learner stays usable in memory)."""
        try:
            self.settle()
        finally:
            if self._store is not None:
                self._store.close()
                self._store = None

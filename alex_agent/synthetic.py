"""Internal helpers that build learner state directly (benchmarks, tests); not the learning
path. ``populate_random`` fills an empty learner with random boxes so that a benchmark can
measure the real ``Alex.step`` at a chosen agent count; ``place_agent`` puts one agent of an
exact box (rule tests)."""

from __future__ import annotations

import numpy as np

from .learner import Alex


def place_agent(
    alex: Alex,
    action: float,
    utility: float,
    box: dict[str, tuple[float, float]],
    step: float = 0.2,
) -> int:
    """Add an agent bounded on the signals of ``box`` (id -> (lo, hi); the others unbounded),
    AVT steps ``step`` on its bounds, without a learning step. Returns its id."""
    sig = alex.signal_table
    lo, hi = np.full(sig.m, -np.inf), np.full(sig.m, np.inf)
    for s, (a, b) in box.items():
        lo[sig.index[s]], hi[sig.index[s]] = a, b
    d = np.where(np.isfinite(lo), step, 0.0)
    return alex._insert_agent(action, utility, lo, hi, d, d)


def signal_ids(m: int) -> list[str]:
    return [f"sig/{i:02d}" for i in range(m)]


def populate_random(
    alex: Alex,
    n_agents: int,
    n_signals: int,
    rng: np.random.Generator,
    actions: tuple[float, ...] = (-100.0, -50.0, 0.0, 50.0, 100.0),
    half_width: tuple[float, float] = (0.05, 0.3),
    demos: int | None = None,
) -> list[str]:
    """Declare ``n_signals`` signals on [0, 1] and add ``n_agents`` agents bounding every
    signal (random centres, half widths uniform in ``half_width``, random action among
    ``actions``, random utility), then fill the demonstration window with points drawn
    inside random agents (labelled with that agent's action). Returns the signal ids."""
    ids = signal_ids(n_signals)
    populate_boxes(alex, n_agents, dict.fromkeys(ids, (0.0, 1.0)), rng, actions, half_width)
    for _ in range(alex.config.demo_window if demos is None else demos):
        x, action = point_inside(alex, rng)
        alex._remember(x, np.ones(n_signals, bool), action)
    alex._flush()
    return ids


def populate_boxes(
    alex: Alex,
    n_agents: int,
    signals: dict[str, tuple[float, float]],
    rng: np.random.Generator,
    actions: tuple[float, ...],
    half_width: tuple[float, float] = (0.05, 0.3),
) -> None:
    """Declare ``signals`` (id -> declared range) and add ``n_agents`` agents bounding every
    one: random centres in the range, half widths of ``half_width`` of its span, a random
    action among ``actions`` and a random utility; no demonstrations."""
    for sid, (lo, hi) in signals.items():
        alex.declare_signal(sid, min=lo, max=hi)
    base = np.array([lo for lo, _ in signals.values()])
    span = np.array([hi - lo for lo, hi in signals.values()])
    cfg = alex.config
    alex._reserve(2 * (alex.n_agents + n_agents))
    centre = base + rng.random((n_agents, len(signals))) * span
    half = rng.uniform(*half_width, size=(n_agents, len(signals))) * span
    step = np.full(len(signals), cfg.avt_initial_step)
    for a in range(n_agents):
        action, utility = float(rng.choice(actions)), float(rng.uniform(0.2, 1.0))
        alex._insert_agent(
            action,
            utility,
            centre[a] - half[a],
            centre[a] + half[a],
            step,
            step,
            n_valid=int(rng.integers(0, 50)),
        )
    alex.counters.agents_created += n_agents
    alex._flush()


def point_inside(alex: Alex, rng: np.random.Generator) -> tuple[np.ndarray, float]:
    """A point inside a random agent's box (clipped to [0, 1]) and that agent's action."""
    ag = alex.agent_table
    r = int(rng.integers(ag.n))
    lo, hi = np.clip(ag.lo[:, r], 0, 1), np.clip(ag.hi[:, r], 0, 1)
    return lo + rng.random(lo.size) * (hi - lo), float(ag.action[r])

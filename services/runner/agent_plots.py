"""The paper's figures of a learner's agents as PNG files (matplotlib's object API on an
Agg canvas: no display and no backend switch needed).

- :func:`plot_agent_bounds`: for chosen agents, each signal's valid range (yellow) inside
  its extensible range (green), on the signal's span (grey), like the paper's figures 5, 8;
- :func:`plot_agents_2d`: every agent of one learner over two signals, rectangles coloured
  by action (unbounded sides drawn to the span's edge, dashed);
- :func:`plot_relevance`: the relevance of every signal as a bar chart (figure 11's idea).

Each takes an ``Alex`` or a snapshot (the library's ``alex_agent.views.Snapshot`` or the wire
``schemas.learner.Snapshot``: the same fields) (relevance: an ``Alex`` or a mapping) and a
path.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

from matplotlib import colormaps
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.cm import ScalarMappable
from matplotlib.colors import Normalize
from matplotlib.figure import Figure
from matplotlib.patches import Rectangle

MIN_DRAWN = 0.006  # of a span: the narrowest valid range drawn


def _snapshot(source):
    """The snapshot of ``source``: itself when it is one, else ``source.snapshot()``."""
    return source.snapshot() if callable(getattr(source, "snapshot", None)) else source


def _figure(figsize) -> Figure:
    fig = Figure(figsize=figsize)
    FigureCanvasAgg(fig)
    return fig


def _extent(sig) -> tuple[float, float]:
    lo = sig.min if sig.min is not None else 0.0
    hi = sig.max if sig.max is not None else lo + sig.span
    return lo, max(hi, lo + sig.span)


def plot_agent_bounds(source, path, agent_ids=None, signals=None, max_agents: int = 6) -> Path:
    """Per chosen agent (default: the most used), one panel with a bar per signal, in
    span-normalised units (0 = the signal's lowest seen/declared value, 1 = its highest)."""
    snap = _snapshot(source)
    agents = snap.agents
    if agent_ids is None:
        agents = sorted(agents, key=lambda a: -(a.utility * (1 + a.times_valid)))[:max_agents]
    else:
        wanted = set(agent_ids)
        agents = [a for a in agents if a.id in wanted]
    sigs = [s for s in snap.signals if signals is None or s.id in signals]
    n = max(1, len(agents))
    fig = _figure((7, 0.45 * len(sigs) * n + 1.2 * n))
    axes = fig.subplots(n, 1, squeeze=False)
    for ax, agent in zip(axes[:, 0], agents, strict=False):
        for y, sig in enumerate(sigs):
            lo0, hi0 = _extent(sig)
            width = hi0 - lo0

            def norm(v, lo0=lo0, width=width):
                return (v - lo0) / width

            ax.barh(y, 1.0, left=0.0, color="0.9", height=0.8)
            b = agent.bounds.get(sig.id)
            if b is None or b.lo is None:
                ax.text(0.5, y, "unbounded", ha="center", va="center", fontsize=7)
                continue
            elo, ehi = b.lo - (b.step_lo or 0.0), b.hi + (b.step_hi or 0.0)
            ax.barh(y, norm(ehi) - norm(elo), left=norm(elo), color="#9bd49b", height=0.8)
            # a box reduced to a point still shows, as a line
            valid = max(norm(b.hi) - norm(b.lo), MIN_DRAWN)
            ax.barh(y, valid, left=norm(b.lo), color="#f2d94e", height=0.5)
        ax.set_yticks(range(len(sigs)), [s.id for s in sigs], fontsize=7)
        ax.set_xlim(-0.25, 1.25)
        ax.set_title(
            f"agent {agent.id}: action {agent.action:g}, utility {agent.utility:.2f}, "
            f"valid {agent.times_valid}",
            fontsize=8,
        )
    axes[-1, 0].set_xlabel("position in the signal's span (yellow: valid, green: extensible)")
    return _save(fig, path)


def plot_agents_2d(source, path, x_signal: str, y_signal: str) -> Path:
    """All agents over ``x_signal`` x ``y_signal``: one rectangle each, coloured by action."""
    snap = _snapshot(source)
    by_id = {s.id: s for s in snap.signals}
    (x0, x1), (y0, y1) = _extent(by_id[x_signal]), _extent(by_id[y_signal])
    lo_a, hi_a = snap.action_range
    cmap = colormaps["coolwarm"]
    fig = _figure((6, 5))
    ax = fig.subplots()
    for agent in sorted(snap.agents, key=lambda a: a.utility):
        bx, by = agent.bounds.get(x_signal), agent.bounds.get(y_signal)
        xl = x0 if bx is None or bx.lo is None else bx.lo
        xh = x1 if bx is None or bx.hi is None else bx.hi
        yl = y0 if by is None or by.lo is None else by.lo
        yh = y1 if by is None or by.hi is None else by.hi
        dashed = any(b is None or b.lo is None for b in (bx, by))
        colour = cmap((agent.action - lo_a) / (hi_a - lo_a))
        ax.add_patch(
            Rectangle(
                (xl, yl),
                xh - xl,
                yh - yl,
                facecolor=colour,
                edgecolor=colour,
                alpha=0.15 + 0.35 * agent.utility,
                lw=1,
                ls="--" if dashed else "-",
            )
        )
    ax.set_xlim(x0, x1)
    ax.set_ylim(y0, y1)
    ax.set_xlabel(x_signal)
    ax.set_ylabel(y_signal)
    sm = ScalarMappable(cmap=cmap, norm=Normalize(lo_a, hi_a))
    fig.colorbar(sm, ax=ax, label="action")
    ax.set_title(f"{len(snap.agents)} context agents (opacity: utility)", fontsize=9)
    return _save(fig, path)


def plot_relevance(source, path) -> Path:
    """Bar chart of every signal's relevance in [0, 1], most relevant first."""
    rel = dict(source) if isinstance(source, Mapping) else source.relevance()
    items = sorted(rel.items(), key=lambda kv: -kv[1])
    fig = _figure((max(4, 0.5 * len(items) + 1), 3.5))
    ax = fig.subplots()
    ax.bar(range(len(items)), [v for _, v in items], color="#4c72b0")
    ax.set_xticks(range(len(items)), [k for k, _ in items], rotation=45, ha="right", fontsize=7)
    ax.set_ylim(0, 1)
    ax.set_ylabel("relevance (contrast)")
    return _save(fig, path)


def _save(fig, path) -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    return path

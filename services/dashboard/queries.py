"""What the learners say of themselves, asked on the bus for the dashboard: their stats,
relevance and ambiguity (one row each), and one learner's context agents.

A reply that does not decode is counted in `rejections` (the live view's, so the page
shows one count) and left out.
"""

from __future__ import annotations

import logging
import re
from collections.abc import Callable

from alex_platform.bus import Bus
from alex_platform.messaging import Rejections, query_typed

log = logging.getLogger(__name__)
AGENTS_SHOWN = 12  # agents per learner on the page by default ...
MAX_AGENTS_SHOWN = 500  # ... and at most (the page offers 12, 50 and 500)
# the orders the page offers for a learner's agents: the most often valid, the highest
# utility or the newest first (ties: the oldest id first)
AGENT_ORDERS = {
    "valid": lambda a: (-a.times_valid, a.id),
    "utility": lambda a: (-a.utility, a.id),
    "newest": lambda a: -a.id,
}
IDENTIFIER = re.compile(r"[a-z][a-z0-9_-]{0,62}")  # an effector name (schemas.base.Identifier)


class UnreadableReply(Exception):
    """A learner answered, but with a reply that does not decode (counted)."""


class LearnerQueries:
    """The learners' queryables; `last_action(effector)` is what the live view heard
    last on `alex/action/<effector>` (for the agent behind it)."""

    def __init__(
        self,
        bus: Bus,
        prefix: str,
        rejections: Rejections,
        last_action: Callable[[str], dict],
    ) -> None:
        self.bus, self.prefix, self.rejections, self.last_action = (
            bus,
            prefix,
            rejections,
            last_action,
        )

    def _ask_learners(self, topic: str, timeout: float, effector: str = "*") -> list:
        """Every learner's reply on `topic`; a malformed one is counted and left out."""
        try:
            return query_typed(
                self.bus,
                f"{self.prefix}/learner/{effector}/{topic}",
                timeout=timeout,
                prefix=self.prefix,
                rejections=self.rejections,
            )
        except Exception as err:  # refused, or the bus is gone: that column stays empty
            log.warning("learner %s: %s", topic, err)
            return []

    def learners(self, timeout: float = 0.5) -> list[dict]:
        """What each live learner says of itself, by effector: its `stats` counters, plus
        `relevance` (signal -> 0..1) and `ambiguity` (overlapping pairs, the
        inconsistent-demonstration rate and its window) when it answers those."""
        out = {r.effector: r.model_dump() for r in self._ask_learners("stats", timeout)}
        for r in self._ask_learners("relevance", timeout):
            if r.effector in out:
                out[r.effector]["relevance"] = dict(sorted(r.scores.items(), key=lambda kv: -kv[1]))
        for r in self._ask_learners("ambiguities", timeout):
            if r.effector in out:
                a = r.ambiguities
                out[r.effector]["ambiguity"] = {
                    "overlaps": a.n_overlaps,
                    "inconsistent_rate": a.inconsistent_rate,
                    "window": a.window,
                }
        return [out[e] for e in sorted(out)]

    def agents(
        self, effector: str, top: int = AGENTS_SHOWN, order: str = "valid", timeout: float = 2.0
    ) -> dict | None:
        """The first `top` agents of one learner in `order` (AGENT_ORDERS), each with its
        action, utility, counts and, per bounded signal, its bounds: `lo`/`hi` as learnt
        (None = unbounded) and `at` as fractions of the signal's extent (its declared range
        and the values seen), clipped to 0..1, or None when the signal has no extent yet:
        what the paper's figures 8 and 11 draw. The agent behind the learner's last
        published action (`proposer`: it acted, or proposed while the tutor spoke, as
        `proposer_origin` says) is listed too, last, when it is not among them: "why did
        it do that" is the question a designer asks first. None when that learner does
        not answer; `UnreadableReply` when it answered with something that does not
        decode; ValueError for a bad name, count or order."""
        if not IDENTIFIER.fullmatch(effector):
            raise ValueError(f"not an effector name: {effector!r}")
        if not 1 <= top <= MAX_AGENTS_SHOWN:
            raise ValueError(f"top: 1..{MAX_AGENTS_SHOWN} agents, got {top}")
        if order not in AGENT_ORDERS:
            raise ValueError(f"order: one of {', '.join(AGENT_ORDERS)}, got {order!r}")
        last = self.last_action(effector)
        refused = self.rejections.count.value
        replies = [
            r for r in self._ask_learners("contexts", timeout, effector) if r.effector == effector
        ]
        if not replies:
            if self.rejections.count.value > refused:
                raise UnreadableReply(f"learner {effector!r} answered with a malformed reply")
            return None
        snap = replies[0].snapshot
        extent = {s.id: (s.min, s.max) for s in snap.signals}

        def at(b, signal: str) -> list[float] | None:
            lo, hi = extent.get(signal, (None, None))
            if lo is None or hi is None or hi <= lo:
                return None
            f = [
                0.0 if b.lo is None else (b.lo - lo) / (hi - lo),
                1.0 if b.hi is None else (b.hi - lo) / (hi - lo),
            ]
            return [round(min(1.0, max(0.0, v)), 4) for v in f]

        agents = sorted(snap.agents, key=AGENT_ORDERS[order])[:top]
        proposer, listed = last.get("agent_id"), len(agents)
        if proposer is not None and all(a.id != proposer for a in agents):
            agents += [a for a in snap.agents if a.id == proposer]  # none if gone since
        return {
            "effector": effector,
            "n_agents": len(snap.agents),
            "order": order,
            "listed": listed,
            "proposer": proposer,
            "proposer_origin": last.get("origin"),
            "signals": [s.id for s in snap.signals],
            "agents": [
                {
                    "id": a.id,
                    "action": a.action,
                    "utility": a.utility,
                    "times_valid": a.times_valid,
                    "proposer": a.id == proposer,
                    "bounds": {
                        sig: {"lo": b.lo, "hi": b.hi, "at": at(b, sig)}
                        for sig, b in a.bounds.items()
                        if b.lo is not None or b.hi is not None
                    },
                }
                for a in agents
            ],
        }

"""A straightforward reference ALEX: one Python object per context agent and Python loops,
organised the way the original Java code is (an agent owns its bounds and its trackers).

Same rules and choices as ``alex_agent`` (docs/algorithm.md), written for clarity, not
speed. Validity follows AMOEBA's organisation (AMOEBA3 ``Percept.computeContextProjection
Validity``): each percept (signal) checks the projection of every context agent on it and
notifies the agents it validates; an agent is valid when every bounded, present signal
validated it. ``short_circuit=True`` instead loops over agents and stops at the first
failing signal (cheaper when boxes are mostly disjoint; reported separately).

Used by the benchmark as the baseline and by a unit test as an oracle for the vectorised
learner (a test oracle: tests/oracle/; nothing in alex_agent imports it).
"""

from __future__ import annotations

import math
from collections import deque

from alex_agent import AlexConfig
from alex_agent.avt import DOWN, NONE, UP, track


class RefAgent:
    """One context agent: bounds, AVT steps and last feedback per bounded signal."""

    def __init__(self, aid, action, utility):
        self.id, self.action, self.utility = aid, action, utility
        self.lo, self.hi, self.dlo, self.dhi, self.flo, self.fhi = {}, {}, {}, {}, {}, {}
        self.n_valid = self.n_right = self.n_wrong = 0

    def contains(self, x, widen=False):
        for s, lo in self.lo.items():
            if s in x:
                lo_, hi_ = lo, self.hi[s]
                if widen:
                    lo_, hi_ = lo - self.dlo[s], hi_ + self.dhi[s]
                if not (lo_ <= x[s] <= hi_):
                    return False
        return True

    def distance2(self, x, span):
        d = 0.0
        for s, lo in self.lo.items():
            if s in x:
                e = max(lo - x[s], x[s] - self.hi[s], 0.0) / span(s)
                d += e * e
        return d

    def log_volume(self, signals, span):
        v = 0.0
        for s, (smin, smax) in signals.items():
            lo, hi = max(self.lo.get(s, -math.inf), smin), min(self.hi.get(s, math.inf), smax)
            v += math.log(min(max((hi - lo) / span(s), 1e-12), math.inf))
        return v


class RefAlex:
    """``step(observation, tutor_action=None)`` with the same semantics as ``Alex.step``."""

    def __init__(
        self,
        action_range=(-1.0, 1.0),
        config: AlexConfig | None = None,
        short_circuit: bool = False,
    ):
        self.short_circuit = short_circuit
        self.action_range = tuple(float(v) for v in action_range)
        self.cfg = config or AlexConfig()
        self.tol = self.cfg.action_tolerance * (self.action_range[1] - self.action_range[0])
        self.signals: dict[str, list[float]] = {}  # id -> [lo, hi] declared and seen
        self.agents: list[RefAgent] = []
        self.window: deque = deque(maxlen=self.cfg.demo_window)
        self.next_id = 0

    @classmethod
    def from_alex(cls, alex, short_circuit: bool = False) -> RefAlex:
        """A reference learner holding the same state as ``alex`` (for benchmarks, tests)."""
        ref = cls(alex.action_range, alex.config, short_circuit)
        sig, ag, win = alex.signal_table, alex.agent_table, alex.demo_window
        for i, sid in enumerate(sig.ids):
            ref.signals[sid] = [float(sig.lo[i]), float(sig.hi[i])]
        for r in range(ag.n):
            a = RefAgent(int(ag.ids[r]), float(ag.action[r]), float(ag.utility[r]))
            a.n_valid, a.n_right, a.n_wrong = (
                int(v[r]) for v in (ag.n_valid, ag.n_right, ag.n_wrong)
            )
            for i, sid in enumerate(sig.ids):
                if math.isfinite(ag.lo[i, r]):
                    a.lo[sid], a.hi[sid] = float(ag.lo[i, r]), float(ag.hi[i, r])
                    a.dlo[sid], a.dhi[sid] = float(ag.dlo[i, r]), float(ag.dhi[i, r])
                    a.flo[sid], a.fhi[sid] = int(ag.flo[i, r]), int(ag.fhi[i, r])
            ref.agents.append(a)
        order = sorted(range(win.count), key=lambda k: (k - win.seq) % win.size)
        for k in order:
            x = {sid: float(win.x[k, i]) for i, sid in enumerate(sig.ids) if win.present[k, i]}
            ref.window.append((x, float(win.action[k])))
        ref.next_id = ag.next_id
        return ref

    def span(self, s):
        lo, hi = self.signals[s]
        w = hi - lo
        return w if math.isfinite(w) and w > self.cfg.span_floor else self.cfg.span_floor

    def degenerate(self, s):
        lo, hi = self.signals[s]
        return not (math.isfinite(hi - lo) and hi - lo >= self.cfg.span_floor)

    def same(self, a, b):
        return abs(a - b) <= self.tol

    def containing(self, x, widen=False):
        """The agents whose (valid or extensible) box contains x."""
        if self.short_circuit:
            return [a for a in self.agents if a.contains(x, widen)]
        votes = [0] * len(self.agents)
        needed = [0] * len(self.agents)
        for s in self.signals:
            if s not in x:
                continue
            v = x[s]
            for i, a in enumerate(self.agents):
                if s in a.lo:
                    needed[i] += 1
                    lo, hi = a.lo[s], a.hi[s]
                    if widen:
                        lo, hi = lo - a.dlo[s], hi + a.dhi[s]
                    if lo <= v <= hi:
                        votes[i] += 1
        return [a for a, v, k in zip(self.agents, votes, needed, strict=True) if v == k]

    def nearest(self, agents, x):
        return min(agents, key=lambda a: (a.distance2(x, self.span), a.id)) if agents else None

    def step(self, x, tutor_action=None):
        for s, v in x.items():
            lo, hi = self.signals.setdefault(s, [math.inf, -math.inf])
            self.signals[s] = [min(lo, v), max(hi, v)]
        valid = self.containing(x)
        best = None
        if valid:
            top = max(a.utility for a in valid)
            tied = [a for a in valid if a.utility == top]
            best = min(tied, key=lambda a: (a.log_volume(self.signals, self.span), a.id))
        else:
            ext = self.containing(x, widen=True)
            best = self.nearest(ext or self.agents, x)
        if tutor_action is None:
            return None if best is None else best.action
        self.learn(valid, x, tutor_action)
        return tutor_action

    def learn(self, valid, x, t):
        c = self.cfg
        for a in valid:
            right = self.same(a.action, t)
            f = 1.0 if right else 0.0
            a.utility = a.utility * (1.0 - c.utility_rate) + f * c.utility_rate
            a.n_valid += 1
            a.n_right += right
            a.n_wrong += not right
        for a in [a for a in valid if not self.same(a.action, t)]:
            self.reduce(a, x)
        if not any(self.same(a.action, t) for a in valid):
            cands = [a for a in self.containing(x, True) if self.same(a.action, t)]
            target = self.nearest(cands, x)
            if target is not None:
                self.expand(target, x)
            else:
                self.create(x, t)
        self.window.append((dict(x), t))

    def move(self, a, s, side, fb):
        vals, steps, last = (a.lo, a.dlo, a.flo) if side == "lo" else (a.hi, a.dhi, a.fhi)
        sp, c = self.span(s), self.cfg
        vals[s], steps[s] = track(
            vals[s],
            steps[s],
            last[s],
            fb,
            c.avt_min_step * sp,
            c.avt_max_step * sp,
            c.avt_increase,
            c.avt_decrease,
        )
        last[s] = fb
        return vals[s]

    def reduce(self, a, x):
        c = self.cfg
        own = [
            d
            for d, act in self.window
            if self.same(act, a.action)
            and all(s not in d or a.lo[s] <= d[s] <= a.hi[s] for s in a.lo)
        ]
        best = None
        for col, s in enumerate(self.signals):
            if s not in x:
                continue
            eps = c.avt_min_step * self.span(s)
            lo, hi = a.lo.get(s, self.signals[s][0]), a.hi.get(s, self.signals[s][1])
            width = hi - lo
            ok = width > 0 and not self.degenerate(s)
            for side_rank, side in ((0, "hi"), (1, "lo")):
                cut = x[s] - eps if side == "hi" else x[s] + eps
                keep = sum(
                    1 for d in own if s not in d or (d[s] <= cut if side == "hi" else d[s] >= cut)
                )
                lost = (hi - cut) if side == "hi" else (cut - lo)
                loss = min(max(lost / width, 0.0), 1.0) if ok else 1.0
                key = (-keep, loss, side_rank, col)
                if best is None or key < best[0]:
                    best = (key, s, side)
        _, s, side = best
        sp = self.span(s)
        if s not in a.lo:
            a.lo[s], a.hi[s] = self.signals[s]
            a.dlo[s] = a.dhi[s] = c.avt_initial_step * sp
            a.flo[s] = a.fhi[s] = NONE
        eps = c.avt_min_step * sp
        if side == "hi":
            if self.move(a, s, "hi", DOWN) >= x[s]:
                a.hi[s] = x[s] - eps
        elif self.move(a, s, "lo", UP) <= x[s]:
            a.lo[s] = x[s] + eps
        if a.hi[s] < a.lo[s]:
            self.agents.remove(a)

    def expand(self, a, x):
        for s in self.signals:
            if s in x and s in a.lo:
                if x[s] > a.hi[s]:
                    a.hi[s] = max(self.move(a, s, "hi", UP), x[s])
                elif x[s] < a.lo[s]:
                    a.lo[s] = min(self.move(a, s, "lo", DOWN), x[s])

    def create(self, x, t):
        c = self.cfg
        a = RefAgent(self.next_id, t, c.initial_utility)
        self.next_id += 1
        for s, v in x.items():
            if not self.degenerate(s):
                sp = self.span(s)
                a.lo[s], a.hi[s] = v - c.creation_radius * sp, v + c.creation_radius * sp
                a.dlo[s] = a.dhi[s] = c.avt_initial_step * sp
                a.flo[s] = a.fhi[s] = NONE
        self.agents.append(a)

"""Context agents as arrays: one row per agent, one column per signal, stored signal-major.

Logically ``lo[n, m]`` / ``hi[n, m]`` (agents x signals); physically each array is
``[m, capacity]`` C-ordered (i.e. agents x signals in column-major order), so one signal's
bounds over all agents are contiguous and validity is one broadcast comparison per bound
side plus a reduction over signals. Unbounded is ``-inf`` / ``+inf`` (never NaN). Rows are
preallocated with capacity doubling; removal swaps the last row in. Adding a signal appends
a column of +/-inf. ``elo`` / ``ehi`` (the extensible box, bound -/+ AVT step) and float32
mirrors of the four boxes (lower bounds rounded down, upper bounds up, so they contain the
float64 boxes), and which signals each row bounds (``bounded``, counted in ``n_bounded``:
the deciders' specificity, so that it costs nothing per tick), are kept up to date row by
row through :meth:`refresh`. With many agents,
validity is a float32 prefilter on the most selective signals, confirmed in float64 on the
few candidate rows, so the result is exact (see :meth:`_inside`).
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

_INF = np.inf
_BOUND_FIELDS = ("lo", "hi", "dlo", "dhi", "flo", "fhi", "elo", "ehi")
_MIRRORS = ("lo32", "hi32", "elo32", "ehi32")
_FILL = {"lo": -_INF, "hi": _INF, "elo": -_INF, "ehi": _INF}
_F32 = np.float32
_SMALL = 192  # below this many agents a plain float64 comparison is cheapest


def _down32(a: np.ndarray) -> np.ndarray:
    """float32 values <= ``a`` (rounded, then one ulp down: always on the safe side)."""
    return np.nextafter(a.astype(_F32), _F32(-_INF))


def _up32(a: np.ndarray) -> np.ndarray:
    return np.nextafter(a.astype(_F32), _F32(_INF))


_ROW_FIELDS = ("ids", "action", "utility", "n_valid", "n_right", "n_wrong")


class AgentTable:
    """All context agents of one learner; see the module docstring for the layout.

    Per-agent fields: ``ids`` (creation order, so a smaller id is older), ``action``,
    ``utility``, ``n_valid`` / ``n_right`` / ``n_wrong`` (feedback counters). Per bound:
    ``lo``/``hi`` value, ``dlo``/``dhi`` AVT step (signal units), ``flo``/``fhi`` last AVT
    feedback (see :mod:`alex_agent.avt`). ``changed`` / ``removed`` collect agent ids touched
    since the store last drained them.
    """

    # The buffers below are (re)allocated by :meth:`_alloc` through setattr loops over
    # _BOUND_FIELDS, _MIRRORS and _ROW_FIELDS; declared here for the type checker only.
    lo: npt.NDArray[np.float64]
    hi: npt.NDArray[np.float64]
    dlo: npt.NDArray[np.float64]
    dhi: npt.NDArray[np.float64]
    flo: npt.NDArray[np.int8]
    fhi: npt.NDArray[np.int8]
    elo: npt.NDArray[np.float64]
    ehi: npt.NDArray[np.float64]
    lo32: npt.NDArray[np.float32]
    hi32: npt.NDArray[np.float32]
    elo32: npt.NDArray[np.float32]
    ehi32: npt.NDArray[np.float32]
    bounded: npt.NDArray[np.bool_]
    n_bounded: npt.NDArray[np.int64]
    ids: npt.NDArray[np.int64]
    action: npt.NDArray[np.float64]
    utility: npt.NDArray[np.float64]
    n_valid: npt.NDArray[np.int64]
    n_right: npt.NDArray[np.int64]
    n_wrong: npt.NDArray[np.int64]

    def __init__(self, m: int = 0, capacity: int = 64) -> None:
        self.n = 0
        self.m = m
        self.cap = max(1, capacity)
        self.next_id = 0
        self.row_of: dict[int, int] = {}
        self.changed: set[int] = set()
        self.removed: set[int] = set()
        self.version = 0  # bumped by every change of rows or bounds (caches key on it)
        self.cache: dict[str, tuple[object, np.ndarray]] = {}  # per-tick results, by version
        self._alloc(self.cap, m)

    def _alloc(self, cap: int, m: int) -> None:
        """(Re)allocate every buffer at ``cap`` rows and ``m`` columns, keeping live rows."""
        n, old = self.n, dict(self.__dict__)
        self.version = old.get("version", 0) + 1
        for f in _BOUND_FIELDS:
            dtype = np.int8 if f in ("flo", "fhi") else np.float64
            a = np.full((m, cap), _FILL.get(f, 0), dtype=dtype)
            if f in old:
                om = old[f].shape[0]
                a[:om, :n] = old[f][:, :n]
            setattr(self, f, a)
        for f, src in zip(_MIRRORS, ("lo", "hi", "elo", "ehi"), strict=True):
            rnd = _down32 if src in ("lo", "elo") else _up32
            setattr(self, f, np.ascontiguousarray(rnd(getattr(self, src))))
        for f in _ROW_FIELDS:
            row_dtype = np.float64 if f in ("action", "utility") else np.int64
            col = np.zeros(cap, dtype=row_dtype)
            if f in old:
                col[:n] = old[f][:n]
            setattr(self, f, col)
        self.bounded = np.isfinite(self.lo) | np.isfinite(self.hi)
        self.n_bounded = self.bounded.sum(axis=0)
        self._b1 = np.empty((m, cap), bool)
        self._b2 = np.empty((m, cap), bool)
        self._f1 = np.empty((m, cap))
        self._f2 = np.empty((m, cap))
        self._mask = np.empty(cap, bool)
        self._dist = np.empty(cap)
        self._order = {"": np.arange(m), "e": np.arange(m)}  # most selective signals first
        self._calls = {"": 0, "e": 0}
        self.cap, self.m = cap, m

    def reserve(self, capacity: int) -> None:
        """Grow the row buffers to at least ``capacity`` rows now (not during a step)."""
        if capacity > self.cap:
            self._alloc(capacity, self.m)

    def add_column(self) -> None:
        """Append one signal column, unbounded on every existing agent."""
        self._alloc(self.cap, self.m + 1)

    def add(
        self,
        action: float,
        utility: float,
        lo: npt.ArrayLike,
        hi: npt.ArrayLike,
        dlo: npt.ArrayLike,
        dhi: npt.ArrayLike,
        agent_id: int | None = None,
    ) -> int:
        """Append an agent (bounds are length-m vectors) and return its row."""
        if self.n == self.cap:
            self._alloc(self.cap * 2, self.m)
        r = self.n
        self.n += 1
        aid = self.next_id if agent_id is None else agent_id
        self.next_id = max(self.next_id, aid + 1)
        self.ids[r], self.action[r], self.utility[r] = aid, action, utility
        self.n_valid[r] = self.n_right[r] = self.n_wrong[r] = 0
        self.lo[:, r], self.hi[:, r], self.dlo[:, r], self.dhi[:, r] = lo, hi, dlo, dhi
        self.flo[:, r] = self.fhi[:, r] = 0
        self.row_of[aid] = r
        self.refresh(r)
        return r

    def remove(self, r: int) -> None:
        """Destroy the agent at row ``r`` (the last row moves into its place)."""
        aid = int(self.ids[r])
        last = self.n - 1
        if r != last:
            for f in _BOUND_FIELDS + _MIRRORS:
                a = getattr(self, f)
                a[:, r] = a[:, last]
            self.bounded[:, r] = self.bounded[:, last]
            for f in _ROW_FIELDS + ("n_bounded",):
                a = getattr(self, f)
                a[r] = a[last]
            moved = int(self.ids[r])
            self.row_of[moved] = r
            self.changed.add(moved)
        for f in _BOUND_FIELDS + _MIRRORS:
            getattr(self, f)[:, last] = _FILL.get(f.removesuffix("32"), 0)
        self.bounded[:, last], self.n_bounded[last] = False, 0
        del self.row_of[aid]
        self.n = last
        self.version += 1
        self.changed.discard(aid)
        self.removed.add(aid)

    def row_bounds(self, r: int) -> list[np.ndarray]:
        """A copy of row ``r``'s bounds, AVT steps and feedback (for :meth:`set_row_bounds`)."""
        return [getattr(self, f)[:, r].copy() for f in _BOUND_FIELDS]

    def set_row_bounds(self, r: int, saved: list[np.ndarray]) -> None:
        """Put back what :meth:`row_bounds` copied, float32 mirrors included."""
        for f, v in zip(_BOUND_FIELDS, saved, strict=True):
            getattr(self, f)[:, r] = v
        self.refresh(r)

    def refresh(self, r: int) -> None:
        """Recompute row ``r``'s extensible box, float32 mirrors and bounded signals after
        its bounds or steps changed."""
        np.subtract(self.lo[:, r], self.dlo[:, r], out=self.elo[:, r])
        np.add(self.hi[:, r], self.dhi[:, r], out=self.ehi[:, r])
        self.lo32[:, r], self.hi32[:, r] = _down32(self.lo[:, r]), _up32(self.hi[:, r])
        self.elo32[:, r], self.ehi32[:, r] = _down32(self.elo[:, r]), _up32(self.ehi[:, r])
        b = self.bounded[:, r]
        np.logical_or(np.isfinite(self.lo[:, r]), np.isfinite(self.hi[:, r]), out=b)
        self.n_bounded[r] = np.count_nonzero(b)
        self.changed.add(int(self.ids[r]))
        self.version += 1

    def _inside(self, box: str, xa: np.ndarray, xb: np.ndarray) -> np.ndarray:
        """Rows (ascending) whose ``box`` ('' or 'e' for extensible) contains x, exactly.

        Small tables: one float64 comparison. Large ones: the float32 mirrors of the most
        selective signals first (their order, per box kind, re-estimated every 64 calls from
        a full float32 pass), while they still shrink the candidates; then the surviving
        rows in float64 over every signal.
        """
        n = self.n
        lo, hi = getattr(self, box + "lo"), getattr(self, box + "hi")
        if n <= _SMALL or self.m == 0:
            ok = lo[:, :n] <= xa[:, None]
            ok &= xb[:, None] <= hi[:, :n]
            return np.flatnonzero(np.logical_and.reduce(ok, axis=0))
        lo32, hi32 = getattr(self, box + "lo32"), getattr(self, box + "hi32")
        xa32, xb32 = xa.astype(_F32), xb.astype(_F32)
        calls = self._calls[box] = self._calls[box] + 1
        order = self._order[box]
        rows = None
        if calls % 64 != 1 and len(order) == self.m:
            s = order[0]
            mask = lo32[s, :n] <= xa32[s]
            mask &= hi32[s, :n] >= xb32[s]
            rows = np.flatnonzero(mask)
            if rows.size > n // 2:
                rows = None  # poorly selective boxes: one full float32 pass is cheaper
        if rows is None:
            b1, b2 = self._b1[:, :n], self._b2[:, :n]
            np.less_equal(lo32[:, :n], xa32[:, None], out=b1)
            np.less_equal(xb32[:, None], hi32[:, :n], out=b2)
            b1 &= b2
            if calls % 64 == 1 or len(order) != self.m:
                self._order[box] = np.argsort(b1.sum(axis=1), kind="stable")
            rows = np.flatnonzero(np.logical_and.reduce(b1, axis=0))
        else:
            for s in order[1:].tolist():
                if rows.size <= 32:
                    break
                kept = rows[(lo32[s][rows] <= xa32[s]) & (hi32[s][rows] >= xb32[s])]
                shrunk, rows = kept.size < 0.8 * rows.size, kept
                if not shrunk:  # the remaining signals hardly filter: confirm directly
                    break
        if rows.size:
            ok = lo[:, rows] <= xa[:, None]
            ok &= xb[:, None] <= hi[:, rows]
            rows = rows[np.logical_and.reduce(ok, axis=0)]
        return rows

    def valid(self, xa: np.ndarray, xb: np.ndarray) -> np.ndarray:
        """Rows with ``lo <= x <= hi`` on every present signal (``xa``/``xb``: see signals)."""
        return self._inside("", xa, xb)

    def extensible(self, xa: np.ndarray, xb: np.ndarray) -> np.ndarray:
        """Rows whose box widened by each bound's AVT step contains x."""
        return self._inside("e", xa, xb)

    def distance(
        self, x0: np.ndarray, weight: np.ndarray, rows: np.ndarray | None = None
    ) -> np.ndarray:
        """Squared normalised distance from x to each box (all rows, or ``rows`` only).

        Per signal ``max(lo - x, x - hi, 0) / span`` over present signals, squared and summed
        (``weight = present / span``; the sum is one matrix-vector product).
        """
        if rows is not None and rows.size > self.n // 4:  # cheaper than gathering the rows
            picked: np.ndarray = self.distance(x0, weight)[rows]
            return picked
        if rows is None:
            # the live rows rounded up to a whole block of 64 (spare rows are +/-inf:
            # distance 0), sliced, no gathering; on contiguous scratch of that shape BLAS
            # sums every column as it does for the whole buffer, whatever the capacity
            m, n = self.m, min(self.cap, -(-self.n // 64) * 64)
            f1 = self._f1.reshape(-1)[: m * n].reshape(m, n)
            f2 = self._f2.reshape(-1)[: m * n].reshape(m, n)
            out, lo, hi = self._dist[:n], self.lo[:, :n], self.hi[:, :n]
        else:
            lo, hi = self.lo[:, rows], self.hi[:, rows]
            f1, f2, out = np.empty_like(lo), np.empty_like(lo), np.empty(len(rows))
        np.subtract(lo, x0[:, None], out=f1)
        np.subtract(x0[:, None], hi, out=f2)
        np.maximum(f1, f2, out=f1)
        np.maximum(f1, 0.0, out=f1)
        np.multiply(f1, f1, out=f1)
        np.matmul(weight * weight, f1, out=out)
        return out if rows is not None else out[: self.n]

"""Every tunable of the ALEX specification (docs/algorithm.md), with its default."""

from __future__ import annotations

import dataclasses
import json
import math
from dataclasses import dataclass, field
from typing import Any


def _number(
    lo: float | None = None,
    hi: float | None = None,
    *,
    lo_open: bool = True,
    hi_open: bool = False,
    integer: bool = False,
) -> dict[str, Any]:
    """Field metadata: the allowed interval (``lo_open``: lo excluded, ``hi_open``: hi
    excluded) and whether the value is an integer."""
    return {"lo": lo, "hi": hi, "lo_open": lo_open, "hi_open": hi_open, "integer": integer}


def _choice(*values: str) -> dict[str, Any]:
    return {"choices": values}


@dataclass(frozen=True, slots=True)
class AlexConfig:
    """Learner parameters. Fractions are of the effector's action range or of a signal's span.

    The defaults are the specification's; each field's comment names the rule it drives.
    Frozen: a learner's config never changes (a store refuses another one); derive one with
    ``dataclasses.replace(config, field=value)``. Every value is checked on construction
    (ValueError naming the field); ``from_dict`` and ``from_json`` also refuse unknown keys.
    ``to_dict`` / ``to_json`` give every field in declaration order.
    """

    # two actions are the same when |a-b| <= this x range
    action_tolerance: float = field(default=0.05, metadata=_number(0.0, 1.0, hi_open=True))
    # u <- u (1 - rate) + F rate (the paper's 0.8)
    utility_rate: float = field(default=0.8, metadata=_number(0.0, 1.0))
    # utility of a new agent
    initial_utility: float = field(default=0.5, metadata=_number(0.0, 1.0, lo_open=False))
    # new agent bounds x_s +/- radius x span (AMOEBA's span/4)
    creation_radius: float = field(default=0.25, metadata=_number(0.0))
    # initial AVT step, x span
    avt_initial_step: float = field(default=0.2, metadata=_number(0.0))
    # AVT step floor, x span
    avt_min_step: float = field(default=0.001, metadata=_number(0.0))
    # AVT step ceiling, x span
    avt_max_step: float = field(default=0.5, metadata=_number(0.0))
    # step factor on same-direction feedback
    avt_increase: float = field(default=2.0, metadata=_number(1.0))
    # step divisor on a reversal or 'good'
    avt_decrease: float = field(default=3.0, metadata=_number(1.0))
    # a span is never below this
    span_floor: float = field(default=1e-6, metadata=_number(0.0))
    # recent demonstrations used for reduction evidence and diagnostics
    demo_window: int = field(default=300, metadata=_number(1, lo_open=False, integer=True))
    # neighbour radius of the inconsistency rate (relevance-weighted, span units)
    inconsistency_radius: float = field(default=0.05, metadata=_number(0.0))
    # agent rows preallocated at start
    initial_capacity: int = field(default=64, metadata=_number(1, lo_open=False, integer=True))
    # no valid agent: the nearest agent, extensible ones first (spec); or the nearest of all
    # (see decide.fallback)
    fallback: str = field(default="nearest", metadata=_choice("nearest", "nearest-all"))
    # agents that may decide (winner and fallback): all (spec), or only those bounding the
    # most present signals, so that agents born before a sensor joined (insensitive to it)
    # stop deciding once agents that bound it exist (see decide.most_bounded); learning still
    # uses every valid agent
    deciders: str = field(default="all", metadata=_choice("all", "most-bounded"))
    # which valid agents that agree with the tutor make a demonstration already known (no
    # expansion, no creation): every one (spec), or only the deciders, so that a
    # demonstration which only an agent that may not decide agrees with still gives a
    # deciding agent, and only deciders are expanded (the same as 'valid' with
    # deciders='all')
    covers: str = field(default="valid", metadata=_choice("valid", "deciders"))
    # how boxes grow: as the spec says, or never over a remembered demonstration of another
    # action that saw every signal the box bounds (the last consistency_window
    # demonstrations): a creation halves its radius until its box holds none, an expansion
    # that would hold one is replaced by a creation (see adapt.exclusive_create)
    boxes: str = field(default="spec", metadata=_choice("spec", "exclusive", "separating"))
    # demonstrations remembered for boxes='exclusive' (the window then keeps
    # max(demo_window, this); reduction evidence and the diagnostics still use the last
    # demo_window)
    consistency_window: int = field(default=2000, metadata=_number(1, lo_open=False, integer=True))

    def __post_init__(self) -> None:
        for f in dataclasses.fields(self):
            object.__setattr__(self, f.name, _checked(f, getattr(self, f.name)))
        if not self.avt_min_step <= self.avt_initial_step <= self.avt_max_step:
            raise ValueError(
                "AlexConfig: need avt_min_step <= avt_initial_step <= avt_max_step,"
                f" got {self.avt_min_step}, {self.avt_initial_step}, "
                f"{self.avt_max_step}"
            )

    @property
    def window_capacity(self) -> int:
        """Demonstrations the learner's window keeps."""
        if self.boxes in ("exclusive", "separating"):
            return max(self.demo_window, self.consistency_window)
        return self.demo_window

    def to_dict(self) -> dict[str, Any]:
        """Every field by name, in declaration order (JSON-safe values)."""
        return {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}

    @classmethod
    def from_dict(cls, d: Any) -> AlexConfig:
        """The config of a mapping of field names; missing fields take their default.
        ValueError on an unknown key or a bad value."""
        if not isinstance(d, dict):
            raise ValueError(f"AlexConfig: expected an object of fields, got {d!r}")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(k for k in d if k not in names)
        if unknown:
            raise ValueError(
                f"AlexConfig: unknown field(s) {', '.join(map(repr, unknown))}; "
                f"the fields are {', '.join(sorted(names))}"
            )
        return cls(**d)

    def to_json(self) -> str:
        """:meth:`to_dict` as compact JSON."""
        return json.dumps(self.to_dict(), separators=(",", ":"))

    @classmethod
    def from_json(cls, s: str | bytes) -> AlexConfig:
        """The config of a JSON object (:meth:`from_dict`); ValueError on bad JSON."""
        try:
            d = json.loads(s)
        except json.JSONDecodeError as e:
            raise ValueError(f"AlexConfig: invalid JSON: {e}") from None
        return cls.from_dict(d)


def _checked(f: dataclasses.Field[Any], v: Any) -> Any:
    """``v`` as field ``f``'s type (an int given for a float becomes a float), or ValueError
    naming the field."""
    meta = f.metadata
    if "choices" in meta:
        if v not in meta["choices"]:
            raise ValueError(
                f"AlexConfig.{f.name}: {v!r} is not one of {', '.join(map(repr, meta['choices']))}"
            )
        return v
    if isinstance(v, bool) or not isinstance(v, int | float):
        raise ValueError(f"AlexConfig.{f.name}: {v!r} is not a number")
    if meta["integer"]:
        if isinstance(v, float) and not v.is_integer():
            raise ValueError(f"AlexConfig.{f.name}: {v!r} is not an integer")
        v = int(v)
    else:
        v = float(v)
        if not math.isfinite(v):
            raise ValueError(f"AlexConfig.{f.name}: {v!r} is not finite")
    lo, hi = meta["lo"], meta["hi"]
    if lo is not None and (v <= lo if meta["lo_open"] else v < lo):
        raise ValueError(
            f"AlexConfig.{f.name}: {v!r} must be {'>' if meta['lo_open'] else '>='} {lo}"
        )
    if hi is not None and (v >= hi if meta["hi_open"] else v > hi):
        raise ValueError(
            f"AlexConfig.{f.name}: {v!r} must be {'<' if meta['hi_open'] else '<='} {hi}"
        )
    return v

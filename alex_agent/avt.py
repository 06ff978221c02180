"""Adaptive Value Tracker: the step rule that drives each bound of each context agent.

A bound keeps a value ``v``, a step ``d`` and the last feedback it received. Feedback ``UP``
or ``DOWN`` in the same direction as the last one doubles the step (up to ``d_max``); a
reversal, or a previous ``GOOD``, divides it by three (down to ``d_min``); then ``v`` moves
by ``d``. ``GOOD`` divides the step and leaves ``v``. Choice (the spec is silent): the first
feedback a bound ever receives (last = ``NONE``) keeps the step as it is.
"""

from __future__ import annotations

NONE, UP, DOWN, GOOD = 0, 1, 2, 3
FEEDBACK_NAMES = {NONE: "none", UP: "up", DOWN: "down", GOOD: "good"}


def next_step(
    step: float,
    last: int,
    feedback: int,
    d_min: float,
    d_max: float,
    increase: float = 2.0,
    decrease: float = 3.0,
) -> float:
    """The step after ``feedback`` given the ``last`` feedback (x2 / ÷3 rule, clamped)."""
    if feedback == GOOD or last == GOOD:
        return max(step / decrease, d_min)
    if feedback == last:
        return min(step * increase, d_max)
    if last == NONE:
        return min(max(step, d_min), d_max)
    return max(step / decrease, d_min)


def track(
    value: float,
    step: float,
    last: int,
    feedback: int,
    d_min: float,
    d_max: float,
    increase: float = 2.0,
    decrease: float = 3.0,
) -> tuple[float, float]:
    """Apply one feedback: returns the new ``(value, step)``; the caller stores ``feedback``."""
    step = next_step(step, last, feedback, d_min, d_max, increase, decrease)
    if feedback == UP:
        value += step
    elif feedback == DOWN:
        value -= step
    return value, step

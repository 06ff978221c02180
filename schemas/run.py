"""Experiment control (`alex/run/**`): the tutor's mode and what it is doing."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from schemas.base import Tick, WireModel

TutorMode = Literal["demonstrate", "silent", "corrective"]


class TutorControl(WireModel):
    """Query payload on `alex/run/tutor`: switch the virtual tutor's mode."""

    schema_name = "alex.tutor_control"
    mode: TutorMode | None = None
    takeover_after: int | None = Field(default=None, ge=1, le=1000)
    takeover_ticks: int | None = Field(default=None, ge=1, le=10000)


class TutorStatus(WireModel):
    """`alex/run/tutor/status` (each tick) and the reply of `alex/run/tutor`."""

    schema_name = "alex.tutor_status"
    tick: Tick
    episode: Tick
    mode: TutorMode
    phase: str = Field(max_length=32)
    finished: bool
    demonstrating: bool
    takeovers: Tick = 0
    demonstrated_ticks: Tick = 0
    # corrective checks made on a wheel learner's action of another tick than the one
    # the planner's previous command was for (not arrived yet, or the learner is gone);
    # expected 0 in lock-step, where a tick's actions come before the next truth (the
    # callbacks of two keys are not ordered, hence the count); meaningless in real time
    stale_action_ticks: Tick = 0


class TutorStats(WireModel):
    """Reply of `alex/run/tutor/stats`: the virtual tutor's counters. `rejected` counts
    every payload and request it refused; `stale_action_ticks` the corrective checks
    that found a learner's action older than the tick before (as `TutorStatus` has it);
    `callback_errors` the bus callbacks that raised; `layout_queries` how often it asked
    the world for the layout of an episode whose truths came without one."""

    schema_name = "alex.tutor_stats"
    rejected: Tick = 0
    stale_action_ticks: Tick = 0
    callback_errors: Tick = 0
    layout_queries: Tick = 0


class DashboardStats(WireModel):
    """Reply of `alex/run/dashboard/stats`: the dashboard's counters. `rejected` counts
    the bus payloads and learner replies it refused, `bad_requests` the HTTP requests
    it refused, `callback_errors` the bus callbacks that raised, `layout_queries` how
    often it asked the world for the layout (joined mid-episode, or truths of an episode
    whose layout never came)."""

    schema_name = "alex.dashboard_stats"
    rejected: Tick = 0
    bad_requests: Tick = 0
    callback_errors: Tick = 0
    layout_queries: Tick = 0

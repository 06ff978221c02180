"""What the tutor demonstrates and what an effector is told to do."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from schemas.base import ActionValue, Finite, Tick, WireModel


class TutorAction(WireModel):
    """`alex/tutor/<effector>`: the demonstrated action, or `None` when the tutor is
    present but silent at this tick (lets lock-step learners stop waiting)."""

    schema_name = "alex.tutor"
    value: ActionValue | None  # within +/-1e6 (MAX_ACTION), and the effector's range
    tick: Tick | None = None
    source: Literal["virtual", "human"] = "virtual"


class Action(WireModel):
    """`alex/action/<effector>`: what to apply. `value` is `None` when the learner has
    no agent yet (the effector keeps its safe default). `proposal` is what the learner
    itself would do, `from_valid` whether a valid agent (not the nearest) proposed it."""

    schema_name = "alex.action"
    value: ActionValue | None
    origin: Literal["tutor", "alex", "none"]
    agent_id: int | None = None
    utility: Finite | None = Field(default=None, ge=0.0, le=1.0)
    proposal: ActionValue | None = None
    from_valid: bool | None = None
    tick: Tick | None = None

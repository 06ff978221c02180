"""Every tunable of the ALEX specification (alex-algorithm.md), with its default."""

from __future__ import annotations

from typing import Literal

from pydantic import BaseModel, ConfigDict, Field, model_validator


class AlexConfig(BaseModel):
    """Learner parameters. Fractions are of the effector's action range or of a signal's span.

    The defaults are the specification's; each field's description names the rule it
    drives. Frozen: a learner's config never changes (a store refuses another one).
    """

    model_config = ConfigDict(frozen=True, extra="forbid")

    action_tolerance: float = Field(
        0.05, gt=0.0, lt=1.0, description="two actions are the same when |a-b| <= this x range"
    )
    utility_rate: float = Field(
        0.8, gt=0.0, le=1.0, description="u <- u (1 - rate) + F rate (the paper's 0.8)"
    )
    initial_utility: float = Field(0.5, ge=0.0, le=1.0, description="utility of a new agent")
    creation_radius: float = Field(
        0.25, gt=0.0, description="new agent bounds x_s +/- radius x span (AMOEBA's span/4)"
    )
    avt_initial_step: float = Field(0.2, gt=0.0, description="initial AVT step, x span")
    avt_min_step: float = Field(0.001, gt=0.0, description="AVT step floor, x span")
    avt_max_step: float = Field(0.5, gt=0.0, description="AVT step ceiling, x span")
    avt_increase: float = Field(2.0, gt=1.0, description="step factor on same-direction feedback")
    avt_decrease: float = Field(3.0, gt=1.0, description="step divisor on a reversal or 'good'")
    span_floor: float = Field(1e-6, gt=0.0, description="a span is never below this")
    demo_window: int = Field(
        300, ge=1, description="recent demonstrations used for reduction evidence and diagnostics"
    )
    inconsistency_radius: float = Field(
        0.05, gt=0.0, description="neighbour radius (relevance-weighted, span units)"
    )
    initial_capacity: int = Field(64, ge=1, description="agent rows preallocated at start")
    winner: Literal["utility", "specific", "experience"] = Field(
        "utility", description="valid-agent choice: highest utility (spec); first the agent "
        "bounded on the most present signals, then utility; or the highest Laplace accuracy "
        "(n_right + 1) / (n_valid + 2), then utility (see decide.best_valid)"
    )
    fallback: Literal["nearest", "nearest-all", "vote", "hold"] = Field(
        "nearest", description="no valid agent: nearest, extensible first (spec); nearest of "
        "all; a utility-weighted vote among the fallback_k nearest (see decide.fallback); or "
        "hold the last valid agent's action (nearest before any; not persisted)"
    )
    fallback_k: int = Field(5, ge=1, description="agents that vote when fallback='vote'")
    deciders: Literal["all", "most-bounded"] = Field(
        "all", description="agents that may decide (winner and fallback): all (spec), or "
        "only those bounding the most present signals, so that agents born before a sensor "
        "joined (insensitive to it) stop deciding once agents that bound it exist (see "
        "decide.most_bounded); learning still uses every valid agent")
    covers: Literal["valid", "deciders"] = Field(
        "valid", description="which valid agents that agree with the tutor make a "
        "demonstration already known (no expansion, no creation): every one (spec), or only "
        "the deciders, so that a demonstration which only an agent that may not decide agrees "
        "with still gives a deciding agent, and only deciders are expanded (the same as "
        "'valid' with deciders='all')")

    boxes: Literal["spec", "consistent"] = Field(
        "spec", description="how boxes grow: as the spec says, or never over a remembered "
        "demonstration of another action (the last consistency_window demonstrations): a "
        "creation halves its radius until its box holds none, an expansion that would hold "
        "one is replaced by a creation (see adapt.consistent_create)")
    consistency_window: int = Field(
        2000, ge=1, description="demonstrations remembered for boxes='consistent' (the "
        "window then keeps max(demo_window, this); reduction evidence and the diagnostics "
        "still use the last demo_window)")
    consistency_demos: Literal["all", "seen"] = Field(
        "all", description="which remembered demonstrations a box may not hold under "
        "boxes='consistent': every one, a demonstration counting as inside on a signal it "
        "did not see; or only those that saw every signal the box bounds, so that teaching "
        "given before a sensor joined does not shrink the boxes that bound it")

    @property
    def window_capacity(self) -> int:
        """Demonstrations the learner's window keeps."""
        if self.boxes == "consistent":
            return max(self.demo_window, self.consistency_window)
        return self.demo_window

    @model_validator(mode="after")
    def _steps_ordered(self) -> AlexConfig:
        if not self.avt_min_step <= self.avt_initial_step <= self.avt_max_step:
            raise ValueError("need avt_min_step <= avt_initial_step <= avt_max_step")
        return self

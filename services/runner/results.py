"""What `alex experiment paper` writes to `results.json` (documented pydantic models)."""

from __future__ import annotations

from pydantic import AliasChoices, BaseModel, ConfigDict, Field, model_validator

# m a trial must drive without a collision to count as a clean drive: a rover that spins
# in place or stands still touches nothing but does not drive
CLEAN_DRIVE_M = 1.0


class _Model(BaseModel):
    # a field may be written under another name than its own (a file format kept)
    model_config = ConfigDict(
        frozen=True,
        extra="forbid",
        validate_by_name=True,
        validate_by_alias=True,
        serialize_by_alias=True,
    )


class Trial(_Model):
    """One autonomous run with the tutor silent, on a hold-out seed."""

    seed: int
    complete: bool = Field(description="rover in area B and door closed")
    door_reached: bool = Field(description="the rover came within 0.6 m of the door")
    collisions: int = Field(ge=0, description="collision onsets during the run")
    sim_time: float = Field(description="simulated seconds until complete or the run ended")
    tutor_time: float | None = Field(description="the tutor's own time on this seed")
    tutor_detour_s: float | None = Field(
        default=None,
        description="seconds the tutor alone follows its A* path on this seed "
        "instead of heading straight for the door (steering by the hidden obstacle map)",
    )
    valid_rate: float | None = Field(description="fraction of ticks a valid agent decided")
    end: str = Field(description="complete | door | stuck | timeout")
    end_place: str | None = Field(
        default=None,
        description="where the rover ended (Layout.place): area A, before the "
        "door, at a jamb, along the wall, in the doorway or area B",
    )
    door_max_opening: float | None = Field(
        default=None, description="widest the door opened during the trial, m (0 shut)"
    )

    @model_validator(mode="before")
    @classmethod
    def _not_hinged(cls, data):
        if isinstance(data, dict) and "door_max_angle" in data:
            raise ValueError(
                "door_max_angle: these results were written when the door was "
                "hinged and this was its angle in radians; they cannot be read as "
                "today's sliding door's opening, run the experiment again"
            )
        return data

    path_length: float | None = Field(
        default=None, description="m the rover centre travelled during the trial"
    )
    trajectory: list[tuple[float, float]] = Field(default_factory=list, exclude=True)


def clean_drive(collisions: int, path_length: float | None) -> bool:
    """No collision and at least CLEAN_DRIVE_M driven (False when the length is unknown):
    the one rule of a clean drive, for a `Trial` and a benchmark's run alike."""
    return collisions == 0 and (path_length or 0.0) >= CLEAN_DRIVE_M


class LearnerReport(_Model):
    effector: str
    agents: int
    demonstrations: int
    agreements: int
    agents_per_demonstration: float | None
    overlapping_pairs: int
    inconsistent_rate: float
    most_relevant: list[tuple[str, float]]
    least_relevant: list[tuple[str, float]]
    relevance: dict[str, float] = Field(
        default_factory=dict, description="every signal's relevance, most relevant first"
    )
    late_ticks: int = Field(
        0,
        description="ticks this learner has acted on at a deadline "
        "since it started (a sensor's or the tutor's message late): "
        "above 0, the run may not repeat figure for figure",
    )


class Stage(_Model):
    stage: str = Field(description='"1a", "1b", "2" or "3"')
    devices: list[str] = Field(description="sensors and effectors alive in this stage")
    added: list[str] = Field(description="services hot-plugged at the start of this stage")
    ticks: int = Field(description="lock-step ticks run in this stage, all episodes")
    demonstrations: int = Field(description="tutor demonstrations given")
    demonstrations_complete: int = Field(
        description="demonstrations that ended with the task complete (only possible in 3)"
    )
    corrected_runs: int = Field(description="runs with corrective takeover by the tutor")
    practice_runs: int = Field(
        default=0,
        description="corrected runs that started in front "
        "of the door (door practice, since removed: 0 in new runs)",
    )
    demonstrated_ticks: int = Field(description="ticks where the tutor acted (demos + takeovers)")
    takeovers: int
    agents: dict[str, int] = Field(description="context agents per learner at stage end")
    trials: list[Trial]
    success_rate: float = Field(description="trials complete (rover in B and door closed)")
    door_reached_rate: float
    collision_free_rate: float = Field(
        description="trials without a collision, a rover that never moves included"
    )
    clean_drive_rate: float | None = Field(
        default=None,
        validation_alias=AliasChoices("collision_free_driving_rate", "clean_drive_rate"),
        serialization_alias="collision_free_driving_rate",
        description="clean drives: trials without a collision that drove at least "
        f"{CLEAN_DRIVE_M:g} m (CLEAN_DRIVE_M): what 'drives without hitting obstacles' means; "
        "in results.json as collision_free_driving_rate",
    )
    time_vs_tutor: float | None = Field(description="mean trial time / tutor time, successes")
    inconsistent_rate: float = Field(description="mean over the wheel learners")
    overlapping_pairs: int = Field(description="sum over the wheel learners")
    most_relevant: list[tuple[str, float]]
    least_relevant: list[tuple[str, float]]
    learners: list[LearnerReport]
    pids_unchanged: bool = Field(description="every process of earlier stages kept its PID")
    wall_s: float


class PaperResults(_Model):
    code_version: str
    demo_seeds: list[int]
    correction_seeds: list[int]
    practice_seeds: list[int] = Field(
        default_factory=list,
        description="stage 3's door practice runs (since removed: empty in new runs)",
    )
    trial_seeds: list[int]
    distance_beam: tuple[float, int] = Field(
        default=(0.0, 1),
        description="the distance sensor: half-angle in degrees and rays "
        "(0, 1: one thin ray; WorldConfig.beam_deg / beam_rays)",
    )
    obstacles: str = Field(
        default="grey",
        description="the obstacles' colour: yellow, "
        "which the camera reports (camera/yellow_x, _y), or grey, which it "
        "does not see (the default for results written before the field)",
    )
    nudges: float = Field(
        default=0.0,
        description="the chance per control tick that the "
        "world nudged the wheels in a demonstration (services/world/nudge.py;"
        " 0, none, for results written before the field)",
    )
    correction_nudges: tuple[float, float, float, float] = Field(
        default=(0.0, 0.0, 0.0, 0.0),
        description="the same in the corrected runs, per stage "
        "(1a, 1b, 2, 3; none in results written before the field)",
    )
    learner: str = Field(
        default="unknown",
        description="the learners' config in words: "
        "a preset's name (alex_agent.presets), or the nearest preset with "
        "the fields that differ ('unknown' in results written before it)",
    )
    learner_config: dict = Field(
        default_factory=dict,
        description="every AlexConfig field the learners ran with (empty before it was recorded)",
    )
    stages: list[Stage]
    ticks_per_s: float = Field(description="lock-step ticks per wall second, whole run")
    wall_s: float

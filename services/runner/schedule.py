"""The paper's experiment (ERTS 2016, section 6) as a schedule: its stages, the devices
each hot-plugs, the episodes of a stage (demonstrations, corrected runs, silent trials)
with their seeds, nudges and end rules. Both back ends of the engine
(services/runner/engine.py) run this one schedule.

Stage 1a has the distance sensor, both wheels and their learners; 1b adds the wheel
encoders, 2 the camera, 3 the door motor and its learner. Each stage: tutor
demonstrations, runs with corrective takeover, then autonomous trials with the tutor
silent on hold-out seeds. Agents are kept from stage to stage.
"""

from __future__ import annotations

from dataclasses import dataclass

from alex_agent.config import AlexConfig
from alex_agent.presets import DEFAULT_LEARNER, LEARNERS
from services.world.ending import EndRule
from services.world.layout import DEFAULT_OBSTACLES, check_obstacles
from services.world.nudge import check_rate
from services.world.rover import check_beam

__all__ = ["DEFAULT_LEARNER", "LEARNERS", "PaperConfig"]  # the presets, for the CLIs

STAGES: tuple[tuple[str, tuple[str, ...]], ...] = (
    (
        "1a",
        (
            "router",
            "world",
            "distance",
            "left-wheel",
            "right-wheel",
            "alex-left-wheel",
            "alex-right-wheel",
            "tutor",
        ),
    ),
    ("1b", ("encoders",)),
    ("2", ("camera",)),
    ("3", ("door", "alex-door")),
)
STAGE_NAMES = tuple(name for name, _ in STAGES)
SENSORS = ("distance", "encoders", "camera")
EFFECTORS = ("left-wheel", "right-wheel", "door")
WHEELS = EFFECTORS[:2]

# Demonstrations per stage (see docs/experiment-log.md).
DEMOS = 4
# Corrected runs per stage, 1a, 1b, 2, 3 (see docs/experiment-log.md).
CORRECTIONS = (4, 8, 12, 4)
# The demonstrations' nudge rate, a chance per control tick (see docs/experiment-log.md).
NUDGES = 0.05
# The corrected runs' nudge rate per stage, 1a, 1b, 2, 3 (see docs/experiment-log.md).
CORRECTION_NUDGES = (0.0, 0.1, 0.0, 0.0)


def _seeds(value, name: str) -> tuple[int, ...]:
    seeds = tuple(value)
    if any(isinstance(s, bool) or not isinstance(s, int) for s in seeds):
        raise ValueError(f"{name}: integer seeds, got {value!r}")
    return seeds


@dataclass(frozen=True)
class PaperConfig:
    demos: int = DEMOS
    corrections: int | tuple[int, ...] = CORRECTIONS  # one count for every stage, or per stage
    trial_seeds: tuple[int, ...] = tuple(range(1000, 1010))
    demo_max_s: float = 60.0  # a demonstration ends when the tutor is done (36 s at most, nudged)
    trial_max_s: float = 40.0
    stuck_s: float = 4.0
    control_hz: int = 20
    learner: AlexConfig = LEARNERS[DEFAULT_LEARNER]  # every ALEX instance's (ALEX_LEARNER_CONFIG)
    beam: tuple[float, int] = (0.0, 1)  # the distance sensor: degrees each side, rays
    obstacles: str = DEFAULT_OBSTACLES  # their colour; the camera reports yellow, so sees them
    nudges: float = NUDGES  # in the demonstrations: the chance per tick that a nudge starts
    # in the corrected runs: one rate for every stage, or one per stage
    correction_nudges: float | tuple[float, ...] = CORRECTION_NUDGES
    # added to every demonstration and correction seed: an independent teaching replicate
    # on the same trial seeds (make validate's replicate sets)
    demo_offset: int = 0
    # the trial seeds of stages 1a and 1b (None: trial_seeds), and more trial seeds run
    # after them in stages 2 and 3 only; a silent trial teaches nothing, so neither changes
    # what a later stage learns
    early_trial_seeds: tuple[int, ...] | None = None
    extra_trial_seeds: tuple[int, ...] = ()

    def __post_init__(self) -> None:
        c = self.corrections
        counts = (
            (c,) * len(STAGES)
            if isinstance(c, int)
            else tuple(c)
            if isinstance(c, tuple | list)
            else ()
        )
        if len(counts) != len(STAGES) or any(
            isinstance(n, bool) or not isinstance(n, int) or n < 0 for n in counts
        ):
            raise ValueError(
                f"corrections: one count, or {len(STAGES)} (1a, 1b, 2, 3), "
                f"each an int >= 0; got {c!r}"
            )
        if not isinstance(c, int):
            object.__setattr__(self, "corrections", counts)  # a list becomes a tuple
        check_beam(*self.beam)  # refused here, not when the world service starts
        check_obstacles(self.obstacles)  # refused here too, as the beam is
        object.__setattr__(self, "nudges", check_rate(self.nudges))
        r = self.correction_nudges
        rates = (r,) * len(STAGES) if not isinstance(r, tuple | list) else tuple(r)
        if len(rates) != len(STAGES):
            raise ValueError(
                f"correction_nudges: one rate, or {len(STAGES)} (1a, 1b, 2, 3); got {r!r}"
            )
        checked = []
        for (name, _), rate in zip(STAGES, rates, strict=True):
            try:
                checked.append(check_rate(rate))
            except ValueError:
                raise ValueError(
                    f"correction_nudges: stage {name}'s rate is a chance per "
                    f"tick in [0, 1), got {rate!r}"
                ) from None
        object.__setattr__(self, "correction_nudges", tuple(checked))
        object.__setattr__(self, "trial_seeds", _seeds(self.trial_seeds, "trial_seeds"))
        if self.early_trial_seeds is not None:
            object.__setattr__(
                self, "early_trial_seeds", _seeds(self.early_trial_seeds, "early_trial_seeds")
            )
        object.__setattr__(
            self, "extra_trial_seeds", _seeds(self.extra_trial_seeds, "extra_trial_seeds")
        )

    @property
    def camera_colours(self) -> tuple[str, ...]:
        """What the camera reports: the default colours, without yellow when the obstacles
        are grey (the measurements before yellow became the default)."""
        from devices.vision import COLOURS  # OpenCV: not at the CLI's start

        return tuple(c for c in COLOURS if self.obstacles == "yellow" or c != "yellow")

    def nudges_in(self, mode: str, stage: int) -> float:
        """The nudge rate of an episode in a tutor mode and a stage (0 for 1a .. 3 for 3):
        demonstrations at `nudges`, corrected runs at the stage's `correction_nudges`,
        trials never."""
        if not 0 <= stage < len(STAGES):
            raise ValueError(f"stage: 0 to {len(STAGES) - 1} (1a to 3), got {stage!r}")
        if mode == "demonstrate":
            return self.nudges
        return self.correction_nudges[stage] if mode == "corrective" else 0.0

    def demo_seeds(self, stage: int) -> list[int]:
        return [100 * (stage + 1) + self.demo_offset + i for i in range(self.demos)]

    @property
    def corrections_per_stage(self) -> tuple[int, ...]:
        c = self.corrections
        return (c,) * len(STAGES) if isinstance(c, int) else tuple(c)

    def corrections_in(self, stage: int) -> int:
        return self.corrections_per_stage[stage]

    def correction_seeds(self, stage: int) -> list[int]:
        return [
            100 * (stage + 1) + 50 + self.demo_offset + i for i in range(self.corrections_in(stage))
        ]

    def trial_seeds_in(self, stage: int) -> list[int]:
        """The silent trials of a stage, in the order they run."""
        if stage < 2:
            early = self.trial_seeds if self.early_trial_seeds is None else self.early_trial_seeds
            return list(early)
        return [*self.trial_seeds, *self.extra_trial_seeds]

    def max_ticks(self, mode: str) -> int:
        """An episode's length at most: demonstrations `demo_max_s`, the others
        `trial_max_s`."""
        return int(
            (self.demo_max_s if mode == "demonstrate" else self.trial_max_s) * self.control_hz
        )


def has_door_motor(stage: int) -> bool:
    """The door motor (and its learner) is plugged in the last stage only."""
    return stage == len(STAGES) - 1


def end_rule(cfg: PaperConfig, door_motor: bool) -> EndRule:
    """Corrected runs and trials end at the door when there is no motor, or when the
    rover has moved less than 3 cm in `stuck_s` (the world stops on that very tick)."""
    return EndRule(
        at_door=not door_motor, stuck_ticks=int(cfg.stuck_s * cfg.control_hz), stuck_m=0.03
    )

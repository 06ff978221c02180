"""Named learner configs: the specification's rules and two memory-like ones. Every ALEX
service, `alex experiment paper` and the in-process experiment take one by name
(`ALEX_LEARNER`, `--learner`); their measured results are in docs/experiment-log.md.

- `consistent` (the default): boxes that start small, grow by AVT steps but never over a
  remembered demonstration of another action, decided by the agents that bound every live
  sensor; named for its consistent teaching: exclusive boxes (``AlexConfig.boxes``).
- `memory`: small boxes grown by small steps with the same deciders, so that ALEX acts
  as a nearest-neighbour memory of its demonstrations; named for that.
- `spec`: the specification's defaults (``AlexConfig()``), whose boxes a person can read;
  named for the specification.
"""

from __future__ import annotations

from typing import Any

from alex_agent.config import AlexConfig

SPEC = AlexConfig()
MEMORY = AlexConfig(
    creation_radius=0.005, avt_initial_step=0.002, fallback="nearest-all", deciders="most-bounded"
)
CONSISTENT = AlexConfig(
    creation_radius=0.005,
    avt_initial_step=0.02,
    fallback="nearest-all",
    deciders="most-bounded",
    covers="deciders",
    boxes="exclusive",
)
LEARNERS: dict[str, AlexConfig] = {"spec": SPEC, "memory": MEMORY, "consistent": CONSISTENT}
DEFAULT_LEARNER = "consistent"


def preset_name(config: AlexConfig) -> str:
    """`config` in words: a preset's name, or the nearest preset with the fields that
    differ from it, e.g. 'consistent with initial_capacity=96'."""
    mine = config.to_dict()

    def differing(preset: AlexConfig) -> dict[str, Any]:
        theirs = preset.to_dict()
        return {k: v for k, v in mine.items() if theirs[k] != v}

    name = min(LEARNERS, key=lambda n: len(differing(LEARNERS[n])))
    diff = differing(LEARNERS[name])
    return name if not diff else name + " with " + ", ".join(f"{k}={v}" for k, v in diff.items())

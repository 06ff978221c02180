"""Named learner configs: the default that generalises, the specification's rules, and two
memory-like ones. Every ALEX service, `alex experiment paper` and the in-process experiment
take one by name (`ALEX_LEARNER`, `--learner`); their measured results are in
docs/experiment.md and docs/experiment-log.md.

- `separating` (the default): the specification's boxes (radius 0.25 of a span, AVT steps
  from 0.2), each new or grown box cut, one signal at a time and halfway, until it holds no
  remembered demonstration of another action (``AlexConfig.boxes``); decided by the agents
  that bound every live sensor. On consistent teaching (the fixed tasks) few wide agents,
  tight only on the signals that separate the actions, so a designer can read them; on
  the rover's inconsistent demonstrations many are cut to slivers on one signal.
- `consistent` (the former default): boxes that start small, grow by AVT steps but never
  over a remembered demonstration of another action: in behaviour a nearest-neighbour
  memory.
- `memory`: small boxes grown by small steps with the same deciders, so that ALEX acts
  as a nearest-neighbour memory of its demonstrations; named for that.
- `spec`: the specification's defaults (``AlexConfig()``); named for the specification.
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
SEPARATING = AlexConfig(
    fallback="nearest-all", deciders="most-bounded", covers="deciders", boxes="separating"
)
LEARNERS: dict[str, AlexConfig] = {
    "separating": SEPARATING,
    "spec": SPEC,
    "memory": MEMORY,
    "consistent": CONSISTENT,
}
DEFAULT_LEARNER = "separating"


def preset_name(config: AlexConfig) -> str:
    """`config` in words: a preset's name, or the nearest preset with the fields that
    differ from it, e.g. 'separating with initial_capacity=96'."""
    mine = config.to_dict()

    def differing(preset: AlexConfig) -> dict[str, Any]:
        theirs = preset.to_dict()
        return {k: v for k, v in mine.items() if theirs[k] != v}

    name = min(LEARNERS, key=lambda n: len(differing(LEARNERS[n])))
    diff = differing(LEARNERS[name])
    return name if not diff else name + " with " + ", ".join(f"{k}={v}" for k, v in diff.items())

"""Named learner configs: the specification's rules and two memory-like ones measured
against them (README, "The paper's experiment"). Every ALEX service, `alex experiment
paper` and the replica take one by name (`ALEX_LEARNER`, `--learner`).

Replica, validation (8 teaching replicates x seeds 3000-3019), at commit 202c1fa, with
today's teaching schedule, its demonstrations not yet nudged (README, Results):

- `consistent` (the default): stage 3 127/160, stage 2 door 147/160, stage 1b drove 1 m
  collision-free in 19/80. Before 2bc01cc, with AVT steps from 0.2 of a span (the
  specification's): 128/160, 149/160, 6/80. Over validation-16 257/320 against 251/320;
  over the confirmation set (at 1d75f93) 228/320 against 213/320. Its boxes start as
  small as the memory's and grow by AVT steps from 0.02 of a span, but never over one of
  the last 2000 demonstrations of another action (AlexConfig.boxes); only the agents
  that bound every sensor now alive decide, the nearest of them when none is valid. Its
  boxes are nearly points, so its relevance and bound figures tell a designer less than
  the specification's. Since covers='deciders' (a demonstration is known only when a
  deciding agent agrees; README, Results), with nudged demonstrations: validation-16
  stage 3 269/320 against 275/320 and stage 2 door 305/320 against 289/320; confirmation
  246/320 against 231/320 and 269/320 against 254/320; stage 1b drove 1 m clean in
  20/160 and 3/160 against 26/160 and 10/160. Since consistency_demos='seen' (a box may
  hold a demonstration of another action that did not see a signal it bounds; README,
  Results): validation-16 stage 3 276/320 against 269/320, confirmation 241/320 against
  246/320; stage 2 door 298/320 against 305/320 and 260/320 against 269/320; stage 1b
  drove 1 m clean in 27/160 and 9/160 against 20/160 and 3/160.
- `memory`: small boxes grown by small steps with the same deciders: ALEX as a
  nearest-neighbour memory of the demonstrations. Stage 3 82/160, stage 2 door 109/160,
  but stage 1b drove 1 m collision-free in 38/80.
- `spec`: the specification's defaults (AlexConfig()), whose boxes a person can read.
  Stage 3 87/160, stage 2 door 117/160.
"""

from __future__ import annotations

from alex_agent.config import AlexConfig

SPEC = AlexConfig()
MEMORY = AlexConfig(creation_radius=0.005, avt_initial_step=0.002, fallback="nearest-all",
                    deciders="most-bounded")
CONSISTENT = AlexConfig(creation_radius=0.005, avt_initial_step=0.02, fallback="nearest-all",
                        deciders="most-bounded", covers="deciders", boxes="consistent",
                        consistency_demos="seen")
LEARNERS: dict[str, AlexConfig] = {"spec": SPEC, "memory": MEMORY, "consistent": CONSISTENT}
DEFAULT_LEARNER = "consistent"


def preset_name(config: AlexConfig) -> str:
    """`config` in words: a preset's name, or the nearest preset with the fields that
    differ from it, e.g. 'consistent with initial_capacity=96'."""
    mine = config.model_dump()

    def differing(preset: AlexConfig) -> dict:
        theirs = preset.model_dump()
        return {k: v for k, v in mine.items() if theirs[k] != v}

    name = min(LEARNERS, key=lambda n: len(differing(LEARNERS[n])))
    diff = differing(LEARNERS[name])
    return name if not diff else name + " with " + ", ".join(f"{k}={v}" for k, v in diff.items())

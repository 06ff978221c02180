"""A learner's inspection replies built from the library's views: the wire models of
`schemas.learner`, as the learner service answers them and the in-process experiment
reports them."""

from __future__ import annotations

import dataclasses

from alex_agent.learner import Alex
from schemas.learner import (
    Ambiguities,
    AmbiguitiesReply,
    ContextsReply,
    RelevanceReply,
    Snapshot,
)


def contexts_reply(effector: str, alex: Alex) -> ContextsReply:
    snapshot = Snapshot.model_validate(dataclasses.asdict(alex.snapshot()))
    return ContextsReply(effector=effector, snapshot=snapshot)


def ambiguities_reply(effector: str, alex: Alex) -> AmbiguitiesReply:
    ambiguities = Ambiguities.model_validate(dataclasses.asdict(alex.ambiguities()))
    return AmbiguitiesReply(effector=effector, ambiguities=ambiguities)


def relevance_reply(effector: str, alex: Alex) -> RelevanceReply:
    return RelevanceReply(effector=effector, scores=alex.relevance())

"""ALEX (Adaptive Learner by EXperiments): a pure context-agent learner (numpy and the
standard library only).

``Alex`` learns one effector's behaviour from a tutor; ``AlexConfig`` holds every default of
docs/algorithm.md, which states the rules, choices and deviations.
"""

from .config import AlexConfig
from .learner import Alex, Decision
from .state import AgentTableView, DemoWindowView, SignalTableView
from .views import AgentView, Ambiguities, Bound, Overlap, SignalView, Snapshot, Stats

__all__ = [
    "Alex",
    "AlexConfig",
    "Decision",
    "Ambiguities",
    "AgentView",
    "AgentTableView",
    "Bound",
    "DemoWindowView",
    "Overlap",
    "SignalTableView",
    "SignalView",
    "Snapshot",
    "Stats",
]

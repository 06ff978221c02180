"""ALEX (Adaptive Learner by EXperiments): a pure, Zenoh-free context-agent learner.

``Alex`` learns one effector's behaviour from a tutor; ``AlexConfig`` holds every default of
alex-algorithm.md. See ``ALGORITHM.md`` for the rules, choices and deviations.
"""

from .config import AlexConfig
from .learner import Alex, Decision
from .models import AgentView, Ambiguities, Bound, Overlap, SignalView, Snapshot, Stats

__all__ = [
    "Alex", "AlexConfig", "Decision", "Ambiguities", "AgentView", "Bound", "Overlap",
    "SignalView", "Snapshot", "Stats",
]

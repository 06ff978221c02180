"""The engine's two back ends run the same experiment: a short schedule (stages 1a and 1b,
one demonstration, one corrected run, two trials, episodes of a few dozen ticks) on the
bus (real router and services on loopback) and in one process gives the same episodes
tick for tick, the same trial records and the same learners."""

from __future__ import annotations

import pytest

from alex_platform.settings import free_port
from services.runner.bus_backend import BusBackend, service_env
from services.runner.engine import Episode, run_experiment
from services.runner.inprocess_backend import InProcessBackend
from services.runner.schedule import PaperConfig
from services.runner.system import System

pytestmark = pytest.mark.e2e

# short episodes: demonstrations end at their length, trials by the stuck rule or theirs
CFG = PaperConfig(
    demos=1, corrections=1, trial_seeds=(1000, 1001), demo_max_s=3.0, trial_max_s=4.0, stuck_s=1.5
)
STAGES = 2
# what each tick of an episode is compared on (the bus counts ticks across episodes)
FIELDS = (
    "sim_time",
    "x",
    "y",
    "yaw",
    "door_opening",
    "area",
    "collisions",
    "in_collision",
    "complete",
    "door_motor",
    "door_reached",
    "nudging",
)


class Recording:
    """A back end that keeps every episode it ran, in order, by (stage, mode, seed)."""

    def __init__(self, backend) -> None:
        self.backend = backend
        self.episodes: list[tuple[tuple[int, str, int], Episode]] = []

    def run_episode(self, seed: int, mode: str, stage: int) -> Episode:
        episode = self.backend.run_episode(seed, mode, stage)
        self.episodes.append(((stage, mode, seed), episode))
        return episode

    def __getattr__(self, name):
        return getattr(self.backend, name)


def run(backend) -> tuple:
    recording = Recording(backend)
    try:
        results, _ = run_experiment(CFG, recording, progress=print, stages=STAGES)
    finally:
        backend.close()
    return results, recording.episodes


@pytest.fixture(scope="module")
def bus(tmp_path_factory):
    out = tmp_path_factory.mktemp("bus")
    system = System(out / "run", free_port(), out / "services.log", env=service_env(CFG, out))
    return run(BusBackend(CFG, system))


@pytest.fixture(scope="module")
def inprocess():
    return run(InProcessBackend(CFG))


def ticks(episode: Episode) -> list[tuple]:
    return [tuple(getattr(t, f) for f in FIELDS) for t in episode.truths]


def test_the_same_episodes_tick_for_tick(bus, inprocess):
    (_, on_bus), (_, alone) = bus, inprocess
    assert [name for name, _ in on_bus] == [name for name, _ in alone]
    assert len(on_bus) == STAGES * 4  # a demonstration, a corrected run, two trials
    for (name, a), (_, b) in zip(on_bus, alone, strict=True):
        assert ticks(a) == ticks(b), name
        assert (a.demonstrated_ticks, a.takeovers) == (b.demonstrated_ticks, b.takeovers), name
    # the schedule is short enough that episodes end each way: at length, stuck, taught
    kinds = {(name[1], len(e.truths) - 1) for name, e in alone}
    assert ("demonstrate", CFG.max_ticks("demonstrate")) in kinds
    assert any(e.takeovers for (_, mode, _), e in alone if mode == "corrective")


def test_the_same_trials_and_learners(bus, inprocess):
    (on_bus, _), (alone, _) = bus, inprocess
    assert [s.stage for s in on_bus.stages] == ["1a", "1b"]
    for a, b in zip(on_bus.stages, alone.stages, strict=True):
        assert a.trials == b.trials  # every Trial field, and the trajectories
        assert [t.trajectory for t in a.trials] == [t.trajectory for t in b.trials]
        assert a.agents == b.agents and all(n > 0 for n in a.agents.values())
        skip = {"wall_s", "learners"}
        assert a.model_dump(exclude=skip) == b.model_dump(exclude=skip)
        late = {r.effector: r.late_ticks for r in a.learners}
        assert [r.model_copy(update={"late_ticks": 0}) for r in a.learners] == b.learners, late

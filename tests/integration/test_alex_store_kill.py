"""SIGKILL a learning process at a random point: the store opens and holds every step that
returned (the child prints each returned step index, flushed, after step returns)."""

import os
import random
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import numpy as np
import pytest

from alex_agent import Alex, AlexConfig

CHILD = textwrap.dedent(
    """
    import sys
    import numpy as np
    from alex_agent import Alex, AlexConfig

    config = AlexConfig.from_json(sys.argv[3])
    alex = Alex(action_range=(-1.0, 1.0), config=config, store=sys.argv[1])
    rng = np.random.default_rng(int(sys.argv[2]))
    for i in range(100000):
        x = {"a": float(rng.random()), "b": float(rng.random())}
        t = None if rng.random() < 0.3 else (1.0 if x["a"] > x["b"] else -1.0)
        alex.step(x, t)
        print(i, flush=True)
    """
)


# the spec's learner, and two whose window (kept for their boxes) wraps within the run
CONFIGS = {
    "spec": AlexConfig(),
    "separating": AlexConfig(boxes="separating", demo_window=20, consistency_window=60),
    "consistent": AlexConfig(
        boxes="exclusive", creation_radius=0.05, demo_window=20, consistency_window=60
    ),
}


def replay(seed: int, n: int, config: AlexConfig) -> Alex:
    alex = Alex(action_range=(-1.0, 1.0), config=config)
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = {"a": float(rng.random()), "b": float(rng.random())}
        t = None if rng.random() < 0.3 else (1.0 if x["a"] > x["b"] else -1.0)
        alex.step(x, t)
    return alex


@pytest.mark.parametrize("name", sorted(CONFIGS))
def test_sigkill_mid_learning_leaves_every_returned_step(tmp_path, name):
    config = CONFIGS[name]
    seed = random.randrange(1000)
    target = random.randint(30, 400)
    path = tmp_path / "alex.sqlite"
    root = str(Path(__file__).resolve().parents[2])
    env = {**os.environ, "PYTHONPATH": root + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path), str(seed), config.to_json()],
        stdout=subprocess.PIPE,
        text=True,
        env=env,
        start_new_session=True,
    )
    last = -1
    try:
        for line in proc.stdout:
            last = int(line)
            if last >= target:
                break
        os.kill(proc.pid, signal.SIGKILL)
        proc.wait(timeout=10)
    finally:
        if proc.poll() is None:
            proc.kill()
        proc.stdout.close()
    assert last >= target, "the child stopped early"
    reopened = Alex(action_range=(-1.0, 1.0), store=path)  # no config: the stored one
    assert reopened.config == config
    ticks = reopened.stats().ticks
    assert ticks >= last + 1  # every printed step is there (perhaps one more)
    again = replay(seed, ticks, config)
    assert reopened.snapshot() == again.snapshot()
    assert np.array_equal(reopened.demo_window.action, again.demo_window.action)
    rng = np.random.default_rng(seed + 1)
    for _ in range(50):  # and both go on alike
        x = {"a": float(rng.random()), "b": float(rng.random())}
        t = 1.0 if x["a"] > x["b"] else -1.0
        assert reopened.step(x, t) == again.step(x, t)
    assert reopened.snapshot() == again.snapshot()

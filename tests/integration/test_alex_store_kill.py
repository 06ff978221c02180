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

from alex_agent import Alex

CHILD = textwrap.dedent(
    """
    import sys
    import numpy as np
    from alex_agent import Alex

    alex = Alex(action_range=(-1.0, 1.0), store=sys.argv[1])
    rng = np.random.default_rng(int(sys.argv[2]))
    for i in range(100000):
        x = {"a": float(rng.random()), "b": float(rng.random())}
        t = None if rng.random() < 0.3 else (1.0 if x["a"] > x["b"] else -1.0)
        alex.step(x, t)
        print(i, flush=True)
    """
)


def replay(seed: int, n: int) -> Alex:
    alex = Alex(action_range=(-1.0, 1.0))
    rng = np.random.default_rng(seed)
    for _ in range(n):
        x = {"a": float(rng.random()), "b": float(rng.random())}
        t = None if rng.random() < 0.3 else (1.0 if x["a"] > x["b"] else -1.0)
        alex.step(x, t)
    return alex


def test_sigkill_mid_learning_leaves_every_returned_step(tmp_path):
    seed = random.randrange(1000)
    target = random.randint(30, 400)
    path = tmp_path / "alex.sqlite"
    root = str(Path(__file__).resolve().parents[2])
    env = {**os.environ, "PYTHONPATH": root + os.pathsep + os.environ.get("PYTHONPATH", "")}
    proc = subprocess.Popen(
        [sys.executable, "-c", CHILD, str(path), str(seed)],
        stdout=subprocess.PIPE, text=True, env=env, start_new_session=True,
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
    reopened = Alex(action_range=(-1.0, 1.0), store=path)
    ticks = reopened.stats().ticks
    assert ticks >= last + 1  # every printed step is there (perhaps one more)
    assert reopened.snapshot() == replay(seed, ticks).snapshot()

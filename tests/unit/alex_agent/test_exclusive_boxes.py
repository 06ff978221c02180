"""AlexConfig.boxes='exclusive': no box grows over a remembered demonstration of another
action; the spec's boxes do (the defaults are unchanged)."""

import numpy as np
import pytest

from alex_agent import Alex, AlexConfig
from alex_agent.window import DemoWindow

CONSISTENT = AlexConfig(boxes="exclusive")


def _boxes_on_a(alex: Alex) -> list[tuple[float, float, float]]:
    return [(ag.action, ag.bounds["a"].lo, ag.bounds["a"].hi) for ag in alex.snapshot().agents]


def _teach(cfg: AlexConfig, demos) -> Alex:
    alex = Alex((-1, 1), cfg)
    alex.declare_signal("a", 0, 10)
    for x, t in demos:
        alex.step({"a": x}, t)
    return alex


def _other_action_inside(alex: Alex, demos) -> int:
    """Demonstrations lying in a box of another action."""
    return sum(
        lo <= x <= hi and abs(action - t) > alex.tolerance
        for action, lo, hi in _boxes_on_a(alex)
        for x, t in demos
    )


def test_a_consistent_learner_remembers_the_longer_of_its_two_windows():
    assert AlexConfig(consistency_window=3000).window_capacity == AlexConfig().demo_window
    assert CONSISTENT.window_capacity == CONSISTENT.consistency_window
    assert AlexConfig(boxes="exclusive", demo_window=3000).window_capacity == 3000


def test_a_new_box_shrinks_until_it_holds_no_demonstration_of_another_action():
    demos = [(5.0, 1.0), (6.0, -1.0)]  # 1.0 apart: inside a radius-0.25 box (2.5 of 10)
    spec = _teach(AlexConfig(), demos)
    assert _other_action_inside(spec, demos) > 0  # the spec's second box covers the first
    alex = _teach(CONSISTENT, demos)
    assert _other_action_inside(alex, demos) == 0
    (_, lo1, hi1) = _boxes_on_a(alex)[1]
    assert 5.0 < lo1 < 6.0 < hi1 and hi1 - lo1 == pytest.approx(1.25)  # radius halved twice


def test_an_expansion_over_a_demonstration_of_another_action_becomes_a_creation():
    small = {"creation_radius": 0.05, "avt_initial_step": 0.2}  # boxes 1 wide, steps 2
    demos = [(2.0, 1.0), (3.0, -1.0), (3.8, 1.0)]  # 3.8: past the first box, in its reach
    spec = _teach(AlexConfig(**small), demos)
    assert spec.n_agents == 2 and _other_action_inside(spec, demos) == 1  # grew over 3.0
    alex = _teach(AlexConfig(boxes="exclusive", **small), demos)
    assert alex.n_agents == 3 and _other_action_inside(alex, demos) == 0
    before = _teach(AlexConfig(boxes="exclusive", **small), demos[:2])
    first = alex.snapshot().agents[0]
    assert first.bounds == before.snapshot().agents[0].bounds  # bounds and steps undone
    now, then = alex.agent_table, before.agent_table
    for name in ("flo", "fhi"):  # AVT feedback too
        assert np.array_equal(
            getattr(now, name)[:, now.row_of[first.id]],
            getattr(then, name)[:, then.row_of[first.id]],
        )


def test_an_expansion_that_holds_nothing_of_another_action_still_grows_the_box():
    alex = _teach(CONSISTENT, [(5.0, 1.0), (8.0, 1.0)])  # 8 is just past the first box
    assert alex.n_agents == 1
    ((_, lo, hi),) = _boxes_on_a(alex)
    assert lo <= 5.0 and hi >= 8.0


def test_it_remembers_further_back_than_the_demo_window():
    cfg = AlexConfig(boxes="exclusive", demo_window=5, consistency_window=50)
    demos = [(1.0, -1.0)] + [(9.0, 1.0)] * 20 + [(1.5, 1.0)]
    alex = _teach(cfg, demos)
    assert alex.demo_window.count == 22
    assert _other_action_inside(alex, demos) == 0  # the first demonstration, 21 back
    assert alex.ambiguities().window == 5  # the diagnostics still look at the last 5


def test_it_forgets_past_the_consistency_window_even_with_a_longer_demo_window():
    cfg = AlexConfig(boxes="exclusive", demo_window=50, consistency_window=5)
    demos = [(1.0, -1.0)] + [(9.0, 1.0)] * 20 + [(1.5, 1.0)]
    alex = _teach(cfg, demos)
    assert alex.demo_window.count == 22  # kept for the diagnostics, not for the boxes
    assert _other_action_inside(alex, demos) > 0  # 21 back: past the consistency window


def test_recent_returns_the_last_k_pushes():
    win = DemoWindow(4, 1)
    for v in range(6):
        win.push(np.array([float(v)]), np.array([True]), float(v))
    x, _, action = win.recent(3)
    assert sorted(action.tolist()) == [3.0, 4.0, 5.0]
    assert sorted(x[:, 0].tolist()) == [3.0, 4.0, 5.0]
    assert win.recent(10)[2].size == 4


@pytest.mark.parametrize("explicit", [True, False])
def test_a_consistent_learner_reopens_with_its_whole_window(tmp_path, explicit):
    """Reopened with its config or without one (a service with no learner setting),
    the window has the stored config's size, wrapped as it was."""
    cfg = AlexConfig(boxes="exclusive", demo_window=3, consistency_window=10)
    alex = Alex((-1, 1), cfg, store=tmp_path / "s.db")
    alex.declare_signal("a", 0, 10)
    rng = np.random.default_rng(0)
    for _ in range(25):  # past the window's 10: it has wrapped
        alex.step({"a": float(rng.uniform(0, 10))}, float(rng.choice([-1.0, 1.0])))
    alex.close()  # it goes on in memory
    again = Alex((-1, 1), cfg if explicit else None, store=tmp_path / "s.db")
    assert again.config == cfg
    assert (again.demo_window.size, again.demo_window.seq) == (10, 25)
    for name in ("x", "present", "action"):
        assert np.array_equal(
            getattr(again.demo_window, name), getattr(alex.demo_window, name), equal_nan=name == "x"
        )
    assert again.snapshot() == alex.snapshot()
    for x in (0.5, 3.0, 7.5):  # and they go on alike
        assert again.step({"a": x}, 1.0) == alex.step({"a": x}, 1.0)
    assert again.snapshot() == alex.snapshot()


def test_a_box_may_hold_a_demonstration_that_did_not_see_a_signal_it_bounds():
    """A demonstration of -1 at a=5 before signal b exists, then one of 1 at a=5.5 with b:
    the new box keeps its full radius, as the first demonstration never saw b (teaching
    given before a sensor joined does not shrink the boxes that bound it)."""
    alex = Alex((-1, 1), CONSISTENT)
    alex.declare_signal("a", 0, 10)
    alex.step({"a": 5.0}, -1.0)
    alex.declare_signal("b", 0, 10)
    alex.step({"a": 5.5, "b": 5.0}, 1.0)
    new = alex.snapshot().agents[-1]
    assert new.action == 1.0
    assert (new.bounds["a"].lo, new.bounds["a"].hi) == (pytest.approx(3.0), pytest.approx(8.0))
    assert (new.bounds["b"].lo, new.bounds["b"].hi) == (pytest.approx(2.5), pytest.approx(7.5))


def test_no_box_holds_a_demonstration_of_another_action_that_saw_its_signals():
    """A random teaching with b joining half-way: every box, checked against every
    remembered demonstration of another action that saw each signal it bounds."""
    alex = Alex((-1, 1), AlexConfig(boxes="exclusive", creation_radius=0.1, avt_initial_step=0.05))
    alex.declare_signal("a", 0, 1)
    rng = np.random.default_rng(5)
    demos = []
    for i in range(300):
        if i == 100:
            alex.declare_signal("b", 0, 1)
        obs = {"a": float(rng.random())} | ({"b": float(rng.random())} if i >= 100 else {})
        t = 1.0 if (obs["a"] > 0.5) != (obs.get("b", 0.0) > 0.6) else -1.0
        alex.step(obs, t)
        demos.append((obs, t))
    checked = 0
    for agent in alex.snapshot().agents:
        bounded = [s for s, b in agent.bounds.items() if np.isfinite(b.lo) or np.isfinite(b.hi)]
        for obs, t in demos:
            if abs(t - agent.action) <= alex.tolerance or not set(bounded) <= set(obs):
                continue
            checked += 1
            assert not all(agent.bounds[s].lo <= obs[s] <= agent.bounds[s].hi for s in bounded), (
                agent.id,
                obs,
            )
    assert checked > 1000

"""AlexConfig.boxes='separating': a new or grown box is cut, one signal at a time, until it
holds no remembered demonstration of another action; the cut falls on the signal that
separates the actions (the evidence rule), halfway between the two."""

import numpy as np
import pytest

from alex_agent import Alex, AlexConfig

SEPARATING = AlexConfig(boxes="separating")


def _teach(cfg: AlexConfig, demos, signals=("a",)) -> Alex:
    alex = Alex((-1, 1), cfg)
    for s in signals:
        alex.declare_signal(s, 0, 10)
    for x, t in demos:
        alex.step(dict(zip(signals, x, strict=True)), t)
    return alex


def _holds_other(alex: Alex, demos, signals=("a",)) -> int:
    """(agent, demonstration) pairs where the box holds a demonstration of another action."""
    count = 0
    for ag in alex.snapshot().agents:
        for x, t in demos:
            if abs(ag.action - t) <= alex.tolerance:
                continue
            b = [ag.bounds[s] for s in signals]
            count += all(
                (v.lo is None or v.lo <= xi) and (v.hi is None or xi <= v.hi)
                for v, xi in zip(b, x, strict=True)
            )
    return count


def test_a_new_box_is_cut_halfway_to_the_demonstration_of_another_action():
    demos = [((5.0,), 1.0), ((6.0,), -1.0)]  # 1.0 apart: inside a radius-0.25 box (2.5 of 10)
    alex = _teach(SEPARATING, demos)
    assert _holds_other(alex, demos) == 0
    second = alex.snapshot().agents[1].bounds["a"]
    assert second.lo == pytest.approx(5.5) and second.hi == pytest.approx(8.5)  # one side cut


def test_the_cut_falls_on_the_signal_that_separates_the_actions_not_on_noise():
    # action 1 on the left half, action -1 on the right half of signal a; signal b is noise
    rng = np.random.default_rng(3)
    demos = []
    for _ in range(120):
        a, b = rng.uniform(0, 10), rng.uniform(0, 10)
        demos.append(((a, b), 1.0 if a < 5 else -1.0))
    alex = _teach(SEPARATING, demos, ("a", "b"))
    assert _holds_other(alex, demos, ("a", "b")) == 0
    relevance = alex.relevance()
    assert relevance["a"] > 3 * relevance["b"]
    spec = _teach(AlexConfig(), demos, ("a", "b"))
    assert alex.n_agents <= spec.n_agents + 10  # as few agents as the spec's, about


def test_a_grown_box_keeps_its_old_box_and_x_and_is_cut_short_of_the_other_action():
    small = {"creation_radius": 0.05, "avt_initial_step": 0.2}  # boxes 1 wide, steps 2
    demos = [((2.0,), 1.0), ((4.0,), -1.0), ((3.0,), 1.0)]  # 3.0: outside the first box
    spec = _teach(AlexConfig(**small), demos)
    assert _holds_other(spec, demos) == 1  # the spec's expansion grew over 4.0
    alex = _teach(AlexConfig(boxes="separating", **small), demos)
    assert alex.n_agents == 2 and _holds_other(alex, demos) == 0
    first = alex.snapshot().agents[0].bounds["a"]
    assert first.lo <= 1.5 and 3.0 <= first.hi < 4.0  # grew to 3.0, cut before 4.0


def test_an_expansion_that_cannot_be_cut_clear_becomes_a_creation():
    small = {"creation_radius": 0.05, "avt_initial_step": 0.2}
    # 3.5 lies between the first box (1.5..2.5) and x = 4.0: no cut keeps both and drops it
    demos = [((2.0,), 1.0), ((3.5,), -1.0), ((4.0,), 1.0)]
    alex = _teach(AlexConfig(boxes="separating", **small), demos)
    ones = [ag.bounds["a"] for ag in alex.snapshot().agents if ag.action == 1.0]
    assert len(ones) == 2 and _holds_other(alex, demos) == 0
    assert (ones[0].lo, ones[0].hi) == pytest.approx((1.5, 2.5))  # the expansion undone
    assert ones[1].lo == pytest.approx(3.75)  # the new box cut halfway to 3.5


@pytest.mark.timeout(20)
@pytest.mark.parametrize("direction", [np.inf, -np.inf])
def test_a_conflict_one_float_away_is_cut_off_and_the_cut_ends(direction):
    """Halfway between two neighbouring floats rounds to one of them: the cut must still
    leave the other action's demonstration out (it used to cut at that demonstration
    itself, forever)."""
    near = float(np.nextafter(5.0, direction))
    demos = [((5.0,), 1.0), ((near,), -1.0)]
    alex = _teach(SEPARATING, demos)
    assert _holds_other(alex, demos) == 0
    newest = alex.snapshot().agents[-1]
    assert newest.action == -1.0
    bound = newest.bounds["a"]
    assert bound.lo <= near <= bound.hi

"""One focused test per rule of docs/algorithm.md."""

import pytest

from alex_agent import Alex, AlexConfig
from alex_agent.avt import DOWN, GOOD, NONE, UP, next_step, track
from alex_agent.synthetic import place_agent


def learner(config: AlexConfig | None = None, signals=("a",)) -> Alex:
    alex = Alex(action_range=(0.0, 1.0), config=config)
    for s in signals:
        alex.declare_signal(s, min=0.0, max=1.0)
    return alex


def add_agent(alex: Alex, action: float, utility: float, box: dict, step: float = 0.2) -> int:
    """Place an agent directly (rule tests need exact boxes); returns its id."""
    return place_agent(alex, action, utility, box, step)


def agent(alex: Alex, aid: int):
    return next(a for a in alex.snapshot().agents if a.id == aid)


# -- AVT --------------------------------------------------------------------------------
def test_avt_doubles_on_same_direction_divides_by_three_on_reversal():
    assert next_step(0.1, UP, UP, 0.001, 0.5) == pytest.approx(0.2)
    assert next_step(0.4, UP, UP, 0.001, 0.5) == 0.5  # capped at d_max
    assert next_step(0.3, UP, DOWN, 0.001, 0.5) == pytest.approx(0.1)
    assert next_step(0.3, GOOD, UP, 0.001, 0.5) == pytest.approx(0.1)
    assert next_step(0.002, DOWN, UP, 0.001, 0.5) == 0.001  # floored at d_min
    assert next_step(0.3, NONE, UP, 0.001, 0.5) == 0.3  # choice: first feedback keeps d


def test_avt_moves_value_after_step_update_and_good_leaves_value():
    assert track(1.0, 0.1, UP, UP, 0.001, 0.5) == (pytest.approx(1.2), pytest.approx(0.2))
    assert track(1.0, 0.3, UP, DOWN, 0.001, 0.5) == (pytest.approx(0.9), pytest.approx(0.1))
    assert track(1.0, 0.3, UP, GOOD, 0.001, 0.5) == (1.0, pytest.approx(0.1))


# -- utility ---------------------------------------------------------------------------
def test_utility_rule_right_and_wrong():
    alex = learner()
    right = add_agent(alex, 1.0, 0.5, {"a": (0.0, 1.0)})
    wrong = add_agent(alex, 0.0, 0.5, {"a": (0.0, 1.0)})
    alex.step({"a": 0.5}, tutor_action=1.0)
    assert agent(alex, right).utility == pytest.approx(0.2 * 0.5 + 0.8)
    assert agent(alex, right).times_right == 1
    survivors = {a.id for a in alex.snapshot().agents}
    if wrong in survivors:
        assert agent(alex, wrong).utility == pytest.approx(0.2 * 0.5)
        assert agent(alex, wrong).times_wrong == 1


def test_right_agents_keep_their_bounds():
    alex = learner()
    aid = add_agent(alex, 1.0, 0.5, {"a": (0.2, 0.8)})
    before = agent(alex, aid).bounds
    alex.step({"a": 0.5}, tutor_action=1.02)  # the same action within 5 % of the range
    assert agent(alex, aid).bounds == before
    assert alex.n_agents == 1


# -- creation --------------------------------------------------------------------------
def test_creation_bounds_x_plus_minus_quarter_span_and_degenerate_signal_unbounded():
    alex = Alex(action_range=(-100.0, 100.0))
    alex.declare_signal("a", min=0.0, max=2.0)
    assert alex.step({"a": 1.0, "new": 7.0}, tutor_action=50.0) == 50.0
    (a,) = alex.snapshot().agents
    assert (a.action, a.utility) == (50.0, 0.5)
    assert (a.bounds["a"].lo, a.bounds["a"].hi) == (0.5, 1.5)
    assert a.bounds["a"].step_lo == pytest.approx(0.4)
    assert a.bounds["new"].lo is None and a.bounds["new"].hi is None  # seen once: no span


# -- reduction -------------------------------------------------------------------------
def test_reduction_excludes_x_moving_hi_down_by_its_step():
    alex = learner()
    alex.step({"a": 0.5}, tutor_action=1.0)  # agent 0: [0.25, 0.75]
    alex.step({"a": 0.7}, tutor_action=0.0)  # wrong: hi keeps the 0.5 demo
    b = agent(alex, 0).bounds["a"]
    assert (b.lo, b.hi) == (0.25, pytest.approx(0.55))
    assert alex.step({"a": 0.7}) == 0.0  # now only the new agent is valid there


def test_reduction_clamps_just_past_x_when_the_step_is_too_small():
    alex = learner(AlexConfig(avt_initial_step=0.01))
    alex.step({"a": 0.5}, tutor_action=1.0)
    alex.step({"a": 0.6}, tutor_action=0.0)
    assert agent(alex, 0).bounds["a"].hi == pytest.approx(0.6 - 0.001)


def test_reduction_chooses_the_bound_by_evidence_not_width():
    alex = learner(signals=("a", "b"))
    alex.step({"a": 0.5, "b": 0.5}, tutor_action=1.0)  # box [0.25, 0.75]^2
    for a, b in ((0.3, 0.74), (0.3, 0.5), (0.5, 0.3)):
        alex.step({"a": a, "b": b}, tutor_action=1.0)  # right: no change, remembered
    # b's hi would lose least width, but would drop the (0.3, 0.74) demonstration
    alex.step({"a": 0.6, "b": 0.73}, tutor_action=0.0)
    bounds = agent(alex, 0).bounds
    assert bounds["a"].hi < 0.6 and (bounds["b"].lo, bounds["b"].hi) == (0.25, 0.75)


def test_reduction_may_bound_a_signal_the_agent_ignored_from_its_full_span():
    alex = learner(signals=("a",))
    aid = add_agent(alex, 1.0, 0.5, {"a": (0.0, 1.0)})
    alex.declare_signal("b", min=0.0, max=1.0)
    alex.step({"a": 0.5, "b": 0.9}, tutor_action=0.0)
    b = agent(alex, aid).bounds["b"]
    assert b.lo == 0.0 and b.hi < 0.9


# -- suppression -----------------------------------------------------------------------
def test_suppression_destroys_an_agent_whose_box_became_empty():
    alex = learner(AlexConfig(creation_radius=0.1, avt_initial_step=0.3))
    alex.step({"a": 0.5}, tutor_action=1.0)  # [0.4, 0.6], steps 0.3
    alex.step({"a": 0.55}, tutor_action=0.0)  # hi -> 0.3 < lo: destroyed
    snap = alex.snapshot()
    assert [a.action for a in snap.agents] == [0.0]
    assert snap.stats.agents_destroyed == 1 and snap.stats.agents_created == 2


# -- expansion -------------------------------------------------------------------------
def test_expansion_grows_the_extensible_agent_instead_of_creating():
    alex = learner()
    alex.step({"a": 0.5}, tutor_action=1.0)  # [0.25, 0.75], extensible to [0.05, 0.95]
    alex.step({"a": 0.85}, tutor_action=1.0)
    assert alex.n_agents == 1
    assert agent(alex, 0).bounds["a"].hi == pytest.approx(0.95)


def test_expansion_reaches_at_least_x_after_a_reversal_shrank_the_step():
    alex = learner()
    alex.step({"a": 0.5}, tutor_action=1.0)  # agent 0 [0.25, 0.75]
    alex.step({"a": 0.7}, tutor_action=0.0)  # agent 0 hi -> 0.55 (DOWN); agent 1 created
    alex.step({"a": 0.7}, tutor_action=1.0)  # UP after DOWN: step 0.2/3, then up to x
    b = agent(alex, 0).bounds["a"]
    assert b.hi == 0.7 and b.step_hi == pytest.approx(0.2 / 3)


def test_expansion_takes_the_nearest_extensible_agent():
    alex = learner()
    far = add_agent(alex, 1.0, 0.5, {"a": (0.0, 0.2)}, step=0.5)
    near = add_agent(alex, 1.0, 0.5, {"a": (0.6, 0.7)}, step=0.5)
    alex.step({"a": 0.5}, tutor_action=1.0)
    assert agent(alex, near).bounds["a"].lo == pytest.approx(0.1)
    assert agent(alex, far).bounds["a"].hi == 0.2


# -- winner choice ---------------------------------------------------------------------
def test_winner_is_the_valid_agent_with_highest_utility():
    alex = learner()
    add_agent(alex, 0.0, 0.4, {"a": (0.0, 1.0)})
    add_agent(alex, 1.0, 0.9, {"a": (0.0, 1.0)})
    add_agent(alex, 0.5, 1.0, {"a": (0.8, 1.0)})  # not valid at 0.5
    assert alex.step({"a": 0.5}) == 1.0
    assert alex.last_decision.from_valid_agent and alex.last_decision.n_valid == 2


def test_winner_ties_smallest_volume_then_oldest():
    alex = learner()
    add_agent(alex, 0.0, 0.7, {"a": (0.0, 1.0)})
    add_agent(alex, 1.0, 0.7, {"a": (0.4, 0.6)})
    assert alex.step({"a": 0.5}) == 1.0
    alex = learner()
    first = add_agent(alex, 0.0, 0.7, {"a": (0.4, 0.6)})
    add_agent(alex, 1.0, 0.7, {"a": (0.3, 0.5)})
    alex.step({"a": 0.45})
    assert alex.last_decision.agent_id == first


# -- fallbacks -------------------------------------------------------------------------
def test_no_agent_means_no_action():
    alex = learner()
    assert alex.step({"a": 0.5}) is None
    assert alex.last_decision.agent_id is None and alex.n_agents == 0


def test_no_valid_agent_prefers_an_extensible_one_then_the_nearest():
    alex = learner()
    add_agent(alex, 0.0, 0.5, {"a": (0.0, 0.1)}, step=0.5)  # extensible to 0.6
    add_agent(alex, 1.0, 0.5, {"a": (0.6, 0.7)}, step=0.001)  # nearer, not extensible
    assert alex.step({"a": 0.5}) == 0.0
    assert not alex.last_decision.from_valid_agent
    assert alex.step({"a": 0.95}) == 1.0  # nothing extensible: the nearest


def test_no_tutor_changes_no_agent_and_counts_agreement():
    alex = learner()
    alex.step({"a": 0.5}, tutor_action=1.0)
    before = alex.snapshot().agents
    assert alex.step({"a": 0.6}) == 1.0
    assert alex.snapshot().agents == before
    alex.step({"a": 0.55}, tutor_action=1.0)
    st = alex.stats()
    assert (st.ticks, st.demonstrations, st.agreements) == (3, 2, 1)


def test_absent_signal_is_ignored_by_validity():
    alex = learner(signals=("a", "b"))
    alex.step({"a": 0.5, "b": 0.5}, tutor_action=1.0)
    assert alex.step({"a": 0.5}) == 1.0
    assert alex.last_decision.from_valid_agent

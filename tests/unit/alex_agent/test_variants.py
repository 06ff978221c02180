"""The decision-rule variants of AlexConfig (fallback, deciders, covers) and the learner
settings that name them."""

import dataclasses

import numpy as np
import pytest

from alex_agent import Alex, AlexConfig


@pytest.mark.parametrize("fallback", ["nearest", "nearest-all"])
def test_fallbacks_output_an_agent_action_when_none_is_valid(fallback):
    alex = Alex((-1, 1), AlexConfig(fallback=fallback))
    alex.declare_signal("a", 0, 10)
    for x, t in ((1, 1.0), (1.6, 1.0), (9, -1.0)):
        alex.step({"a": x}, t)
    out = alex.step({"a": 5.2})
    assert out in (1.0, -1.0) and not alex.last_decision.from_valid_agent


def _born_before_b(deciders: str, fallback: str = "nearest") -> Alex:
    """Agent 0 (action 1) learnt on a alone; then b joins and agent 1 (action -1) is created
    elsewhere on a, bounding a and b."""
    alex = Alex((-1, 1), AlexConfig(deciders=deciders, fallback=fallback))
    alex.declare_signal("a", 0, 1)
    alex.step({"a": 0.5}, 1.0)
    alex.declare_signal("b", 0, 1)
    assert alex.step({"a": 0.5, "b": 0.9}) == 1.0  # nothing bounds b yet: agent 0 decides
    alex.step({"a": 0.1, "b": 0.9}, -1.0)
    assert alex.n_agents == 2
    return alex


@pytest.mark.parametrize("fallback", ["nearest", "nearest-all"])
def test_most_bounded_deciders_leave_agents_born_before_a_sensor_out(fallback):
    spec = _born_before_b("all")
    assert spec.step({"a": 0.5, "b": 0.9}) == 1.0  # agent 0 is valid whatever b reads
    alex = _born_before_b("most-bounded", fallback)
    assert alex.step({"a": 0.5, "b": 0.9}) == -1.0  # only agent 1 bounds b: it decides
    assert not alex.last_decision.from_valid_agent
    # learning still reaches every valid agent, agent 0 included
    before = {a.id: a.times_valid for a in alex.snapshot().agents}
    alex.step({"a": 0.5, "b": 0.9}, 1.0)
    after = {a.id: a.times_valid for a in alex.snapshot().agents}
    assert after[0] == before[0] + 1


def _known_only_to_an_old_agent(covers: str) -> Alex:
    """Agent 0 (action 1) learnt on a alone; b joins and agent 1 (action -1) is made
    elsewhere, bounding a and b; then a demonstration of 1 where agent 0 is valid (it
    ignores b) but agent 1 is not."""
    alex = Alex((-1, 1), AlexConfig(deciders="most-bounded", covers=covers))
    alex.declare_signal("a", 0, 1)
    alex.step({"a": 0.5}, 1.0)
    alex.declare_signal("b", 0, 1)
    alex.step({"a": 0.1, "b": 0.9}, -1.0)
    alex.step({"a": 0.5, "b": 0.2}, 1.0)
    return alex


def test_covers_deciders_makes_a_deciding_agent_where_only_an_old_one_agreed():
    old = _known_only_to_an_old_agent("valid")
    assert old.n_agents == 2  # agent 0 agreed: nothing made, though it may not decide
    assert old.step({"a": 0.5, "b": 0.2}) == -1.0  # so agent 1, the nearest decider, acts
    assert not old.last_decision.from_valid_agent
    new = _known_only_to_an_old_agent("deciders")
    assert new.n_agents == 3
    assert new.step({"a": 0.5, "b": 0.2}) == 1.0  # as taught, by the agent made there
    assert new.last_decision.from_valid_agent
    assert new.last_decision.agent_id == 2


def test_covers_deciders_expands_only_deciders():
    """An old agent (unbounded on b) within a step of x is not grown: a decider is made."""
    for covers, made in (("valid", 0), ("deciders", 1)):
        alex = Alex((-1, 1), AlexConfig(deciders="most-bounded", covers=covers))
        alex.declare_signal("a", 0, 1)
        alex.step({"a": 0.5}, 1.0)
        alex.declare_signal("b", 0, 1)
        alex.step({"a": 0.1, "b": 0.9}, -1.0)
        n = alex.n_agents
        alex.step({"a": 0.8, "b": 0.2}, 1.0)  # outside agent 0's box, within its step
        assert alex.n_agents == n + made, covers


def test_covers_deciders_changes_nothing_when_every_agent_decides():
    def run(covers):
        alex = Alex((-1, 1), AlexConfig(covers=covers))
        alex.declare_signal("a", 0, 1)
        alex.step({"a": 0.5}, 1.0)
        alex.declare_signal("b", 0, 1)
        for a, b, t in ((0.1, 0.9, -1.0), (0.5, 0.2, 1.0), (0.3, 0.3, -1.0)):
            alex.step({"a": a, "b": b}, t)
        return alex.snapshot()

    assert run("deciders") == run("valid")


def test_store_keeps_the_variant_fields(tmp_path):
    cfg = AlexConfig(
        fallback="nearest-all", deciders="most-bounded", covers="deciders", boxes="exclusive"
    )
    alex = Alex((-1, 1), cfg, store=tmp_path / "s.db")
    alex.step({"a": 0.1}, 1.0)
    alex.close()
    again = Alex((-1, 1), store=tmp_path / "s.db")
    assert again.config == cfg
    assert Alex.load(tmp_path / "s.db").config == cfg


def test_the_learner_settings_name_a_preset_and_set_fields_on_top_or_say_what_is_wrong():
    from alex_agent.presets import DEFAULT_LEARNER, LEARNERS
    from services.learner.__main__ import learner_config

    assert learner_config("") == learner_config("  ") == LEARNERS[DEFAULT_LEARNER]
    assert learner_config("", "spec") == AlexConfig()
    # fields on top of the preset; the rest stay the preset's
    cfg = learner_config('{"initial_capacity": 96}')
    assert cfg == dataclasses.replace(LEARNERS[DEFAULT_LEARNER], initial_capacity=96)
    assert cfg.boxes == "separating"
    # a full config (what the experiment runner passes) is taken whole, whatever the preset
    for name, preset in LEARNERS.items():
        assert learner_config(AlexConfig().to_json(), name) == AlexConfig()
        assert learner_config(preset.to_json(), "spec") == preset
    for bad in ('{"creation_radius": -1}', '{"no_such_field": 1}', "{not json", "[1, 2]"):
        with pytest.raises(ValueError, match="ALEX_LEARNER_CONFIG"):
            learner_config(bad)
    with pytest.raises(ValueError, match="ALEX_LEARNER must be one of"):
        learner_config("", "nearest")


def test_a_config_is_named_by_its_preset_or_the_nearest_preset_and_what_differs():
    from alex_agent.presets import LEARNERS, preset_name

    assert {preset_name(c) for c in LEARNERS.values()} == set(LEARNERS)
    assert preset_name(dataclasses.replace(LEARNERS["consistent"], creation_radius=0.01)) == (
        "consistent with creation_radius=0.01"
    )
    assert preset_name(AlexConfig(deciders="most-bounded")) == "spec with deciders=most-bounded"


def _settings(store, **env):
    from services.learner.__main__ import LearnerSettings

    return LearnerSettings(learner_effector="left-wheel", learner_store=str(store), **env)


def _write_store(path, config):
    alex = Alex((-1, 1), config, store=path)
    alex.step({"a": 0.5}, 1.0)
    alex.close()


def test_with_no_learner_setting_a_new_store_gets_the_default_and_an_old_one_keeps_its_own(
    tmp_path,
):
    from alex_agent.presets import SEPARATING, SPEC
    from services.learner.__main__ import choose_config

    assert choose_config(_settings(tmp_path / "new.sqlite")) == SEPARATING
    assert choose_config(_settings(tmp_path / "new.sqlite", learner_config="  ")) == SEPARATING
    _write_store(tmp_path / "old.sqlite", SPEC)  # e.g. written before the default changed
    assert choose_config(_settings(tmp_path / "old.sqlite")) is None  # the store's own
    again = Alex((-1, 1), None, store=tmp_path / "old.sqlite")
    assert again.config == SPEC
    again.close()


def test_a_learner_setting_that_contradicts_the_store_is_refused_naming_both(tmp_path):
    from alex_agent.presets import SPEC
    from services.learner.__main__ import choose_config

    _write_store(tmp_path / "s.sqlite", SPEC)
    assert choose_config(_settings(tmp_path / "s.sqlite", learner="spec")) == SPEC
    with pytest.raises(
        ValueError, match="holds a learner of config 'spec'.*ask for 'consistent'.*remove the store"
    ):
        choose_config(_settings(tmp_path / "s.sqlite", learner="consistent"))
    with pytest.raises(ValueError, match="ALEX_LEARNER must be one of"):
        choose_config(_settings(tmp_path / "other.sqlite", learner="nearest"))


def test_the_deciders_fast_paths_equal_their_definitions():
    """most_bounded (from the table's kept counts) is the agents bounding the most present
    signals, counted from their bounds, and restrict is np.intersect1d, on tables with
    unbounded sides, an absent signal and rows of any order of ids."""
    from alex_agent import decide
    from alex_agent.synthetic import place_agent, signal_ids

    rng = np.random.default_rng(3)
    ids = signal_ids(6)
    for n in (1, 50, 400):
        alex = Alex((-100.0, 100.0))
        for sid in ids:
            alex.declare_signal(sid, min=0.0, max=1.0)
        for _ in range(n):  # boxes with some sides unbounded
            centre, half = rng.random(6), rng.uniform(0.05, 0.3, 6)
            lo = np.where(rng.random(6) < 0.3, -np.inf, centre - half)
            hi = np.where(rng.random(6) < 0.3, np.inf, centre + half)
            box = dict(zip(ids, zip(lo.tolist(), hi.tolist(), strict=True), strict=True))
            place_agent(alex, float(rng.choice([-100.0, 0.0, 100.0])), 0.5, box)
        alex.step({sid: 0.5 for sid in ids[:-1]})  # the last signal absent this tick
        agents, sig = alex.agent_table, alex.signal_table
        assert not sig.present.all()
        rows = np.arange(agents.n)
        finite = np.isfinite(agents.lo) | np.isfinite(agents.hi)
        nb = finite[sig.present].sum(axis=0)
        assert np.array_equal(decide.n_bounded(agents, None, sig), nb)
        assert np.array_equal(decide.n_bounded(agents, rows[::-2], sig), nb[::-2])
        assert np.array_equal(decide.most_bounded(agents, sig), rows[nb == nb.max()])
        for _ in range(20):
            a = np.flatnonzero(rng.random(agents.n) < 0.5)
            b = np.flatnonzero(rng.random(agents.n) < 0.5)
            assert np.array_equal(decide.restrict(a, b, agents.n), np.intersect1d(a, b))


@pytest.mark.parametrize("boxes", ["spec", "exclusive"])
def test_with_covers_deciders_every_demonstration_is_then_acted_on_as_taught(boxes):
    """After each taught tick, the same observation silently gets the taught action from a
    valid agent, also while reductions destroy agents and after a sensor joins; with
    covers='valid' it does not (an old agent that agreed may not decide)."""

    def misses(covers: str) -> tuple[int, int]:
        rng = np.random.default_rng(3)
        alex = Alex(
            (-1, 1),
            AlexConfig(
                deciders="most-bounded",
                covers=covers,
                boxes=boxes,
                creation_radius=0.1,
                avt_initial_step=0.05,
            ),
        )
        alex.declare_signal("a", 0, 1)
        alex.declare_signal("b", 0, 1)
        missed = 0
        for i in range(400):
            obs = {"a": float(rng.random())}
            if i >= 40:  # b joins
                obs["b"] = float(rng.random())
            t = 1.0 if (obs["a"] > 0.5) != (obs.get("b", 0.0) > 0.7) else -1.0
            if rng.random() < 0.1:
                t = -t
            alex.step(obs, t)
            out = alex.step(obs)
            missed += not (alex.last_decision.from_valid_agent and abs(out - t) <= 1e-9)
        return missed, alex.counters.agents_destroyed

    missed, destroyed = misses("deciders")
    assert destroyed > 0 and missed == 0
    assert misses("valid")[0] > 0


def _rewrite_stored_config(path, **changes):
    """Make the config stored in `path` one written before config_version 2, with these
    changes (a value None deletes the key)."""
    import json
    import sqlite3

    with sqlite3.connect(path) as conn:
        setup = json.loads(conn.execute("SELECT value FROM meta WHERE key='setup'").fetchone()[0])
        del setup["config_version"]
        setup["config"].setdefault("consistency_demos", "seen")
        for field, value in changes.items():
            if value is None:
                setup["config"].pop(field, None)
            else:
                setup["config"][field] = value
        conn.execute("UPDATE meta SET value=? WHERE key='setup'", (json.dumps(setup),))


def test_a_store_written_before_covers_existed_loads_with_its_old_behaviour(tmp_path):
    """A store written before `covers` existed has no such key: it loads with 'valid'."""
    cfg = AlexConfig(deciders="most-bounded")
    _write_store(tmp_path / "s.db", cfg)
    _rewrite_stored_config(tmp_path / "s.db", covers=None)
    assert Alex.load(tmp_path / "s.db").config == cfg


@pytest.mark.parametrize(
    "changes",
    [
        {"winner": "utility", "fallback_k": 3},  # the behaviour that remains
        {"consistency_demos": "all"},  # no effect with the spec's boxes
    ],
)
def test_a_store_with_a_removed_field_of_the_remaining_behaviour_loads(tmp_path, changes):
    _write_store(tmp_path / "s.db", AlexConfig())
    _rewrite_stored_config(tmp_path / "s.db", **changes)
    assert Alex.load(tmp_path / "s.db").config == AlexConfig()


@pytest.mark.parametrize(
    ("config", "changes", "field"),
    [
        (AlexConfig(), {"winner": "specific"}, "winner"),
        (AlexConfig(), {"fallback": "vote", "fallback_k": 3}, "fallback"),
        (AlexConfig(boxes="exclusive"), {"consistency_demos": "all"}, "consistency_demos"),
        (AlexConfig(boxes="exclusive"), {"consistency_demos": None}, "consistency_demos"),
    ],
)
def test_a_store_with_a_removed_variant_is_refused_naming_the_field(
    tmp_path, config, changes, field
):
    _write_store(tmp_path / "s.db", config)
    _rewrite_stored_config(tmp_path / "s.db", **changes)
    with pytest.raises(ValueError, match=field):
        Alex.load(tmp_path / "s.db")
    with pytest.raises(ValueError, match=field):
        Alex((-1, 1), store=tmp_path / "s.db")


@pytest.mark.parametrize("version", [1, 2])
def test_a_store_that_called_exclusive_boxes_consistent_loads_as_exclusive(tmp_path, version):
    import json
    import sqlite3

    from alex_agent.presets import CONSISTENT as cfg

    _write_store(tmp_path / "s.db", cfg)
    with sqlite3.connect(tmp_path / "s.db") as conn:
        setup = json.loads(conn.execute("SELECT value FROM meta WHERE key='setup'").fetchone()[0])
        setup["config"]["boxes"] = "consistent"
        if version == 1:
            del setup["config_version"]
            setup["config"]["consistency_demos"] = "seen"
        else:
            setup["config_version"] = 2
        conn.execute("UPDATE meta SET value=? WHERE key='setup'", (json.dumps(setup),))
    assert Alex.load(tmp_path / "s.db").config == cfg


def test_the_deciders_kept_between_ticks_follow_every_change_of_agents_and_signals():
    """deciders() keeps most_bounded's rows while nothing changes; a creation, a removal, a
    new signal or a signal gone absent gives the rows most_bounded gives afresh."""
    from alex_agent import decide

    rng = np.random.default_rng(5)
    alex = Alex((-1.0, 1.0), AlexConfig(deciders="most-bounded", creation_radius=0.02))
    ids = ["a", "b", "c"]
    for tick in range(300):
        present = ids if tick < 100 else ids + ["d"]  # d joins at tick 100
        if tick % 7 == 0:
            present = present[1:]  # a absent now and then
        x = {s: float(rng.random()) for s in present}
        alex.step(x, float(rng.choice([-1.0, 1.0])) if tick % 3 else None)
        agents, sig = alex._agents, alex._sig
        kept = decide.deciders(agents, sig, "most-bounded")
        assert np.array_equal(kept, decide.most_bounded(agents, sig))

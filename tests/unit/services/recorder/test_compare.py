"""`alex compare`: the learners' ticks come through the live learner's path; the
baselines are fitted and judged on the tutor's ticks."""

from __future__ import annotations

import pytest

from alex_agent import Alex
from services.recorder.compare import compare, table
from services.recorder.relearn import tape
from tests.unit.services.recorder.test_record_replay_relearn import CONFIG, EFFECTOR, teach

pytest.importorskip("sklearn")


@pytest.fixture(scope="module")
def session(tmp_path_factory):
    return teach(tmp_path_factory.mktemp("compare"))


def test_the_tape_is_what_the_live_learner_was_taught(session):
    path, _, service = session
    taped = tape([path], EFFECTOR)
    assert len(taped.ticks) == 120
    assert sum(value is not None for _, value, _ in taped.ticks) == 90  # silent every 4th
    assert [d[1] for d in taped.declared] == ["distance/range", "bearing/angle", "bearing/seen"]
    alex = Alex(action_range=taped.action_range, config=CONFIG)
    taped.replay(alex)
    assert alex.n_agents == service.alex.n_agents
    assert alex.counters == service.alex.counters


def test_each_learner_is_judged_on_the_held_out_tutor_ticks(session):
    path, _, service = session
    scores = {
        s.learner: s for s in compare([path], [path], [EFFECTOR], ["consistent", "knn1", "tree"])
    }
    # judged on what they were fitted on, with one right answer per observation
    assert scores["knn1"].agreement == (1.0,) and scores["tree"].agreement == (1.0,)
    assert scores["knn1"].size == 90 and scores["knn1"].tutor_ticks == (90,)
    assert scores["consistent"].size == service.alex.n_agents
    assert 0.0 <= scores["consistent"].overall <= 1.0
    lines = table(list(scores.values()), [path])
    assert lines[0] == "| learner | effector | size | fit s | agreement | session.mcap |"
    assert any(line.startswith("| knn1 | left-wheel | 90 |") for line in lines)


def test_no_demonstration_to_fit_on_is_an_error(session, tmp_path):
    from services.recorder.mcap_file import RecordingWriter

    empty = tmp_path / "empty.mcap"
    RecordingWriter(empty, "alex", "alex/**", frames=False).close()
    path, _, _ = session
    from services.recorder.relearn import RelearnError

    with pytest.raises(RelearnError, match="no description of an effector"):
        compare([empty], [path], [EFFECTOR], ["knn1"])

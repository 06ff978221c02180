"""The agent table's kept per-row state follows the rows it belongs to."""

import numpy as np

from alex_agent.agents import AgentTable

INF = np.inf


def _add(table: AgentTable, lo: list[float], hi: list[float]) -> int:
    return table.add(0.0, 0.5, lo, hi, [0.1] * len(lo), [0.1] * len(lo))


def test_a_removal_moves_the_last_rows_bounded_signals_into_the_gap():
    table = AgentTable(m=3)
    _add(table, [0.0, 0.0, 0.0], [1.0, 1.0, 1.0])
    _add(table, [-INF, 0.0, -INF], [INF, 1.0, INF])
    _add(table, [0.0, -INF, -INF], [1.0, INF, INF])
    table.remove(0)  # the last row (bounding signal 0 only) moves to row 0
    assert table.n == 2
    assert table.bounded[:, 0].tolist() == [True, False, False]
    assert table.bounded[:, 1].tolist() == [False, True, False]
    assert table.n_bounded[:2].tolist() == [1, 1]
    assert not table.bounded[:, 2].any() and table.n_bounded[2] == 0


def test_a_new_signal_is_bounded_by_no_agent_and_counts_are_kept():
    table = AgentTable(m=2, capacity=1)
    _add(table, [0.0, 0.0], [1.0, 1.0])
    _add(table, [0.0, -INF], [1.0, INF])  # grows the buffers
    table.add_column()
    assert table.bounded[:, :2].tolist() == [[True, True], [True, False], [False, False]]
    assert table.n_bounded[:2].tolist() == [2, 1]

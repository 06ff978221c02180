"""bench_system's profile summary: py-spy's raw stacks to each service's busiest leaves."""

from __future__ import annotations

from benchmarks.bench_system import profile_summary


def test_the_summary_ranks_each_services_leaf_functions_by_their_samples(tmp_path):
    (tmp_path / "world.txt").write_text(
        "main (w.py:1);render (camera.py:61) 30\n"
        "main (w.py:1);step (core.py:9) 10\n"
        "main (w.py:1);render (camera.py:70) 10\n"
        "garbage line\n"
    )
    (tmp_path / "camera.txt").write_text("sched_yield (libc.so.6) 3\nread (c.py:2) 1\n")
    summary = profile_summary(tmp_path)
    assert summary["world"] == [("render", 0.8), ("step", 0.2)]
    assert summary["camera"][0] == ("sched_yield", 0.75)

"""The arguments a tool passes on to the in-process run (benchmarks/paper_inprocess.py)
after `--`: `paper_replicates`, `trace_trial` and `shadow_knn` split and check them alike."""

from __future__ import annotations


def split_at_dashes(argv: list[str]) -> tuple[list[str], list[str]]:
    """`(own, rest)`: the tool's own arguments before `--`, the in-process run's after it (none
    without `--`)."""
    if "--" not in argv:
        return list(argv), []
    split = argv.index("--")
    return argv[:split], argv[split + 1 :]


def given_options(argv: list[str]) -> set[str]:
    """The long options `argv` names, `--opt value` and `--opt=value` alike (what a tool
    that runs in process checks before adding or refusing options)."""
    return {a.split("=", 1)[0] for a in argv if a.startswith("--")}

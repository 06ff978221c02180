"""The arguments a tool passes on to the replica (benchmarks/paper_offline.py) after `--`:
`paper_replicates.py`, `trace_trial.py` and `shadow_knn.py` split and check them alike."""

from __future__ import annotations


def split_at_dashes(argv: list[str]) -> tuple[list[str], list[str]]:
    """`(own, rest)`: the tool's own arguments before `--`, the replica's after it (none
    without `--`)."""
    if "--" not in argv:
        return list(argv), []
    split = argv.index("--")
    return argv[:split], argv[split + 1:]


def given_options(argv: list[str]) -> set[str]:
    """The long options `argv` names, `--opt value` and `--opt=value` alike (what a tool
    that runs the replica checks before adding or refusing options)."""
    return {a.split("=", 1)[0] for a in argv if a.startswith("--")}

"""Running the in-process replica (benchmarks/paper_offline.py) for a test and reading its
JSON back, without what differs from run to run (wall times, the JSON path)."""

from __future__ import annotations

import json


def replica_json(argv: list[str], path, observers=()) -> dict:
    """The replica's run record for `argv` (`--quiet` added), written to `path`."""
    from benchmarks import paper_offline

    paper_offline.main([*argv, "--quiet", "--json", str(path)], observers=observers)
    run = json.loads(path.read_text())
    for stage in run["stages"]:
        stage.pop("wall_s")
    run["args"].pop("json")
    return run

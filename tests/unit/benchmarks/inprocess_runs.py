"""Running the in-process experiment (benchmarks/paper_inprocess.py) for a test and reading
its results back, without what differs from run to run (wall times, the rate)."""

from __future__ import annotations

from services.runner.results import PaperResults


def inprocess_results(argv: list[str], path, observers=()) -> PaperResults:
    """The run's results for `argv` (`--quiet` added), written to `path` and read back."""
    from benchmarks import paper_inprocess

    paper_inprocess.main([*argv, "--quiet", "--json", str(path)], observers=observers)
    return PaperResults.model_validate_json(path.read_text())


def comparable(results: PaperResults) -> dict:
    """The results as a dict, without wall times and the tick rate."""
    run = results.model_dump(exclude={"wall_s", "ticks_per_s"})
    for stage in run["stages"]:
        stage.pop("wall_s")
    return run

"""What the checking benchmarks (fuzz_keys, soak, fault_matrix, link_cut) print and write
alike: one line per check, seconds in their tables, and the report as JSON with its
verdict."""

from __future__ import annotations

import json
from collections.abc import Mapping
from dataclasses import asdict
from pathlib import Path
from typing import Any


def seconds(value: float | None) -> str:
    """A table's seconds to the hundredth, `-` for none measured."""
    return "-" if value is None else f"{value:.2f}"


def print_checks(checks: Mapping[str, str]) -> None:
    """`ok  NAME` for a check that passed (empty reason), `FAIL NAME: why` for one that
    did not."""
    for name, why in checks.items():
        print(f"{'ok  ' if not why else 'FAIL'} {name}{': ' + why if why else ''}")


def write_report(path: Path | None, report: Any) -> None:
    """The dataclass `report` and its `ok` as JSON at `path` (nothing when None)."""
    if path is None:
        return
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(asdict(report) | {"ok": report.ok}, indent=1))

"""`python -m schemas.export [DIR]`: write the JSON Schema of every wire model.

The files in `schemas/json/` are part of the contract for non-Python clients; a test
fails when they are stale (run `make schemas` after changing a model).
"""

from __future__ import annotations

import json
import sys
from pathlib import Path

from schemas.base import SCHEMA_VERSION
from schemas.keyspace import all_models

DEFAULT_DIR = Path(__file__).parent / "json"


def rendered() -> dict[str, str]:
    out = {}
    for name, model in all_models().items():
        schema = model.model_json_schema()
        schema["$id"] = f"{name}/{SCHEMA_VERSION}"
        out[f"{name}.json"] = json.dumps(schema, indent=2, sort_keys=True) + "\n"
    return out


def main(argv: list[str] | None = None) -> None:
    target = Path((argv or sys.argv[1:] or [str(DEFAULT_DIR)])[0])
    target.mkdir(parents=True, exist_ok=True)
    files = rendered()
    for stale in target.glob("*.json"):
        if stale.name not in files:
            stale.unlink()
    for name, text in files.items():
        (target / name).write_text(text)
    print(f"wrote {len(files)} schemas to {target}")


if __name__ == "__main__":
    main()

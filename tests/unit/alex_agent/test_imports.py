"""The learner library imports numpy and the standard library only (nothing of the project
above it, no pydantic, matplotlib or zenoh)."""

import ast
import sys
from pathlib import Path

import alex_agent

ALLOWED = set(sys.stdlib_module_names) | {"numpy", "alex_agent"}


def test_alex_agent_imports_numpy_and_the_standard_library_only():
    imported = {}
    for path in Path(alex_agent.__file__).parent.glob("*.py"):
        for node in ast.walk(ast.parse(path.read_text())):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0:
                names = [node.module]
            else:
                continue
            for name in names:
                imported.setdefault(name.split(".")[0], set()).add(path.name)
    assert imported  # the walk saw the imports
    assert {k: v for k, v in imported.items() if k not in ALLOWED} == {}

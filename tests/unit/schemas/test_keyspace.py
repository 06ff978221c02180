"""The key-space table is complete, consistent, and the exported JSON Schemas are fresh."""

from __future__ import annotations

import importlib
import inspect
import pkgutil

import schemas
from schemas.base import WireModel
from schemas.export import DEFAULT_DIR, rendered
from schemas.keyspace import KEYSPACE, all_models, key, spec_for

NESTED = {"alex.signal_spec", "alex.obstacle", "alex.pose"}
"""Models that only travel inside another message."""

ARCHITECTURE_KEYS = [  # the key space of architecture.md
    "device/{device}",
    "device/{device}/describe",
    "signal/{device}",
    "tutor/{effector}",
    "action/{effector}",
    "learner/{effector}",
    "learner/{effector}/stats",
    "learner/{effector}/relevance",
]


def _every_wire_model() -> set[str]:
    names = set()
    for info in pkgutil.iter_modules(schemas.__path__):
        module = importlib.import_module(f"schemas.{info.name}")
        for _, obj in inspect.getmembers(module, inspect.isclass):
            if issubclass(obj, WireModel) and obj is not WireModel:
                names.add(obj.schema_name)
    return names


def test_every_model_travels_on_a_key():
    assert _every_wire_model() - NESTED == set(all_models())


def test_architecture_keys_are_in_the_table():
    patterns = {spec.pattern for spec in KEYSPACE}
    assert set(ARCHITECTURE_KEYS) <= patterns


def test_each_concrete_key_finds_its_row():
    for spec in KEYSPACE:
        if spec.model is None:
            continue
        parts = {p: "x-1" for p in ("device", "name", "effector", "source")}
        concrete = key(
            spec.pattern, **{k: v for k, v in parts.items() if "{" + k + "}" in spec.pattern}
        )
        assert spec_for(concrete).model is spec.model


def test_prefix_is_configurable():
    assert spec_for("home/signal/camera", prefix="home").pattern == "signal/{device}"


def test_exported_json_schemas_are_fresh():
    expected = rendered()
    on_disk = {p.name: p.read_text() for p in DEFAULT_DIR.glob("*.json")}
    assert on_disk == expected, "JSON Schemas are stale: run `make schemas`"

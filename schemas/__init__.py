"""The contract everyone shares: message models and the key-space table."""

from schemas.base import SCHEMA_VERSION, MessageError, WireModel
from schemas.keyspace import DEFAULT_PREFIX, KEYSPACE, KeySpec, decode, encode, key, spec_for

__all__ = [
    "DEFAULT_PREFIX",
    "KEYSPACE",
    "SCHEMA_VERSION",
    "KeySpec",
    "MessageError",
    "WireModel",
    "decode",
    "encode",
    "key",
    "spec_for",
]

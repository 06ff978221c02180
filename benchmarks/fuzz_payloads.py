"""Hypothesis-made bad payloads for one key, and what each listener must make of them.

`payloads(base, max_bytes)` draws bytes around one valid payload `base` (a dict): random
bytes, text in wrong encodings, any JSON of the wrong shape, the valid shape with one
field wrong (a wrong type, NaN or inf as JSON tokens, huge and tiny numbers, a field
missing or unknown), the valid payload truncated, and one over the key's size limit.
`draw(strategy, n, seed)` collects `n` of them, reproducibly for a seed.
"""

from __future__ import annotations

import json
import random
from collections.abc import Callable

from hypothesis import HealthCheck, Phase, given, settings
from hypothesis import seed as hypothesis_seed
from hypothesis import strategies as st

EDGE_NUMBERS = (
    1e308,
    -1e308,
    5e-324,
    -5e-324,
    0.0,
    -0.0,
    2**53,
    2**53 + 1,
    2**63,
    2**64 + 1,
    -1,
    -(2**31) - 1,
    2**31,
    1e6 + 1,
    -1e6 - 1,
    1e9 + 1,
    10**400,  # an integer no double holds
)
NON_FINITE_TOKENS = ("NaN", "Infinity", "-Infinity", "1e999", "-1e999")
ENCODINGS = ("utf-16", "utf-32", "latin-1", "cp1252")


def weird_values() -> st.SearchStrategy:
    """A value to put where a field's own should be."""
    return st.one_of(
        st.none(),
        st.booleans(),
        st.integers(min_value=-(2**70), max_value=2**70),
        st.floats(allow_nan=True, allow_infinity=True),
        st.sampled_from(EDGE_NUMBERS),
        st.text(max_size=24),
        st.lists(st.integers(), max_size=3),
        st.dictionaries(st.text(max_size=6), st.integers(), max_size=2),
    )


def _dumps(value: object) -> bytes:
    """JSON with NaN and inf written as the tokens Python's json writes for them."""
    return json.dumps(value).encode()


def _with_token(base: dict, rng: random.Random) -> bytes:
    """`base` with one numeric field written as a non-finite token (1e999, NaN, ...)."""
    fields = [k for k, v in base.items() if isinstance(v, int | float) and not isinstance(v, bool)]
    if not fields:
        return _dumps(base) + b" NaN"
    field = rng.choice(fields)
    marker = "__alex_token__"
    text = json.dumps({**base, field: marker})
    return text.replace(f'"{marker}"', rng.choice(NON_FINITE_TOKENS)).encode()


def mutated(base: dict) -> st.SearchStrategy[bytes]:
    """The valid shape with one thing wrong: a field's value, a missing or unknown
    field, a nested dict's entry, or a number written as a non-finite token."""
    names = sorted(base)
    one_field = st.builds(
        lambda name, value: _dumps({**base, name: value}), st.sampled_from(names), weird_values()
    )
    missing = st.sampled_from(names).map(
        lambda n: _dumps({k: v for k, v in base.items() if k != n})
    )
    unknown = st.builds(
        lambda name, value: _dumps({**base, name: value}),
        st.text(min_size=1, max_size=12).filter(lambda n: n not in base),
        weird_values(),
    )
    nested = [n for n in names if isinstance(base[n], dict) and base[n]]
    strategies = [one_field, missing, unknown, st.randoms().map(lambda r: _with_token(base, r))]
    if nested:
        strategies.append(
            st.builds(
                lambda outer, inner, value: _dumps({**base, outer: {**base[outer], inner: value}}),
                st.sampled_from(nested),
                st.text(max_size=10),
                weird_values(),
            )
        )
    return st.one_of(*strategies)


def json_values() -> st.SearchStrategy[bytes]:
    """Any JSON document (mostly of the wrong shape)."""
    scalars = st.one_of(
        st.none(), st.booleans(), st.integers(), st.floats(allow_nan=True), st.text(max_size=16)
    )
    return st.recursive(
        scalars,
        lambda inner: (
            st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4)
        ),
        max_leaves=12,
    ).map(_dumps)


def payloads(base: dict, max_bytes: int) -> st.SearchStrategy[bytes]:
    """Bad payloads around the valid `base` for a key whose limit is `max_bytes`."""
    valid = _dumps(base)
    return st.one_of(
        st.binary(max_size=256),
        st.builds(
            lambda text, codec: text.encode(codec, "replace"),
            st.text(max_size=64),
            st.sampled_from(ENCODINGS),
        ),
        st.sampled_from(ENCODINGS).map(lambda codec: valid.decode().encode(codec)),
        json_values(),
        mutated(base),
        mutated(base),  # twice the weight: the shape the services are most likely to take
        st.integers(min_value=0, max_value=max(len(valid) - 1, 0)).map(lambda n: valid[:n]),
        st.integers(min_value=1, max_value=1024).map(
            lambda extra: valid[:-1] + b"," + b" " * (max_bytes + extra) + b'"pad": 1}'
        ),
    )


def draw(strategy: st.SearchStrategy, n: int, seed: int = 0, batch: int = 10) -> list:
    """`n` examples of `strategy`, the same for a seed. Drawn `batch` to a hypothesis
    example (its overhead per example is most of the cost), in as many runs as it takes."""
    out: list = []
    for attempt in range(20):
        if len(out) >= n:
            break
        wanted = -(-(n - len(out)) // batch)

        @hypothesis_seed(seed * 1000 + attempt)
        @settings(
            max_examples=wanted,
            database=None,
            deadline=None,
            phases=[Phase.generate],
            suppress_health_check=list(HealthCheck),
        )
        @given(st.lists(strategy, min_size=batch, max_size=batch, unique=True))
        def collect(examples) -> None:
            out.extend(examples)

        collect()
    return out[:n]


Rule = Callable[[bytes], bool]
"""Whether one listener must reject a payload (count it in its stats)."""

"""Command-line argument types and a parser whose mistakes are one line.

Every bad value is refused while the arguments are parsed, before anything starts: one
line on stderr naming the value and what is expected, exit status 2, no traceback.
"""

from __future__ import annotations

import argparse
import math
import re
import sys
from typing import NoReturn

from schemas.base import MAX_SEED  # seeds feed numpy's and Python's generators: 0..2^31 - 1

MAX_SEEDS = 100_000  # seeds one argument may name (each is a run of its own)


class OneLineParser(argparse.ArgumentParser):
    """An ArgumentParser whose error is `<prog>: <message>` on one line, exit status 2
    (argparse's own error prints the usage first, a second line)."""

    def error(self, message: str) -> NoReturn:
        self.exit(2, f"{self.prog}: {message} (see {self.prog} --help)\n")


NAME = re.compile(r"^[a-z][a-z0-9_-]{0,62}$")  # schemas.base.Identifier


def name(text: str) -> str:
    """A device, effector or service name (lower case, digits, '-', '_')."""
    if not NAME.match(text):
        raise argparse.ArgumentTypeError(
            f"a name of lower-case letters, digits, '-' and '_', not {text!r}"
        )
    return text


def refuse(prog: str, message: str) -> NoReturn:
    """The same one-line refusal for a mistake found after parsing."""
    sys.stderr.write(f"{prog}: {message}\n")
    raise SystemExit(2)


def _number(text: str, kind: type[int] | type[float], what: str) -> float:
    try:
        value = kind(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{what}, not {text!r}") from None
    if not math.isfinite(value):
        raise argparse.ArgumentTypeError(f"{what}, not {text!r}")
    return value


def count(text: str) -> int:
    """A count of at least 1."""
    value = int(_number(text, int, "a whole number >= 1"))
    if value < 1:
        raise argparse.ArgumentTypeError(f"a whole number >= 1, not {text!r}")
    return value


def seed(text: str) -> int:
    """A seed: a whole number from 0 to 2^31 - 1."""
    what = f"a seed from 0 to {MAX_SEED}"
    value = int(_number(text, int, what))
    if not 0 <= value <= MAX_SEED:
        raise argparse.ArgumentTypeError(f"{what}, not {text!r}")
    return value


def seeds(text: str) -> tuple[int, ...]:
    """Seeds as `1000-1009`, `1000,1003` or both (`1,5-7`); ranges run upwards."""
    out: list[int] = []
    for part in (p.strip() for p in text.split(",")):
        if not part:
            continue
        if part.startswith("-"):
            seed(part)  # refused: seeds are >= 0
        lo, sep, hi = part.partition("-")
        if not sep:
            out.append(seed(part))
            continue
        first, last = seed(lo), seed(hi)
        if last < first:
            raise argparse.ArgumentTypeError(f"an upward range like 1000-1009, not {part!r}")
        if len(out) + last - first + 1 > MAX_SEEDS:
            raise argparse.ArgumentTypeError(f"at most {MAX_SEEDS} seeds, not {part!r}")
        out.extend(range(first, last + 1))
    if not out:
        raise argparse.ArgumentTypeError(f"seeds like 1000-1009 or 1000,1003, not {text!r}")
    return tuple(out)


def seconds(text: str) -> float:
    """A duration in seconds, > 0."""
    value = float(_number(text, float, "a number of seconds > 0"))
    if value <= 0:
        raise argparse.ArgumentTypeError(f"a number of seconds > 0, not {text!r}")
    return value


def port(text: str) -> int:
    """A TCP port, 1 to 65535 (0 asks the system for a free one where a caller allows it)."""
    value = int(_number(text, int, "a TCP port from 1 to 65535"))
    if not 1 <= value <= 65535:
        raise argparse.ArgumentTypeError(f"a TCP port from 1 to 65535, not {text!r}")
    return value


def pose(text: str) -> tuple[float, float, float]:
    """`x,y,yaw` (m, m, rad): three finite numbers."""
    parts = text.split(",")
    what = "x,y,yaw: three numbers (m, m, rad)"
    if len(parts) != 3:
        raise argparse.ArgumentTypeError(f"{what}, not {text!r}")
    x, y, yaw = (float(_number(p, float, what)) for p in parts)
    return x, y, yaw

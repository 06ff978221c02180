"""`alex record`, `alex replay`, `alex relearn`: the parsers and the commands.

A recording that cannot be read (not MCAP, a channel whose schema is not its key's
model) or is cut short is one line naming the file (and the channel), exit status 2, no
traceback, after saying what could be read; `replay` and `relearn` still do what they
can with a cut file's complete part.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path
from typing import Any

from alex_platform.arguments import name, refuse


def key_expression(text: str) -> str:
    """A Zenoh key expression: chunks separated by '/', none empty, no spaces."""
    if not text or "" in text.split("/") or set(text) & set("?#$ "):
        raise argparse.ArgumentTypeError(f"a key expression like 'alex/**', not {text!r}")
    return text


def speed(text: str) -> float:
    """A replay speed: a factor > 0 of the recorded pace, or 0 / max: as fast as it goes."""
    if text in ("0", "max"):
        return 0.0
    try:
        value = float(text)
    except ValueError:
        value = -1.0
    if not 0 < value < 1e6:
        raise argparse.ArgumentTypeError(
            f"a factor > 0 (1: as recorded), or 0 or max, not {text!r}"
        )
    return value


def learner_spec(text: str):
    """A learner config: a preset's name, a JSON object of `AlexConfig` fields on top of
    the default preset, or a JSON file holding one."""
    from alex_agent.presets import LEARNERS
    from services.learner.__main__ import learner_config

    try:
        if text in LEARNERS:
            return learner_config("", text)
        if text.lstrip().startswith("{"):
            return learner_config(text)
        path = Path(text)
        if path.is_file():
            return learner_config(path.read_text())
    except (ValueError, OSError) as err:
        raise argparse.ArgumentTypeError(str(err).replace("ALEX_LEARNER_CONFIG", text)) from None
    raise argparse.ArgumentTypeError(
        f"a preset ({', '.join(LEARNERS)}), a JSON object of AlexConfig fields or a JSON "
        f"file, not {text!r}"
    )


def _fail(command: str, err: Exception) -> None:
    refuse(f"alex {command}", str(err))


def _cut(command: str, contents) -> None:
    if contents.problem:
        refuse(f"alex {command}", f"{contents.path}: {contents.problem}")


def cmd_record(args: argparse.Namespace) -> int:
    from alex_platform.lifecycle import stop_event
    from alex_platform.settings import BusSettings
    from alex_platform.zenoh_bus import ZenohBus
    from services.recorder.record import Recorder

    out = Path(args.out)
    if out.exists():
        refuse("alex record", f"{out} exists: remove it, or give another --out")
    if not out.parent.is_dir():
        refuse("alex record", f"no folder {out.parent} for {out}")
    settings = BusSettings()
    stop = stop_event()
    with ZenohBus(settings) as bus:
        recorder = Recorder(bus, settings.prefix, out, args.keys, args.frames)
        totals = recorder.run(stop, args.duration, sys.stderr)
    print(f"recorded {out}: {totals.line()}")
    return 0


def cmd_replay(args: argparse.Namespace) -> int:
    from services.recorder.mcap_file import RecordingError

    path = Path(args.file)
    if args.info:
        from services.recorder.mcap_file import Contents, info_lines

        contents = Contents(path)
        try:
            lines = info_lines(path, contents)
        except RecordingError as err:
            _fail("replay", err)
        try:
            sys.stdout.write("\n".join(lines) + "\n")
            sys.stdout.flush()
        except BrokenPipeError:  # `alex replay FILE --info | head` ends quietly
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
            return 0
        _cut("replay", contents)
        return 0
    from alex_platform.lifecycle import stop_event
    from alex_platform.settings import BusSettings
    from alex_platform.zenoh_bus import ZenohBus
    from services.recorder.replay import Replayer

    settings = BusSettings()
    stop = stop_event()
    with ZenohBus(settings) as bus:
        try:
            result = Replayer(bus, settings.prefix, args.speed, args.keys).run(path, stop)
        except RecordingError as err:
            _fail("replay", err)
    print(f"replayed {path}: {result.line()}")
    for reason in result.reasons:
        print(f"  skipped {reason}")
    _cut("replay", result.contents)
    return 0


def cmd_relearn(args: argparse.Namespace) -> int:
    from services.recorder.mcap_file import RecordingError
    from services.recorder.relearn import RelearnError, relearn
    from services.recorder.stores import compare_stores

    paths, out = [Path(f) for f in args.files], Path(args.out)
    try:
        result = relearn(paths, args.effector, args.learner, out)
    except (RecordingError, RelearnError) as err:
        _fail("relearn", err)
    for warning in result.warnings:
        print(f"warning: {warning}")
    print(f"relearnt {args.effector} into {out}: {result.line()}")
    _cut("relearn", result.contents)
    if args.compare:
        differences = compare_stores(out, Path(args.compare))
        if differences:
            print(f"{out} differs from {args.compare}:")
            for line in differences:
                print(f"  {line}")
            return 1
        print(f"{out} equals {args.compare}: every agent, every bound")
    return 0


def names(text: str) -> list[str]:
    """A comma-separated list of names."""
    out = [name(part.strip()) for part in text.split(",") if part.strip()]
    if not out:
        raise argparse.ArgumentTypeError(f"one name or more, comma-separated, not {text!r}")
    return out


def learner_names(text: str) -> list[str]:
    from alex_agent.presets import LEARNERS
    from services.recorder.compare import BASELINES

    known = (*LEARNERS, *BASELINES)
    out = names(text)
    unknown = [n for n in out if n not in known]
    if unknown:
        raise argparse.ArgumentTypeError(
            f"learners among {', '.join(known)}, not {', '.join(map(repr, unknown))}"
        )
    return out


def add_parsers(sub: argparse._SubParsersAction[Any]) -> None:
    from alex_agent.presets import DEFAULT_LEARNER
    from alex_platform import arguments as types

    record = sub.add_parser("record", help="record the key space to an MCAP file")
    record.add_argument(
        "--keys", type=key_expression, default=None, help="key expression (default: 'alex/**')"
    )
    record.add_argument("--out", required=True, help="the MCAP file to write (must not exist)")
    record.add_argument(
        "--duration", type=types.seconds, default=None, help="seconds (default: until Ctrl-C)"
    )
    record.add_argument("--frames", action="store_true", help="the camera's raw frames too")
    record.set_defaults(func=cmd_record)

    replay = sub.add_parser("replay", help="publish a recording back onto the bus")
    replay.add_argument("file")
    replay.add_argument(
        "--speed",
        type=speed,
        default=1.0,
        help="factor of the recorded pace (default 1; 0 or max: as fast as it goes)",
    )
    replay.add_argument("--keys", type=key_expression, default=None, help="only these keys")
    replay.add_argument(
        "--info", action="store_true", help="print what the recording holds; publish nothing"
    )
    replay.set_defaults(func=cmd_replay)

    relearn = sub.add_parser(
        "relearn", help="build a learner from a recording's signals and tutor actions, offline"
    )
    relearn.add_argument(
        "files", nargs="+", metavar="FILE", help="a recording, or a series of them in order"
    )
    relearn.add_argument("--effector", type=name, required=True)
    relearn.add_argument(
        "--learner",
        type=learner_spec,
        default=DEFAULT_LEARNER,
        help=f"a preset (default {DEFAULT_LEARNER}), a JSON object of AlexConfig fields, "
        "or a JSON file: the live learner's config gives the live learner's store",
    )
    relearn.add_argument("--out", required=True, help="the learner store to write (new)")
    relearn.add_argument(
        "--compare", default=None, metavar="STORE", help="then compare with this store"
    )
    relearn.set_defaults(func=cmd_relearn)

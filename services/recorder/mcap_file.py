"""The recording format: an MCAP file of the key space, one channel per key.

Every channel's topic is its Zenoh key (`alex/signal/distance`), its message encoding
`json` and its schema the key's model as the exported JSON Schema (`schemas/export.py`,
encoding `jsonschema`, named by the model's schema name), so Foxglove and the `mcap` CLI
read a recording with no code of ours. Three channels are ours:

- `liveliness`: a `LivelinessChange` (key, alive) for every token that joins or leaves
  (devices, learners, the tutor, services), those alive when the recording starts first;
- `<prefix>/device/<device>/describe`: the device's `DeviceDescription`, asked for by the
  recorder as the device joins (a learner needs it to use the device's samples);
- `<prefix>/world/raw/camera` (only with frames on): the raw frame (4-byte length,
  `FrameHeader` JSON, pixels), encoding `x-alex-frame`, schema the header's.

A message's log time is the recorder's wall clock when it arrived; its publish time the
message's own `sim_time` when it has one (else its log time), its sequence its `tick`.
The file's metadata `alex.recording` holds the prefix and the keys recorded, and
`alex.alive_at_start` the tokens alive when the recording began.

Reading is sequential and tolerant (`read`): a file cut short (a recorder killed) yields
every message of its complete chunks and then says where it stopped; a file that is not
MCAP, or a channel whose schema is not its key's model, raises `RecordingError` naming
the file and the channel, with what was read before it.
"""

from __future__ import annotations

import json
import struct
import zlib
from collections.abc import Iterator
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO

from mcap.exceptions import McapError
from mcap.records import Channel, Message, Metadata, Schema
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer
from pydantic import BaseModel, ConfigDict

from schemas.base import MessageError, WireModel
from schemas.export import rendered
from schemas.frames import FrameHeader
from schemas.keyspace import spec_for

LIVELINESS = "liveliness"
JSON = "json"
FRAME = "x-alex-frame"
METADATA = "alex.recording"
ALIVE_AT_START = "alex.alive_at_start"
LIBRARY = "alex-recorder"
CHUNK_BYTES = 256 * 1024  # a chunk is written when it holds this much, or at `flush`


class LivelinessChange(BaseModel):
    """A liveliness token joined (alive) or left, on the `liveliness` channel."""

    model_config = ConfigDict(frozen=True, extra="forbid", strict=True)
    key: str
    alive: bool


LIVELINESS_SCHEMA = "alex.liveliness"


@dataclass(frozen=True)
class Record:
    """One recorded message: its topic (a key, or `liveliness`), times in ns, payload."""

    topic: str
    log_time: int
    publish_time: int
    sequence: int
    data: bytes
    encoding: str = JSON


class RecordingError(Exception):
    """A recording that cannot be read on: names the file and, when one is to blame, the
    channel; `read` counts the messages read before it."""

    def __init__(self, path: Path, problem: str, channel: str = "", read: int = 0) -> None:
        where = f" channel {channel}:" if channel else ""
        super().__init__(f"{path}:{where} {problem} ({read} messages could be read before it)")
        self.path, self.channel, self.read = path, channel, read


def expected_schema(topic: str, prefix: str) -> str | None:
    """The schema name a channel of this topic must carry (None: any, an unknown key)."""
    if topic == LIVELINESS:
        return LIVELINESS_SCHEMA
    try:
        spec = spec_for(topic, prefix)
    except MessageError:
        return None
    if spec.model is None:  # raw bytes: the camera frame
        return FrameHeader.schema_name
    return spec.model.schema_name


def _schema_texts() -> dict[str, bytes]:
    texts = {name.removesuffix(".json"): t.encode() for name, t in rendered().items()}
    liveliness = LivelinessChange.model_json_schema()
    liveliness["$id"] = f"{LIVELINESS_SCHEMA}/1"
    texts[LIVELINESS_SCHEMA] = json.dumps(liveliness, indent=2, sort_keys=True).encode()
    return texts


class _Unbuffered:
    """The file as the writer's stream, with no buffer of Python's between them: every
    chunk the writer finishes is in the operating system's hands at once, so a recorder
    killed outright leaves every finished chunk readable."""

    def __init__(self, path: Path) -> None:
        self._file: IO[bytes] = open(path, "wb", buffering=0)  # noqa: SIM115 - closed in close()

    def write(self, data: bytes) -> int:
        view = memoryview(data)
        while view:
            n = self._file.write(view) or 0
            view = view[n:]
        return len(data)

    def tell(self) -> int:
        return self._file.tell()

    def flush(self) -> None:
        pass

    def close(self) -> None:
        self._file.close()


class RecordingWriter:
    """Writes records to an MCAP file, registering each topic's channel on first use."""

    def __init__(self, path: Path, prefix: str, keys: str, frames: bool) -> None:
        self.path, self.prefix = path, prefix
        self._stream = _Unbuffered(path)
        self._writer = Writer(
            self._stream,  # type: ignore[arg-type]  # write and tell are all it uses
            chunk_size=CHUNK_BYTES,
            compression=CompressionType.ZSTD,
        )
        self._writer.start(library=LIBRARY)
        self._writer.add_metadata(
            METADATA, {"prefix": prefix, "keys": keys, "frames": str(frames).lower()}
        )
        self._texts = _schema_texts()
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self.messages = 0
        self.bytes = 0

    def _channel(self, topic: str, encoding: str) -> int:
        channel = self._channels.get(topic)
        if channel is None:
            name = expected_schema(topic, self.prefix)
            schema = 0
            if name is not None and name in self._texts:
                schema = self._schemas.get(name, 0)
                if not schema:
                    schema = self._writer.register_schema(name, "jsonschema", self._texts[name])
                    self._schemas[name] = schema
            channel = self._writer.register_channel(topic, encoding, schema)
            self._channels[topic] = channel
        return channel

    def write(self, record: Record) -> None:
        channel = self._channel(record.topic, record.encoding)
        self._writer.add_message(
            channel, record.log_time, record.data, record.publish_time, record.sequence
        )
        self.messages += 1
        self.bytes += len(record.data)

    def alive_at_start(self, tokens: list[str]) -> None:
        """The tokens alive as the recording begins (their joins are recorded too)."""
        self._writer.add_metadata(ALIVE_AT_START, {t: "alive" for t in tokens})

    def flush(self) -> None:
        """Finish the chunk in progress: what is written so far survives a SIGKILL."""
        self._writer.flush()

    def close(self) -> None:
        """Write the summary and the footer: the file is complete and indexed."""
        try:
            self._writer.finish()
        finally:
            self._stream.close()


def stamp(topic: str, data: bytes, log_time: int) -> Record:
    """A record of a payload that arrived at `log_time`: its publish time is its own sim
    time and its sequence its tick, when it carries them (read leniently: a malformed
    payload is recorded as it came, with the log time)."""
    encoding, head = JSON, data
    if topic.endswith("/world/raw/camera"):
        encoding = FRAME
        if len(data) >= 4:
            (n,) = struct.unpack(">I", data[:4])
            head = data[4 : 4 + n]
    publish, sequence = log_time, 0
    try:
        fields = json.loads(head)
    except (ValueError, UnicodeDecodeError):
        fields = None
    if isinstance(fields, dict):
        sim_time, tick = fields.get("sim_time"), fields.get("tick")
        if isinstance(sim_time, int | float) and 0 <= sim_time < 1e9:
            publish = int(round(sim_time * 1e9))
        if isinstance(tick, int) and tick >= 0:
            sequence = tick % 2**32
    return Record(topic, log_time, publish, sequence, data, encoding)


@dataclass
class Contents:
    """What `read` found: the prefix and keys recorded, and, once read to the end,
    whether the file was complete and where a cut one stopped."""

    path: Path
    prefix: str = "alex"
    keys: str = ""
    messages: int = 0
    channels: dict[str, str] = field(default_factory=dict)  # topic -> schema name
    alive_at_start: frozenset[str] = frozenset()
    complete: bool = False
    problem: str = ""  # why reading stopped early ("" when complete)


def read(path: Path, contents: Contents | None = None) -> Iterator[Record]:
    """Every message of the recording in file order (the order it was written, which is
    log-time order). Fills `contents` as it goes. A cut file ends early with
    `contents.problem` set; not MCAP, or a channel whose schema is not its key's model,
    raises `RecordingError`."""
    contents = contents if contents is not None else Contents(path)
    try:
        handle = open(path, "rb")  # noqa: SIM115 - closed below
    except OSError as err:
        raise RecordingError(path, err.strerror or str(err)) from None
    with handle:
        schemas: dict[int, Schema] = {}
        channels: dict[int, Channel] = {}
        records = StreamReader(handle, record_size_limit=64 * 2**20).records
        seen = 0  # records of any kind: none at all means it is not MCAP
        try:
            for record in records:
                seen += 1
                if isinstance(record, Metadata) and record.name == METADATA:
                    contents.prefix = record.metadata.get("prefix", contents.prefix)
                    contents.keys = record.metadata.get("keys", "")
                elif isinstance(record, Metadata) and record.name == ALIVE_AT_START:
                    contents.alive_at_start = frozenset(record.metadata)
                elif isinstance(record, Schema):
                    schemas[record.id] = record
                elif isinstance(record, Channel):
                    channels[record.id] = record
                    _check_channel(path, record, schemas, contents)
                elif isinstance(record, Message):
                    channel = channels.get(record.channel_id)
                    if channel is None:
                        raise RecordingError(
                            path,
                            f"message of unknown channel id {record.channel_id}",
                            "",
                            contents.messages,
                        )
                    contents.messages += 1
                    yield Record(
                        channel.topic,
                        record.log_time,
                        record.publish_time,
                        record.sequence,
                        record.data,
                        channel.message_encoding,
                    )
        except RecordingError:
            raise
        except (McapError, struct.error, zlib.error, ValueError, EOFError, OSError) as err:
            if not seen:
                raise RecordingError(path, "not an MCAP file (no MCAP magic and header)") from None
            contents.problem = (
                f"cut short after {contents.messages} messages "
                f"({type(err).__name__}{': ' + str(err) if str(err) else ''})"
            )
            return
        except Exception as err:  # noqa: BLE001 - a decompressor's own errors, whatever they are
            if not seen:
                raise RecordingError(path, "not an MCAP file (no MCAP magic and header)") from None
            contents.problem = f"cut short after {contents.messages} messages ({err})"
            return
    contents.complete = True


def _check_channel(
    path: Path, channel: Channel, schemas: dict[int, Schema], contents: Contents
) -> None:
    schema = schemas.get(channel.schema_id)
    name = schema.name if schema is not None else ""
    wanted = expected_schema(channel.topic, contents.prefix)
    if wanted is not None and name != wanted:
        raise RecordingError(
            path,
            f"schema {name or 'none'!r} is not {wanted!r}, the model of its key",
            channel.topic,
            contents.messages,
        )
    contents.channels[channel.topic] = name


def decoded(record: Record, prefix: str) -> WireModel:
    """The record's payload checked against its key's model (raises `MessageError`)."""
    from schemas.keyspace import decode

    return decode(record.topic, record.data, prefix)


def info_lines(path: Path, contents: Contents | None = None) -> list[str]:
    """What `mcap info` prints of a recording: its library, messages, time span, and per
    channel its message count and schema (read sequentially, so a cut file's part too)."""
    contents = contents if contents is not None else Contents(path)
    counts: dict[str, int] = {}
    first = last = None
    for record in read(path, contents):
        counts[record.topic] = counts.get(record.topic, 0) + 1
        first = record.log_time if first is None else min(first, record.log_time)
        last = record.log_time if last is None else max(last, record.log_time)
    span = (last - first) / 1e9 if first is not None and last is not None else 0.0
    size = path.stat().st_size
    lines = [
        f"file:      {path} ({size / 1e6:.2f} MB)",
        f"library:   {LIBRARY}",
        f"prefix:    {contents.prefix}   keys: {contents.keys}",
        f"messages:  {contents.messages}",
        f"duration:  {span:.3f} s",
        f"complete:  {'yes' if contents.complete else 'no: ' + contents.problem}",
        f"channels:  {len(counts)}",
    ]
    width = max((len(t) for t in counts), default=0)
    for topic in sorted(counts):
        schema = contents.channels.get(topic) or "(no schema)"
        lines.append(f"  {topic:<{width}}  {counts[topic]:>7} msgs  {schema}")
    return lines

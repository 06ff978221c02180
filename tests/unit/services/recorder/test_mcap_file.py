"""The recording format: channels and schemas per key, times, and reading bad files."""

from __future__ import annotations

import json

import pytest
from mcap.writer import Writer

from schemas.actions import Action
from schemas.keyspace import encode
from schemas.signals import DeviceSample
from services.recorder.mcap_file import (
    LIVELINESS,
    Contents,
    LivelinessChange,
    RecordingError,
    RecordingWriter,
    info_lines,
    read,
    stamp,
)


def sample(tick: int, device: str = "distance") -> bytes:
    return encode(
        DeviceSample(
            device=device, tick=tick, sim_time=tick / 20, seq=tick, values={"range": tick / 10}
        )
    )


def write(path, n: int, flush_every: int = 0) -> list[bytes]:
    writer = RecordingWriter(path, "alex", "alex/**", frames=False)
    payloads = []
    writer.write(
        stamp(
            LIVELINESS,
            LivelinessChange(key="alex/device/distance", alive=True).model_dump_json().encode(),
            1_000,
        )
    )
    for tick in range(n):
        payloads.append(sample(tick))
        writer.write(stamp("alex/signal/distance", payloads[-1], 2_000 + tick))
        if flush_every and tick % flush_every == flush_every - 1:
            writer.flush()
    writer.close()
    return payloads


def test_a_recording_reads_back_with_its_channels_schemas_and_times(tmp_path):
    path = tmp_path / "r.mcap"
    payloads = write(path, 50)
    contents = Contents(path)
    records = list(read(path, contents))
    assert contents.complete and contents.problem == ""
    assert contents.prefix == "alex"
    assert contents.channels == {
        LIVELINESS: "alex.liveliness",
        "alex/signal/distance": "alex.device_sample",
    }
    samples = [r for r in records if r.topic == "alex/signal/distance"]
    assert [r.data for r in samples] == payloads
    assert [r.sequence for r in samples] == list(range(50))  # the tick
    assert samples[20].publish_time == 1_000_000_000  # sim time 1.0 s, in ns
    assert samples[20].log_time == 2_020


def test_the_schema_is_the_exported_json_schema(tmp_path):
    from mcap.reader import make_reader

    from schemas.export import rendered

    path = tmp_path / "r.mcap"
    write(path, 3)
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    schemas = {s.name: s for s in summary.schemas.values()}
    assert schemas["alex.device_sample"].encoding == "jsonschema"
    assert schemas["alex.device_sample"].data.decode() == rendered()["alex.device_sample.json"]
    assert {c.message_encoding for c in summary.channels.values()} == {"json"}


def test_a_cut_file_gives_its_complete_chunks_and_says_where_it_stopped(tmp_path):
    path = tmp_path / "r.mcap"
    payloads = write(path, 400, flush_every=100)  # four chunks of 100 samples
    data = path.read_bytes()
    cut, counts = tmp_path / "cut.mcap", []
    for end in range(40, len(data), max(1, len(data) // 40)):
        cut.write_bytes(data[:end])
        contents = Contents(cut)
        got = [r.data for r in read(cut, contents) if r.topic != LIVELINESS]
        assert not contents.complete and "cut short" in contents.problem
        assert got == payloads[: len(got)]  # what it gives is the start, whole chunks
        assert len(got) % 100 == 0
        counts.append(len(got))
    assert counts == sorted(counts)  # the more of the file, the more of it is read
    assert {0, 100, 200, 300, 400} <= set(counts)  # every chunk counts once it is whole


@pytest.mark.parametrize("content", [b"", b"hello, not mcap at all", b"\x89PNG\r\n\x1a\n" * 8])
def test_a_file_that_is_not_mcap_is_one_error_naming_the_file(tmp_path, content):
    path = tmp_path / "photo.mcap"
    path.write_bytes(content)
    with pytest.raises(RecordingError) as raised:
        list(read(path))
    assert str(path) in str(raised.value)
    assert "not an MCAP file" in str(raised.value)


def test_a_missing_file_is_one_error(tmp_path):
    with pytest.raises(RecordingError, match="nosuch.mcap"):
        list(read(tmp_path / "nosuch.mcap"))


def test_a_channel_whose_schema_is_not_its_keys_model_is_refused_by_name(tmp_path):
    path = tmp_path / "wrong.mcap"
    with open(path, "wb") as f:
        writer = Writer(f)
        writer.start()
        good = writer.register_schema("alex.device_sample", "jsonschema", b"{}")
        bad = writer.register_schema("alex.action", "jsonschema", b"{}")
        ok = writer.register_channel("alex/signal/distance", "json", good)
        wrong = writer.register_channel("alex/signal/camera", "json", bad)
        writer.add_message(ok, 1, sample(1), 1)
        action = encode(Action(value=1.0, origin="alex", tick=1))
        writer.add_message(wrong, 2, action, 2)
        writer.finish()
    with pytest.raises(RecordingError) as raised:
        list(read(path))
    text = str(raised.value)
    assert str(path) in text and "channel alex/signal/camera" in text
    assert "'alex.action' is not 'alex.device_sample'" in text


def test_stamp_reads_sim_time_and_tick_leniently():
    assert stamp("alex/x", b"not json", 7).publish_time == 7
    record = stamp("alex/action/door", json.dumps({"tick": 12}).encode(), 7)
    assert (record.publish_time, record.sequence) == (7, 12)


def test_info_lists_every_channel_with_its_count(tmp_path):
    path = tmp_path / "r.mcap"
    write(path, 5)
    lines = info_lines(path)
    assert any("alex/signal/distance" in line and " 5 msgs" in line for line in lines)
    assert "messages:  6" in lines


def test_the_file_holds_together_as_mcap_doctor_checks_it(tmp_path):
    """What `mcap doctor` checks of a file, read record by record with CRCs validated:
    schemas before their channels, channels before their messages, each chunk's time
    range around its messages, a chunk index per chunk, and statistics that agree."""
    from mcap.records import Channel, Chunk, ChunkIndex, Message, Schema, Statistics
    from mcap.stream_reader import StreamReader, breakup_chunk

    path = tmp_path / "r.mcap"
    write(path, 3000, flush_every=700)  # several chunks, one of them flushed early
    schemas, channels, counts, chunks, indexes = set(), {}, {}, [], 0
    statistics = None
    times = []

    def take(record, chunk=None) -> None:
        nonlocal statistics, indexes
        if isinstance(record, Schema):
            schemas.add(record.id)
        elif isinstance(record, Channel):
            assert record.schema_id in schemas, record.topic
            channels[record.id] = record.topic
        elif isinstance(record, Message):
            assert record.channel_id in channels
            if chunk is not None:
                assert chunk.message_start_time <= record.log_time <= chunk.message_end_time
            counts[record.channel_id] = counts.get(record.channel_id, 0) + 1
            times.append(record.log_time)
        elif isinstance(record, Chunk):
            chunks.append(record)
            for inner in breakup_chunk(record, validate_crc=True):
                take(inner, record)
        elif isinstance(record, ChunkIndex):
            indexes += 1
        elif isinstance(record, Statistics):
            statistics = record

    with open(path, "rb") as stream:
        for record in StreamReader(stream, emit_chunks=True, validate_crcs=True).records:
            take(record)
    assert len(chunks) > 3 and indexes == len(chunks)
    assert times == sorted(times)  # log times in order, file-wide
    assert statistics is not None
    assert statistics.message_count == sum(counts.values()) == 3001
    assert statistics.chunk_count == len(chunks)
    assert statistics.channel_count == len(channels)
    assert statistics.schema_count == len(schemas)
    assert dict(statistics.channel_message_counts) == counts
    assert (statistics.message_start_time, statistics.message_end_time) == (times[0], times[-1])

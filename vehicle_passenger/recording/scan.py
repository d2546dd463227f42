"""A tolerant linear scan of an MCAP file: everything readable, even from a truncated file.

The scan walks the data section record by record (and the records inside each chunk) and stops
at the ``DataEnd`` record, at the end of the file or at the first record that does not fit in the
file (a recording cut off by a crash).  A chunk whose CRC or decompression fails is skipped and
reported in ``problems``.  Messages are not copied: the scan returns, per message, the channel,
sequence, log and publish time (ns) and where its CDR bytes are in :attr:`Scan.buffer`.
"""

from __future__ import annotations

import gc
import os
import struct
import sys
import zlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Iterator

import numpy as np

MAGIC = b"\x89MCAP0\r\n"
OP_HEADER, OP_FOOTER, OP_SCHEMA, OP_CHANNEL, OP_MESSAGE, OP_CHUNK = 1, 2, 3, 4, 5, 6
OP_METADATA, OP_DATA_END = 0x0C, 0x0F

#: Zero bytes after the file's bytes in :attr:`Scan.buffer`.
PADDING = 16
_RECORD = struct.Struct("<BQ")
_U16, _U32, _U64 = struct.Struct("<H"), struct.Struct("<I"), struct.Struct("<Q")


@dataclass(frozen=True)
class SchemaRecord:
    id: int
    name: str
    encoding: str
    data: bytes


@dataclass(frozen=True)
class ChannelRecord:
    id: int
    schema_id: int
    topic: str
    message_encoding: str
    metadata: dict[str, str]


@dataclass
class Scan:
    """The result of :func:`scan`.

    Message columns are numpy arrays in file order: ``channel`` (uint16), ``sequence``
    (uint32), ``log_time`` and ``publish_time`` (int64 ns), ``offset`` and ``length`` (int64,
    bytes of :attr:`buffer`).  ``complete`` is True when the data section ended with its
    ``DataEnd`` record (the file was closed properly); ``valid_end`` is the file offset up to
    which records were read.
    """

    path: Path
    buffer: bytes | bytearray  # the file's bytes (+ decompressed chunks), then PADDING zeros
    profile: str = ""
    library: str = ""
    schemas: dict[int, SchemaRecord] = field(default_factory=dict)
    channels: dict[int, ChannelRecord] = field(default_factory=dict)
    metadata: list[tuple[str, dict[str, str]]] = field(default_factory=list)
    channel: np.ndarray = field(default_factory=lambda: np.zeros(0, np.uint16))
    sequence: np.ndarray = field(default_factory=lambda: np.zeros(0, np.uint32))
    log_time: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    publish_time: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    offset: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    length: np.ndarray = field(default_factory=lambda: np.zeros(0, np.int64))
    complete: bool = False
    valid_end: int = 0
    chunks: int = 0
    problems: list[str] = field(default_factory=list)

    def data(self, index: int) -> bytes:
        """The CDR bytes of message ``index``."""
        start = int(self.offset[index])
        return bytes(self.buffer[start:start + int(self.length[index])])

    def messages(self) -> Iterator[tuple[ChannelRecord, int, int, int, bytes]]:
        """(channel, sequence, log_time, publish_time, data) of every message, in file order."""
        for i in range(len(self.channel)):
            yield (self.channels[int(self.channel[i])], int(self.sequence[i]),
                   int(self.log_time[i]), int(self.publish_time[i]), self.data(i))

    def metadata_named(self, name: str) -> dict[str, str] | None:
        """The last metadata record called ``name`` (or None)."""
        found = None
        for record_name, values in self.metadata:
            if record_name == name:
                found = values
        return found


def _string(buf, pos: int) -> tuple[str, int]:
    (n,) = _U32.unpack_from(buf, pos)
    pos += 4
    return bytes(buf[pos:pos + n]).decode("utf-8"), pos + n


def _string_map(buf, pos: int) -> tuple[dict[str, str], int]:
    (n,) = _U32.unpack_from(buf, pos)
    pos += 4
    end = pos + n
    out = {}
    while pos < end:
        key, pos = _string(buf, pos)
        value, pos = _string(buf, pos)
        out[key] = value
    return out, end


def _schema(buf, pos: int) -> SchemaRecord:
    (schema_id,) = _U16.unpack_from(buf, pos)
    name, pos = _string(buf, pos + 2)
    encoding, pos = _string(buf, pos)
    (n,) = _U32.unpack_from(buf, pos)
    return SchemaRecord(schema_id, name, encoding, bytes(buf[pos + 4:pos + 4 + n]))


def _channel(buf, pos: int) -> ChannelRecord:
    channel_id, schema_id = struct.unpack_from("<HH", buf, pos)
    topic, pos = _string(buf, pos + 4)
    encoding, pos = _string(buf, pos)
    metadata, _ = _string_map(buf, pos)
    return ChannelRecord(channel_id, schema_id, topic, encoding, metadata)


def _decompress(compression: str, data: bytes, size: int) -> bytes:
    if compression == "":
        return data
    if compression == "zstd":
        try:
            import zstandard

            return zstandard.ZstdDecompressor().decompress(data, max_output_size=size)
        except ImportError:  # pragma: no cover - mcap's dependency provides one of these
            from backports import zstd

            return zstd.decompress(data)
    if compression == "lz4":
        import lz4.frame

        return lz4.frame.decompress(data)
    raise ValueError(f"unsupported chunk compression {compression!r}")


def scan(path: str | Path, *, progress: Callable[[int], None] | None = None) -> Scan:
    """Scan ``path`` (see the module docstring).  ``progress(bytes_done)`` is called per chunk."""
    path = Path(path)
    data = _read_padded(path)
    result = Scan(path=path, buffer=data)
    enabled = gc.isenabled()
    gc.disable()  # millions of small tuples: the cyclic collector would rescan the lists
    try:
        _scan_records(data, len(data) - PADDING, result, progress)
    finally:
        if enabled:
            gc.enable()
    return result


def _read_padded(path: Path) -> bytearray:
    """The file's bytes followed by PADDING zero bytes (so fixed-size reads near the end of the
    last message stay inside the buffer)."""
    with open(path, "rb") as stream:
        size = os.fstat(stream.fileno()).st_size
        data = bytearray(size + PADDING)
        view = memoryview(data)
        done = 0
        while done < size:
            n = stream.readinto(view[done:size])
            if not n:
                break
            done += n
    if done < size:
        del data[done:size]
    return data


def _scan_records(data, size: int, result: Scan, progress) -> None:
    path = result.path
    if not data.startswith(MAGIC):
        result.problems.append(f"{path}: not an MCAP file (bad magic)")
        return
    extra: list[bytes] = []  # decompressed chunk contents, appended after the file bytes
    extra_size = size
    positions: list[int] = []  # where each message record starts in the final buffer
    pos = len(MAGIC)
    while True:
        if pos + 9 > size:
            what = ("an incomplete record header" if pos < size else
                    "the file ends there without its DataEnd record: it was not closed")
            result.problems.append(f"{path}: truncated at byte {pos} ({what})")
            break
        opcode, length = _RECORD.unpack_from(data, pos)
        body = pos + 9
        end = body + length
        if end > size:
            result.problems.append(f"{path}: truncated at byte {pos} (record 0x{opcode:02x} of "
                                   f"{length} bytes does not fit)")
            break
        try:
            if opcode == OP_HEADER:
                result.profile, p = _string(data, body)
                result.library, _ = _string(data, p)
            elif opcode == OP_SCHEMA:
                record = _schema(data, body)
                result.schemas[record.id] = record
            elif opcode == OP_CHANNEL:
                record = _channel(data, body)
                result.channels[record.id] = record
            elif opcode == OP_MESSAGE:
                _read_records(data, pos, end, 0, result, positions)
            elif opcode == OP_METADATA:
                name, p = _string(data, body)
                values, _ = _string_map(data, p)
                result.metadata.append((name, values))
            elif opcode == OP_CHUNK:
                _, _, uncompressed_size, crc = struct.unpack_from("<QQQI", data, body)
                compression, p = _string(data, body + 28)
                (n,) = _U64.unpack_from(data, p)
                p += 8
                if compression == "":
                    records, base, start, stop = data, 0, p, p + n
                else:
                    records = _decompress(compression, data[p:p + n], uncompressed_size)
                    base, start, stop = extra_size, 0, len(records)
                view = memoryview(records)[start:stop]
                if crc and zlib.crc32(view) != crc:
                    result.problems.append(f"{path}: chunk at byte {pos} fails its CRC; skipped")
                else:
                    if compression:
                        extra.append(records)
                        extra_size += len(records)
                    _read_records(records, start, stop, base, result, positions)
                    result.chunks += 1
                if progress is not None:
                    progress(end)
            elif opcode in (OP_DATA_END, OP_FOOTER):
                result.complete = True
                result.valid_end = end
                break
        except (struct.error, UnicodeDecodeError, ValueError, RuntimeError) as exc:
            result.problems.append(f"{path}: unreadable record 0x{opcode:02x} at byte {pos} "
                                   f"({exc}); stopped there")
            break
        result.valid_end = end
        pos = end
    if extra:
        result.buffer = bytes(data[:size]) + b"".join(extra) + bytes(PADDING)
    _message_columns(result, positions)


def _message_columns(result: Scan, positions: list[int]) -> None:
    """Fill the message columns from the message records' start positions (vectorised)."""
    heads = byte_rows(result.buffer, np.asarray(positions, dtype=np.int64), 31)

    def column(a: int, b: int, dtype: str) -> np.ndarray:
        return np.ascontiguousarray(heads[:, a:b]).view(dtype)[:, 0]

    result.channel = column(9, 11, "<u2").astype(np.uint16)
    result.sequence = column(11, 15, "<u4").astype(np.uint32)
    result.log_time = column(15, 23, "<u8").astype(np.int64)
    result.publish_time = column(23, 31, "<u8").astype(np.int64)
    result.length = column(1, 9, "<u8").astype(np.int64) - 22
    result.offset = np.asarray(positions, dtype=np.int64) + 31


def _read_records(buf, pos: int, end: int, base: int, result: Scan, positions) -> None:
    """The Schema, Channel and Message records in ``buf[pos:end]`` (a chunk's records); message
    records are only located (``positions``, offset by ``base``)."""
    append = positions.append
    unpack_record = _RECORD.unpack_from
    while pos + 9 <= end:
        opcode, n = unpack_record(buf, pos)
        if opcode == OP_MESSAGE:
            if n < 22:
                raise ValueError("message record too short")
            append(base + pos)
        elif opcode == OP_SCHEMA:
            record = _schema(buf, pos + 9)
            result.schemas[record.id] = record
        elif opcode == OP_CHANNEL:
            record = _channel(buf, pos + 9)
            result.channels[record.id] = record
        pos += 9 + n
    if pos != end:
        raise ValueError("records overrun their chunk")


def merge_scans(scans: list[Scan]) -> Scan:
    """One :class:`Scan` of several files (a split rosbag2 bag), in the given order: buffers
    concatenated, schema and channel ids renumbered per file."""
    if len(scans) == 1:
        return scans[0]
    merged = Scan(path=scans[0].path, buffer=b"".join(bytes(s.buffer) for s in scans),
                  profile=scans[0].profile, library=scans[0].library)
    base = 0
    columns = {name: [] for name in ("channel", "sequence", "log_time", "publish_time",
                                     "offset", "length")}
    for part in scans:
        schema_ids = {}
        for schema in part.schemas.values():
            schema_ids[schema.id] = len(merged.schemas) + 1
            merged.schemas[schema_ids[schema.id]] = SchemaRecord(
                schema_ids[schema.id], schema.name, schema.encoding, schema.data)
        lookup = np.zeros(max(part.channels, default=0) + 1, dtype=np.uint16)
        for channel in part.channels.values():
            new_id = len(merged.channels) + 1
            lookup[channel.id] = new_id
            merged.channels[new_id] = ChannelRecord(new_id, schema_ids.get(channel.schema_id, 0),
                                                    channel.topic, channel.message_encoding,
                                                    dict(channel.metadata))
        columns["channel"].append(lookup[part.channel] if len(part.channel) else part.channel)
        for name in ("sequence", "log_time", "publish_time", "length"):
            columns[name].append(getattr(part, name))
        columns["offset"].append(part.offset + base)
        base += len(part.buffer)
        merged.metadata.extend(part.metadata)
        merged.problems.extend(part.problems)
        merged.chunks += part.chunks
    for name, parts in columns.items():
        setattr(merged, name, np.concatenate(parts))
    merged.complete = all(part.complete for part in scans)
    merged.valid_end = sum(part.valid_end for part in scans)
    return merged


def byte_rows(buffer, offsets: np.ndarray, size: int) -> np.ndarray:
    """``buffer[o:o + size]`` for every o of ``offsets``, as one (len(offsets), size) uint8 array
    (a row gather over a sliding-window view: no per-message Python work)."""
    data = np.frombuffer(buffer, dtype=np.uint8)
    if len(data) < size:
        return np.zeros((0, size), dtype=np.uint8)
    return np.lib.stride_tricks.sliding_window_view(data, size)[offsets]


def is_interactive() -> bool:
    return sys.stderr.isatty()

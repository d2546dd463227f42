"""Write ROS 2 messages to MCAP the way rosbag2's MCAP storage does on ROS 2 Jazzy.

File layout (see docs/RECORDING.md):

* header: profile ``ros2``, library ``vehicle_passenger <version>; mcap-python/<version>``;
* one schema per message type, named ``pkg/msg/Type``, encoding ``ros2msg``, data = the installed
  ``.msg`` text with its dependencies (:mod:`vehicle_passenger.recording.schemas`);
* one channel per topic, message encoding ``cdr``, metadata ``offered_qos_profiles`` (rosbag2
  v9 YAML) and ``topic_type_hash`` (``RIHS01_...``);
* messages: CDR bytes as ``rclpy.serialization.serialize_message`` produces them (or as received
  by a raw subscription); log time and publish time in nanoseconds of simulation time;
* a metadata record ``vehicle_passenger/parameters`` (the model parameters, written first, so a
  crashed recording still has them) and at the end the ``rosbag2`` metadata record (key
  ``serialized_metadata``: the bag's ``metadata.yaml`` text);
* chunks with message indexes, then a summary (schemas, channels, statistics, chunk and
  metadata indexes, summary offsets).

Crash safety: the chunk in progress is closed, flushed and ``fsync``-ed when it holds
``chunk_size`` bytes of messages or when ``chunk_interval`` seconds of wall time have passed
since its first message (checked on every write and by :meth:`RecordingWriter.tick`).  A process
killed at any moment therefore loses at most the chunk in progress; ``recover`` rebuilds a valid
file from the rest.

Errors (unwritable path, disk full, ...) raise :class:`RecordingError` with a one-line reason;
after one, the writer is ``failed`` and every later call raises the same error without touching
the file again.
"""

from __future__ import annotations

import errno
import io
import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

import yaml
from mcap import __version__ as MCAP_VERSION
from mcap.writer import CompressionType, Writer

from vehicle_passenger import __version__ as PACKAGE_VERSION
from vehicle_passenger.interfaces import QosSpec
from vehicle_passenger.outputs import open_exclusive
from vehicle_passenger.recording.qos import offered_qos_profiles_yaml
from vehicle_passenger.recording.schemas import SCHEMA_ENCODING, message_definition, type_hash

PROFILE = "ros2"
LIBRARY = f"vehicle_passenger {PACKAGE_VERSION}; mcap-python/{MCAP_VERSION}"
MESSAGE_ENCODING = "cdr"
ROSBAG2_METADATA_NAME = "rosbag2"
ROSBAG2_METADATA_KEY = "serialized_metadata"
ROSBAG2_METADATA_VERSION = 9
ROS_DISTRO = "jazzy"
#: Name of the metadata record holding the model parameters (values are decimal text, SI units).
PARAMETERS_METADATA_NAME = "vehicle_passenger/parameters"

DEFAULT_CHUNK_SIZE = 1024 * 1024  # bytes
DEFAULT_CHUNK_INTERVAL = 1.0  # s of wall time
#: Bytes a message record takes in a chunk besides its data (opcode, length, fixed fields).
MESSAGE_RECORD_OVERHEAD = 1 + 8 + 2 + 4 + 8 + 8


class RecordingError(OSError):
    """Writing the recording failed (the reason is one line, naming the file)."""


@dataclass(frozen=True)
class TopicInfo:
    """A recorded topic: name, type ``pkg/msg/Type`` and the QoS it was offered with."""

    name: str
    type: str
    qos: QosSpec
    #: ``RIHS01_...``; ``None``: look it up in the installed type description
    type_hash: str | None = None


@dataclass
class WriterStatistics:
    """What has been written so far (counts of messages accepted, bytes durably on disk)."""

    messages: int = 0
    per_topic: dict[str, int] = field(default_factory=dict)
    chunks_synced: int = 0
    bytes_synced: int = 0  # file size after the last fsync, bytes
    first_log_time: int | None = None  # ns
    last_log_time: int | None = None  # ns


def rosbag2_metadata(topics: list[TopicInfo], counts: Mapping[str, int], start_ns: int,
                     end_ns: int, relative_paths: list[str]) -> dict:
    """The ``rosbag2_bagfile_information`` document (metadata version 9) of a recording."""
    total = int(sum(counts.get(t.name, 0) for t in topics))
    duration = max(0, end_ns - start_ns) if total else 0
    start = start_ns if total else 0
    return {"rosbag2_bagfile_information": {
        "version": ROSBAG2_METADATA_VERSION,
        "storage_identifier": "mcap",
        "duration": {"nanoseconds": duration},
        "starting_time": {"nanoseconds_since_epoch": start},
        "message_count": total,
        "topics_with_message_count": [
            {"topic_metadata": {
                "name": t.name,
                "type": t.type,
                "serialization_format": MESSAGE_ENCODING,
                "offered_qos_profiles": yaml.safe_load(offered_qos_profiles_yaml(t.qos)),
                "type_description_hash": (type_hash(t.type) if t.type_hash is None
                                          else t.type_hash),
            },
             "message_count": int(counts.get(t.name, 0))}
            for t in topics],
        "compression_format": "",
        "compression_mode": "",
        "relative_file_paths": list(relative_paths),
        "files": [{"path": p,
                   "starting_time": {"nanoseconds_since_epoch": start},
                   "duration": {"nanoseconds": duration},
                   "message_count": total} for p in relative_paths],
        "custom_data": {},
        "ros_distro": ROS_DISTRO,
    }}


def bag_paths(path: str | Path, bag_dir: bool) -> tuple[Path, Path | None]:
    """(the .mcap file, the bag directory or None).  A bag directory ``D`` holds ``D/D_0.mcap``
    and ``D/metadata.yaml`` (rosbag2's layout)."""
    path = Path(path)
    if not bag_dir:
        return path, None
    return path / f"{path.name}_0.mcap", path


class RecordingWriter:
    """An MCAP file being written: add topics, write messages, close.

    ``chunk_size`` (bytes, > 0) and ``chunk_interval`` (s of wall time, > 0) bound what a crash
    can lose (see the module docstring).  ``compression`` is ``"none"`` (rosbag2's default) or
    ``"zstd"``/``"lz4"`` per chunk.  ``parameters`` (name -> value) are stored in the
    :data:`PARAMETERS_METADATA_NAME` metadata record.  ``bag_dir=True`` writes rosbag2's
    directory layout (``path/`` with ``metadata.yaml`` and ``path/<name>_0.mcap``).
    An existing file is not replaced unless ``force`` (a symlink is replaced itself, never
    followed: :func:`vehicle_passenger.outputs.open_exclusive`).  ``wall_clock`` (s, monotonic)
    is injectable for tests.
    """

    def __init__(self, path: str | Path, *, chunk_size: int = DEFAULT_CHUNK_SIZE,
                 chunk_interval: float = DEFAULT_CHUNK_INTERVAL, compression: str = "none",
                 parameters: Mapping[str, float] | None = None, bag_dir: bool = False,
                 force: bool = False, wall_clock: Callable[[], float] = time.monotonic):
        if not chunk_size > 0:
            raise ValueError(f"chunk_size must be > 0 bytes, got {chunk_size!r}")
        if not chunk_interval > 0:
            raise ValueError(f"chunk_interval must be > 0 s, got {chunk_interval!r}")
        try:
            kind = {"none": CompressionType.NONE, "zstd": CompressionType.ZSTD,
                    "lz4": CompressionType.LZ4}[compression]
        except KeyError:
            raise ValueError(f"compression must be none, zstd or lz4, got {compression!r}") \
                from None
        self.path, self.bag_dir = bag_paths(path, bag_dir)
        self.force = bool(force)
        self.chunk_size = int(chunk_size)
        self.chunk_interval = float(chunk_interval)
        self.statistics = WriterStatistics()
        self.error: str | None = None
        self.closed = False
        self._parameters_written = False
        self._clock = wall_clock
        self._topics: dict[str, tuple[TopicInfo, int]] = {}
        self._schemas: dict[str, int] = {}
        self._chunk_bytes = 0
        self._chunk_started: float | None = None
        self._stream: io.BufferedWriter | None = None
        self._guard("open", self._open, kind, parameters)

    # -- public API ----------------------------------------------------------------------------

    @property
    def failed(self) -> bool:
        return self.error is not None

    @property
    def topics(self) -> list[TopicInfo]:
        return [info for info, _ in self._topics.values()]

    def add_topic(self, name: str, type_name: str, qos: QosSpec) -> None:
        """Register a topic (its schema on first use of the type).  Idempotent per name."""
        if name in self._topics:
            return
        self._check_usable()
        schema_id = self._schemas.get(type_name)
        if schema_id is None:
            definition = message_definition(type_name).encode("utf-8")
            schema_id = self._guard("add schema", self._mcap.register_schema, type_name,
                                    SCHEMA_ENCODING, definition)
            self._schemas[type_name] = schema_id
        metadata = {"offered_qos_profiles": offered_qos_profiles_yaml(qos),
                    "topic_type_hash": type_hash(type_name)}
        channel_id = self._guard("add channel", self._mcap.register_channel, name,
                                 MESSAGE_ENCODING, schema_id, metadata)
        self._topics[name] = (TopicInfo(name, type_name, qos), channel_id)
        self.statistics.per_topic.setdefault(name, 0)

    def write(self, topic: str, data: bytes, log_time: int, publish_time: int | None = None,
              sequence: int = 0) -> None:
        """Add one CDR message; times in ns (``publish_time`` defaults to ``log_time``)."""
        self._check_usable()
        try:
            _, channel_id = self._topics[topic]
        except KeyError:
            raise KeyError(f"topic {topic!r} was not added to the recording") from None
        log_time = int(log_time)
        publish_time = log_time if publish_time is None else int(publish_time)
        if log_time < 0 or publish_time < 0:
            raise ValueError(f"{topic}: MCAP times are >= 0 ns, got log time {log_time}, "
                             f"publish time {publish_time}")
        self._guard("write", self._mcap.add_message, channel_id, log_time, data, publish_time,
                    sequence)
        stats = self.statistics
        stats.messages += 1
        stats.per_topic[topic] += 1
        if stats.first_log_time is None or log_time < stats.first_log_time:
            stats.first_log_time = log_time
        if stats.last_log_time is None or log_time > stats.last_log_time:
            stats.last_log_time = log_time
        if self._chunk_started is None:
            self._chunk_started = self._clock()
        self._chunk_bytes += MESSAGE_RECORD_OVERHEAD + len(data)
        if self._chunk_bytes >= self.chunk_size:
            self.sync()
        else:
            self.tick()

    def add_parameters(self, parameters: Mapping[str, float]) -> None:
        """Write the :data:`PARAMETERS_METADATA_NAME` record now (the recorder does once the
        parameters' owners have answered; an offline writer passes ``parameters`` to the
        constructor instead); synced at once.  A recording holds it at most once."""
        self._check_usable()
        if self._parameters_written:
            raise RecordingError(f"{self.path}: the parameters are already in the recording")
        self.sync()  # the messages so far in their chunk, then the record
        self._guard("write", self._mcap.add_metadata, PARAMETERS_METADATA_NAME,
                    {str(k): repr(float(v)) for k, v in parameters.items()})
        self._parameters_written = True
        self._guard("write", self._flush_and_sync)

    @property
    def parameters_written(self) -> bool:
        return self._parameters_written

    def tick(self) -> bool:
        """Close the chunk in progress if it is older than ``chunk_interval``; True if it did."""
        if (self._chunk_started is not None and not self.failed and not self.closed
                and self._clock() - self._chunk_started >= self.chunk_interval):
            self.sync()
            return True
        return False

    def sync(self) -> None:
        """Close the chunk in progress (if any), flush and fsync the file."""
        self._check_usable()
        had_chunk = self._chunk_started is not None
        self._guard("write", self._flush_and_sync)
        if had_chunk:
            self.statistics.chunks_synced += 1
        self._chunk_bytes = 0
        self._chunk_started = None

    def close(self) -> None:
        """Write the last chunk, the ``rosbag2`` metadata record and the summary; close the file.

        After a failure this only releases the file (what was synced stays recoverable).
        """
        if self.closed:
            return
        self.closed = True
        if self.failed:
            self._release()
            return
        try:
            self._guard("close", self._finish)
        finally:
            self._release()

    def __enter__(self) -> "RecordingWriter":
        return self

    def __exit__(self, *exc) -> None:
        self.close()

    # -- internals ----------------------------------------------------------------------------

    def _open(self, compression: CompressionType, parameters: Mapping[str, float] | None) -> None:
        if self.bag_dir is not None:
            self.bag_dir.mkdir(parents=False, exist_ok=False)
        # Created exclusively under its own name, never through a symlink (outputs.py): a
        # crash leaves a recoverable file where the user looks for it.
        self._stream = open_exclusive(self.path, force=self.force)
        self._mcap = Writer(self._stream, chunk_size=2 ** 62, compression=compression,
                            enable_crcs=True)
        self._mcap.start(profile=PROFILE, library=LIBRARY)
        if parameters:
            self._mcap.add_metadata(PARAMETERS_METADATA_NAME,
                                    {str(k): repr(float(v)) for k, v in parameters.items()})
            self._parameters_written = True
        self._flush_and_sync()
        if self.bag_dir is not None:
            self._write_bag_metadata()

    def _flush_and_sync(self) -> None:
        self._mcap.flush()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        self.statistics.bytes_synced = self._stream.tell()
        self._check_still_named()

    def _check_still_named(self) -> None:
        # Writes to a file whose name was removed (or replaced) still succeed on POSIX, and
        # would vanish with the process: make that an error instead of a silent loss.
        opened = os.fstat(self._stream.fileno())
        try:
            named = os.stat(self.path)
        except FileNotFoundError:
            raise OSError(errno.ENOENT, "the file was removed while recording (what was written "
                          "is lost once the recorder exits)") from None
        if (named.st_dev, named.st_ino) != (opened.st_dev, opened.st_ino):
            raise OSError(errno.EEXIST, "the file was replaced by another while recording")

    def _finish(self) -> None:
        self._mcap.flush()
        stats = self.statistics
        start = stats.first_log_time or 0
        end = stats.last_log_time or 0
        document = rosbag2_metadata(self.topics, stats.per_topic, start, end, [self.path.name])
        self._mcap.add_metadata(ROSBAG2_METADATA_NAME,
                                {ROSBAG2_METADATA_KEY: yaml.safe_dump(document, sort_keys=False)})
        self._mcap.finish()
        self._stream.flush()
        os.fsync(self._stream.fileno())
        stats.bytes_synced = self._stream.tell()
        if self.bag_dir is not None:
            self._write_bag_metadata()

    def _write_bag_metadata(self) -> None:
        stats = self.statistics
        document = rosbag2_metadata(self.topics, stats.per_topic, stats.first_log_time or 0,
                                    stats.last_log_time or 0, [self.path.name])
        target = self.bag_dir / "metadata.yaml"
        temporary = target.with_suffix(".yaml.tmp")
        temporary.write_text(yaml.safe_dump(document, sort_keys=False), encoding="utf-8")
        os.replace(temporary, target)

    def _release(self) -> None:
        stream, self._stream = self._stream, None
        if stream is not None:
            try:
                stream.close()
            except OSError:
                pass  # the error was reported already (a failed flush on a full disk)

    def _check_usable(self) -> None:
        if self.error is not None:
            raise RecordingError(self.error)
        if self.closed:
            raise RecordingError(f"{self.path}: the recording is closed")

    def _guard(self, action: str, function, *args):
        try:
            return function(*args)
        except OSError as exc:
            reason = exc.strerror or str(exc)
            self.error = f"cannot {action} {self.path}: {reason}"
            self.closed = self.closed or action == "close"
            raise RecordingError(self.error) from exc

"""The little CDR (XCDR1, little-endian) this package needs beyond rclpy: the byte layout of a
``sensor_msgs/JointState``, to decode or encode a whole stream of them at once with numpy (the
recordings) or one message at a time with struct (the nodes' 1 kHz streams,
:class:`JointStateCodec`).

Alignment is relative to the end of the 4-byte encapsulation header.  Padding bytes carry no
meaning (Fast CDR leaves them uninitialised), so only the meaningful bytes are compared.
"""

from __future__ import annotations

import struct
from dataclasses import dataclass
from typing import NamedTuple, Sequence

import numpy as np

from vehicle_passenger.messages import stamp_seconds

ENCAPSULATION_LE = b"\x00\x01"


def serialized_stamp_ns(data: bytes) -> int | None:
    """``header.stamp`` (ns) of a serialised (CDR) message that starts with a std_msgs/Header,
    without deserialising it; ``None`` if it is too short, the encapsulation is not plain CDR
    (big- or little-endian) or the stamp is not a valid time (nanosec >= 10^9)."""
    if len(data) < 12 or data[0] != 0 or data[1] not in (0, 1):
        return None
    sec, nanosec = struct.unpack_from("<iI" if data[1] == 1 else ">iI", data, STAMP_OFFSET)
    if nanosec >= 1_000_000_000:
        return None
    return sec * 1_000_000_000 + nanosec


def serialized_stamp(data: bytes) -> float | None:
    """:func:`serialized_stamp_ns` in seconds, ``sec + nanosec / 10^9`` as
    :func:`vehicle_passenger.messages.stamp_to_seconds` reads a stamp (``None`` where it is)."""
    ns = serialized_stamp_ns(data)
    if ns is None:
        return None
    return stamp_seconds(*divmod(ns, 1_000_000_000))


class _Cursor:
    def __init__(self, data: bytes):
        if data[:2] != ENCAPSULATION_LE:
            raise ValueError("not little-endian CDR")
        self.data = data
        self.pos = 4

    def align(self, n: int) -> None:
        self.pos += (-(self.pos - 4)) % n

    def u32(self) -> tuple[int, int]:
        self.align(4)
        start = self.pos
        (value,) = struct.unpack_from("<I", self.data, start)
        self.pos += 4
        return value, start

    def string(self) -> tuple[bytes, tuple[int, int]]:
        n, start = self.u32()
        text = self.data[self.pos:self.pos + n]
        if len(text) != n:
            raise ValueError("string runs past the end of the message")
        self.pos += n
        return text, (start, self.pos)


@dataclass(frozen=True)
class JointStateLayout:
    """Where a JointState's fields are in its CDR bytes (offsets from the start of the bytes).

    ``checked``: byte ranges with meaning besides the stamp and the numbers (string lengths and
    characters, array lengths) — identical in every message of a uniform stream.
    """

    names: tuple[str, ...]
    checked: tuple[tuple[int, int], ...]
    position: int
    velocity: int
    effort: int
    counts: tuple[int, int, int]  # len(position), len(velocity), len(effort)
    size: int  # bytes the message needs


STAMP_OFFSET = 4  # int32 sec, uint32 nanosec (a Header's stamp, first in the message)


def joint_state_layout(data: bytes) -> JointStateLayout:
    """The layout of the JointState message ``data`` (CDR bytes)."""
    c = _Cursor(data)
    c.pos = STAMP_OFFSET + 8
    checked = []
    _, span = c.string()  # header.frame_id
    checked.append(span)
    count, start = c.u32()
    checked.append((start, start + 4))
    names = []
    for _ in range(count):
        text, span = c.string()
        names.append(text.rstrip(b"\x00").decode("utf-8"))
        checked.append(span)
    offsets, counts = [], []
    for _ in range(3):  # position, velocity, effort
        n, start = c.u32()
        checked.append((start, start + 4))
        if n:
            c.align(8)
        offsets.append(c.pos)
        counts.append(n)
        c.pos += 8 * n
    if c.pos > len(data):
        raise ValueError("arrays run past the end of the message")
    return JointStateLayout(tuple(names), tuple(checked), offsets[0], offsets[1], offsets[2],
                            tuple(counts), c.pos)


def encode_joint_states(stamps_ns: np.ndarray, names, positions: np.ndarray,
                        velocities: np.ndarray) -> np.ndarray:
    """CDR bytes of many JointStates at once: one row (uint8) per message.

    ``positions``, ``velocities``: shape (messages, joints).  The template message comes from
    ``rclpy.serialization.serialize_message``; stamps and numbers are filled in with numpy.
    """
    from rclpy.serialization import serialize_message
    from sensor_msgs.msg import JointState

    positions = np.asarray(positions, dtype="<f8")
    velocities = np.asarray(velocities, dtype="<f8")
    n, joints = positions.shape
    template = JointState()
    template.name = list(names)
    template.position = [0.0] * joints
    template.velocity = [0.0] * joints
    data = bytearray(serialize_message(template))
    layout = joint_state_layout(bytes(data))
    size = layout.size
    # Zero the padding so that every message is deterministic.
    clean = bytearray(size)
    clean[:4] = data[:4]
    for a, b in layout.checked:
        clean[a:b] = data[a:b]
    rows = np.tile(np.frombuffer(bytes(clean), dtype=np.uint8), (n, 1))
    stamps_ns = np.asarray(stamps_ns, dtype=np.int64)
    sec = np.floor_divide(stamps_ns, 1_000_000_000)
    stamp = np.empty((n, 2), dtype="<u4")
    stamp[:, 0] = sec.astype("<i4").view("<u4")
    stamp[:, 1] = (stamps_ns - sec * 1_000_000_000).astype("<u4")
    rows[:, STAMP_OFFSET:STAMP_OFFSET + 8] = stamp.view(np.uint8).reshape(n, 8)
    rows[:, layout.position:layout.position + 8 * joints] = (
        np.ascontiguousarray(positions).view(np.uint8).reshape(n, 8 * joints))
    rows[:, layout.velocity:layout.velocity + 8 * joints] = (
        np.ascontiguousarray(velocities).view(np.uint8).reshape(n, 8 * joints))
    return rows


class JointStateSample(NamedTuple):
    """One JointState as the nodes take it: ``header.stamp`` (``sec``, ``nanosec``), the joint
    names, positions and velocities."""

    sec: int
    nanosec: int
    names: Sequence[str]
    position: Sequence[float]
    velocity: Sequence[float]

    @property
    def time(self) -> float:
        """The stamp in seconds (:func:`~vehicle_passenger.messages.stamp_seconds`)."""
        return stamp_seconds(self.sec, self.nanosec)


class JointStateCodec:
    """The CDR bytes of one JointState stream, message by message: ``names`` fixed, one position
    and one velocity per joint, no effort, an empty ``frame_id`` — the layout the nodes
    publish.  rclpy's message (de)serialisation through Python objects is most of a 1 kHz
    node's time; struct on the known layout is a fraction of it (docs/PIPELINE.md,
    Performance).

    :meth:`encode` writes that layout (padding zeroed); :meth:`decode` reads it without building
    a message object, and any other JointState (other names or lengths, an effort, a frame_id,
    big-endian) through ``rclpy.serialization`` in full: every valid message is read.
    """

    def __init__(self, names: Sequence[str]):
        from rclpy.serialization import serialize_message
        from sensor_msgs.msg import JointState

        self.names = tuple(names)
        n = len(self.names)
        template = serialize_message(JointState(name=list(self.names), position=[0.0] * n,
                                                velocity=[0.0] * n))
        layout = joint_state_layout(template)
        clean = bytearray(layout.size)
        clean[:4] = template[:4]
        for a, b in layout.checked:
            clean[a:b] = template[a:b]
        self._template = bytes(clean)
        #: the bytes with meaning besides the stamp and the numbers (lengths, names), by span
        self._fixed = tuple((a, b, self._template[a:b]) for a, b in layout.checked)
        self._size = layout.size
        self._stamp = struct.Struct("<iI")
        self._numbers = struct.Struct(f"<{n}d")
        self._position, self._velocity = layout.position, layout.velocity

    def encode(self, sec: int, nanosec: int, position: Sequence[float],
               velocity: Sequence[float]) -> bytes:
        """The message stamped ``sec``, ``nanosec`` with ``position``, ``velocity`` (one value
        per joint each)."""
        data = bytearray(self._template)
        self._stamp.pack_into(data, STAMP_OFFSET, sec, nanosec)
        self._numbers.pack_into(data, self._position, *position)
        self._numbers.pack_into(data, self._velocity, *velocity)
        return bytes(data)

    def decode(self, data: bytes) -> JointStateSample:
        """The sample of the JointState ``data`` (CDR bytes, as a raw subscription gets them)."""
        if len(data) >= self._size and data[:2] == ENCAPSULATION_LE:
            for a, b, fixed in self._fixed:
                if data[a:b] != fixed:
                    break
            else:
                sec, nanosec = self._stamp.unpack_from(data, STAMP_OFFSET)
                return JointStateSample(sec, nanosec, self.names,
                                        self._numbers.unpack_from(data, self._position),
                                        self._numbers.unpack_from(data, self._velocity))
        from rclpy.serialization import deserialize_message
        from sensor_msgs.msg import JointState

        msg = deserialize_message(data, JointState)
        return JointStateSample(msg.header.stamp.sec, msg.header.stamp.nanosec, msg.name,
                                msg.position, msg.velocity)

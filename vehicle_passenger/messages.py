"""The messages of :mod:`vehicle_passenger.interfaces` to and from the model's values, written
once: stamps, impacts.  Imports message packages only (no rclpy node): the nodes, the recording
reader, the synthetic recordings and the tests share it.
"""

from __future__ import annotations

from dataclasses import dataclass

from builtin_interfaces.msg import Time
from geometry_msgs.msg import Vector3Stamped

from vehicle_passenger.interfaces import WALL_FRAMES, WALLS_BY_FRAME
from vehicle_passenger.model.excitation import orientation_missing, quaternion_pitch
from vehicle_passenger.model.simulate import Impact


def stamp_seconds(sec: int, nanosec: int) -> float:
    """A stamp's ``sec``, ``nanosec`` in seconds (``sec + nanosec / 10^9``, the rule of every
    reader of stamps in the package: nodes, recorder, recording reader)."""
    return sec + nanosec / 1e9


def stamp_to_seconds(stamp) -> float:
    """A ``builtin_interfaces/Time`` in seconds (:func:`stamp_seconds`)."""
    return stamp_seconds(stamp.sec, stamp.nanosec)


def seconds_to_sec_nanosec(t: float) -> tuple[int, int]:
    """``t`` (s) as a stamp's ``(sec, nanosec)``, rounded to the nanosecond."""
    return divmod(round(t * 1e9), 1_000_000_000)


def seconds_to_stamp(t: float) -> Time:
    """``t`` (s) as a ``builtin_interfaces/Time``, rounded to the nanosecond."""
    sec, nanosec = seconds_to_sec_nanosec(t)
    return Time(sec=sec, nanosec=nanosec)


class TimeBase:
    """Stamps as seconds after the whole second of the first stamp seen, and back, in integers
    first: wall-clock stamps (≈ 1.7e9 s, where a float resolves 0.24 µs) keep their nanosecond
    precision.  Simulation stamps (the first in second 0) stay what :func:`stamp_to_seconds`
    gives, bit for bit."""

    def __init__(self) -> None:
        self.reference_sec: int | None = None  #: the whole second of the first stamp

    def seconds(self, stamp) -> float:
        """``stamp`` (``builtin_interfaces/Time``) in seconds after the reference, s."""
        if self.reference_sec is None:
            self.reference_sec = int(stamp.sec)
        return (stamp.sec - self.reference_sec) + stamp.nanosec / 1e9

    def stamp(self, t: float) -> Time:
        """``t`` (s after the reference) as a stamp, rounded to the nanosecond."""
        ns = round(t * 1e9) + (self.reference_sec or 0) * 1_000_000_000
        return Time(sec=ns // 1_000_000_000, nanosec=ns % 1_000_000_000)


@dataclass(frozen=True)
class ImuPitch:
    """What the chassis input takes from a ``sensor_msgs/Imu``: ψ (rad, the pitch about y,
    positive nose-down), ψ̇ (rad/s, angular_velocity.y), and whether the message carries an
    orientation at all (REP-145: ``orientation_covariance[0] = -1`` marks none)."""

    psi: float
    psi_dot: float
    has_orientation: bool


def imu_pitch(msg) -> ImuPitch:
    """ψ, ψ̇ of an Imu message (:func:`~vehicle_passenger.model.excitation.quaternion_pitch`,
    the conversion of the offline monitor)."""
    q = msg.orientation
    missing = bool(orientation_missing(q.x, q.y, q.z, q.w, msg.orientation_covariance[0]))
    return ImuPitch(float(quaternion_pitch(q.x, q.y, q.z, q.w)), float(msg.angular_velocity.y),
                    not missing)


def impact_to_msg(impact, time_base: TimeBase | None = None) -> Vector3Stamped:
    """A ``passenger/impacts`` message of an impact (``time``, ``wall``, ``velocity_before``,
    ``velocity_after``, ``energy``: :class:`~vehicle_passenger.model.simulate.Impact`; its time
    in ``time_base`` when given)."""
    msg = Vector3Stamped()
    msg.header.stamp = (seconds_to_stamp(impact.time) if time_base is None
                        else time_base.stamp(impact.time))
    msg.header.frame_id = WALL_FRAMES[impact.wall]
    msg.vector.x = float(impact.velocity_before)
    msg.vector.y = float(impact.velocity_after)
    msg.vector.z = float(impact.energy)
    return msg


@dataclass(frozen=True)
class ImpactMessage:
    """A ``passenger/impacts`` message read back: time (s), the frame as sent, velocities Θ̇
    just before and after (rad/s), energy (J); ``wall`` is 1 or 2, ``None`` for a frame that
    names neither wall."""

    time: float
    frame: str
    velocity_before: float
    velocity_after: float
    energy: float

    @property
    def wall(self) -> int | None:
        return WALLS_BY_FRAME.get(self.frame)

    def to_impact(self, unknown_wall: int = 0) -> Impact:
        """The model's :class:`Impact` (``unknown_wall`` for a frame naming neither wall)."""
        wall = self.wall
        return Impact(self.time, unknown_wall if wall is None else wall, self.velocity_before,
                      self.velocity_after, self.energy)


def impact_from_msg(msg: Vector3Stamped, time_base: TimeBase | None = None) -> ImpactMessage:
    """The impact of a ``passenger/impacts`` message (its time in ``time_base`` when given)."""
    v = msg.vector
    t = (stamp_to_seconds(msg.header.stamp) if time_base is None
         else time_base.seconds(msg.header.stamp))
    return ImpactMessage(t, msg.header.frame_id, v.x, v.y, v.z)

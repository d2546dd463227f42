"""A recorded chassis (IMU or this package's vehicle/state) run through the passenger and the
vehicle monitor: what ``vehicle-passenger monitor`` does.

**Input.**  A rosbag2 directory (metadata.yaml and .mcap files, as ``ros2 bag record -s mcap``
writes it) or a bare .mcap, read with the scanner of :mod:`vehicle_passenger.recording.scan`.
Either ``sensor_msgs/msg/Imu`` (REP-103 body frame: x forward, y left, z up) or the
``vehicle/state`` JointState of this package.  From an Imu: ψ is the pitch about y of the
orientation quaternion, ``asin(2 (w q_y - q_z q_x))`` (the Z-Y-X Euler pitch), positive
nose-down — the sign of the paper's ψ (Eq. 12: a raised front axle, y1 > 0, gives ψ < 0) — and
ψ̇ is ``angular_velocity.y``.  Stamps are taken relative to the first one in integer
nanoseconds (wall-clock stamps ≈ 1.7e9 s keep their precision).

Rejected samples are counted by kind: ``no_orientation`` (orientation_covariance[0] = -1, the
REP-145 mark of an Imu without orientation, or a zero quaternion), ``non_finite``,
``repeated_stamp``, ``out_of_order``.
"""

from __future__ import annotations

import math
import time as _time
from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from vehicle_passenger.interfaces import CHASSIS_TOPIC, IMU_TOPIC, TOPICS_BY_NAME
from vehicle_passenger.model.excitation import (orientation_missing, quaternion_pitch,
                                                relative_seconds)
from vehicle_passenger.model.parameters import ParameterError, Parameters
from vehicle_passenger.model.streaming import SampleError, StreamingPassenger
from vehicle_passenger.monitoring.vehicle_monitor import (MonitorSettings, MonitorUpdate,
                                                          VehicleMonitor)
from vehicle_passenger.outputs import save_figure

IMU_TYPE = TOPICS_BY_NAME[IMU_TOPIC].type
STATE_TOPIC = CHASSIS_TOPIC
STATE_TYPE = TOPICS_BY_NAME[CHASSIS_TOPIC].type


@dataclass(frozen=True)
class ChassisLog:
    """Chassis samples of a recording: ``t`` s after the first stamp (``reference``: that stamp,
    s, as in the file), ψ rad, ψ̇ rad/s (in stamp order as recorded); ``rejected`` counts by
    kind."""

    path: Path
    topic: str
    type: str
    messages: int
    reference: float
    t: np.ndarray
    psi: np.ndarray
    psi_dot: np.ndarray
    rejected: Counter = field(default_factory=Counter)


def _u32(buf, offsets: np.ndarray) -> np.ndarray:
    rows = np.frombuffer(buf, dtype=np.uint8)
    idx = offsets[:, None] + np.arange(4)
    return rows[idx].copy().view("<u4").ravel()


def _f64(buf, offsets: np.ndarray) -> np.ndarray:
    rows = np.frombuffer(buf, dtype=np.uint8)
    idx = offsets[:, None] + np.arange(8)
    return rows[idx].copy().view("<f8").ravel()


def decode_imu(buf, offsets: np.ndarray):
    """``(sec, nanosec, qx, qy, qz, qw, orientation_covariance[0], angular_velocity.y)`` of the
    little-endian CDR Imu messages starting at ``offsets`` of ``buf``, vectorised.

    Layout after the 4-byte encapsulation header: stamp (int32 sec, uint32 nanosec), frame_id
    (uint32 length including the NUL, characters), then the doubles aligned to 8 relative to
    the end of the header: orientation (x, y, z, w), its 9 covariances, angular_velocity (x, y,
    z), …
    """
    offsets = np.asarray(offsets, dtype=np.int64)
    sec = _u32(buf, offsets + 4).astype(np.int64)
    sec = np.where(sec >= 2 ** 31, sec - 2 ** 32, sec)  # int32
    nanosec = _u32(buf, offsets + 8).astype(np.int64)
    name_length = _u32(buf, offsets + 12).astype(np.int64)
    doubles = offsets + 4 + (-(-(12 + name_length) // 8)) * 8
    q = [_f64(buf, doubles + 8 * k) for k in range(4)]
    covariance0 = _f64(buf, doubles + 32)
    rate_y = _f64(buf, doubles + 32 + 72 + 8)
    return sec, nanosec, q[0], q[1], q[2], q[3], covariance0, rate_y


def _scan_all(path: Path):
    from vehicle_passenger.recording.reader import bag_files
    from vehicle_passenger.recording.scan import merge_scans, scan

    return merge_scans([scan(f) for f in bag_files(path)])


def read_chassis_log(path: str | Path, topic: str | None = None) -> ChassisLog:
    """The chassis samples of the recording at ``path`` from ``topic`` (default: the only Imu
    topic; with none, ``vehicle/state``)."""
    path = Path(path)
    if not path.exists():
        raise ParameterError([("LOG", f"{path}: no such file or directory")])
    result = _scan_all(path)
    types = {}
    for channel in result.channels.values():
        schema = result.schemas.get(channel.schema_id)
        types[channel.topic] = schema.name if schema else ""
    if topic is None:
        imus = sorted(name for name, kind in types.items() if kind == IMU_TYPE)
        if len(imus) > 1:
            raise ParameterError([("--imu-topic", f"the log has several Imu topics "
                                                  f"({', '.join(imus)}): choose one")])
        states = [name for name in types if name.rstrip("/").endswith(STATE_TOPIC)]
        if imus:
            topic = imus[0]
        elif states:
            topic = states[0]
        else:
            raise ParameterError([("LOG", f"{path}: no {IMU_TYPE} topic and no {STATE_TOPIC}")])
    matches = [name for name in types if name == topic or name.lstrip("/") == topic.lstrip("/")]
    if not matches:
        raise ParameterError([("--imu-topic", f"{topic!r} is not in the log (topics: "
                                              f"{', '.join(sorted(types))})")])
    topic = matches[0]
    kind = types[topic]
    ids = [c.id for c in result.channels.values() if c.topic == topic]
    idx = np.nonzero(np.isin(result.channel, ids))[0]
    idx = idx[np.argsort(result.log_time[idx], kind="stable")]
    rejected: Counter = Counter()
    if kind == IMU_TYPE:
        sec, nanosec, qx, qy, qz, qw, cov0, rate = decode_imu(result.buffer, result.offset[idx])
        psi = quaternion_pitch(qx, qy, qz, qw)
        no_orientation = orientation_missing(qx, qy, qz, qw, cov0)
        rejected["no_orientation"] += int(np.count_nonzero(no_orientation))
        keep = ~no_orientation
        sec, nanosec, psi, rate = sec[keep], nanosec[keep], psi[keep], rate[keep]
    elif kind == STATE_TYPE:
        from vehicle_passenger.recording.reader import recording_from_scan

        chassis = recording_from_scan(result).chassis
        ns = np.round(chassis["t"] * 1e9).astype(np.int64)
        sec, nanosec = ns // 1_000_000_000, ns % 1_000_000_000
        psi, rate = chassis["psi"], chassis["dpsi"]
    else:
        raise ParameterError([("--imu-topic", f"{topic!r} carries {kind}, not {IMU_TYPE} or "
                                              f"{STATE_TYPE}")])
    if len(sec) == 0:
        raise ParameterError([("LOG", f"{path}: no usable samples on {topic}")])
    t = relative_seconds(sec, nanosec, int(sec[0]), int(nanosec[0]))
    reference = float(sec[0]) + float(nanosec[0]) * 1e-9
    return ChassisLog(path, topic, kind, int(len(idx)), reference, t, np.asarray(psi, float),
                      np.asarray(rate, float), rejected)


@dataclass(frozen=True)
class MonitorReport:
    """The result of :func:`monitor_log`: the log, the impacts (times relative to the first
    stamp), the monitor's updates and transitions, and the wall time it took (s)."""

    log: ChassisLog
    impacts: list
    updates: list[MonitorUpdate]
    transitions: list
    rejected: Counter
    wall_time: float

    def as_dict(self) -> dict:
        """The ``vehicle-passenger monitor --json`` document (times as stamps in the file)."""
        ref = self.log.reference

        def stamped(d: dict) -> dict:
            return {**d, "time": ref + d["time"]}

        return {"source": {"path": str(self.log.path), "topic": self.log.topic,
                           "type": self.log.type, "messages": self.log.messages,
                           "rejected": dict(self.rejected)},
                "impacts": [stamped(i.as_dict()) for i in self.impacts],
                "excitation": [stamped(u.excitation_dict()) for u in self.updates],
                "stability": [stamped(u.stability_dict()) for u in self.updates],
                "warnings": [stamped(w.as_dict()) for w in self.transitions],
                "wall_time": self.wall_time}


def monitor_log(log: ChassisLog, params: Parameters, settings: MonitorSettings) -> MonitorReport:
    """Run the passenger (:class:`.streaming.StreamingPassenger`, upright at rest at the first
    sample) and the :class:`VehicleMonitor` on the samples of ``log``."""
    tic = _time.perf_counter()
    rejected = Counter(log.rejected)
    t, psi, psi_dot = log.t, log.psi, log.psi_dot
    finite = np.isfinite(t) & np.isfinite(psi) & np.isfinite(psi_dot)
    first = int(np.argmax(finite)) if finite.any() else None
    if first is None:
        raise ParameterError([("LOG", "no finite chassis sample")])
    rejected["non_finite"] += first
    passenger = StreamingPassenger(params, float(t[first]), 0.0, 0.0, float(psi[first]),
                                   float(psi_dot[first]))
    monitor = VehicleMonitor(params, settings)
    monitor.add_sample(float(t[first]), float(psi[first]))
    impacts = []
    for k in range(first + 1, len(t)):
        tk, pk, dk = float(t[k]), float(psi[k]), float(psi_dot[k])
        try:
            new = passenger.step(tk, pk, dk)
        except SampleError as exc:
            rejected[exc.kind] += 1
            continue
        for impact in new:
            impacts.append(impact)
            monitor.add_impact(impact)
        monitor.add_sample(tk, pk)
    return MonitorReport(log, impacts, monitor.updates, monitor.transitions,
                         Counter({k: v for k, v in rejected.items() if v}),
                         _time.perf_counter() - tic)


def summary_text(report: MonitorReport, settings: MonitorSettings) -> str:
    """The summary ``vehicle-passenger monitor`` prints without ``--json``."""
    log = report.log
    lines = [f"{log.path}: {log.messages} {log.type} messages on {log.topic} "
             f"({log.t[-1] - log.t[0]:.3f} s from stamp {log.reference:.9f} s)"]
    if report.rejected:
        lines.append("rejected: " + ", ".join(f"{k} {v}"
                                              for k, v in sorted(report.rejected.items())))
    walls = Counter(i.wall for i in report.impacts)
    lines.append(f"impacts: {len(report.impacts)} (front {walls.get(1, 0)}, rear {walls.get(2, 0)})"
                 + (f", fastest {max(abs(i.velocity_before) for i in report.impacts):.3g} rad/s"
                    if report.impacts else ""))
    periodic = [u for u in report.updates if u.excitation is not None and u.excitation.periodic]
    lines.append(f"updates: {len(report.updates)} every {settings.update_period:g} s, "
                 f"{len(periodic)} periodic")
    if report.updates and report.updates[-1].excitation is not None:
        u = report.updates[-1]
        e = u.excitation
        lines.append(f"last excitation: {e.frequency:.5g} Hz, pitch amplitude {e.amplitude:.5g} "
                     f"rad, offset {e.offset:.5g} rad, fit {e.fit:.4f}")
        lines.append(f"last verdict: {u.stability[1]}")
    for w in report.transitions:
        lines.append(f"  {w.level:5s} t = {log.reference + w.time:.6f} s  [{w.name}] {w.message}")
    lines.append(f"wall time {report.wall_time:.3g} s "
                 f"({(log.t[-1] - log.t[0]) / max(report.wall_time, 1e-9):.1f} × real time)")
    return "\n".join(lines)


def plot_report(report: MonitorReport, settings: MonitorSettings, path: Path) -> None:
    """Pitch and its fit, margin over time with the warning band, impacts: one PNG."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    log = report.log
    fig, axes = plt.subplots(3, 1, figsize=(10, 9), sharex=True)
    ax = axes[0]
    ax.plot(log.t, log.psi, lw=0.6, color="0.3", label="ψ measured")
    for u in report.updates:
        e = u.excitation
        if e is not None and e.periodic:
            tt = np.linspace(u.time - settings.update_period, u.time, 50)
            ax.plot(tt, e.pitch(tt), color="C1", lw=1.2)
    ax.plot([], [], color="C1", label="identified sinusoid (periodic windows)")
    ax.set_ylabel("pitch ψ (rad)")
    ax.legend(loc="upper right")
    ax = axes[1]
    times = np.array([u.time for u in report.updates])
    margins = np.array([u.margin.margin if u.margin is not None and u.margin.margin is not None
                        else math.nan for u in report.updates])
    ax.axhspan(0.0, settings.margin_warning, color="C3", alpha=0.15, label="warning band")
    ax.plot(times, margins, "o-", ms=3, label="margin")
    for u in report.updates:
        if u.stability[0] == 2:
            ax.axvline(u.time, color="C3", alpha=0.3, lw=2)
    ax.set_ylabel("margin (fraction)")
    ax.legend(loc="upper right")
    ax = axes[2]
    for wall, color in ((1, "C0"), (2, "C2")):
        hits = [i for i in report.impacts if i.wall == wall]
        ax.plot([i.time for i in hits], [abs(i.velocity_before) for i in hits], ".", color=color,
                label=f"wall {wall} ({'front' if wall == 1 else 'rear'})")
    ax.axhline(settings.velocity_limit, color="C3", ls="--", label="velocity limit")
    ax.set_ylabel("|Θ̇| before impact (rad/s)")
    ax.set_xlabel(f"time after stamp {log.reference:.3f} s (s)")
    ax.legend(loc="upper right")
    fig.tight_layout()
    # the command's own file in its output folder: replaced on every run (outputs.py)
    save_figure(fig, path, force=True, dpi=110)
    plt.close(fig)

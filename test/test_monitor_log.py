"""`vehicle-passenger monitor` on logs written like `ros2 bag record -s mcap` does (the rosbags
rosbag2 writer), with Imu messages from a synthetic pitch: noise, stamp jitter, dropouts and
wall-clock stamps; and the quaternion -> pitch sign against REP-103."""

from __future__ import annotations

import io
import json
import math
from contextlib import redirect_stdout

import numpy as np
import pytest

from vehicle_passenger.analysis.chassis_log import quaternion_pitch, read_chassis_log
from vehicle_passenger.cli import main
from vehicle_passenger.interfaces import CHASSIS_JOINTS
from vehicle_passenger.model.parameters import Parameters
from vehicle_passenger.model.periodic import find_period1_orbits
from vehicle_passenger.model.simulate import Model
from vehicle_passenger.model.streaming import StreamingVehicle

WALL_CLOCK_NS = 1_734_000_000_123_456_789  # a wall-clock stamp (≈ 1.7e9 s)
DURATION, RATE = 30.0, 200.0


def _typestore():
    from rosbags.typesys import Stores, get_typestore

    return get_typestore(Stores.ROS2_JAZZY)


def _stamp(store, ns: int):
    Time = store.types["builtin_interfaces/msg/Time"]
    return Time(sec=int(ns // 1_000_000_000), nanosec=int(ns % 1_000_000_000))


def _imu(store, ns: int, pitch: float, rate: float, covariance0: float = 0.0):
    t = store.types
    q = t["geometry_msgs/msg/Quaternion"](x=0.0, y=math.sin(pitch / 2), z=0.0,
                                          w=math.cos(pitch / 2))
    zero = t["geometry_msgs/msg/Vector3"](x=0.0, y=0.0, z=0.0)
    cov = np.zeros(9)
    cov[0] = covariance0
    return t["sensor_msgs/msg/Imu"](
        header=t["std_msgs/msg/Header"](stamp=_stamp(store, ns), frame_id="imu_link"),
        orientation=q, orientation_covariance=cov,
        angular_velocity=t["geometry_msgs/msg/Vector3"](x=0.0, y=rate, z=0.0),
        angular_velocity_covariance=np.zeros(9), linear_acceleration=zero,
        linear_acceleration_covariance=np.zeros(9))


def write_imu_bag(path, stamps_ns, pitch, rate, *, topic="/imu/data", bad=()):
    """A rosbag2 directory (metadata.yaml + .mcap) of Imu messages; ``bad``: indices written
    with orientation_covariance[0] = -1 (no orientation, REP-145)."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    store = _typestore()
    kind = "sensor_msgs/msg/Imu"
    with Writer(path, version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection(topic, kind, typestore=store)
        for k, (ns, p, r) in enumerate(zip(stamps_ns, pitch, rate)):
            msg = _imu(store, int(ns), float(p), float(r), -1.0 if k in bad else 0.0)
            writer.write(conn, int(ns), store.serialize_cdr(msg, kind))
    return path


@pytest.fixture(scope="module")
def paper_imu_bag(tmp_path_factory):
    """The paper's vehicle at A = 0.4 m (C3 = 0) seen by an AHRS: 200 Hz with 0.2 ms jitter,
    2 % dropouts, noise (1e-5 rad on the orientation, 1e-4 rad/s on the rate: a fused AHRS
    output; Eq. 13 takes ψ̈ of the interpolated samples, so orientation noise of 1e-4 rad already
    scatters the impact velocities by tenths of a rad/s), wall-clock stamps, one repeated stamp
    and one message without orientation."""
    params = Parameters()
    model = Model.from_parameters(params)
    rng = np.random.default_rng(13)
    t = np.arange(0.0, DURATION, 1.0 / RATE) + rng.normal(0.0, 2e-4, int(DURATION * RATE))
    t = np.sort(t[rng.uniform(size=t.size) > 0.02])
    ns = WALL_CLOCK_NS + np.round(t * 1e9).astype(np.int64)
    ns[101] = ns[100]  # a repeated stamp
    pitch = model.pitch(t) + rng.normal(0.0, 1e-5, t.size)
    rate = model.pitch(t, 1) + rng.normal(0.0, 1e-4, t.size)
    path = write_imu_bag(tmp_path_factory.mktemp("imu") / "drive", ns, pitch, rate, bad={200})
    return path, params, model, t


def run_json(*argv) -> dict:
    out = io.StringIO()
    with redirect_stdout(out):
        assert main(["monitor", *map(str, argv), "--json"]) == 0
    return json.loads(out.getvalue())


def test_quaternion_pitch_sign_against_rep103():
    """REP-103: x forward, y left, z up.  A rotation by β about +y (quaternion (0, sin β/2, 0,
    cos β/2)) turns the nose x = (1, 0, 0) into (cos β, 0, -sin β): positive β is nose-down,
    and quaternion_pitch returns β.  The paper's ψ is positive nose-down too: a raised front
    axle (y1 > 0, the nose goes up) gives ψ < 0 in the chassis model of Eqs. (11)-(12)."""
    for beta in (-0.3, -0.01, 0.02, 0.4):
        x, y, z, w = 0.0, math.sin(beta / 2), 0.0, math.cos(beta / 2)
        # The nose direction by the rotation matrix of the quaternion (its third row, first
        # column is 2(xz - wy)): negative z for positive β.
        nose_z = 2.0 * (x * z - w * y)
        assert nose_z == pytest.approx(-math.sin(beta))
        assert quaternion_pitch(x, y, z, w) == pytest.approx(beta)
        # A yaw about z before it does not change the pitch (Z-Y-X order).
        yaw = 0.7
        qz = (0.0, 0.0, math.sin(yaw / 2), math.cos(yaw / 2))
        qy = (x, y, z, w)
        qw = qz[3] * qy[3] - qz[2] * qy[2]
        qx = -qz[2] * qy[1]
        qyy = qz[3] * qy[1]
        qzz = qz[2] * qy[3]
        assert quaternion_pitch(qx, qyy, qzz, qw) == pytest.approx(beta, abs=1e-12)
    params = Parameters(amplitude=0.0)
    chassis = StreamingVehicle(params, 0.0, (0.0, 0.0, 0.0, 0.0))
    sag = chassis.state[1]  # the static pitch under gravity
    # The softer front springs (K1 < K2) sag more under the weight: the nose goes down and the
    # static ψ is positive.
    assert params.front_stiffness < params.rear_stiffness and sag > 1e-3
    for k in range(1, 3001):  # the front wheel raised by 5 cm, held for 30 s
        state = chassis.step(k * 0.01, 0.05, 0.0, 0.0, 0.0)
    assert state[1] - sag < -1e-3  # nose up: ψ decreases, so ψ = +pitch about y


def test_monitor_json_of_an_imu_bag(paper_imu_bag):
    path, params, model, t = paper_imu_bag
    doc = run_json(path)
    assert list(doc) == ["source", "impacts", "excitation", "stability", "warnings", "wall_time"]
    src = doc["source"]
    assert src["topic"] == "/imu/data" and src["type"] == "sensor_msgs/msg/Imu"
    assert src["messages"] == t.size
    assert src["rejected"] == {"no_orientation": 1, "repeated_stamp": 1}
    assert list(doc["impacts"][0]) == ["time", "wall", "velocity_before", "velocity_after",
                                       "energy"]
    assert list(doc["excitation"][0]) == ["time", "frequency", "amplitude", "offset", "fit",
                                          "periodic"]
    assert list(doc["stability"][0]) == ["time", "classification", "eigenvalues", "margin",
                                         "margin_to"]
    # One entry per second of log time, stamped as in the file (wall clock).
    times = np.array([e["time"] for e in doc["excitation"]])
    assert len(times) == pytest.approx(DURATION - 1, abs=1)
    assert np.allclose(np.diff(times), 1.0, atol=0.02)
    assert times[0] == pytest.approx(WALL_CLOCK_NS / 1e9 + t[0] + 1.0, abs=0.02)
    amp = abs(model.pitch.modes[1].coefficients[0])
    late = [e for e in doc["excitation"] if e["periodic"]]
    assert len(late) >= DURATION - 12  # periodic once the window is full enough
    for e in late:
        assert e["frequency"] == pytest.approx(params.speed / params.wavelength, rel=1e-4)
        assert e["amplitude"] == pytest.approx(amp, rel=1e-3)
        assert e["offset"] == pytest.approx(model.pitch.modes[0].coefficients[0].real, abs=1e-5)
        assert e["fit"] > 0.999
    # The margin is A_cr/A - 1 of the period doubling at A_cr = 0.456635506 m (sweep).
    judged = [s for s in doc["stability"] if s["margin"] is not None]
    assert len(judged) == len(late)
    for s in judged:
        assert s["classification"] == "stable_focus" and s["margin_to"] == "period_doubling"
        assert s["margin"] == pytest.approx(0.456635506 / 0.4 - 1.0, abs=2e-3)
        assert len(s["eigenvalues"]) == 2
    assert doc["warnings"] == []  # margin 0.14 > 0.10: no WARN
    # The streamed passenger, started upright at rest, settles on the predicted stable orbit.
    stable = next(o for o in find_period1_orbits(params) if o.is_stable)
    # The sensor noise, through ψ̈ of the interpolated samples, scatters each impact a little;
    # on average the impacts are those of the orbit.
    front = [i for i in doc["impacts"] if i["wall"] == 1 and i["time"] > times[-1] - 10.0]
    assert len(front) >= 9
    velocity = np.array([i["velocity_before"] for i in front])
    phase = np.array([math.remainder(2 * math.pi * (i["time"] - WALL_CLOCK_NS / 1e9)
                                     - stable.phase_i, 2 * math.pi) for i in front])
    assert abs(velocity.mean() - stable.velocity_before[0]) < 0.01
    assert np.max(np.abs(velocity - stable.velocity_before[0])) < 0.1
    assert abs(phase.mean()) < 3e-3 and np.max(np.abs(phase)) < 0.02


def test_bare_mcap_and_topic_choice(paper_imu_bag, tmp_path):
    path, _, _, _ = paper_imu_bag
    mcap_file = next(path.glob("*.mcap"))
    log = read_chassis_log(mcap_file)
    assert log.topic == "/imu/data" and log.reference == pytest.approx(WALL_CLOCK_NS / 1e9)
    # Relative times computed in integer nanoseconds: exact to the float's resolution at 30 s.
    assert log.t[0] == 0.0 and np.all(np.diff(log.t) >= 0)
    out = io.StringIO()
    err = io.StringIO()
    from contextlib import redirect_stderr

    with redirect_stdout(out), redirect_stderr(err):
        assert main(["monitor", str(mcap_file), "--imu-topic", "/nope"]) == 2
    assert err.getvalue().count("\n") == 1 and "/nope" in err.getvalue()
    with redirect_stdout(out), redirect_stderr(err):
        assert main(["monitor", str(tmp_path / "missing.mcap")]) == 2


def test_summary_and_plot(paper_imu_bag, tmp_path, capsys):
    path, _, _, _ = paper_imu_bag
    assert main(["monitor", str(path), "--out", str(tmp_path / "o"), "--set",
                 "margin_warning=0.2"]) == 0
    text = capsys.readouterr().out
    assert "WARN" in text and "period-doubling" in text  # 0.14 < 0.2
    assert (tmp_path / "o" / "monitor.png").stat().st_size > 10_000
    # --out names a folder: a file there is refused before the work, one line, exit 2
    (tmp_path / "file").write_text("keep me\n")
    assert main(["monitor", str(path), "--out", str(tmp_path / "file")]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "is not a folder" in err
    assert (tmp_path / "file").read_text() == "keep me\n"


def test_vehicle_state_log(tmp_path):
    """This package's own vehicle/state JointState (simulation time) is read as well."""
    from rosbags.rosbag2 import StoragePlugin, Writer

    params = Parameters(seat_damping=100.0)
    model = Model.from_parameters(params)
    store = _typestore()
    kind = "sensor_msgs/msg/JointState"
    t = np.arange(0.0, 14.0, 0.005)
    with Writer(tmp_path / "state", version=9, storage_plugin=StoragePlugin.MCAP) as writer:
        conn = writer.add_connection("/vehicle/state", kind, typestore=store)
        for tk in t:
            ns = int(round(tk * 1e9))
            msg = store.types[kind](
                header=store.types["std_msgs/msg/Header"](stamp=_stamp(store, ns), frame_id=""),
                name=list(CHASSIS_JOINTS),
                position=np.array([0.0, model.pitch(tk)]),
                velocity=np.array([0.0, model.pitch(tk, 1)]), effort=np.zeros(0))
            writer.write(conn, ns, store.serialize_cdr(msg, kind))
    doc = run_json(tmp_path / "state", "--set", "seat_damping=100")
    assert doc["source"]["topic"] == "/vehicle/state" and doc["source"]["rejected"] == {}
    last = doc["stability"][-1]
    assert last["margin_to"] == "period_doubling"
    assert last["margin"] == pytest.approx(0.556611188 / 0.4 - 1.0, abs=1e-5)


def test_monitor_settings_are_the_stability_nodes_parameters(paper_imu_bag, tmp_path):
    """``monitor --set`` reads the stability node's parameter specs: a value outside a spec's
    range is one error line (exit 2), a good one applies (a shorter window identifies
    earlier), and the defaults are the specs' defaults."""
    from contextlib import redirect_stderr

    from vehicle_passenger.monitoring.vehicle_monitor import MonitorSettings
    from vehicle_passenger.nodes.parameters import (MONITOR_PARAMETERS, NODE_SPECS_BY_NAME,
                                                    monitor_settings)

    path = paper_imu_bag[0]
    err = io.StringIO()
    with redirect_stdout(io.StringIO()), redirect_stderr(err):
        assert main(["monitor", str(path), "--set", "periodic_fit=1.5", "--json"]) == 2
    assert "periodic_fit" in err.getvalue() and "1.5" in err.getvalue()
    default = run_json(path)
    short = run_json(path, "--set", "window=4", "--set", "update_period=2")
    first = [e["time"] for e in default["excitation"] if e["frequency"] is not None][0]
    first_short = [e["time"] for e in short["excitation"] if e["frequency"] is not None][0]
    assert first_short < first and len(short["excitation"]) < len(default["excitation"])
    assert set(MONITOR_PARAMETERS) == set(MonitorSettings.names())
    assert monitor_settings({}) == MonitorSettings(
        **{n: NODE_SPECS_BY_NAME[n].default for n in MONITOR_PARAMETERS})


def test_time_base_keeps_wall_clock_nanoseconds():
    """The nodes' IMU stamps: seconds after the first one's whole second and back are exact to
    the nanosecond at ≈ 1.7e9 s (seconds since the epoch as a float are not); simulation stamps
    (second 0) read as stamp_to_seconds reads them, bit for bit."""
    from builtin_interfaces.msg import Time

    from vehicle_passenger.messages import TimeBase, seconds_to_stamp, stamp_to_seconds

    rng = np.random.default_rng(5)
    ns = WALL_CLOCK_NS + np.sort(rng.integers(0, 10 ** 13, 2000))  # up to 10^4 s later
    stamps = [Time(sec=int(v // 10 ** 9), nanosec=int(v % 10 ** 9)) for v in ns]
    base = TimeBase()
    for stamp in stamps:
        back = base.stamp(base.seconds(stamp))
        assert (back.sec, back.nanosec) == (stamp.sec, stamp.nanosec)
    assert base.reference_sec == WALL_CLOCK_NS // 10 ** 9
    naive = [seconds_to_stamp(stamp_to_seconds(s)) for s in stamps]
    assert any((a.sec, a.nanosec) != (s.sec, s.nanosec) for a, s in zip(naive, stamps))
    sim = TimeBase()
    for t in (0.0, 0.001, 1.5, 12.345678901):
        stamp = seconds_to_stamp(t)
        assert sim.seconds(stamp) == stamp_to_seconds(stamp)
        assert sim.stamp(sim.seconds(stamp)) == stamp


def test_road_parameter_builds_the_road():
    """The terrain node's ``road``: the sinusoid of Eq. (3) or an ISO 8608 road of the class
    and seed (the same harmonics as model/roads.py gives)."""
    from vehicle_passenger.model.parameters import ParameterError
    from vehicle_passenger.model.roads import iso8608_terrain, road_terrain
    from vehicle_passenger.model.terrain import Terrain
    from vehicle_passenger.nodes.parameters import NODE_SPECS_BY_NAME

    params = Parameters()
    assert road_terrain(params) == Terrain.from_parameters(params)
    iso = road_terrain(params, "iso8608", "D", 7)
    assert iso == iso8608_terrain("D", params.speed, params.half_wheelbase, 7)
    assert iso != road_terrain(params, "iso8608", "D", 8)
    with pytest.raises(ParameterError, match="road"):
        road_terrain(params, "cobbles")
    assert NODE_SPECS_BY_NAME["road"].check("cobbles") is not None
    assert NODE_SPECS_BY_NAME["road_class"].check("H") is None

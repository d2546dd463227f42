"""vehicle_passenger.monitoring: input gates, impact limits, stability verdicts, orbit tracking,
orbit prediction (no ROS)."""

from __future__ import annotations

import math
from collections import deque

import pytest

from vehicle_passenger import interfaces
from vehicle_passenger.model.parameters import make_parameters
from vehicle_passenger.model.periodic import find_period1_orbits
from vehicle_passenger.model.simulate import Impact, simulate
from vehicle_passenger.monitoring import (ACK_REJECTIONS, ERROR, IMPACT_REJECTIONS, OK, WARN,
                                          AckGate, ImpactGate, ImpactPeaks, OrbitMonitor,
                                          SampleGate, impact_limit_verdict, impact_phase,
                                          wrap_angle)

NAMES = ("a", "b")


def test_gate_rejects_and_counts():
    gate = SampleGate(NAMES, gap_factor=1.5)
    assert gate.check(0.0, NAMES, [0, 0], [0, 0]).accepted
    assert gate.check(0.001, NAMES, [0, 0], [0, 0]).accepted
    assert gate.check(0.001, NAMES, [1, 1], [0, 0]).problem == "repeated_stamp"
    assert gate.check(0.0005, NAMES, [1, 1], [0, 0]).problem == "out_of_order_stamp"
    assert gate.check(0.002, NAMES, [math.nan, 1], [0, 0]).problem == "non_finite"
    assert gate.check(0.002, NAMES, [1, 1], [0, -math.inf]).problem == "non_finite"
    assert gate.check(math.inf, NAMES, [1, 1], [0, 0]).problem == "non_finite"
    assert gate.check(0.002, ("b", "a"), [1, 1], [0, 0]).problem == "wrong_names"
    assert gate.check(0.002, (), [], []).problem == "wrong_length"
    assert gate.check(0.002, NAMES, [1, 1, 1], [0, 0]).problem == "wrong_length"
    assert gate.last_time == 0.001 and gate.rejected == 8
    assert gate.check(0.002, NAMES, [0, 0], [0, 0]).accepted
    assert gate.counts["gap"] == 0
    assert gate.check(0.004, NAMES, [0, 0], [0, 0]).accepted  # accepted, but a gap
    assert gate.counts["gap"] == 1 and gate.accepted == 4
    level, message, values = gate.verdict("road")
    assert level == WARN and "8 bad road samples ignored" in message and "1 gaps" in message
    assert values["repeated_stamp"] == 1 and values["non_finite"] == 3


def test_gate_tells_overflowing_finite_values_from_non_finite_ones():
    """The finiteness check sums first: finite values whose sum overflows are still finite,
    an inf and a NaN that would cancel in no sum are not."""
    gate = SampleGate(NAMES)
    big = 1.7e308
    assert gate.check(0.0, NAMES, [big, big], [big, big]).accepted
    assert gate.check(0.001, NAMES, [big, -big], [-big, -big]).accepted
    assert gate.check(0.002, NAMES, [math.inf, -math.inf], [0, 0]).problem == "non_finite"
    assert gate.check(0.002, NAMES, [big, big], [math.nan, 0]).problem == "non_finite"
    assert gate.check(-math.inf, NAMES, [0, 0], [0, 0]).problem == "non_finite"
    assert gate.accepted == 2 and gate.counts["non_finite"] == 3


def test_gates_say_when_their_status_changed():
    """``changed``: a count moved (a rejection, a gap), so the node refreshes its ``input``
    status exactly then; a regular input changes nothing."""
    gate = SampleGate(NAMES, gap_factor=1.5)
    assert [gate.check(t, NAMES, [0, 0], [0, 0]).changed for t in (0.0, 0.001, 0.002)] == [
        False, False, False]
    repeated = gate.check(0.002, NAMES, [0, 0], [0, 0])
    assert (repeated.accepted, repeated.problem, repeated.changed) == (
        False, "repeated_stamp", True)
    gap = gate.check(0.005, NAMES, [0, 0], [0, 0])
    assert gap.accepted and gap.changed and gate.counts["gap"] == 1
    accepted = gate.accepted
    model = gate.refuse()  # the model refused a sample the gate accepted
    assert (model.accepted, model.changed, gate.counts["model_error"]) == (False, True, 1)
    assert gate.accepted == accepted - 1  # accepted = the samples the node output
    assert gate.rejected == 2 and "1 model_error" in gate.verdict("road")[1]

    impacts = ImpactGate()
    assert not impacts.check(1.0, 1, 2.0, -1.6, 5.0).changed
    assert impacts.check(1.0, 1, 2.0, -1.6, 5.0).changed

    acks = AckGate(1000.0)
    first = acks.check(0.001, 10)
    assert (first.accepted, first.index, first.changed) == (True, 1, False)
    again = acks.check(0.001, 10)
    assert (again.accepted, again.index, again.changed) == (False, None, True)


def test_impact_limit_verdict_takes_any_iterable():
    """A generator is read once: both maxima and the count come from the same impacts (the
    velocity maximum used to exhaust it, leaving no impacts for the energy maximum)."""
    impacts = [Impact(1.0, 1, 4.0, -3.2, 50.0), Impact(2.0, 2, -6.0, 4.8, 180.0)]
    from_list = impact_limit_verdict(impacts, 5.0, 100.0)
    from_generator = impact_limit_verdict((i for i in impacts), 5.0, 100.0)
    assert from_generator == from_list
    level, message, values = from_generator
    assert level == ERROR and values["impacts"] == 2 and values["max_energy"] == 180.0
    assert "rear wall at 6 rad/s" in message and "dissipated 180 J" in message
    assert impact_limit_verdict(iter(()), 5.0, 100.0)[:2] == (OK, "no impacts yet")


def test_gate_verdicts_ok_and_gap_only():
    gate = SampleGate(NAMES)
    for k in range(5):
        gate.check(k * 0.01, NAMES, [0, 0], [0, 0])
    assert gate.verdict("road")[0] == OK
    gate.check(0.1, NAMES, [0, 0], [0, 0])
    level, message, _ = gate.verdict("road")
    assert level == WARN and "gaps" in message


def test_impact_limits():
    peaks = ImpactPeaks()
    assert peaks.verdict(5.0, 100.0)[0] == OK
    peaks.add(Impact(1.0, 1, 4.0, -3.2, 50.0))
    assert peaks.verdict(5.0, 100.0)[0] == OK
    peaks.add(Impact(2.0, 2, -6.0, 4.8, 80.0))
    level, message, values = peaks.verdict(5.0, 100.0)
    assert level == ERROR and "rear wall at 6 rad/s" in message and "injury" in message
    assert values["max_velocity"] == 6.0 and values["impacts"] == 2
    peaks.add(Impact(3.0, 1, 1.0, -0.8, 150.0))
    level, message, _ = peaks.verdict(10.0, 100.0)
    assert level == ERROR and "150 J" in message and "front wall" in message


def _stable(orbits):
    """The stable one of the period-1 orbits (the paper's parameters have one)."""
    (orbit,) = [o for o in orbits if o.is_stable]
    return orbit


class _Orbit:
    def __init__(self, eigenvalues, stable=True, periods=1):
        self.eigenvalues = eigenvalues
        self.is_stable = stable
        self.periods = periods
        self.impact_energy = (1.0, 1.0)
        self.classification = "test"
        self.velocity_i = -5.0
        self.phase_i = 1.0


def test_wrap_and_phase():
    assert wrap_angle(2 * math.pi + 0.1) == pytest.approx(0.1)
    assert wrap_angle(-0.1) == pytest.approx(-0.1)
    assert wrap_angle(math.pi) == pytest.approx(math.pi)
    assert impact_phase(1.25, 2 * math.pi) == pytest.approx(0.5 * math.pi)


def _monitor(orbit, omega, **kw):
    return OrbitMonitor(omega=omega, periods=orbit.periods, predicted_phase=orbit.phase_i,
                        predicted_velocity=orbit.velocity_i, t_start=0.0, **kw)


def test_simulated_impacts_follow_the_predicted_stable_orbit():
    """Independent route: the event-driven simulation settles on the orbit of Eq. (32)."""
    params = make_parameters(amplitude=0.4)
    orbit = _stable(find_period1_orbits(params))
    monitor = _monitor(orbit, params.omega, settle_time=30.0, window=4)
    for impact in simulate(params, 0.0, 0.0, 0.0, 60.0).impacts:
        monitor.add(impact.time, impact.wall, impact.velocity_after)
    level, message, values = monitor.verdict()
    assert level == OK and "follow the predicted orbit" in message, message
    assert values["front_impacts_in_window"] >= 3


def test_period_two_motion_does_not_follow_the_orbit():
    """Past the period doubling the motion alternates; compared with the (unstable) period-1
    orbit it is flagged."""
    params = make_parameters(amplitude=0.47)
    unstable = [o for o in find_period1_orbits(params) if o.classification ==
                "saddle_second_kind"][0]
    monitor = _monitor(unstable, params.omega, settle_time=30.0, window=4)
    for impact in simulate(params, 0.0, 0.0, 0.0, 60.0).impacts:
        monitor.add(impact.time, impact.wall, impact.velocity_after)
    level, message, _ = monitor.verdict()
    assert level == WARN and "do not follow" in message


def test_monitor_settling_and_missing_impacts():
    orbit = _Orbit((0j, 0j))
    monitor = _monitor(orbit, 2 * math.pi, settle_time=5.0, window=2)
    monitor.advance(3.0)
    assert "settling" in monitor.verdict()[1]
    monitor.advance(20.0)
    level, message, _ = monitor.verdict()
    assert level == WARN and "no front-wall impact" in message
    none = OrbitMonitor(2 * math.pi, 1, None, None, 0.0)
    assert none.verdict()[0] == OK


def test_gap_detector_finds_a_gap_from_the_first_interval():
    from vehicle_passenger.monitoring import Gap, GapDetector

    detector = GapDetector("road")
    stamps = [k / 1000 for k in range(5)] + [0.010, 0.011, 0.011, 0.0105, 0.012]
    found = [g for g in (detector.step(t) for t in stamps) if g is not None]
    # 0.004 -> 0.010 at 1 ms: 5 samples (0.005 ... 0.009) are missing; the repeated and the
    # backwards stamp are ignored and do not end a gap.
    assert found == [Gap("road", 0.004, 0.010, 5, 0.001)]
    assert detector.gaps == 1 and detector.missing == 5 and detector.last_time == 0.012
    assert "between 0.004000 s and 0.010000 s (5 missing)" in found[0].describe()
    # A step just inside gap_factor × the nominal interval is not a gap; just outside, it is.
    detector = GapDetector("road", gap_factor=1.5)
    assert [detector.step(t) for t in (0.0, 0.002, 0.0049)] == [None, None, None]
    assert detector.step(0.0080001) is not None


def test_sample_gate_counts_the_gaps_of_its_detector_and_names_its_first_stamp():
    gate = SampleGate(NAMES, gap_factor=2.0)
    for t in (3.0, 3.001, 3.0025, 3.0031):  # 1.5 ms < 2 × 1 ms: not a gap
        assert gate.check(t, NAMES, [0, 0], [0, 0]).accepted
    assert gate.counts["gap"] == 0 and gate.nominal_interval == pytest.approx(0.001)
    gate.gap_factor = 1.5
    assert gate.stamps.gap_factor == 1.5
    gate.check(3.0051, NAMES, [0, 0], [0, 0])  # 2 ms > 1.5 × 1 ms
    assert gate.counts["gap"] == 1
    level, message, values = gate.verdict("road")
    assert values["first_stamp"] == 3.0
    fresh = SampleGate(NAMES)
    fresh.check(12.5, NAMES, [0, 0], [0, 0])
    level, message, values = fresh.verdict("road")
    assert level == OK and "since t = 12.500000 s" in message


def test_stream_gaps_verdict_names_each_topic_with_its_last_gap():
    from vehicle_passenger.monitoring import StreamGaps

    gaps = StreamGaps(["/a", "/b", "/c"])
    assert gaps.verdict()[0] == OK
    for k in range(10):
        gaps.step("/a", k * 0.001)
        gaps.step("/b", k * 0.01)
        gaps.step("/c", k * 0.001)
    assert gaps.step("/a", 0.5) is not None and gaps.step("/a", 0.501) is None
    assert gaps.step("/a", 0.6) is not None
    assert gaps.step("/b", 0.5) is not None
    level, message, values = gaps.verdict()
    assert level == WARN
    assert "2 gaps in /a (588 samples missing), the last between 0.501000 s and 0.600000 s " \
           "(98 missing)" in message
    assert "1 gap in /b (40 samples missing)" in message and "/c" not in message
    assert values["gaps"] == 3 and values["missing samples"] == 628 and values["gaps /c"] == 0
    gaps.gap_factor = 1000.0
    assert all(d.gap_factor == 1000.0 for d in gaps.detectors.values())


def test_gap_marks_round_trip_exactly_and_reject_bad_values():
    import random

    from vehicle_passenger.monitoring import Gap
    from vehicle_passenger.recording.marks import gap_from_mark_values, gap_mark_values

    rng = random.Random(6)
    for _ in range(2000):
        start_ns = rng.randrange(0, 10**13)
        end_ns = start_ns + rng.randrange(1, 10**11)
        gap = Gap("/vehicle/state", start_ns / 1e9, end_ns / 1e9, rng.randrange(1, 10**6),
                  rng.randrange(1, 10**7) / 1e9)
        assert gap_from_mark_values(dict(gap_mark_values(gap))) == gap
    good = dict(gap_mark_values(Gap("/x", 1.0, 2.0, 999, 0.001)))
    for key, value in (("start", "soon"), ("end", "0.5"), ("missing", "1.5")):
        with pytest.raises(ValueError):
            gap_from_mark_values({**good, key: value})
    with pytest.raises(ValueError, match="without interval"):
        gap_from_mark_values({k: v for k, v in good.items() if k != "interval"})


def test_orbit_monitor_memory_does_not_grow_with_the_run():
    """The monitor keeps only the front-wall impacts of its window (it used to keep up to 4096,
    i.e. grow for 4096 orbit periods); the verdicts are those of a monitor that keeps all."""
    params = make_parameters(amplitude=0.4)
    orbit = _stable(find_period1_orbits(params))
    impacts = simulate(params, 0.0, 0.0, 0.0, 600.0).impacts  # ~600 front-wall impacts
    monitor = _monitor(orbit, params.omega, settle_time=30.0, window=4)
    keep_all = _monitor(orbit, params.omega, settle_time=30.0, window=4,
                        recent=deque(maxlen=None))
    keep_all._forget = lambda: None  # the reference forgets nothing
    longest = 0
    for k, impact in enumerate(impacts):
        for m in (monitor, keep_all):
            m.add(impact.time, impact.wall, impact.velocity_after)
        longest = max(longest, len(monitor.recent))
        if k % 50 == 0:
            assert monitor.verdict() == keep_all.verdict()
    assert len(keep_all.recent) > 500
    # window × N × T = 4 s: at most 4 + 1 front-wall impacts of the period-1 orbit
    assert longest <= monitor.window * monitor.periods + 1
    assert monitor.verdict() == keep_all.verdict()
    assert monitor.verdict()[0] == OK


def test_impact_gate_rejects_and_counts():
    gate = ImpactGate()
    assert gate.verdict(interfaces.IMPACTS_TOPIC)[:2] == (OK, "passenger/impacts messages regular")
    assert gate.check(1.0, 1, 2.0, -1.6, 5.0).accepted
    assert gate.check(1.0, 2, 2.0, -1.6, 5.0).problem == "repeated_stamp"
    assert gate.check(0.5, 2, 2.0, -1.6, 5.0).problem == "out_of_order_stamp"
    assert gate.check(1.5, None, 2.0, -1.6, 5.0).problem == "unknown_wall"
    assert gate.check(1.5, 2, math.nan, -1.6, 5.0).problem == "non_finite"
    assert gate.check(1.5, 2, 2.0, math.inf, 5.0).problem == "non_finite"
    assert gate.check(1.5, 2, 2.0, -1.6, -math.inf).problem == "non_finite"
    assert gate.check(math.inf, 2, 2.0, -1.6, 5.0).problem == "non_finite"
    assert gate.last_time == 1.0 and gate.accepted == 1
    assert gate.check(11.5, 2, -2.0, 1.6, 5.0).accepted  # 10 s without an impact: accepted
    assert gate.check(11.5 + 1e-9, 1, 2.0, -1.6, 5.0).accepted
    level, message, values = gate.verdict(interfaces.IMPACTS_TOPIC)
    assert level == WARN and message.startswith("7 bad passenger/impacts messages ignored (4 "
                                                "non_finite, 1 unknown_wall, 1 repeated_stamp")
    assert values["accepted"] == 3 and values["rejected"] == 7 == gate.rejected
    assert {k: values[k] for k in IMPACT_REJECTIONS} == {
        "non_finite": 4, "unknown_wall": 1, "implausible_value": 0, "repeated_stamp": 1,
        "out_of_order_stamp": 1, "stamp_jump": 0}


def test_ack_gate_accepts_only_published_samples_in_order():
    gate = AckGate(1000.0)
    published = 10  # samples 0..10 published
    assert gate.check(None, published).problem == "malformed"
    assert gate.check(math.nan, published).problem == "malformed"
    assert gate.check(0.0005, published).problem == "off_grid"
    assert gate.check(0.011, published).problem == "unpublished_sample"
    assert gate.check(1e9, published).problem == "unpublished_sample"
    assert gate.check(-0.001, published).problem == "unpublished_sample"
    assert gate.check(0.003, published).index == 3
    assert gate.check(0.003, published).problem == "repeated_stamp"
    assert gate.check(0.002, published).problem == "out_of_order_stamp"
    assert gate.check(0.010, published).index == 10
    assert gate.check(0.011, 11).index == 11  # once published
    assert gate.last_index == 11 and gate.accepted == 3
    level, message, values = gate.verdict(interfaces.PASSENGER_TOPIC)
    assert level == WARN and message.startswith("8 bad passenger/state acknowledgements ignored")
    assert {k: values[k] for k in ACK_REJECTIONS} == {
        "malformed": 2, "off_grid": 1, "unpublished_sample": 3, "repeated_stamp": 1,
        "out_of_order_stamp": 1}


def test_ack_gate_takes_nanosecond_stamps_at_any_rate():
    """Stamps are k / rate rounded to the nanosecond: on the grid at every allowed rate (up to
    10^6 Hz), for large k too."""
    for rate in (1.0, 1000.0, 3.0e5, 1.0e6):
        gate = AckGate(rate)
        for k in (0, 1, 7, 12345, 10**9):
            ns = round(k / rate * 1e9)
            t = ns // 1_000_000_000 + (ns % 1_000_000_000) * 1e-9
            assert gate.check(t, 10**9).index == k, (rate, k)
        assert gate.rejected == 0


def test_monitor_flags_missing_front_wall_impacts():
    """One impact per orbit period, ± 1 over the window: after 10 s without impacts (a gap in
    the stream) the window holds one where the orbit has four — WARN; four periods later the
    window is full again — OK.  (Only an empty window used to be flagged.)"""
    params = make_parameters(amplitude=0.4)
    orbit = _stable(find_period1_orbits(params))
    monitor = _monitor(orbit, params.omega, settle_time=30.0, window=4)
    impacts = simulate(params, 0.0, 0.0, 0.0, 80.0).impacts
    for impact in impacts:
        if impact.time <= 50.0:
            monitor.add(impact.time, impact.wall, impact.velocity_after)
    assert monitor.verdict()[0] == OK
    after = [i for i in impacts if i.time > 60.0]
    first_front = next(k for k, i in enumerate(after) if i.wall == 1)
    for impact in after[:first_front + 1]:
        monitor.add(impact.time, impact.wall, impact.velocity_after)
    level, message, values = monitor.verdict()
    assert level == WARN and "1 front-wall impacts where the orbit has 4" in message, message
    for impact in after[first_front + 1:]:
        if impact.time <= 70.0:
            monitor.add(impact.time, impact.wall, impact.velocity_after)
    assert monitor.verdict()[0] == OK, monitor.verdict()


def test_monitoring_pacing_and_interfaces_need_no_ros():
    """The plain modules the nodes use import no rclpy and no message package."""
    import subprocess
    import sys

    code = ("import sys\n"
            "import vehicle_passenger.interfaces, vehicle_passenger.monitoring\n"
            "import vehicle_passenger.monitoring.vehicle_monitor\n"
            "import vehicle_passenger.monitoring.pacing\n"
            "ros = sorted(m for m in sys.modules if m.split('.')[0] in "
            "('rclpy', 'sensor_msgs', 'geometry_msgs', 'std_msgs', 'diagnostic_msgs'))\n"
            "print(ros)\n")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                            check=True)
    assert result.stdout.strip() == "[]", result.stdout

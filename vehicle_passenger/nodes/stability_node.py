"""stability_node: the vehicle monitor online — the excitation identified from the chassis pitch,
every period-1 orbit of Eq. (13) forced by it, the stability margin, and checks of the observed
impacts.

* Input: the chassis pitch from ``vehicle/state`` (``chassis_input: vehicle_state``) or a
  vehicle's IMU (``chassis_input: imu``, ``sensor_msgs/Imu`` on ``imu/data``, remap it; the
  conversion of the passenger node and the offline monitor, stamps in a
  :class:`~vehicle_passenger.messages.TimeBase`), checked by the passenger node's gate (``chassis
  input``); and ``passenger/impacts`` (:class:`ImpactGate`, ``input``).
* Every ``update_period`` of chassis time the :class:`~vehicle_passenger.monitoring.
  vehicle_monitor.VehicleMonitor` identifies the excitation over the last ``window``, finds the
  orbits and the margin.  The update runs in a timer of its own callback group (or the
  pipeline's tick), never in a sample callback: samples are only appended.
* Published per update: ``stability/excitation``, ``stability/margin`` and, with a period-1
  claim, ``stability/orbits`` (times in the node's time base).
* ``/diagnostics``: ``stability`` (ERROR: the identified excitation has no stable period-1
  orbit; WARN: margin < ``margin_warning``, naming the bifurcation ahead; OK "not periodic: no
  period-1 claim" for a random road), ``orbit tracking`` (WARN: observed front-wall impacts do
  not follow the orbit predicted from the identified excitation after ``settle_time``),
  ``impact limits``, ``input``, ``chassis input``, ``parameters``.
* The node owns no model parameter: it follows only the passenger's (passenger_node); the road
  and the chassis are what the measured pitch says.
"""

from __future__ import annotations

import dataclasses
import math
from collections import deque

# At start, not in the first warm margin update (model.forced.update_margin imports it when
# first needed, so the other nodes never load it): imported there, it held up the chassis
# samples for about 130 ms.
import scipy.optimize  # noqa: F401
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from vehicle_passenger.interfaces import (CHASSIS_INPUTS, CHASSIS_JOINTS, EXCITATION_COLUMNS,
                                          EXCITATION_TOPIC, IMPACTS_TOPIC, IMU_TOPIC,
                                          MARGIN_COLUMNS, MARGIN_KINDS, MARGIN_TOPIC,
                                          ORBIT_COLUMNS, ORBITS_TOPIC)
from vehicle_passenger.messages import (TimeBase, impact_from_msg, imu_pitch, seconds_to_stamp,
                                        stamp_to_seconds)
from vehicle_passenger.model.forced import same_excitation
from vehicle_passenger.monitoring import OK, ImpactGate
from vehicle_passenger.monitoring.orbit import MAX_RECENT, OrbitMonitor
from vehicle_passenger.monitoring.plausibility import chassis_envelope
from vehicle_passenger.monitoring.vehicle_monitor import MonitorUpdate, VehicleMonitor
from vehicle_passenger.nodes.common import (WALL_CLOCK, ModelNode, run_node, topic_publisher,
                                            topic_subscription)
from vehicle_passenger.nodes.parameters import (MONITOR_PARAMETERS, PASSENGER_PARAMETERS,
                                                monitor_settings, node_parameter_names)
from vehicle_passenger.recording.cdr import JointStateCodec

#: Wall-clock period of the update timer, s.
RECOMPUTE_PERIOD = 0.02
#: The orbit tracking settles afresh when the identified excitation moved by more than this
#: (relative: frequency, amplitude, offset / amplitude) between two updates.
SETTLED = 5e-3

_NAN = math.nan


def orbit_row(orbit, shift: float = 0.0) -> list[float]:
    """One ``stability/orbits`` row (ORBIT_COLUMNS) of ``orbit``, its times moved by ``shift``
    s (a forced orbit's model time τ → the node's time base)."""
    (l1, l2), (e1, e2) = orbit.eigenvalues, orbit.impact_energy
    t_i = orbit.t_i + shift
    phase = math.fmod(orbit.omega * t_i, 2.0 * math.pi)
    return [t_i, phase, orbit.velocity_i, orbit.t_j + shift, orbit.velocity_j,
            l1.real, l1.imag, l2.real, l2.imag, 1.0 if orbit.is_stable else 0.0, e1, e2]


def table_message(rows: list[list[float]], row_label: str, columns) -> Float64MultiArray:
    """A Float64MultiArray of ``rows`` (layout.dim[1].label = the columns, comma-separated)."""
    msg = Float64MultiArray()
    cols = len(columns)
    msg.layout.dim = [
        MultiArrayDimension(label=row_label, size=len(rows), stride=cols * len(rows)),
        MultiArrayDimension(label=",".join(columns), size=cols, stride=cols)]
    msg.data = [float(v) for row in rows for v in row]
    return msg


def orbits_message(orbits, shift: float = 0.0) -> Float64MultiArray:
    """The ``stability/orbits`` message of ``orbits`` (one row each, ORBIT_COLUMNS)."""
    return table_message([orbit_row(o, shift) for o in orbits], "orbit", ORBIT_COLUMNS)


def excitation_row(stamp, update: MonitorUpdate) -> list[float]:
    """The ``stability/excitation`` row (EXCITATION_COLUMNS) of ``update`` at ``stamp``."""
    e = update.excitation
    if e is None:
        return [stamp.sec, stamp.nanosec, *[_NAN] * 5, 0.0]
    return [stamp.sec, stamp.nanosec, e.frequency, e.amplitude, e.offset, e.phase, e.fit,
            1.0 if e.periodic else 0.0]


def margin_row(stamp, update: MonitorUpdate) -> list[float]:
    """The ``stability/margin`` row (MARGIN_COLUMNS) of ``update`` at ``stamp``."""
    m, orbits = update.margin, update.orbits
    margin = m.margin if m is not None and m.margin is not None else _NAN
    kind = MARGIN_KINDS.index(m.margin_to) if m is not None and m.margin_to else -1
    searched = m.searched if m is not None else _NAN
    stable = _NAN if orbits is None else (1.0 if orbits.stable is not None else 0.0)
    eig = [_NAN] * 4
    if update.eigenvalues is not None:
        eig = [v for lam in update.eigenvalues[:2] for v in (lam.real, lam.imag)]
    return [stamp.sec, stamp.nanosec, margin, kind, searched, stable, *eig,
            0.0 if orbits is None else len(orbits.orbits)]


class StabilityNode(ModelNode):
    FOLLOWED_PARAMETERS = PASSENGER_PARAMETERS
    NODE_PARAMETERS = node_parameter_names("stability_node")

    def __init__(self, **kwargs):
        super().__init__("stability_node", **kwargs)
        s = self.settings
        self.input_topic = CHASSIS_INPUTS[s["chassis_input"]]
        #: IMU stamps are wall clock: seconds after the first one's whole second
        self.time_base = TimeBase() if self.input_topic == IMU_TOPIC else None
        self.gate = self.input_gate(CHASSIS_JOINTS, chassis_envelope(self.params))
        #: checks the passenger/impacts messages (bad ones touch neither limits nor tracking)
        self.impact_gate = ImpactGate()
        self._configure_gates()
        self.monitor = VehicleMonitor(self.params, monitor_settings(s))
        #: the last update (None before the first)
        self.latest: MonitorUpdate | None = None
        self.tracking = self._tracking(0.0)
        self._tracked_excitation = None  # the excitation of the last update tracked
        self._orbits = topic_publisher(self, ORBITS_TOPIC)
        self._excitation = topic_publisher(self, EXCITATION_TOPIC)
        self._margin = topic_publisher(self, MARGIN_TOPIC)
        self._chassis_codec = JointStateCodec(CHASSIS_JOINTS)
        if self.time_base is None:
            topic_subscription(self, self.input_topic, self._on_chassis, raw=True)
        else:
            topic_subscription(self, self.input_topic, self._on_imu)
        topic_subscription(self, IMPACTS_TOPIC, self._on_impact)
        if self.use_timers:
            self.create_timer(RECOMPUTE_PERIOD, self.update_if_due,
                              callback_group=MutuallyExclusiveCallbackGroup(), clock=WALL_CLOCK)
        self.diagnostics.add("stability", self._stability_verdict)
        self.diagnostics.add("orbit tracking", self.monitor_verdict)
        self.diagnostics.add("impact limits", lambda: self.monitor.impact_verdict())
        self.diagnostics.add("input", lambda: self.impact_gate.verdict(IMPACTS_TOPIC))
        self.diagnostics.add("chassis input", lambda: self.gate.verdict(self.input_topic))

    # -- time ---------------------------------------------------------------------------------
    def _seconds(self, stamp) -> float:
        return stamp_to_seconds(stamp) if self.time_base is None else self.time_base.seconds(stamp)

    def _stamp(self, t: float):
        return seconds_to_stamp(t) if self.time_base is None else self.time_base.stamp(t)

    # -- chassis samples ----------------------------------------------------------------------
    def _on_chassis(self, data: bytes) -> None:
        """One ``vehicle/state`` message (CDR bytes)."""
        chassis = self._chassis_codec.decode(data)
        self._take((chassis.time, chassis.names, chassis.position, chassis.velocity))

    def _on_imu(self, msg) -> None:
        pitch = imu_pitch(msg)
        if not pitch.has_orientation:
            self.gate.reject("no_orientation")
            self.diagnostics.refresh("chassis input")
            return
        self._take((self.time_base.seconds(msg.header.stamp), CHASSIS_JOINTS,
                    (0.0, pitch.psi), (0.0, pitch.psi_dot)))

    def _take(self, sample: tuple) -> None:
        """One chassis sample ``(t, names, position, velocity)``, ``t`` in the node's time
        base."""
        admission = self.gate.check(*sample)
        t = sample[0]
        if admission.resync:  # a new timeline: the window and the tracking start afresh there
            self.monitor.restart()
            self._restart_tracking(t)
            self.get_logger().warning(f"{self.input_topic} resynchronised to a new timeline at "
                                      f"t = {t!r} s: the excitation is identified afresh")
        if admission.accepted:
            self.monitor.append(t, sample[2][1])  # the update runs off this path
            self.tracking.advance(t)
        if admission.changed:
            self.diagnostics.refresh("chassis input")

    def tick(self) -> None:
        super().tick()
        self.update_if_due()

    def update_if_due(self) -> None:
        """Run the monitor's updates that are due (the timer, or the pipeline's tick)."""
        if not self.parameters_known or not self.monitor.pending:
            return
        for update in self.monitor.run_due():
            self._publish(update)
        self.diagnostics.refresh("stability")
        self.diagnostics.refresh("orbit tracking")

    def _publish(self, update: MonitorUpdate) -> None:
        self.latest = update
        stamp = self._stamp(update.time)
        self._excitation.publish(table_message([excitation_row(stamp, update)], "update",
                                               EXCITATION_COLUMNS))
        self._margin.publish(table_message([margin_row(stamp, update)], "update",
                                           MARGIN_COLUMNS))
        if update.orbits is not None:
            self._orbits.publish(orbits_message(update.orbits.orbits,
                                                update.excitation.reference_time))
        self._track(update)

    # -- orbit tracking -----------------------------------------------------------------------
    def _tracking(self, t_start: float, orbit=None, excitation=None) -> OrbitMonitor:
        s = self.settings
        omega = excitation.omega if excitation is not None else 1.0
        phase = velocity = None
        if orbit is not None:
            phase = (omega * (orbit.t_i + excitation.reference_time)) % (2.0 * math.pi)
            velocity = orbit.velocity_i  # Θ̇ just after wall 1
        return OrbitMonitor(omega=omega, periods=orbit.periods if orbit else 1,
                            predicted_phase=phase, predicted_velocity=velocity,
                            t_start=t_start, settle_time=s["settle_time"],
                            window=s["orbit_window"], phase_tolerance=s["phase_tolerance"],
                            velocity_tolerance=s["velocity_tolerance"], now=t_start)

    def _track(self, update: MonitorUpdate) -> None:
        """Compare the impacts with the stable orbit of the identified excitation: its phase
        and frequency follow every update; settling restarts when the orbit appears, vanishes
        or changes its number of periods, or when the excitation moved by more than
        :data:`SETTLED` since the last update (the passenger is in a transient then: a road
        that changed is not a passenger off its orbit)."""
        orbit = update.orbits.stable if update.orbits is not None else None
        old, last = self.tracking, self._tracked_excitation
        fresh = self._tracking(update.time, orbit, update.excitation)
        steady = (last is not None and update.excitation is not None
                  and same_excitation(update.excitation, last, SETTLED))
        if ((old.predicted_phase is None) == (orbit is None) and old.periods == fresh.periods
                and (orbit is None or steady)):
            fresh.t_start, fresh.now, fresh.recent = old.t_start, old.now, old.recent
        else:
            fresh.now, fresh.recent = old.now, old.recent
        self._tracked_excitation = update.excitation
        self.tracking = fresh

    def _restart_tracking(self, t: float) -> None:
        """The tracking starts afresh at ``t`` (a new timeline), against the same orbit."""
        self.tracking = dataclasses.replace(self.tracking, t_start=t, now=t,
                                            recent=deque(maxlen=MAX_RECENT))

    def monitor_verdict(self):
        return self.tracking.verdict()

    # -- observed impacts ---------------------------------------------------------------------
    def _on_impact(self, msg) -> None:
        impact = impact_from_msg(msg, self.time_base)
        admission = self.impact_gate.check(impact.time, impact.wall, impact.velocity_before,
                                           impact.velocity_after, impact.energy)
        if admission.resync:  # a new timeline: the tracking starts afresh there
            self._restart_tracking(impact.time)
            self.get_logger().warning(f"{IMPACTS_TOPIC} resynchronised to a new timeline at "
                                      f"t = {impact.time!r} s: orbit tracking restarted")
        if admission.accepted:
            self.monitor.add_impact(impact.to_impact())
            self.tracking.add(impact.time, impact.wall, impact.velocity_after)
            self.diagnostics.refresh("impact limits")
            self.diagnostics.refresh("orbit tracking")
        if admission.changed:
            self.diagnostics.refresh("input")

    # -- what a run reports -------------------------------------------------------------------
    @property
    def orbits(self) -> tuple:
        """The period-1 orbits of the last update (model time; empty: none, or not periodic)."""
        u = self.latest
        return () if u is None or u.orbits is None else u.orbits.orbits

    def stable_orbit(self) -> dict | None:
        """The stable orbit of the last update as ``period1 --json`` gives it, its times and
        phase in the node's time base (None: no stable orbit)."""
        u = self.latest
        orbit = None if u is None or u.orbits is None else u.orbits.stable
        if orbit is None:
            return None
        row = orbit_row(orbit, u.excitation.reference_time)
        return {**orbit.as_dict(), "t_i": row[0], "phase_i": row[1], "t_j": row[3]}

    def orbit_text(self) -> str:
        """The stable orbit's classification in words (``computing`` before the first
        update)."""
        u = self.latest
        if u is None:
            return "computing"
        if u.excitation is None:
            return "identifying the excitation"
        if not u.excitation.periodic:
            return "not periodic: no period-1 claim"
        stable = u.orbits.stable if u.orbits is not None else None
        return stable.classification if stable is not None else "no stable period-1 orbit"

    # -- verdicts -----------------------------------------------------------------------------
    def _stability_verdict(self):
        update = self.latest
        if update is None:
            waiting = ("" if self.parameters_known else
                       ": " + self.follower.following.verdict()[1])
            return (OK, f"waiting for samples: the excitation is identified once half a "
                        f"window of {self.input_topic} has arrived{waiting}",
                    {"chassis_input": self.settings["chassis_input"]})
        level, message, values = update.stability
        values = {**values, "time": update.time, "computation_ms": update.seconds * 1e3,
                  "chassis_input": self.settings["chassis_input"]}
        return level, message, values

    # -- parameters ---------------------------------------------------------------------------
    def _configure_gates(self) -> None:
        gate, s = self.impact_gate, self.settings
        gate.inertia = self.params.passenger_mass * self.params.bar_length ** 2
        gate.max_gap = s["max_gap"]
        gate.resynchroniser.needed = s["resync_samples"]
        self.configure_gate(self.gate)
        self.gate.envelope = chassis_envelope(self.params)

    def on_parameters_changed(self, model_changed, settings_changed) -> None:
        self._configure_gates()
        if model_changed:
            self.monitor.set_parameters(self.params)
        if set(settings_changed) & set(MONITOR_PARAMETERS):
            self.monitor.set_settings(monitor_settings(self.settings))
        if set(settings_changed) & {"settle_time", "orbit_window", "phase_tolerance",
                                    "velocity_tolerance"}:
            t = self.tracking
            t.settle_time, t.window = self.settings["settle_time"], self.settings["orbit_window"]
            t.phase_tolerance = self.settings["phase_tolerance"]
            t.velocity_tolerance = self.settings["velocity_tolerance"]
        for check in ("stability", "impact limits", "orbit tracking"):
            self.diagnostics.refresh(check)


def main(args=None) -> int:
    return run_node(StabilityNode, args)

"""stability_node: the period-1 impact orbits of the current parameters and their stability,
and online checks of the observed impacts.

* At start a cold multi-start finds every period-1 orbit (Eq. 32) and its eigenvalues (Eq. 35);
  after a parameter change each known orbit is re-solved from its old value (warm start, well
  under a millisecond); a cold search is added whenever no stable orbit survives the warm start.
  Recomputation runs in a timer of its own callback group, never in the impact callback.
* ``stability/orbits`` (transient-local) carries the orbits, one row each.
* ``/diagnostics`` checks: ``stability`` (ERROR: no stable period-1 orbit; WARN: the stable orbit
  is within ``bifurcation_margin`` of a bifurcation, naming which), ``orbit tracking`` (WARN:
  observed front-wall impacts do not follow the predicted orbit after ``settle_time``),
  ``impact limits`` (ERROR: an impact above ``velocity_limit`` or ``energy_limit``), ``input``
  (WARN: bad ``passenger/impacts`` messages — NaN/inf, an unknown wall frame, a repeated or
  earlier stamp — were ignored, counted by kind; :class:`ImpactGate`).
"""

from __future__ import annotations

import time
from collections import deque

import rclpy
from geometry_msgs.msg import Vector3Stamped
from rclpy.callback_groups import MutuallyExclusiveCallbackGroup
from rclpy.executors import ExternalShutdownException
from std_msgs.msg import Float64MultiArray, MultiArrayDimension

from vehicle_passenger import interfaces
from vehicle_passenger.model.monitoring import (OK, ImpactGate, ImpactPeaks, OrbitMonitor,
                                                stability_verdict, stable_orbit)
from vehicle_passenger.model.parameters import PARAMETER_NAMES
from vehicle_passenger.model.periodic import (find_period1_orbits, merge_orbits,
                                              solve_period1)
from vehicle_passenger.model.simulate import Impact
from vehicle_passenger.nodes.common import (IMPACT_QOS, LATCHED_QOS, WALL_CLOCK, ModelNode,
                                            stamp_to_seconds)
from vehicle_passenger.nodes.parameters import node_parameter_names

_WALLS = {frame: wall for wall, frame in interfaces.WALL_FRAMES.items()}
#: Wall-clock period of the recomputation timer, s.
RECOMPUTE_PERIOD = 0.02


def orbit_row(orbit) -> list[float]:
    """One ``stability/orbits`` row in the column order of :data:`interfaces.ORBIT_COLUMNS`."""
    (l1, l2), (e1, e2) = orbit.eigenvalues, orbit.impact_energy
    return [orbit.t_i, orbit.phase_i, orbit.velocity_i, orbit.t_j, orbit.velocity_j,
            l1.real, l1.imag, l2.real, l2.imag, 1.0 if orbit.is_stable else 0.0, e1, e2]


class StabilityNode(ModelNode):
    MODEL_PARAMETERS = PARAMETER_NAMES
    NODE_PARAMETERS = node_parameter_names("stability_node")

    def __init__(self, **kwargs):
        super().__init__("stability_node", **kwargs)
        self.orbits: list = []
        self.computed = 0  # number of (re)computations done
        self.compute_times: deque = deque(maxlen=100)  # wall seconds of the last ones
        self.last_compute = ("none", 0.0)
        self._dirty = True
        self.peaks = ImpactPeaks()
        #: checks the passenger/impacts messages (bad ones touch neither peaks nor monitor)
        self.impact_gate = ImpactGate()
        self.monitor = self._new_monitor(0.0)
        self._orbits = self.create_publisher(Float64MultiArray, "stability/orbits", LATCHED_QOS)
        self.create_subscription(Vector3Stamped, "passenger/impacts", self._on_impact, IMPACT_QOS)
        if self.use_timers:
            self.create_timer(RECOMPUTE_PERIOD, self._recompute_if_needed,
                              callback_group=MutuallyExclusiveCallbackGroup(), clock=WALL_CLOCK)
        self.diagnostics.add("stability", self._stability_verdict)
        self.diagnostics.add("orbit tracking", self.monitor_verdict)
        self.diagnostics.add("impact limits", lambda: self.peaks.verdict(
            self.settings["velocity_limit"], self.settings["energy_limit"]))
        self.diagnostics.add("input", lambda: self.impact_gate.verdict("passenger/impacts"))

    # -- orbits -------------------------------------------------------------------------------
    def _stability_verdict(self):
        if not self.computed:
            return OK, "computing the period-1 orbits", {}
        level, message, values = stability_verdict(self.orbits,
                                                    self.settings["bifurcation_margin"])
        kind, seconds = self.last_compute
        values.update({"last_computation": kind, "computation_ms": seconds * 1e3,
                       "amplitude": self.params.amplitude})
        return level, message, values

    def tick(self) -> None:
        super().tick()
        self._recompute_if_needed()

    def _recompute_if_needed(self) -> None:
        if self._dirty:
            self._dirty = False
            self.recompute()

    def recompute(self) -> None:
        """Find the period-1 orbits of ``self.params`` (warm start from the last ones)."""
        start = time.perf_counter()
        kind = "warm"
        orbits = [o for o in (solve_period1(self.params, old) for old in self.orbits)
                  if o is not None]
        if not orbits or stable_orbit(orbits) is None:
            kind = "cold" if not self.orbits else "warm+cold"
            orbits = merge_orbits(orbits, find_period1_orbits(self.params))
        seconds = time.perf_counter() - start
        self.orbits = orbits
        self.computed += 1
        self.compute_times.append(seconds)
        self.last_compute = (kind, seconds)
        self._publish_orbits()
        self.monitor = self._new_monitor(self.monitor.now if self.computed > 1 else 0.0)
        self.diagnostics.refresh("stability")
        self.diagnostics.refresh("orbit tracking")

    def _publish_orbits(self) -> None:
        msg = Float64MultiArray()
        cols = len(interfaces.ORBIT_COLUMNS)
        msg.layout.dim = [
            MultiArrayDimension(label="orbit", size=len(self.orbits), stride=cols * len(self.orbits)),
            MultiArrayDimension(label=",".join(interfaces.ORBIT_COLUMNS), size=cols, stride=cols)]
        msg.data = [float(v) for o in self.orbits for v in orbit_row(o)]
        self._orbits.publish(msg)

    # -- observed impacts ---------------------------------------------------------------------
    def _new_monitor(self, t_start: float) -> OrbitMonitor:
        orbit = stable_orbit(self.orbits)
        s = self.settings
        return OrbitMonitor(
            omega=self.params.omega, periods=orbit.periods if orbit else 1,
            predicted_phase=orbit.phase_i if orbit else None,
            predicted_velocity=orbit.velocity_i if orbit else None,  # Θ̇ just after wall 1
            t_start=t_start, settle_time=s["settle_time"], window=s["orbit_window"],
            phase_tolerance=s["phase_tolerance"], velocity_tolerance=s["velocity_tolerance"],
            now=t_start)

    def monitor_verdict(self):
        return self.monitor.verdict()

    def _on_impact(self, msg: Vector3Stamped) -> None:
        wall = _WALLS.get(msg.header.frame_id)
        v = msg.vector
        t = stamp_to_seconds(msg.header.stamp)
        if self.impact_gate.check(t, wall, v.x, v.y, v.z) is None:
            impact = Impact(t, wall, v.x, v.y, v.z)
            self.peaks.add(impact)
            self.monitor.add(impact.time, wall, impact.velocity_after)
            self.diagnostics.refresh("impact limits")
            self.diagnostics.refresh("orbit tracking")
        if self.impact_gate.last_problem is not None:
            self.impact_gate.last_problem = None
            self.diagnostics.refresh("input")

    # -- parameters ---------------------------------------------------------------------------
    def on_parameters_changed(self, model_changed, settings_changed) -> None:
        if model_changed:
            self._dirty = True
        elif settings_changed:
            self.monitor = self._new_monitor(self.monitor.now)
        self.diagnostics.refresh("stability")
        self.diagnostics.refresh("impact limits")


def main(args=None):
    rclpy.init(args=args)
    node = None
    try:
        node = StabilityNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()

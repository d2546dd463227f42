"""passenger_node: Eq. (13) between the walls, integrated sample by sample from the chassis
pitch: ``vehicle/state`` (``chassis_input: vehicle_state``, the simulated chassis) or a vehicle's
IMU (``chassis_input: imu``: ``sensor_msgs/Imu`` on ``imu/data``, remap it; ψ = the pitch about
y of the orientation, ψ̇ = angular_velocity.y, :func:`vehicle_passenger.messages.imu_pitch`).
IMU stamps (wall clock) are taken in seconds after the first one's whole second
(:class:`~vehicle_passenger.messages.TimeBase`) and the impacts stamped back exactly.  The
samples are not pre-filtered: ψ̈ of the interpolant amplifies orientation noise (docs/MONITOR.md),
which the impact statistics show; the stability node's fit is not affected.

Between two chassis samples the pitch ψ is the cubic Hermite interpolant of (ψ, ψ̇); the flight
is closed form and impacts are found at their exact sub-sample times
(:class:`vehicle_passenger.model.streaming.StreamingPassenger`).  The passenger starts at
``theta0``, ``theta_dot0`` (default upright at rest) at the first chassis sample's time.
Publishes ``passenger/state`` per accepted sample (same stamp) and one ``passenger/impacts``
message per impact (stamp = the impact time).  The node owns the passenger's parameters
(Eq. 13 needs no other: the chassis comes in as ψ, ψ̇).  Chassis samples outside
:func:`chassis_envelope` or stamped beyond ``max_gap`` are rejected; a new timeline
(``resync_samples``) or a failure of the model (:class:`ModelHealth`: e.g. a non-finite state)
restarts the passenger from ``theta0``, ``theta_dot0`` at the next sample.
"""

from __future__ import annotations

import math

from vehicle_passenger.interfaces import (CHASSIS_INPUTS, CHASSIS_JOINTS, IMPACTS_TOPIC,
                                          IMU_TOPIC, PASSENGER_JOINTS, PASSENGER_TOPIC)
from vehicle_passenger.messages import TimeBase, impact_to_msg, imu_pitch
from vehicle_passenger.model.parameters import ParameterError
from vehicle_passenger.model.streaming import StreamingPassenger
from vehicle_passenger.monitoring import ModelHealth
from vehicle_passenger.monitoring.plausibility import chassis_envelope
from vehicle_passenger.nodes.common import (ModelNode, StatePublisher, run_node,
                                            topic_publisher, topic_subscription, waiting_for)
from vehicle_passenger.nodes.parameters import PASSENGER_PARAMETERS, node_parameter_names
from vehicle_passenger.recording.cdr import JointStateCodec


class PassengerNode(ModelNode):
    MODEL_PARAMETERS = PASSENGER_PARAMETERS
    NODE_PARAMETERS = node_parameter_names("passenger_node")

    def __init__(self, **kwargs):
        super().__init__("passenger_node", **kwargs)
        self.passenger: StreamingPassenger | None = None
        self.impact_count = 0
        s = self.settings
        self.gate = self.input_gate(CHASSIS_JOINTS, chassis_envelope(self.params))
        self.health = ModelHealth("passenger")
        self._state = StatePublisher(self, PASSENGER_TOPIC, PASSENGER_JOINTS)
        self._impacts = topic_publisher(self, IMPACTS_TOPIC)
        self.input_topic = CHASSIS_INPUTS[s["chassis_input"]]
        #: IMU stamps are wall clock: seconds after the first one's whole second
        self.time_base = TimeBase() if self.input_topic == IMU_TOPIC else None
        self._chassis_codec = JointStateCodec(CHASSIS_JOINTS)
        source = (topic_subscription(self, self.input_topic, self._on_imu) if self.time_base
                  else topic_subscription(self, self.input_topic, self._on_chassis, raw=True))
        self.diagnostics.add("input", lambda: self.gate.verdict(
            self.input_topic, waiting_for(source, self.input_topic)))
        self.diagnostics.add("model", self.health.verdict)

    def check_settings(self, params, settings) -> None:
        theta0 = settings["theta0"]
        if not params.rear_wall_angle <= theta0 <= params.front_wall_angle:
            raise ParameterError([("theta0", f"must lie between the walls "
                                   f"[{params.rear_wall_angle:.6g}, "
                                   f"{params.front_wall_angle:.6g}] rad, got {theta0!r}")])

    def _on_imu(self, msg) -> None:
        pitch = imu_pitch(msg)
        if not pitch.has_orientation:
            if self.gate.reject("no_orientation").changed:
                self.diagnostics.refresh("input")
            return
        stamp = msg.header.stamp
        sample = (self.time_base.seconds(stamp), CHASSIS_JOINTS, (0.0, pitch.psi),
                  (0.0, pitch.psi_dot))  # an IMU gives no heave
        self._take(stamp.sec, stamp.nanosec, sample)

    def _on_chassis(self, data: bytes) -> None:
        """One ``vehicle/state`` message (CDR bytes)."""
        chassis = self._chassis_codec.decode(data)
        self._take(chassis.sec, chassis.nanosec,
                   (chassis.time, chassis.names, chassis.position, chassis.velocity))

    def _take(self, sec: int, nanosec: int, sample: tuple) -> None:
        """One chassis sample stamped ``sec``, ``nanosec``: ``sample`` = (t, names, position,
        velocity), ``t`` in the node's time base."""
        position, velocity = sample[2:]

        def step(t: float) -> list:
            psi, psi_dot = position[1], velocity[1]  # the gate checked the lengths
            if self.passenger is None:
                self.passenger = StreamingPassenger(
                    self.params, t, self.settings["theta0"], self.settings["theta_dot0"],
                    psi, psi_dot)
                return []
            impacts = self.passenger.step(t, psi, psi_dot)
            p = self.passenger
            if not (math.isfinite(p.theta) and math.isfinite(p.theta_dot)):
                raise FloatingPointError(f"the passenger state became non-finite: Θ = "
                                         f"{p.theta!r} rad, Θ̇ = {p.theta_dot!r} rad/s")
            self.health.success()
            return impacts

        def publish(impacts: list) -> None:
            for impact in impacts:
                self.impact_count += 1
                self._impacts.publish(impact_to_msg(impact, self.time_base))
            p, psi, psi_dot = self.passenger, position[1], velocity[1]
            self._state.publish(sec, nanosec, (p.theta, p.theta + psi),  # θ = Θ + ψ, Eq. (1)
                                (p.theta_dot, p.theta_dot + psi_dot))

        self.take_sample(self.gate, self.health, sample, "chassis", step, publish, self._reset)

    def _reset(self) -> None:
        """The passenger restarts from ``theta0``, ``theta_dot0`` at the next sample."""
        self.passenger = None

    def on_parameters_changed(self, model_changed, settings_changed) -> None:
        if model_changed and self.passenger is not None:
            self.passenger.set_parameters(self.params)
        self.configure_gate(self.gate)
        self.gate.envelope = chassis_envelope(self.params)


def main(args=None) -> int:
    return run_node(PassengerNode, args)

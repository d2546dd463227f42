"""passenger_node: Eq. (13) between the walls, integrated sample by sample from
``vehicle/state``.

Between two chassis samples the pitch ψ is the cubic Hermite interpolant of (ψ, ψ̇); the flight
is closed form and impacts are found at their exact sub-sample times
(:class:`vehicle_passenger.model.streaming.StreamingPassenger`).  The passenger starts at
``theta0``, ``theta_dot0`` (default upright at rest) at the first chassis sample's time.
Publishes ``passenger/state`` per accepted sample (same stamp) and one ``passenger/impacts``
message per impact (stamp = the impact time).
"""

from __future__ import annotations

import rclpy
from geometry_msgs.msg import Vector3Stamped
from rclpy.executors import ExternalShutdownException
from sensor_msgs.msg import JointState

from vehicle_passenger import interfaces
from vehicle_passenger.model.monitoring import SampleGate
from vehicle_passenger.model.parameters import PARAMETER_NAMES, ParameterError
from vehicle_passenger.model.streaming import SampleError, StreamingPassenger
from vehicle_passenger.nodes.common import (IMPACT_QOS, SAMPLE_QOS, ModelNode, seconds_to_stamp,
                                            stamp_to_seconds)
from vehicle_passenger.nodes.parameters import node_parameter_names


class PassengerNode(ModelNode):
    MODEL_PARAMETERS = PARAMETER_NAMES
    NODE_PARAMETERS = node_parameter_names("passenger_node")

    def __init__(self, **kwargs):
        super().__init__("passenger_node", **kwargs)
        self.passenger: StreamingPassenger | None = None
        self.impact_count = 0
        self.gate = SampleGate(interfaces.CHASSIS_JOINTS, self.settings["gap_factor"])
        self._state = self.create_publisher(JointState, "passenger/state", SAMPLE_QOS)
        self._msg = JointState(name=list(interfaces.PASSENGER_JOINTS))
        self._impacts = self.create_publisher(Vector3Stamped, "passenger/impacts", IMPACT_QOS)
        self.create_subscription(JointState, "vehicle/state", self._on_chassis, SAMPLE_QOS)
        self.diagnostics.add("input", lambda: self.gate.verdict("vehicle/state"))

    def check_settings(self, params, settings) -> None:
        theta0 = settings["theta0"]
        if not params.rear_wall_angle <= theta0 <= params.front_wall_angle:
            raise ParameterError([("theta0", f"must lie between the walls "
                                   f"[{params.rear_wall_angle:.6g}, "
                                   f"{params.front_wall_angle:.6g}] rad, got {theta0!r}")])

    def _on_chassis(self, msg: JointState) -> None:
        t = stamp_to_seconds(msg.header.stamp)
        if self.gate.check(t, msg.name, msg.position, msg.velocity) is None:
            psi, psi_dot = msg.position[1], msg.velocity[1]
            impacts = []
            try:
                if self.passenger is None:
                    self.passenger = StreamingPassenger(
                        self.params, t, self.settings["theta0"], self.settings["theta_dot0"],
                        psi, psi_dot)
                else:
                    impacts = self.passenger.step(t, psi, psi_dot)
            except (SampleError, ValueError, ArithmeticError) as exc:
                self.gate.counts["model_error"] += 1
                self.gate.last_problem = "model_error"
                self.get_logger().warning(f"chassis sample at t = {t!r} s rejected: {exc}")
            else:
                for impact in impacts:
                    self._publish_impact(impact)
                p = self.passenger
                out = self._msg  # reused: publish() serialises at once
                out.position = [p.theta, p.theta + psi]  # θ = Θ + ψ, Eq. (1)
                out.velocity = [p.theta_dot, p.theta_dot + psi_dot]
                out.header.stamp = msg.header.stamp
                self._state.publish(out)
        if self.gate.last_problem is not None:
            self.gate.last_problem = None
            self.diagnostics.refresh("input")

    def _publish_impact(self, impact) -> None:
        self.impact_count += 1
        msg = Vector3Stamped()
        msg.header.stamp = seconds_to_stamp(impact.time)
        msg.header.frame_id = interfaces.WALL_FRAMES[impact.wall]
        msg.vector.x = impact.velocity_before
        msg.vector.y = impact.velocity_after
        msg.vector.z = impact.energy
        self._impacts.publish(msg)

    def on_parameters_changed(self, model_changed, settings_changed) -> None:
        if model_changed and self.passenger is not None:
            self.passenger.set_parameters(self.params)
        self.gate.gap_factor = self.settings["gap_factor"]


def main(args=None):
    rclpy.init(args=args)
    node = None
    try:
        node = PassengerNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()

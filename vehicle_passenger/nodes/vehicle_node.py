"""vehicle_node: the chassis, Eqs. (11)-(12), integrated sample by sample from ``terrain/road``.

The discretisation is exact for the road's cubic Hermite interpolant between samples
(:class:`vehicle_passenger.model.streaming.StreamingVehicle`); the chassis starts on its steady
response to the road at the first sample's time.  One ``vehicle/state`` per accepted road
sample, with the same stamp.
"""

from __future__ import annotations

import rclpy
from rclpy.executors import ExternalShutdownException
from sensor_msgs.msg import JointState

from vehicle_passenger import interfaces
from vehicle_passenger.model.monitoring import SampleGate
from vehicle_passenger.model.streaming import SampleError, StreamingVehicle
from vehicle_passenger.nodes.common import SAMPLE_QOS, ModelNode, stamp_to_seconds
from vehicle_passenger.nodes.parameters import CHASSIS_PARAMETERS, node_parameter_names


class VehicleNode(ModelNode):
    MODEL_PARAMETERS = CHASSIS_PARAMETERS
    NODE_PARAMETERS = node_parameter_names("vehicle_node")

    def __init__(self, *, initial_state=None, **kwargs):
        super().__init__("vehicle_node", **kwargs)
        #: ``(x, ψ, ẋ, ψ̇)`` at the first sample; ``None``: the steady response there.
        self.initial_state = initial_state
        self.vehicle: StreamingVehicle | None = None
        self.gate = SampleGate(interfaces.ROAD_JOINTS, self.settings["gap_factor"])
        self._state = self.create_publisher(JointState, "vehicle/state", SAMPLE_QOS)
        self._msg = JointState(name=list(interfaces.CHASSIS_JOINTS))
        self.create_subscription(JointState, "terrain/road", self._on_road, SAMPLE_QOS)
        self.diagnostics.add("input", lambda: self.gate.verdict("terrain/road"))

    def _on_road(self, msg: JointState) -> None:
        t = stamp_to_seconds(msg.header.stamp)
        rejected = self.gate.check(t, msg.name, msg.position, msg.velocity)
        if rejected is None:
            y = (*msg.position, *msg.velocity)
            try:
                if self.vehicle is None:
                    self.vehicle = StreamingVehicle(self.params, t, y, self.initial_state)
                    state = self.vehicle.state
                else:
                    state = self.vehicle.step(t, *y)
            except (SampleError, ValueError, ArithmeticError) as exc:
                self.gate.counts["model_error"] += 1
                self.gate.last_problem = "model_error"
                self.get_logger().warning(f"road sample at t = {t!r} s rejected: {exc}")
            else:
                out = self._msg  # reused: publish() serialises at once
                x, psi, dx, dpsi = state.tolist()
                out.position = [x, psi]
                out.velocity = [dx, dpsi]
                out.header.stamp = msg.header.stamp
                self._state.publish(out)
        if self.gate.last_problem is not None:
            self.gate.last_problem = None
            self.diagnostics.refresh("input")

    def on_parameters_changed(self, model_changed, settings_changed) -> None:
        if model_changed and self.vehicle is not None:
            self.vehicle.set_parameters(self.params)
        self.gate.gap_factor = self.settings["gap_factor"]


def main(args=None):
    rclpy.init(args=args)
    node = None
    try:
        node = VehicleNode()
        rclpy.spin(node)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.destroy_node()
        rclpy.try_shutdown()

"""vehicle_node: the chassis, Eqs. (11)-(12), integrated sample by sample from ``terrain/road``.

The discretisation is exact for the road's cubic Hermite interpolant between samples
(:class:`vehicle_passenger.model.streaming.StreamingVehicle`); the chassis starts on its steady
response to the road at the first sample's time.  One ``vehicle/state`` per accepted road
sample, with the same stamp.  The node owns the chassis parameters and follows
``passenger_mass`` (the static load) from passenger_node: it subscribes to ``terrain/road`` once
it has it, so that no sample is integrated with a mass the passenger node does not have.  Road
samples outside :data:`ROAD_ENVELOPE` or stamped beyond
``max_gap`` are rejected; a new timeline (``resync_samples``) or a failure of the model
(:class:`ModelHealth`) starts the chassis afresh on its steady response.
"""

from __future__ import annotations

from vehicle_passenger.interfaces import CHASSIS_JOINTS, CHASSIS_TOPIC, ROAD_JOINTS, ROAD_TOPIC
from vehicle_passenger.model.streaming import StreamingVehicle, all_finite
from vehicle_passenger.monitoring import ModelHealth
from vehicle_passenger.monitoring.plausibility import ROAD_ENVELOPE
from vehicle_passenger.nodes.common import (ModelNode, StatePublisher, run_node,
                                            topic_subscription, waiting_for)
from vehicle_passenger.nodes.parameters import CHASSIS_PARAMETERS, node_parameter_names
from vehicle_passenger.recording.cdr import JointStateCodec


class VehicleNode(ModelNode):
    MODEL_PARAMETERS = CHASSIS_PARAMETERS
    FOLLOWED_PARAMETERS = ("passenger_mass",)
    NODE_PARAMETERS = node_parameter_names("vehicle_node")

    def __init__(self, *, initial_state=None, **kwargs):
        super().__init__("vehicle_node", **kwargs)
        #: ``(x, ψ, ẋ, ψ̇)`` at the first sample; ``None``: the steady response there.
        self.initial_state = initial_state
        self.vehicle: StreamingVehicle | None = None
        self.gate = self.input_gate(ROAD_JOINTS, ROAD_ENVELOPE)
        self.health = ModelHealth("chassis")
        self._state = StatePublisher(self, CHASSIS_TOPIC, CHASSIS_JOINTS)
        self._road_codec = JointStateCodec(ROAD_JOINTS)
        self._road = None
        self.diagnostics.add("input", lambda: self.gate.verdict(ROAD_TOPIC, (
            "waiting for its followed parameters" if self._road is None
            else waiting_for(self._road, ROAD_TOPIC))))
        self.diagnostics.add("model", self.health.verdict)
        if self.parameters_known:
            self.on_parameters_known()

    def on_parameters_known(self) -> None:
        if self._road is None:
            self._road = topic_subscription(self, ROAD_TOPIC, self._on_road, raw=True)

    def _on_road(self, data: bytes) -> None:
        """One ``terrain/road`` message (CDR bytes)."""
        road = self._road_codec.decode(data)
        y = (*road.position, *road.velocity)

        def step(t: float) -> list[float]:
            if self.vehicle is None:
                self.vehicle = StreamingVehicle(self.params, t, y, self.initial_state)
                return self.vehicle.state.tolist()
            state = self.vehicle.step(t, *y).tolist()
            if not all_finite(state):
                raise FloatingPointError(f"the chassis state became non-finite: "
                                         f"{self.vehicle.state}")
            self.health.success()
            return state

        def publish(state: list[float]) -> None:
            x, psi, dx, dpsi = state
            self._state.publish(road.sec, road.nanosec, (x, psi), (dx, dpsi))

        sample = (road.time, road.names, road.position, road.velocity)
        self.take_sample(self.gate, self.health, sample, "road", step, publish, self._reset)

    def _reset(self) -> None:
        """The chassis starts afresh (on its steady response) at the next sample."""
        self.vehicle = None

    def on_parameters_changed(self, model_changed, settings_changed) -> None:
        if model_changed and self.vehicle is not None:
            self.vehicle.set_parameters(self.params)
        self.configure_gate(self.gate)


def main(args=None) -> int:
    return run_node(VehicleNode, args)

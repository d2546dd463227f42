"""The node-only ROS parameters (not model parameters), defined once.

Pure data: importing this module does not import rclpy, so the command line (``--set
NAME=VALUE``), the documentation and the nodes all read the same table.  The model's parameters
are in :data:`vehicle_passenger.model.parameters.PARAMETER_SPECS`; this table holds what only the
ROS pipeline needs (sampling, pacing, initial state, monitoring limits).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Mapping

from vehicle_passenger.interfaces import CHASSIS_INPUTS
from vehicle_passenger.model.parameters import (PARAMETER_NAMES, SPECS_BY_NAME, ParameterError,
                                                Parameters, make_parameters,
                                                parameter_table_markdown)
from vehicle_passenger.monitoring import DEFAULT_GAP_FACTOR
from vehicle_passenger.model.roads import ROAD_CLASSES, ROADS
from vehicle_passenger.model.simulate import MAX_SPEED
from vehicle_passenger.monitoring.plausibility import DEFAULT_MAX_GAP, DEFAULT_RESYNC_SAMPLES
from vehicle_passenger.monitoring.vehicle_monitor import MonitorSettings
from vehicle_passenger.recording.writer import DEFAULT_CHUNK_INTERVAL, DEFAULT_CHUNK_SIZE


@dataclass(frozen=True)
class NodeParameterSpec:
    """One node parameter: name, ROS type ("double", "integer", "bool" or "string"), default,
    unit; a string parameter takes one of ``choices``."""

    name: str
    type: str
    default: Any
    unit: str
    description: str
    nodes: tuple[str, ...]
    minimum: float = -math.inf
    maximum: float = math.inf
    exclusive_minimum: bool = False
    #: read-only parameters are fixed at start-up (set them with --params-file / overrides)
    read_only: bool = False
    #: the allowed values of a "string" parameter (empty: any)
    choices: tuple[str, ...] = ()

    def check(self, value: Any) -> str | None:
        """The reason ``value`` is not acceptable, or ``None``."""
        if self.type == "bool":
            return None if isinstance(value, bool) else f"must be true or false, got {value!r}"
        if self.type == "string":
            if not isinstance(value, str):
                return f"must be a string, got {value!r}"
            if self.choices and value not in self.choices:
                return f"must be one of {', '.join(self.choices)}, got {value!r}"
            return None
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            return f"must be a number, got {value!r}"
        if not math.isfinite(value):  # before int(): int(nan) and int(inf) raise
            return f"must be finite, got {value!r}"
        if self.type == "integer" and int(value) != value:
            return f"must be an integer, got {value!r}"
        unit = "" if self.unit in ("", "–") else f" {self.unit}"
        if self.exclusive_minimum and value <= self.minimum:
            return f"must be > {self.minimum:g}{unit}, got {value!r}"
        if value < self.minimum:
            return f"must be >= {self.minimum:g}{unit}, got {value!r}"
        if value > self.maximum:
            return f"must be <= {self.maximum:g}{unit}, got {value!r}"
        return None

    def coerce(self, value: Any) -> Any:
        """``value`` converted to this parameter's ROS type (e.g. ``--set`` floats)."""
        if self.type == "double":
            return float(value)
        if self.type == "integer":
            return int(value)
        if self.type == "string":
            return str(value)
        return bool(value)

    def range_text(self) -> str:
        if self.type == "bool":
            return "true / false"
        if self.type == "string":
            return " / ".join(self.choices) if self.choices else "a path"
        low = ">" if self.exclusive_minimum else "≥"
        fmt = "d" if self.type == "integer" else "g"  # (integers in full: 1073741824)
        if math.isfinite(self.minimum) and math.isfinite(self.maximum):
            opening = "(" if self.exclusive_minimum else "["
            return f"{opening}{self.minimum:{fmt}}, {self.maximum:{fmt}}]"
        if math.isfinite(self.minimum):
            return f"{low} {self.minimum:{fmt}}"
        return "any"


_N = NodeParameterSpec
_INPUT_NODES = ("vehicle_node", "passenger_node")
_CHASSIS_NODES = ("passenger_node", "stability_node")

NODE_PARAMETER_SPECS: tuple[NodeParameterSpec, ...] = (
    _N("sample_rate", "double", 1000.0, "Hz",
       "road samples per second of simulation time; sample k is stamped t = k / sample_rate",
       ("terrain_node",), 0.0, 1e6, exclusive_minimum=True, read_only=True),
    _N("realtime_factor", "double", 1.0, "–",
       "simulation seconds per wall-clock second; 0 = as fast as the graph consumes the samples "
       "(back-pressure: no sample is dropped)", ("terrain_node",), 0.0, 1e4),
    _N("duration", "double", 0.0, "s",
       "simulation time after which the terrain stops publishing (0 = forever)",
       ("terrain_node",), 0.0),
    _N("publish_clock", "bool", False, "",
       "also publish the simulation time on /clock (one message per sample)", ("terrain_node",),
       read_only=True),
    _N("max_samples_ahead", "integer", 200, "samples",
       "back-pressure window: never publish more than this many samples beyond the last "
       "passenger/state stamp seen (applies while passenger/state has a publisher; 0 = off)",
       ("terrain_node",), 0, 900),
    _N("start_subscribers", "integer", 1, "subscribers",
       "a terrain_node that starts by itself (ros2 run) publishes its first sample once "
       "terrain/road has at least this many subscribers and, with realtime_factor 0 and "
       "max_samples_ahead > 0, once passenger/state has a publisher (so the back-pressure is "
       "in place: samples published before discovery completes would be lost), and once every "
       "recorder in the graph has its terrain/road subscription connected; 0 = at once",
       ("terrain_node",), 0, 100, read_only=True),
    _N("road", "string", "sinusoid", "",
       "the road: sinusoid (Eq. 3: amplitude, wavelength) or iso8608 (a random road of "
       "road_class, road_seed; model/roads.py), both driven at speed", ("terrain_node",),
       choices=ROADS),
    _N("road_class", "string", "C", "",
       "ISO 8608 road class (road = iso8608): Gd(n0) = 16e-6 m³ × 4^k for A..H at n0 = 0.1 "
       "cycles/m, w = 2", ("terrain_node",), choices=tuple(ROAD_CLASSES)),
    _N("road_seed", "integer", 0, "–", "seed of the ISO 8608 road's random phases",
       ("terrain_node",), 0, 2 ** 31 - 1),
    _N("chassis_input", "string", "vehicle_state", "",
       "where the chassis pitch ψ, ψ̇ comes from: vehicle_state (vehicle/state, the simulated "
       "chassis) or imu (sensor_msgs/Imu on imu/data: remap it to the IMU driver's topic)",
       _CHASSIS_NODES, read_only=True, choices=tuple(CHASSIS_INPUTS)),
    _N("theta0", "double", 0.0, "rad",
       "initial relative angle Θ(t0) of the passenger (between the walls; 0 = upright)",
       ("passenger_node",), read_only=True),
    _N("theta_dot0", "double", 0.0, "rad/s", "initial relative angular velocity Θ̇(t0)",
       ("passenger_node",), -MAX_SPEED, MAX_SPEED, read_only=True),
    _N("gap_factor", "double", DEFAULT_GAP_FACTOR, "–",
       "an interval between two samples longer than gap_factor × the stream's nominal (first) "
       "interval counts as a gap (the input of vehicle_node, passenger_node and stability_node; "
       "every sample topic the recorder_node records, where each gap is marked in the "
       "recording)",
       (*_INPUT_NODES, "stability_node", "recorder_node"), 1.0, exclusive_minimum=True),
    _N("max_gap", "double", DEFAULT_MAX_GAP, "s",
       "a stamp more than this after the last accepted one is a jump of the timeline, not a "
       "gap: the input is rejected (stamp_jump) unless resync_samples such inputs in a row "
       "start a new timeline", (*_INPUT_NODES, "stability_node"), 0.0, exclusive_minimum=True),
    _N("resync_samples", "integer", DEFAULT_RESYNC_SAMPLES, "samples",
       "this many consecutive inputs rejected for their stamp only (repeated, out of order, a "
       "jump) that are consistent with each other (increasing, steps within max_gap) start a "
       "new timeline: the node accepts the last of them, resets its model state and reports "
       "the resynchronisation on its input check", (*_INPUT_NODES, "stability_node"), 2, 10000),
    _N("velocity_limit", "double", 10.0, "rad/s",
       "ERROR when an impact's |Θ̇| just before exceeds this", ("stability_node",), 0.0,
       exclusive_minimum=True),
    _N("energy_limit", "double", 1000.0, "J",
       "ERROR when an impact dissipates more energy than this", ("stability_node",), 0.0,
       exclusive_minimum=True),
    _N("window", "double", 10.0, "s",
       "chassis time over which the excitation is identified (a sliding window)",
       ("stability_node",), 0.0, exclusive_minimum=True),
    _N("update_period", "double", 1.0, "s",
       "chassis time between two identifications + orbits + margin (run off the sample path)",
       ("stability_node",), 0.0, exclusive_minimum=True),
    _N("margin_warning", "double", 0.10, "–",
       "WARN when the stability margin (the fraction the pitch oscillation may grow before "
       "the stable period-1 orbit is lost) is below this", ("stability_node",), 0.0,
       exclusive_minimum=True),
    _N("periodic_fit", "double", 0.9, "–",
       "least R² of the sinusoid fit for a period-1 claim (below: not periodic)",
       ("stability_node",), 0.0, 1.0, exclusive_minimum=True),
    _N("min_cycles", "double", 3.0, "periods",
       "least number of identified periods in the window for a period-1 claim",
       ("stability_node",), 0.0, exclusive_minimum=True),
    _N("max_growth", "double", 1.0, "–",
       "the margin is searched up to this growth of the pitch oscillation (1 = +100 %)",
       ("stability_node",), 0.0, exclusive_minimum=True),
    _N("settle_time", "double", 10.0, "s",
       "chassis time after the start or a change of the predicted orbit's kind before observed "
       "impacts are compared with the orbit predicted from the identified excitation",
       ("stability_node",), 0.0),
    _N("orbit_window", "integer", 4, "periods",
       "number of recent forcing periods (× the orbit's N) over which observed front-wall "
       "impacts are compared with the prediction", ("stability_node",), 1, 1000),
    _N("phase_tolerance", "double", 0.05, "rad",
       "allowed difference between observed and predicted front-wall impact phase ωt mod 2π",
       ("stability_node",), 0.0, exclusive_minimum=True),
    _N("velocity_tolerance", "double", 0.05, "rad/s",
       "allowed difference between observed and predicted front-wall impact velocity",
       ("stability_node",), 0.0, exclusive_minimum=True),
)
NODE_PARAMETER_NAMES: tuple[str, ...] = tuple(s.name for s in NODE_PARAMETER_SPECS)
NODE_SPECS_BY_NAME: dict[str, NodeParameterSpec] = {s.name: s for s in NODE_PARAMETER_SPECS}

_RECORDER = ("recorder_node",)
#: The recorder_node's own parameters (not ``--set`` names of the command line: ``vehicle-passenger
#: record`` has options for them).  It also declares ``gap_factor`` of the table above; the
#: model parameters it follows from their owners (stored in the recording's metadata).
RECORDER_PARAMETER_SPECS: tuple[NodeParameterSpec, ...] = (
    _N("path", "string", "recording.mcap", "",
       "the .mcap file to write (with bag_dir: the rosbag2 directory to create)", _RECORDER,
       read_only=True),
    _N("chunk_size", "integer", DEFAULT_CHUNK_SIZE, "bytes",
       "close a chunk (flush + fsync) when it holds this many bytes: what a crash can lose",
       _RECORDER, 1024, 1 << 30),
    _N("chunk_interval", "double", DEFAULT_CHUNK_INTERVAL, "s",
       "close a chunk (flush + fsync) at the latest this long (wall time) after its first message",
       _RECORDER, 0.01, 3600.0),
    _N("bag_dir", "bool", False, "",
       "write rosbag2's directory layout (path/metadata.yaml, path/*.mcap)", _RECORDER,
       read_only=True),
    _N("compression", "string", "none", "", "chunk compression (none is rosbag2's default)",
       _RECORDER, read_only=True, choices=("none", "zstd", "lz4")),
    _N("record_clock", "bool", False, "", "also record /clock", _RECORDER, read_only=True),
    _N("diagnostics_period", "double", 1.0, "s",
       "period (wall time) of the recorder's /diagnostics statuses", _RECORDER, 0.01, 3600.0),
)
RECORDER_SPECS_BY_NAME: dict[str, NodeParameterSpec] = {s.name: s
                                                        for s in RECORDER_PARAMETER_SPECS}


#: The stability node's parameters that make its :class:`MonitorSettings` (also the offline
#: ``monitor --set`` names).
MONITOR_PARAMETERS: tuple[str, ...] = MonitorSettings.names()
assert set(MONITOR_PARAMETERS) <= set(NODE_PARAMETER_NAMES)


def monitor_settings(values: Mapping[str, Any]) -> MonitorSettings:
    """The :class:`MonitorSettings` of node parameter ``values`` (by name; a name missing takes
    its spec's default): the stability node's and the offline monitor's one source."""
    return MonitorSettings(**{name: float(values.get(name, NODE_SPECS_BY_NAME[name].default))
                              for name in MONITOR_PARAMETERS})


@dataclass(frozen=True)
class CheckedValues:
    """Model and node parameter values after their one check (:func:`check_values`)."""

    params: Parameters
    #: node parameter values, converted to their ROS types
    settings: dict[str, Any]


def check_values(base: Parameters, values: Mapping[str, Any]) -> CheckedValues:
    """The one check of a mix of model and node parameter values by name.

    Model values replace those of ``base`` (checked by :class:`Parameters`); node values are
    checked against their spec and converted to their ROS type.  Every bad value and unknown
    name is reported in one :class:`ParameterError`.
    """
    model = {n: v for n, v in values.items() if n in SPECS_BY_NAME}
    problems: list[tuple[str, str]] = []
    settings: dict[str, Any] = {}
    for name, value in values.items():
        if name in model:
            continue
        spec = NODE_SPECS_BY_NAME.get(name)
        if spec is None:
            problems.append((name, "unknown parameter"))
        elif (reason := spec.check(value)) is not None:
            problems.append((name, reason))
        else:
            settings[name] = spec.coerce(value)
    params = base
    if model:
        try:
            params = make_parameters(base, **model)
        except ParameterError as exc:
            problems[:0] = exc.problems
    if problems:
        raise ParameterError(problems)
    return CheckedValues(params, settings)


assert not set(PARAMETER_NAMES) & set(NODE_PARAMETER_NAMES)

#: The model parameters (names of PARAMETER_SPECS) by the one node that owns (declares) them;
#: a node that needs another's value follows its owner (nodes.common.FollowedParameters).
ROAD_PARAMETERS = ("amplitude", "wavelength", "speed")
CHASSIS_PARAMETERS = ("chassis_mass", "chassis_inertia", "front_stiffness", "rear_stiffness",
                      "front_damping", "rear_damping", "half_wheelbase")
PASSENGER_PARAMETERS = ("passenger_mass", "bar_length", "seat_stiffness", "seat_damping",
                        "front_wall", "rear_wall", "front_restitution", "rear_restitution")
MODEL_PARAMETER_OWNERS: dict[str, tuple[str, ...]] = {
    "terrain_node": ROAD_PARAMETERS, "vehicle_node": CHASSIS_PARAMETERS,
    "passenger_node": PASSENGER_PARAMETERS}
#: The owning node of each model parameter.
OWNER_OF: dict[str, str] = {name: node for node, names in MODEL_PARAMETER_OWNERS.items()
                            for name in names}
assert sorted(OWNER_OF) == sorted(PARAMETER_NAMES), "every model parameter has one owner"


def owned_parameters(node: str) -> tuple[str, ...]:
    """The model parameters ``node`` owns (declares)."""
    return MODEL_PARAMETER_OWNERS.get(node, ())


def owners_of(names) -> dict[str, tuple[str, ...]]:
    """``{owner node: names}`` of the model parameters ``names``, in the owners' order."""
    return {node: tuple(n for n in owned if n in names)
            for node, owned in MODEL_PARAMETER_OWNERS.items() if set(owned) & set(names)}


def node_parameter_names(node: str) -> tuple[str, ...]:
    """The node-only parameters ``node`` declares."""
    return tuple(s.name for s in NODE_PARAMETER_SPECS if node in s.nodes)


def model_parameter_table_markdown() -> str:
    """The documentation's model parameter table with the owning node of each parameter."""
    return parameter_table_markdown(OWNER_OF)


def recorder_parameter_table_markdown() -> str:
    """The documentation's table of the recorder_node's own parameters, from the specs."""
    rows = ["| recorder parameter | type | unit | default | range | meaning |",
            "|---|---|---|---|---|---|"]
    for s in RECORDER_PARAMETER_SPECS:
        default = (str(s.default).lower() if s.type == "bool" else
                   f"`{s.default}`" if s.type == "string" else
                   str(s.default) if s.type == "integer" else f"{s.default:g}")
        ro = " (read-only at run time)" if s.read_only else ""
        rows.append(f"| `{s.name}` | {s.type} | {s.unit or '–'} | {default} | "
                    f"{s.range_text()} | {s.description}{ro} |")
    return "\n".join(rows)


def node_parameter_table_markdown() -> str:
    """The documentation's table of node parameters, generated from the specs."""
    rows = ["| name | nodes | type | unit | default | range | meaning |",
            "|---|---|---|---|---|---|---|"]
    for s in NODE_PARAMETER_SPECS:
        default = (str(s.default).lower() if s.type == "bool" else s.default
                   if s.type == "string" else f"{s.default:g}")
        ro = " (read-only at run time)" if s.read_only else ""
        rows.append(f"| `{s.name}` | {', '.join(s.nodes)} | {s.type} | {s.unit or '–'} | "
                    f"{default} | {s.range_text()} | {s.description}{ro} |")
    return "\n".join(rows)

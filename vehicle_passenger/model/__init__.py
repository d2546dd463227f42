"""The numerical core: physics and mathematics only (numpy + scipy, never rclpy).

Quick use::

    from vehicle_passenger.model import load_parameters, simulate, find_period1_orbits
    params = load_parameters(overrides={"amplitude": 0.4})
    orbits = find_period1_orbits(params)
    result = simulate(params, t0=0.0, theta0=0.0, theta_dot0=0.0, duration=20.0)
"""

from .parameters import (GRAVITY, PARAMETER_NAMES, PARAMETER_SPECS, ParameterError, Parameters,
                         load_parameters, make_parameters)
from .passenger import FRONT_WALL, REAR_WALL, WALL_NAMES, Passenger
from .signals import Mode, Signal
from .simulate import (Impact, Model, Segment, SimulationLimitError, SimulationOptions,
                       SimulationResult, simulate)
from .terrain import RoadHarmonic, Terrain
from .vehicle import FirstOrderHold, Vehicle, VehicleResponse

__all__ = [
    "GRAVITY", "PARAMETER_NAMES", "PARAMETER_SPECS", "ParameterError", "Parameters",
    "load_parameters", "make_parameters", "FRONT_WALL", "REAR_WALL", "WALL_NAMES", "Passenger",
    "Mode", "Signal", "Impact", "Model", "Segment", "SimulationLimitError", "SimulationOptions",
    "SimulationResult", "simulate", "RoadHarmonic", "Terrain", "FirstOrderHold", "Vehicle",
    "VehicleResponse",
]

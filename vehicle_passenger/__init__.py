"""vehicle_passenger: passenger impact dynamics in a vehicle on rough terrain, as a ROS 2 package.

The numerical core lives in :mod:`vehicle_passenger.model` (numpy + scipy only).
"""

__version__ = "0.1.0"

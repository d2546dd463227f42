"""Sample-by-sample integration (what the nodes run) against the offline closed form."""

import math

import numpy as np
import pytest

from vehicle_passenger.model import Terrain, Vehicle, load_parameters, simulate
from vehicle_passenger.model.streaming import (SampleError, StreamingPassenger, StreamingVehicle,
                                               all_finite)


def _stream(params, duration, rate=1000.0, hold="cubic", state0=None):
    terrain = Terrain.from_parameters(params)
    t = np.arange(int(round(duration * rate)) + 1) / rate
    y1, y2, dy1, dy2 = terrain.heights(t)
    vehicle = StreamingVehicle(params, 0.0, (y1[0], y2[0], dy1[0], dy2[0]), state0, hold=hold)
    passenger = StreamingPassenger(params, 0.0, 0.0, 0.0, vehicle.state[1], vehicle.state[3])
    impacts = []
    for k in range(1, len(t)):
        z = vehicle.step(t[k], y1[k], y2[k], dy1[k], dy2[k])
        impacts += passenger.step(t[k], z[1], z[3])
    return impacts, vehicle, passenger


def test_streamed_impacts_equal_offline_at_1khz():
    params = load_parameters()
    streamed, _, passenger = _stream(params, 8.0)
    offline = simulate(params, 0.0, 0.0, 0.0, 8.0)
    assert len(streamed) == len(offline.impacts) > 10
    for a, b in zip(streamed, offline.impacts):
        assert a.wall == b.wall
        assert a.time == pytest.approx(b.time, abs=1e-6)
    theta, theta_dot = offline.final_state()
    assert passenger.theta == pytest.approx(theta, abs=1e-6)


def test_cubic_hold_converges_faster_than_the_first_order_hold():
    params = load_parameters()
    offline = simulate(params, 0.0, 0.0, 0.0, 4.0).impacts
    errors = {}
    for hold in ("linear", "cubic"):
        streamed, _, _ = _stream(params, 4.0, hold=hold)
        errors[hold] = max(abs(a.time - b.time) for a, b in zip(streamed, offline))
    assert errors["cubic"] < 1e-7 < errors["linear"] < 1e-4


def test_streamed_chassis_follows_the_steady_response():
    params = load_parameters()
    _, vehicle, _ = _stream(params, 2.0)
    exact = Vehicle.from_parameters(params).steady_response(Terrain.from_parameters(params))
    assert np.max(np.abs(vehicle.state - exact.state(2.0))) < 1e-10


def test_rejected_samples_leave_the_state_untouched():
    params = load_parameters()
    passenger = StreamingPassenger(params, 0.0, 0.0, 0.0, 0.02, 0.0)
    passenger.step(0.001, 0.0201, 0.1)
    before = (passenger.time, passenger.theta, passenger.theta_dot)
    for t, psi, kind in ((0.001, 0.02, "repeated_stamp"), (0.0005, 0.02, "out_of_order"),
                         (0.002, float("nan"), "non_finite")):
        with pytest.raises(SampleError) as info:
            passenger.step(t, psi, 0.0)
        assert info.value.kind == kind
        assert (passenger.time, passenger.theta, passenger.theta_dot) == before
    passenger.step(0.002, 0.0202, 0.1)  # and it recovers on the next good sample
    assert passenger.time == 0.002


def test_all_finite_is_value_by_value_where_the_sum_overflows():
    big = 1.7e308
    assert all_finite((big, big), (big,)) and all_finite(()) and all_finite((0.0,), [-big, -big])
    assert not all_finite((1.0, math.nan)) and not all_finite((big,), (math.inf,))
    assert not all_finite((math.inf, -math.inf)) and not all_finite((-math.inf,))

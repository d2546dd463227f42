"""Shared test fixtures.

ROS tests get their own rclpy Context in a private ROS domain (never the default one), with
discovery kept on localhost, so parallel runs and other graphs on the machine never cross-talk.
"""

from __future__ import annotations

import itertools
import os
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
os.environ.setdefault("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST")
# The venv root is the ament prefix of the ROS 2 wheels.
os.environ.setdefault("AMENT_PREFIX_PATH", sys.prefix)

_domains = itertools.count()


def claim_domain_id():
    """``(domain_id, lock)``: a ROS domain id no other test run on this machine holds, claimed
    with an exclusive lock file until ``lock.close()`` (concurrent runs skip claimed ids)."""
    import fcntl
    import tempfile

    for _ in range(100):
        domain = 120 + (os.getpid() * 13 + next(_domains)) % 100
        path = Path(tempfile.gettempdir()) / f"vehicle_passenger_ros_domain_{domain}.lock"
        handle = open(path, "w")
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except OSError:
            handle.close()
            continue
        return domain, handle
    raise RuntimeError("no free private ROS domain id in 120..219")


_held = []


def private_domain_id() -> int:
    """A claimed private ROS domain id, held for the rest of this process."""
    domain, lock = claim_domain_id()
    _held.append(lock)
    return domain


@pytest.fixture
def ros_context():
    """An initialised rclpy Context in a private domain; shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    domain, lock = claim_domain_id()
    rclpy.init(context=context, domain_id=domain)
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)
        lock.close()


@pytest.fixture(scope="session")
def colcon_install(tmp_path_factory) -> Path:
    """The install prefix of a ``colcon build`` of this tree, built once per test session."""
    from colcon_support import colcon_build

    return colcon_build(tmp_path_factory.mktemp("colcon"))

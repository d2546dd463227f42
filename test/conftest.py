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
_held_locks: list = []


def private_domain_id() -> int:
    """A ROS domain id no other test run on this machine holds: each id is claimed with an
    exclusive lock file for the life of this process (concurrent runs skip claimed ids)."""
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
        _held_locks.append(handle)
        return domain
    raise RuntimeError("no free private ROS domain id in 120..219")


@pytest.fixture
def ros_context():
    """An initialised rclpy Context in a private domain; shut down after the test."""
    import rclpy
    from rclpy.context import Context

    context = Context()
    rclpy.init(context=context, domain_id=private_domain_id())
    try:
        yield context
    finally:
        rclpy.try_shutdown(context=context)

"""Child process of test_reliability_stop: ``vehicle-passenger run`` with a fault injected into
the passenger's model — every step after the start raises, as a non-finite state would — to
follow a model that cannot proceed through the real command (no input reaches that path since
every parameter is checked against the model's own limits first)."""

import sys

from vehicle_passenger.cli import main
from vehicle_passenger.model import streaming


def failing_step(self, t, psi, psi_dot):
    raise FloatingPointError("injected fault: the passenger state became non-finite")


if __name__ == "__main__":
    streaming.StreamingPassenger.step = failing_step
    sys.exit(main(["run", *sys.argv[1:]]))

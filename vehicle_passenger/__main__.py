"""``python -m vehicle_passenger`` is the ``vehicle-passenger`` command."""

from vehicle_passenger.cli import main

raise SystemExit(main())

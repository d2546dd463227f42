"""Monitor a recorded vehicle: the passenger driven by the recorded chassis pitch (an IMU's
``sensor_msgs/msg/Imu`` or this package's ``vehicle/state``), the excitation identified every
``update_period`` s of log time over a sliding ``window``, every period-1 orbit of Eq. (13)
forced by it, the class of the stable one, the margin to its loss, and the WARN/ERROR
transitions.  The passenger starts upright at rest at the first sample.  Monitor settings
(``window``, ``update_period``, ``margin_warning``, ``periodic_fit``, ``min_cycles``,
``max_growth``) and the impact limits (``velocity_limit``, ``energy_limit``) are set with
``--set NAME=VALUE`` or in the ``--params`` file.

JSON (``--json``): ``{"source": {"path", "topic", "type", "messages", "rejected": {kind:
count}}, "impacts": [{"time", "wall", "velocity_before", "velocity_after", "energy"}],
"excitation": [{"time", "frequency", "amplitude", "offset", "fit", "periodic"}], "stability":
[{"time", "classification", "eigenvalues", "margin", "margin_to"}], "warnings": [{"time",
"level", "name", "message"}], "wall_time"}``; times are header stamps in seconds as in the log.
Without ``--json``: a summary, and the plot monitor.png (pitch and its fit, margin with the
warning band, impacts) in ``--out``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from vehicle_passenger.commands import parameters_from_args, print_json
from vehicle_passenger.outputs import prepare_output_folder

help = "monitor a recorded vehicle (IMU or vehicle/state): excitation, period-1 stability, margin"


def add_arguments(parser) -> None:
    parser.add_argument("log", metavar="LOG",
                        help="rosbag2 directory (metadata.yaml + .mcap) or a bare .mcap file")
    parser.add_argument("--imu-topic", metavar="TOPIC",
                        help="the chassis topic (default: the only Imu topic, else "
                             "vehicle/state)")
    parser.add_argument("--out", metavar="DIR",
                        help="where to write monitor.png (default: LOG_monitor/ next to the log)")
    parser.add_argument("--json", action="store_true", help="print one JSON document")


def settings_from_extras(extras: dict):
    """:class:`MonitorSettings` from ``--set``/``--params`` values: the stability node's
    parameters of the same names, checked against their specs, with their defaults."""
    from vehicle_passenger.model.parameters import Parameters
    from vehicle_passenger.nodes.parameters import (MONITOR_PARAMETERS, check_values,
                                                    monitor_settings)

    values = {n: v for n, v in extras.items() if n in MONITOR_PARAMETERS}
    return monitor_settings(check_values(Parameters(), values).settings)


def run(args) -> int:
    from vehicle_passenger.analysis.chassis_log import (monitor_log, plot_report,
                                                        read_chassis_log, summary_text)
    from vehicle_passenger.nodes.parameters import NODE_PARAMETER_NAMES

    params, extras = parameters_from_args(args, extra_names=NODE_PARAMETER_NAMES)
    settings = settings_from_extras(extras)
    path = Path(args.log)
    try:
        log = read_chassis_log(path, args.imu_topic)
    except OSError as exc:
        print(f"vehicle-passenger monitor: error: cannot read {path}: {exc.strerror or exc}",
              file=sys.stderr)
        return 2
    out = None if args.json else (Path(args.out) if args.out
                                  else path.with_name(f"{path.stem}_monitor"))
    if out is not None and not _writable(out, lambda: prepare_output_folder(out)):
        return 2  # (before the work: a folder that cannot be made fails at once)
    report = monitor_log(log, params, settings)
    if out is None:
        print_json(report.as_dict())
        return 0
    print(summary_text(report, settings))
    if not _writable(out, lambda: plot_report(report, settings, out / "monitor.png")):
        return 2
    print(f"plot: {out / 'monitor.png'}")
    return 0


def _writable(out: Path, write) -> bool:
    """Run ``write()``; an OSError is one line on stderr (False)."""
    try:
        write()
    except OSError as exc:
        print(f"vehicle-passenger monitor: error: cannot write to {out}: "
              f"{exc.strerror or exc}", file=sys.stderr)
        return False
    return True

"""Record the ROS graph's vehicle_passenger topics (every topic of the interface table and
/diagnostics) into one MCAP file in rosbag2's Jazzy layout, until Ctrl-C or --duration.
The model parameters stored in the recording are those of the graph's nodes that own them (the
recorder follows them): ``--params``/``--set`` do not apply here."""

from __future__ import annotations

import sys
import time

from vehicle_passenger.commands import positive, replace_existing_output
from vehicle_passenger.model.parameters import ParameterError

help = "record the package's topics to MCAP"


def add_arguments(parser) -> None:
    parser.add_argument("path", metavar="PATH.mcap", help="the file to write (with --bag-dir: "
                        "the rosbag2 directory to create)")
    parser.add_argument("--bag-dir", action="store_true",
                        help="rosbag2 directory layout: PATH/metadata.yaml + PATH/PATH_0.mcap")
    parser.add_argument("--chunk-size", type=int, default=1024 * 1024, metavar="BYTES",
                        help="close (fsync) a chunk at this size (default 1 MiB)")
    parser.add_argument("--chunk-interval", type=float, default=1.0, metavar="SECONDS",
                        help="close (fsync) a chunk at the latest this long after its first "
                             "message (default 1 s)")
    parser.add_argument("--clock", action="store_true", help="also record /clock")
    parser.add_argument("--force", action="store_true",
                        help="replace PATH.mcap if it exists (a symlink is replaced, never "
                             "followed)")
    parser.add_argument("--duration", type=float, metavar="SECONDS",
                        help="stop after this many seconds of wall time (default: on Ctrl-C)")


def run(args) -> int:
    positive("--chunk-size", args.chunk_size)
    positive("--chunk-interval", args.chunk_interval)
    if args.duration is not None:
        positive("--duration", args.duration)
    if args.params or args.assignments:
        raise ParameterError([("--params/--set", "the recording stores the model parameters of "
                               "the graph's nodes that own them (terrain_node, vehicle_node, "
                               "passenger_node): set them there")])
    replace_existing_output(args.path, args.bag_dir, args.force)
    import rclpy
    from rclpy.exceptions import InvalidParameterValueException
    from rclpy.executors import ExternalShutdownException
    from rclpy.experimental import EventsExecutor
    from rclpy.parameter import Parameter
    from rclpy.signals import SignalHandlerOptions

    from vehicle_passenger.nodes.signals import StopFlag
    from vehicle_passenger.nodes.recorder_node import RecorderNode

    stop = StopFlag()  # SIGINT/SIGTERM end the loop below: the file is closed, exit 0
    rclpy.init(signal_handler_options=SignalHandlerOptions.NO)
    node = None
    try:
        overrides = [Parameter("path", value=str(args.path)),
                     Parameter("bag_dir", value=bool(args.bag_dir)),
                     Parameter("chunk_size", value=int(args.chunk_size)),
                     Parameter("chunk_interval", value=float(args.chunk_interval)),
                     Parameter("record_clock", value=bool(args.clock))]
        try:
            node = RecorderNode(parameter_overrides=overrides)
        except InvalidParameterValueException as exc:  # the node's bounds (e.g. chunk_size)
            raise ParameterError([("record", str(exc).replace("\n", " "))]) from None
        if node.error is not None:
            return 2  # already reported on stderr
        executor = EventsExecutor()
        executor.add_node(node)
        end = None if args.duration is None else time.monotonic() + args.duration
        while not stop.set and rclpy.ok() and (end is None or time.monotonic() < end):
            executor.spin_once(timeout_sec=0.1)
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    finally:
        if node is not None:
            node.close()
            stats = node.writer.statistics if node.writer is not None else None
            if stats is not None:
                print(f"recorded {stats.messages} messages, {stats.bytes_synced} bytes: "
                      f"{node.writer.path}", file=sys.stderr)
            failed = node.error is not None
            node.destroy_node()
        rclpy.try_shutdown()
        stop.restore()
    return 2 if node is not None and failed else 0

"""The ``vehicle-passenger`` command: a thin dispatcher over ``vehicle_passenger/commands/``.

Each command module provides ``help``, ``add_arguments(parser)`` and ``run(args) -> int``.  Every
command takes ``--params FILE`` and repeatable ``--set NAME=VALUE`` (``record`` refuses them: the
recorder follows the model parameters from their owners).  ``--json`` prints one JSON
document on stdout and nothing else there; errors are one line on stderr and exit status 2.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import sys
import warnings

from vehicle_passenger.commands import describe_os_error
from vehicle_passenger.model.parameters import ParameterError

#: Subcommand name -> module under vehicle_passenger.commands.
COMMANDS = {
    "record": "record",
    "recover": "recover",
    "replay": "replay",
    "analyze": "analyze",
    "period1": "period1",
    "simulate": "simulate",
    "run": "run",
    "sweep": "sweep",
    "reproduce": "reproduce",
    "monitor": "monitor",
    "study": "study",
}

EXIT_USAGE = 2
#: A bug (an exception the command did not expect), reported in one line.
EXIT_INTERNAL = 70


#: A value that starts with '-' but is a number (``--t0 -1e6``, ``-inf``): argparse's own test
#: knows only plain decimals, and took "-1e6" for an option.
_NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$|^-(inf|infinity|nan)$",
                              re.IGNORECASE)


class _Parser(argparse.ArgumentParser):
    """argparse that reports bad arguments in one line with exit status 2 and takes negative
    numbers in any float spelling as values."""

    def __init__(self, *args, **kwargs):
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = _NEGATIVE_NUMBER

    def error(self, message: str):  # noqa: D401 - argparse API
        self.exit(EXIT_USAGE, f"{self.prog}: error: {message}\n")


def add_common_arguments(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--params", metavar="FILE",
                        help="ROS 2 parameters YAML file (default: the packaged config/paper.yaml)")
    parser.add_argument("--set", metavar="NAME=VALUE", action="append", default=[],
                        dest="assignments", help="override one parameter (repeatable)")


def build_parser() -> argparse.ArgumentParser:
    parser = _Parser(prog="vehicle-passenger",
                     description="Passenger impact dynamics in a vehicle on rough terrain.")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND", parser_class=_Parser)
    sub.required = True
    for name, module_name in COMMANDS.items():
        module = importlib.import_module(f"vehicle_passenger.commands.{module_name}")
        cmd = sub.add_parser(name, help=module.help, description=module.__doc__)
        add_common_arguments(cmd)
        module.add_arguments(cmd)
        cmd.set_defaults(_module=module)
    return parser


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    prefix = f"vehicle-passenger {args.command}: error:"
    try:
        with warnings.catch_warnings():
            # numpy's overflow warnings inside the model: the results are checked for being
            # finite instead (commands.require_finite), and a warning is not one line.
            warnings.simplefilter("ignore", RuntimeWarning)
            return int(args._module.run(args) or 0)
    except ParameterError as exc:
        print(f"{prefix} {exc}", file=sys.stderr)
        return EXIT_USAGE
    except OSError as exc:  # a file the command was asked to read or write
        print(f"{prefix} {describe_os_error(exc)}", file=sys.stderr)
        return EXIT_USAGE
    except (OverflowError, FloatingPointError, ZeroDivisionError) as exc:
        print(f"{prefix} numerical overflow ({exc}): the inputs are beyond what the model "
              "resolves", file=sys.stderr)
        return EXIT_USAGE
    except MemoryError:
        print(f"{prefix} out of memory", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        # Every executable ends on Ctrl-C with exit 0, saying so (what it wrote is complete)
        print(f"vehicle-passenger {args.command}: interrupted", file=sys.stderr)
        return 0
    except BrokenPipeError:  # e.g. piped into `head`
        sys.stderr.close()
        return 0
    except Exception as exc:  # a bug: one line, and a status distinct from bad input
        if os.environ.get("VEHICLE_PASSENGER_TRACEBACK"):
            raise
        print(f"vehicle-passenger {args.command}: internal error: {type(exc).__name__}: "
              f"{str(exc).splitlines()[0] if str(exc) else ''} (set "
              "VEHICLE_PASSENGER_TRACEBACK=1 for the traceback)", file=sys.stderr)
        return EXIT_INTERNAL


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())

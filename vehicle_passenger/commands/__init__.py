"""The subcommands of ``vehicle-passenger`` (thin glue: parse, call the API, print)."""

from __future__ import annotations

import json
import math
import sys
from typing import Any

from vehicle_passenger.model.parameters import (ParameterError, Parameters,
                                                load_parameters_and_extras, parse_assignment)


def parameters_from_args(args, extra_names=()) -> tuple[Parameters, dict[str, Any]]:
    """The model parameters from ``--params`` and ``--set`` (and any extra names' values)."""
    overrides = dict(parse_assignment(text) for text in args.assignments)
    return load_parameters_and_extras(args.params, overrides, extra_names=extra_names)


def print_json(document: Any, stream=None) -> None:
    """One JSON document on stdout (non-finite floats become null, as JSON has no NaN)."""
    json.dump(_finite(document), stream or sys.stdout, indent=2, allow_nan=False)
    (stream or sys.stdout).write("\n")


def _finite(value: Any) -> Any:
    if isinstance(value, float):
        return value if math.isfinite(value) else None
    if isinstance(value, dict):
        return {k: _finite(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_finite(v) for v in value]
    return value


def positive(name: str, value: float, *, allow_zero: bool = False) -> float:
    """Check a numeric option; raises :class:`ParameterError` naming it."""
    if not math.isfinite(value) or value < 0 or (value == 0 and not allow_zero):
        raise ParameterError([(name, f"must be {'>=' if allow_zero else '>'} 0, got {value!r}")])
    return value

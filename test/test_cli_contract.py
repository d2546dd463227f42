"""The command line under adversarial input (issue 12): every case of the issue, and
property-based tests (hypothesis) that generate command lines, parameter files and non-MCAP
bytes, all checked against the contract of test/cli_contract.py — exit 0 with a correct result
or exit 2 with one line naming what was wrong; no traceback; bounded time and memory; nothing
touched outside the named outputs.  The MCAP half (truncated and corrupted recordings, run
--record) is test_cli_contract_mcap.py.  VP_CONTRACT_EXAMPLES=200 for a local soak.
"""

from __future__ import annotations

import math
import os
import tempfile
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from cli_contract import DERANDOMIZE, EXAMPLES, check_contract, parse_json, run_cli

from vehicle_passenger.model.parameters import PARAMETER_NAMES

PARAMS_HEADER = "/**:\n  ros__parameters:\n"


def _folder(tmp: Path) -> Path:
    """A working folder with the things an adversary points outputs at."""
    (tmp / "existing.txt").write_text("keep me\n")
    (tmp / "link.csv").symlink_to(tmp / "existing.txt")
    (tmp / "adir").mkdir()
    return tmp


# -------------------------------------------------------------------------- the issue's cases

STUDY = b"cases: [{amplitude: 0.4}]\n"

# (command, option, value, a fragment of the one error line): values beyond the limits
OUT_OF_RANGE = [
    ("simulate", "--set", "amplitude=1e200", "amplitude: must be <= 2 m"),
    ("simulate", "--set", "passenger_mass=1e308", "passenger_mass: must be <= 1000"),
    ("simulate", "--set", "half_wheelbase=1e308", "half_wheelbase: must be <= 10"),
    ("simulate", "--set", "speed=1e200", "speed: must be <= 100"),
    ("simulate", "--set", "wavelength=1e-300", "wavelength: must be >= 0.1"),
    ("period1", "--set", "bar_length=1e308", "bar_length: must be <= 3"),
    ("simulate", "--set", "seat_stiffness=1e20", "seat_stiffness: must be <= 1e+06"),
    ("simulate", "--set", "passenger_mass=1e-20", "passenger_mass: must be >= 1"),
    ("simulate", "--theta-dot0", "1e308", "theta_dot0: must lie in [-1000, 1000]"),
    # the same limit for the pipeline's passenger (a node parameter): refused before the graph
    ("run", "--theta-dot0", "1e308", "theta_dot0: must be <= 1000 rad/s"),
    ("run", "--theta-dot0", "-1001", "theta_dot0: must be >= -1000 rad/s"),
]

# (arguments after ``study s.yaml``, a fragment of the error): a study's outputs follow the
# output rules, checked before the (long) study runs
STUDY_OUTPUTS = [
    (["--out", "existing.txt"], "already exists (a file); pass --force"),
    (["--plot", "link.csv"], "already exists (a symlink)"),
    (["--out", "s.yaml", "--force"], "is the input 's.yaml' itself"),
    (["--out", "missing/c.parquet"], "the folder 'missing' does not exist"),
    (["--out", "c.parquet", "--plot", "c.parquet"], "is also the --out file"),
]

REFUSED = [
    # (arguments, files to create first {name: bytes}, a fragment of the one error line)
    *(([command, option, value], {}, fragment)
      for command, option, value, fragment in OUT_OF_RANGE),
    (["simulate", "--set", "amplitude=1e308", "--json"], {}, "amplitude: must be <= 2 m"),
    # the recorder follows the model parameters from their owners: none to give it
    (["record", "r.mcap", "--set", "amplitude=0.3"], {}, "--params/--set: the recording stores"),
    *((["study", "s.yaml", *args], {"s.yaml": STUDY}, fragment)
      for args, fragment in STUDY_OUTPUTS),
    (["period1", "--params", "bin.yaml"], {"bin.yaml": b"\x89PNG\r\n\x1a\n\x00\xff"},
     "not UTF-8 text"),
    (["period1", "--params", "latin1.yaml"],
     {"latin1.yaml": (PARAMS_HEADER + "    amplitude: 0.4 # caf\xe9\n").encode("latin-1")},
     "line 3: not UTF-8"),
    (["period1", "--params", "tag.yaml"], {"tag.yaml": (PARAMS_HEADER + "    amplitude: !foo 1\n")
                                           .encode()}, "line 3: amplitude: could not determine"),
    (["period1", "--params", "py.yaml"],
     {"py.yaml": (PARAMS_HEADER + "    amplitude: !!python/object/apply:os.system [touch x]\n")
      .encode()}, "python/object/apply"),
    (["period1", "--params", "key.yaml"], {"key.yaml": (PARAMS_HEADER + "    [a, b]: 1\n")
                                           .encode()}, "a parameter name must be a plain name"),
    (["period1", "--params", "/dev/zero"], {}, "larger than"),
    (["simulate", "--csv", "adir"], {}, "adir: is a directory"),
    (["simulate", "--csv", "missing/x.csv"], {}, "the folder 'missing' does not exist"),
    (["simulate", "--csv", "existing.txt"], {}, "already exists (a file); pass --force"),
    (["simulate", "--csv", "link.csv", "--duration", "1"], {}, "already exists (a symlink)"),
    (["simulate", "--sample-rate", "1e9", "--csv", "f.csv"], {}, "more than the cap"),
    (["reproduce", "fig2", "--out", "existing.txt"], {}, "existing.txt: is not a folder"),
    (["simulate", "--t0", "1e300"], {}, "t0: the simulation must stay within"),
    (["simulate", "--duration", "1e9"], {}, "--duration: must be <= 100000 s"),
    (["sweep", "--param", "amplitude", "--start", "0.1", "--stop", "0.2", "--num",
      "1" + "0" * 30], {}, "--num: must be in [2, 10000]"),
    (["sweep", "--param", "amplitude", "--start", "nan", "--stop", "0.2"], {},
     "--start: amplitude must be finite"),
    (["sweep", "--param", "amplitude", "--start", "0.1", "--stop", "0.2", "--num", "1e30"], {},
     "invalid int value"),
    (["analyze", "empty.mcap"], {"empty.mcap": b""}, "not a recording"),
    (["analyze", "noise.mcap"], {"noise.mcap": os.urandom(4096)}, "not a recording"),
    (["recover", "noise.mcap", "fixed.mcap"], {"noise.mcap": os.urandom(4096)},
     "not an MCAP file"),
    (["recover", "noise.mcap", "/nonexistent/y"], {"noise.mcap": b"x"}, "/nonexistent/y"),
    (["recover", "noise.mcap", "hard.mcap"], {"noise.mcap": b"x", "=hard.mcap": b"noise.mcap"},
     "is the input 'noise.mcap' itself"),
]


@pytest.mark.parametrize("args,files,fragment", REFUSED,
                         ids=[" ".join(case[0])[:60] for case in REFUSED])
def test_the_issue_cases_are_one_line_and_exit_2(tmp_path, args, files, fragment):
    folder = _folder(tmp_path)
    for name, data in files.items():
        if name.startswith("="):  # a hard link to another file of the folder
            os.link(folder / data.decode(), folder / name[1:])
        else:
            (folder / name).write_bytes(data)
    outcome = run_cli(args, folder)
    check_contract(outcome)
    assert outcome.returncode == 2, outcome.describe()
    assert fragment in outcome.stderr, outcome.describe()
    assert (folder / "existing.txt").read_text() == "keep me\n"


def test_negative_numbers_are_values_and_t0_is_honoured(tmp_path):
    outcome = run_cli(["simulate", "--t0", "-1e3", "--theta-dot0", "-2.5", "--duration", "2",
                       "--json"], tmp_path)
    check_contract(outcome)
    document = parse_json(outcome)
    assert document["t0"] == -1e3
    assert document["final_state"]["time"] == pytest.approx(-998.0)
    assert all(-1e3 <= i["time"] <= -998.0 for i in document["impacts"])


def test_the_elastic_case_of_the_issue_ends_at_rest_quickly(tmp_path):
    outcome = run_cli(["simulate", "--set", "amplitude=0", "--set", "front_restitution=1",
                       "--set", "seat_damping=100", "--duration", "40", "--json"], tmp_path)
    check_contract(outcome)
    document = parse_json(outcome)
    assert document["contacts"][-1]["wall"] == 1 and document["contacts"][-1]["end"] == 40.0
    assert len(document["impacts"]) < 5_000


def test_csv_output_with_force_replaces_a_symlink_not_its_target(tmp_path):
    folder = _folder(tmp_path)
    outcome = run_cli(["simulate", "--duration", "0.5", "--csv", "link.csv", "--force"], folder)
    check_contract(outcome, outputs=["link.csv"])
    assert outcome.returncode == 0
    assert (folder / "existing.txt").read_text() == "keep me\n"
    rows = (folder / "link.csv").read_text().splitlines()
    assert not (folder / "link.csv").is_symlink()
    assert rows[0] == "time_s,theta_rad,theta_dot_rad_s" and len(rows) == 502


# ----------------------------------------------------------------- property-based: arguments

BAD_NUMBERS = ["nan", "-nan", "inf", "-inf", "1e308", "-1e308", "1e-320", "0", "-0", "-1e6",
               "1e300", "1e9", "1" * 400, "0x10", "1_000", "", " ", "abc", "1e", "-", "--"]


def _numbers(small):
    return st.one_of(st.sampled_from(BAD_NUMBERS), st.sampled_from(small),
                     st.floats(allow_nan=True, allow_infinity=True).map(repr),
                     st.integers(-10**6, 10**6).map(str))


def _assignments():
    names = st.sampled_from([*PARAMETER_NAMES, "bogus", "", "amplitude=1", "sample_rate"])
    return st.lists(st.tuples(names, _numbers(["0.3", "0.5", "100", "1", "0.999"]))
                    .map(lambda nv: ["--set", f"{nv[0]}={nv[1]}"]), max_size=3)


OUTPUT_NAMES = ["out.csv", "existing.txt", "link.csv", "adir", "missing/x.csv", ".", ""]


@st.composite
def command_lines(draw):
    command = draw(st.sampled_from(["simulate", "period1", "sweep"]))
    args, outputs = [command], []
    if command == "simulate":
        for option, small in (("--t0", ["0", "-5", "2.5"]), ("--theta0", ["0", "0.9", "-0.5"]),
                              ("--theta-dot0", ["0", "-3", "999"]),
                              ("--duration", ["0", "0.5", "2", "30"])):
            if draw(st.booleans()):
                args += [option, draw(_numbers(small))]
        if draw(st.booleans()):
            name = draw(st.sampled_from(OUTPUT_NAMES))
            args += ["--csv", name, "--duration", "1", "--sample-rate",
                     draw(_numbers(["10", "1000"]))]
            outputs.append(name)
            if draw(st.booleans()):
                args.append("--force")
    elif command == "period1":
        if draw(st.booleans()):
            args += ["--periods", draw(_numbers(["1", "2", "3"]))]
    else:
        args += ["--param", draw(st.sampled_from(["amplitude", "seat_damping", "bogus", ""])),
                 "--start", draw(_numbers(["0.35", "0"])), "--stop", draw(_numbers(["0.4"])),
                 "--num", draw(st.sampled_from(["2", "3", "1", "0", "-3", "1e3", "x"])),
                 "--seeds", draw(st.sampled_from(["1", "2", "0", "1000"]))]
    args += [a for pair in draw(_assignments()) for a in pair]
    if draw(st.booleans()):
        args.append("--json")
    return args, outputs


def _check_result(outcome) -> None:
    """What a successful --json run must hold."""
    if outcome.returncode != 0 or "--json" not in outcome.args:
        return
    document = parse_json(outcome)
    if outcome.args[0] == "simulate":
        final = document["final_state"]
        assert all(isinstance(final[k], float) and math.isfinite(final[k])
                   for k in ("time", "theta", "theta_dot")), outcome.describe()
        times = [i["time"] for i in document["impacts"]]
        assert times == sorted(times), outcome.describe()
        assert all(document["t0"] <= t <= final["time"] for t in times), outcome.describe()
    elif outcome.args[0] == "period1":
        for orbit in document["solutions"]:
            assert all(isinstance(orbit[k], float) and math.isfinite(orbit[k])
                       for k in ("t_i", "velocity_i", "t_j", "velocity_j")), outcome.describe()


@pytest.mark.slow
@settings(max_examples=EXAMPLES, deadline=None, derandomize=DERANDOMIZE,
          suppress_health_check=[HealthCheck.too_slow])
@given(command_lines())
def test_generated_command_lines_keep_the_contract(case):
    args, outputs = case
    with tempfile.TemporaryDirectory() as tmp:
        outcome = run_cli(args, _folder(Path(tmp)))
        check_contract(outcome, outputs=outputs)
        _check_result(outcome)


# ------------------------------------------------------------ property-based: parameter files

TAGGED = ["!foo 1", "!!python/object/apply:os.system ['touch pwned']", "!!binary aGk=",
          "!!float nan", "!!timestamp 2001-12-14", "!!str 0.4", "!!int 1", "!!set {a}",
          "&a [1, *a]", "*undefined", "{a: 1}", "[0.4]", "~", "yes", "0.4.5", "1e400",
          "-.inf", ".nan", "9" * 5000, "'0.4'", '"\\x00"', "\t0.4"]


@st.composite
def parameter_files(draw):
    kind = draw(st.integers(0, 3))
    if kind == 0:  # random bytes
        return draw(st.binary(max_size=300))
    if kind == 1:  # text that is almost a parameters file
        return draw(st.text(alphabet=st.characters(codec="utf-8"), max_size=200)).encode()
    keys = st.one_of(st.sampled_from([*PARAMETER_NAMES, "ros__parameters", "[a, b]", "? [x]",
                                      "{k: v}", "'amplitude'", "1", "", "Ω"]))
    values = st.one_of(st.sampled_from(TAGGED), _numbers(["0.4", "10"]))
    lines = draw(st.lists(st.tuples(keys, values), max_size=6))
    body = "".join(f"    {k}: {v}\n" for k, v in lines)
    if kind == 2:
        return (PARAMS_HEADER + body).encode()
    node = draw(st.sampled_from(["/**", "[n]", "x", "/**: {ros__parameters: 3}", ""]))
    return f"{node}:\n  ros__parameters:\n{body}".encode()


@pytest.mark.slow
@settings(max_examples=EXAMPLES, deadline=None, derandomize=DERANDOMIZE,
          suppress_health_check=[HealthCheck.too_slow])
@given(parameter_files())
def test_generated_parameter_files_keep_the_contract(data):
    with tempfile.TemporaryDirectory() as tmp:
        folder = _folder(Path(tmp))
        (folder / "p.yaml").write_bytes(data)
        outcome = run_cli(["simulate", "--params", "p.yaml", "--duration", "0.5", "--json"],
                          folder)
        check_contract(outcome)
        _check_result(outcome)
        assert not (folder / "pwned").exists()


@pytest.mark.slow
@settings(max_examples=max(4, EXAMPLES // 3), deadline=None, derandomize=DERANDOMIZE,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.binary(max_size=2000), st.sampled_from(["analyze", "recover"]))
def test_bytes_that_are_not_mcap_are_refused(data, command):
    with tempfile.TemporaryDirectory() as tmp:
        folder = _folder(Path(tmp))
        (folder / "rec.mcap").write_bytes(data)
        args = ["analyze", "rec.mcap", "--out", "an"] if command == "analyze" else \
            ["recover", "rec.mcap", "fixed.mcap"]
        outcome = run_cli(args, folder)
        check_contract(outcome, outputs=["an", "fixed.mcap"])
        assert outcome.returncode == 2, outcome.describe()


def test_the_commands_doc_carries_the_current_limits_table():
    from vehicle_passenger.docs import COMMAND_TABLES, COMMANDS_DOC, render

    text = COMMANDS_DOC.read_text(encoding="utf-8")
    assert render(text, COMMAND_TABLES) == text, "run python -m vehicle_passenger.docs"
    assert "| `simulate --duration` | <= 100000 s |" in text


@st.composite
def parameter_corners(draw):
    """Every model parameter at an end of its range, its default or inside it (walls kept
    inside the bar): the ranges must keep the model finite and its runs bounded."""
    from vehicle_passenger.model.parameters import PARAMETER_SPECS

    values = {}
    for spec in PARAMETER_SPECS:
        low = spec.minimum + (1e-3 * (spec.maximum - spec.minimum) if spec.exclusive_minimum
                              else 0.0)
        values[spec.name] = draw(st.sampled_from([low, spec.maximum, spec.default]) |
                                 st.floats(low, spec.maximum))
    for wall in ("front_wall", "rear_wall"):
        values[wall] = values["bar_length"] * draw(st.sampled_from([0.05, 0.5, 0.99]))
    return values


@pytest.mark.slow
@settings(max_examples=EXAMPLES, deadline=None, derandomize=DERANDOMIZE,
          suppress_health_check=[HealthCheck.too_slow])
@given(parameter_corners(), st.sampled_from(["simulate", "period1"]))
def test_the_parameter_ranges_keep_every_run_finite_and_bounded(values, command):
    args = [command, "--json", *[a for name, value in values.items()
                                 for a in ("--set", f"{name}={value!r}")]]
    with tempfile.TemporaryDirectory() as tmp:
        outcome = run_cli(args, Path(tmp))
        check_contract(outcome)
        if outcome.returncode == 2:  # only the cap of one run may refuse a valid parameter set
            assert "cap of" in outcome.stderr, outcome.describe()
        _check_result(outcome)

"""``vehicle-passenger run``: the pipeline in-process from the command line."""

from __future__ import annotations

import io
import json

import pytest

from conftest import private_domain_id
from vehicle_passenger import interfaces
from vehicle_passenger import cli
from vehicle_passenger.commands import run as run_command
from vehicle_passenger.nodes.run import execute
from vehicle_passenger.model.parameters import ParameterError, make_parameters
from vehicle_passenger.model.simulate import simulate

pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]


def _parse(argv):
    parser = cli._Parser(prog="vehicle-passenger run")
    cli.add_common_arguments(parser)
    run_command.add_arguments(parser)
    return parser.parse_args(argv)


def test_execute_reports_the_impacts(ros_context):
    params = make_parameters()
    status = io.StringIO()
    report = execute(params, {"duration": 6.0, "realtime_factor": 0.0},
                                 context=ros_context, status=status)
    offline = simulate(params, 0.0, 0.0, 0.0, 6.0)
    assert report.samples == 6001
    assert [i["wall"] for i in report.impacts] == [i.wall for i in offline.impacts]
    assert report.impacts[0]["time"] == pytest.approx(offline.impacts[0].time, abs=1e-6)
    assert report.orbit_text == "stable_focus"
    assert report.wall_time > 0 and report.realtime_factor > 0
    assert "samples 6001" in status.getvalue() and "orbit: stable_focus" in status.getvalue()
    out = io.StringIO()
    run_command.print_summary(report, out)
    text = out.getvalue()
    assert f"impacts: {len(offline.impacts)} (front wall" in text
    assert "period-1 orbit: stable_focus" in text and "warnings: none" in text


def test_json_document_only_on_stdout(capfd):
    # (8 s: the stability node identifies the excitation once half its 10 s window is in)
    args = _parse(["--duration", "8", "--json", "--set", "amplitude=0.47",
                   "--domain-id", str(private_domain_id())])
    assert run_command.run(args) == 0
    captured = capfd.readouterr()
    document = json.loads(captured.out)
    assert set(document) == {"impacts", "warnings", "samples", "wall_time", "realtime_factor",
                             "failure", "interrupted"}
    assert document["samples"] == 8001 and document["failure"] == ""
    assert document["interrupted"] is False
    assert set(document["impacts"][0]) == {"time", "wall", "velocity_before", "velocity_after",
                                           "energy"}
    assert any("has no stable period-1 orbit" in w for w in document["warnings"])
    assert "t = " in captured.err  # the status line goes to stderr


@pytest.mark.parametrize("argv, name", [
    (["--theta0", "2.0"], "--theta0"),
    (["--set", "max_samples_ahead=2000"], "max_samples_ahead"),
    (["--realtime-factor", "-1"], "realtime_factor"),
    (["--set", "sample_rte=10"], "sample_rte"),
    (["--duration", "-5"], "--duration"),
    # integer parameters given NaN/inf: int() of them raised instead of a ParameterError
    (["--set", "orbit_window=nan"], "orbit_window"),
    (["--set", "max_samples_ahead=inf"], "max_samples_ahead"),
])
def test_bad_options_are_parameter_errors(argv, name):
    with pytest.raises(ParameterError) as info:
        run_command.run(_parse(["--domain-id", str(private_domain_id()), *argv]))
    assert name in info.value.names


def test_run_records_an_mcap_file(tmp_path, ros_context):
    """--record adds the recorder node to the pipeline (the list of nodes is open)."""
    from mcap.reader import make_reader

    path = tmp_path / "run.mcap"
    report = execute(make_parameters(), {"duration": 2.0, "realtime_factor": 0.0},
                                 context=ros_context, record=str(path))
    assert report.recording == str(path)
    with open(path, "rb") as f:
        counts: dict[str, int] = {}
        for _, channel, _ in make_reader(f).iter_messages():
            topic = channel.topic.lstrip("/")
            counts[topic] = counts.get(topic, 0) + 1
    assert (counts[interfaces.ROAD_TOPIC] == counts[interfaces.PASSENGER_TOPIC]
            == report.samples == 2001)
    assert counts.get(interfaces.IMPACTS_TOPIC, 0) == len(report.impacts)


@pytest.mark.parametrize("signum", ["SIGINT", "SIGTERM"])
def test_ctrl_c_ends_the_run_with_its_report(ros_context, signum):
    """SIGINT (Ctrl-C) or SIGTERM stops the run; the JSON document of what ran so far is still
    printed, exit 0, no traceback."""
    import os
    import signal
    import subprocess
    import sys
    import time

    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_context.get_domain_id()))
    proc = subprocess.Popen([sys.executable, "-m", "vehicle_passenger", "run", "--duration",
                             "100000", "--json"], env=env, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)
    try:
        deadline = time.monotonic() + 60.0
        line = ""
        while "samples" not in line and time.monotonic() < deadline:
            line = proc.stderr.readline()  # the first status line: the pipeline runs
        assert "samples" in line
        proc.send_signal(getattr(signal, signum))
        out, err = proc.communicate(timeout=30)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)
    assert proc.returncode == 0 and "Traceback" not in err, err
    document = json.loads(out)
    assert 0 < document["samples"] < 100000 * 1000 and document["interrupted"] is True

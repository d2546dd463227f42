"""How a run ends when it must: a model that cannot proceed ends ``vehicle-passenger run``
with exit status 1 and the reason (it used to stall the graph for ever), and Ctrl-C on ``run
--record`` stops the sources at once (it used to go on simulating while the recorder
drained).  Both as subprocesses, each bounded by a timeout."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

pytestmark = [pytest.mark.ros, pytest.mark.timeout(120)]


def _run(ros_context, *args: str) -> subprocess.Popen:
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_context.get_domain_id()))
    return subprocess.Popen([sys.executable, "-m", "vehicle_passenger", "run", *args], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _finish(proc: subprocess.Popen, timeout: float) -> tuple[str, str]:
    try:
        return proc.communicate(timeout=timeout)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait(timeout=10)


def test_a_model_that_cannot_proceed_ends_the_run_with_the_reason(ros_context):
    """The passenger's model fails at its first step (a fault injected into the command,
    ``model_failure_child.py``): ERROR on /diagnostics, the run ends (bounded) with exit status
    1 and the reason."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_context.get_domain_id()),
               PYTHONPATH=os.pathsep.join([str(Path(__file__).parent),
                                           os.environ.get("PYTHONPATH", "")]))
    child = Path(__file__).with_name("model_failure_child.py")
    proc = subprocess.Popen([sys.executable, str(child), "--duration", "1"], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    out, err = _finish(proc, 60.0)
    assert proc.returncode == 1, (out, err)
    reason = ("passenger_node: the passenger model cannot proceed: it failed at t = 0.001 s "
              "(injected fault: the passenger state became non-finite) within 10 samples of "
              "its start from the initial state")
    assert err.strip().splitlines()[-1] == f"vehicle-passenger run: error: {reason}"
    assert "ERROR: passenger_node: model: the passenger model cannot proceed" in out
    assert "Traceback" not in err


def test_an_initial_speed_beyond_the_models_limit_is_refused_before_the_graph(ros_context):
    """theta_dot0 = 1e308 is refused by the node parameter's own limit (the model's, |Θ̇0| <=
    1000 rad/s): one line and exit 2 at once, no graph started (it used to reach the model and
    fail there, exit 1)."""
    proc = _run(ros_context, "--duration", "1", "--theta-dot0", "1e308")
    out, err = _finish(proc, 60.0)
    assert proc.returncode == 2, (out, err)
    assert err == "vehicle-passenger run: error: theta_dot0: must be <= 1000 rad/s, got 1e+308\n"
    assert out == ""


def test_ctrl_c_on_run_record_stops_the_sources_at_once(ros_context, tmp_path):
    """SIGINT while the recorded run flows in real time: the summary's simulation time and the
    recording's last stamps are within a fraction of a second of the time at the signal (the
    samples in flight only), exit status 0 (every executable, interrupted or not), the
    recording complete."""
    from vehicle_passenger import interfaces
    from vehicle_passenger.recording import load

    path = tmp_path / "run.mcap"
    proc = _run(ros_context, "--duration", "0", "--realtime-factor", "1", "--record", str(path))
    try:
        deadline = time.monotonic() + 60.0
        t_signal = None
        while time.monotonic() < deadline:
            line = proc.stderr.readline()  # a status line every 5 s (stderr is no terminal)
            if line.startswith("t = ") and float(line.split()[2]) > 1.0:
                t_signal = float(line.split()[2])  # the time now, within a status period
                proc.send_signal(signal.SIGINT)
                break
        assert t_signal is not None, "no status line while the run flows"
    except BaseException:
        proc.kill()
        raise
    out, err = _finish(proc, 30.0)
    assert proc.returncode == 0, (out, err)
    first = out.splitlines()[0]
    assert first.endswith("— interrupted")
    sim_time = float(first.split()[0])
    # real time: what ran after the signal is the drain of what was in flight (0.2 s at most:
    # the window of 200 samples) plus the moments between the line and the signal
    # (t_signal is the status line's time rounded to 0.01 s: the true time was >= it - 0.005)
    assert t_signal - 0.005 <= sim_time <= t_signal + 0.5, (t_signal, sim_time)
    recording = load(path, progress=False)
    assert recording.complete
    for stream in (recording.road, recording.chassis, recording.passenger):
        assert abs(stream["t"][-1] - sim_time) <= 1e-3 + 1e-9, (stream["t"][-1], sim_time)
    assert recording.counts[f"/{interfaces.ROAD_TOPIC}"] == len(recording.road)

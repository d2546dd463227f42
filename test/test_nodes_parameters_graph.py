"""Parameters as a ROS user meets them: one owner per parameter, followed by the others; set
through an rclpy parameter client exactly as ``ros2 param set`` does (the value typed from its
text: ``1`` is an integer); integers for doubles; bad start-up values one line and exit 2 for
every installed executable, run from a sourced ``install/setup.bash``; parameter changes in the
recording; no command needing ``AMENT_PREFIX_PATH``."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
from rcl_interfaces.msg import Parameter as ParameterMsg
from rclpy.experimental import EventsExecutor
from rclpy.parameter import Parameter, get_parameter_value
from rclpy.parameter_client import AsyncParameterClient

from colcon_support import installed_env
from ros_helpers import Probe, spin_until
from vehicle_passenger.monitoring.levels import ERROR, OK

pytestmark = [pytest.mark.ros, pytest.mark.timeout(300)]

ROOT = Path(__file__).resolve().parents[1]


def ros2_param_set(executor, client_node, node_name: str, name: str, text: str,
                   timeout: float = 20.0):
    """``ros2 param set <node_name> <name> <text>``: the value typed from its text (rclpy's
    get_parameter_value, as ros2param does), one SetParameters request; the result."""
    client = AsyncParameterClient(client_node, node_name)
    assert spin_until(executor, client.services_are_ready, timeout), f"no {node_name}"
    parameter = Parameter.from_parameter_msg(ParameterMsg(name=name,
                                                          value=get_parameter_value(text)))
    future = client.set_parameters([parameter])
    assert spin_until(executor, future.done, timeout), "no reply"
    return future.result().results[0]


# -- in-process: integers for doubles, the real ranges, the followed values --------------------

def test_integers_are_accepted_for_doubles_and_followed(ros_context):
    from vehicle_passenger.nodes.pipeline import Pipeline

    from vehicle_passenger.nodes.pipeline import NODE_CLASSES
    from vehicle_passenger.nodes.terrain_node import TerrainNode

    # the graph without its terrain, and a terrain given integers (-p speed:=12)
    pipeline = Pipeline(context=ros_context, node_classes=NODE_CLASSES[1:])
    terrain = pipeline.add_node(TerrainNode(
        context=ros_context, use_timers=False, autostart=False,
        parameter_overrides=[Parameter("speed", value=12), Parameter("realtime_factor", value=0)]))
    probe = pipeline.add_node(Probe(context=ros_context))
    ex = pipeline.executor
    try:
        assert terrain.params.speed == 12.0 and terrain.settings["realtime_factor"] == 0.0
        assert spin_until(ex, pipeline.parameters_known, 20.0)
        result = ros2_param_set(ex, probe, "/terrain_node", "amplitude", "1")
        assert result.successful, result.reason
        assert terrain.params.amplitude == 1.0 and isinstance(terrain.params.amplitude, float)
        # an integer set on the owner is followed as a double (the stability node follows
        # the passenger's parameters)
        result = ros2_param_set(ex, probe, "/passenger_node", "seat_damping", "100")
        assert result.successful, result.reason
        assert spin_until(ex, lambda: pipeline.stability.params.seat_damping == 100.0, 10.0)
        assert isinstance(pipeline.stability.params.seat_damping, float)
        result = ros2_param_set(ex, probe, "/terrain_node", "amplitude", "-1")
        assert not result.successful and "amplitude: must be >= 0 m" in result.reason
        result = ros2_param_set(ex, probe, "/terrain_node", "amplitude", "abc")
        assert not result.successful and "must be a number" in result.reason
        # the one owner: a parameter set on a follower is refused (it is not declared there)
        assert not ros2_param_set(ex, probe, "/stability_node", "amplitude", "0.4").successful
        assert not pipeline.stability.has_parameter("amplitude")
        # the real range is stated (an exclusive bound too), and the node's check, with its
        # own reason, is the one that enforces it (no inclusive ROS range checked first)
        rate = terrain.describe_parameter("sample_rate")
        assert not rate.floating_point_range and rate.additional_constraints == "(0, 1e+06]"
        factor = terrain.describe_parameter("realtime_factor")
        assert not factor.floating_point_range and factor.additional_constraints == "[0, 10000]"
    finally:
        pipeline.destroy()


def test_a_parameter_change_is_recorded_and_analyzed_at_its_time(ros_context, tmp_path,
                                                                 capfd):
    from vehicle_passenger.cli import main as cli
    from vehicle_passenger.nodes.pipeline import Pipeline
    from vehicle_passenger.nodes.recorder_node import RecorderNode
    from vehicle_passenger.model.parameters import PARAMETER_NAMES, Parameters
    from vehicle_passenger.recording import load

    pipeline_parameters = Parameters().as_dict()
    path = tmp_path / "change.mcap"
    recorder = RecorderNode(context=ros_context, parameter_overrides=[
        Parameter("path", value=str(path))])
    # (not the default amplitude: the recorder stores what the owner has, it declares nothing)
    pipeline = Pipeline(context=ros_context, overrides={"duration": 3.0, "realtime_factor": 0.0,
                                                        "amplitude": 0.41},
                        impact_log=True, extra_nodes=[recorder])
    probe = pipeline.add_node(Probe(context=ros_context))
    ex = pipeline.executor
    events = lambda: recorder.received.get("/parameter_events", 0)  # noqa: E731
    try:
        pipeline.start()
        assert pipeline.spin_until(lambda: pipeline.terrain.pacer.sim_time >= 1.0, 60.0)
        before, seen = recorder.sim_now_ns / 1e9, events()
        assert ros2_param_set(ex, probe, "/terrain_node", "amplitude", "0.42").successful
        assert pipeline.spin_until(lambda: events() > seen, 10.0)
        after = pipeline.terrain.pacer.sim_time
        assert pipeline.spin_until(pipeline.finished, 60.0)
        pipeline.spin_until(lambda: False, 0.3)
    finally:
        recorder.close()
        pipeline.destroy()
    assert not any(recorder.has_parameter(name) for name in PARAMETER_NAMES)
    rec = load(path, progress=False)
    assert rec.parameters["amplitude"] == 0.41 and rec.parameters == {
        **pipeline_parameters, "amplitude": 0.41}
    changes = [c for c in rec.parameter_changes if c.name == "amplitude"]
    assert len(changes) == 1 and changes[0].node == "/terrain_node"
    assert changes[0].value == 0.42 and before <= changes[0].time <= after
    assert cli(["analyze", str(path), "--json", "--out", str(tmp_path / "out")]) == 0
    doc = json.loads(capfd.readouterr().out)
    assert {"time": changes[0].time, "node": "/terrain_node", "name": "amplitude",
            "value": 0.42} in doc["parameter_changes"]
    force = doc["parameters_in_force"]
    assert [(e["from"], e["values"]["amplitude"]) for e in force] == [
        (0.0, 0.41), (changes[0].time, 0.42)]
    assert cli(["analyze", str(path), "--out", str(tmp_path / "out")]) == 0
    assert "/terrain_node set amplitude = 0.42" in capfd.readouterr().out


# -- installed executables, separate processes -------------------------------------------------

def _lib(install: Path) -> Path:
    return install / "lib" / "vehicle_passenger"


def _sourced(install: Path, command: str, domain: int) -> subprocess.CompletedProcess:
    """``command`` in a clean bash that sourced the workspace's install/setup.bash (and set
    nothing else but the test's ROS domain and localhost discovery)."""
    env = {"HOME": os.environ.get("HOME", "/tmp"), "PATH": "/usr/bin:/bin",
           "ROS_DOMAIN_ID": str(domain), "ROS_AUTOMATIC_DISCOVERY_RANGE": "LOCALHOST"}
    setup = install.parent / "setup.bash"
    return subprocess.run(["bash", "-c", f"source {setup} && {command}"], env=env,
                          capture_output=True, text=True, timeout=120, cwd=install)


BAD_START = (
    ("terrain_node", "-p amplitude:=-1.0", "amplitude: must be >= 0 m"),
    ("vehicle_node", "-p chassis_mass:=-1", "chassis_mass: must be >= 10 kg"),
    ("passenger_node", "-p bar_length:=-1.0", "bar_length: must be >= 0.05 m"),
    ("stability_node", "-p settle_time:=-1.0", "settle_time: must be >= 0 s"),
    ("pipeline", "-p amplitude:=-1.0", "amplitude: must be >= 0 m"),
    ("recorder_node", "-p chunk_size:=1", "chunk_size"),
    ("replay_node", "-p path:=/nonexistent/x.mcap", "/nonexistent/x.mcap"),
    ("terrain_node", "-p max_samples_ahead:=2.5", "max_samples_ahead: must be an integer"),
)


def test_install_has_setup_bash_and_bad_start_up_values_are_one_line(colcon_install,
                                                                     ros_context):
    from concurrent.futures import ThreadPoolExecutor

    assert (colcon_install.parent / "setup.bash").is_file()
    domain = ros_context.get_domain_id()
    with ThreadPoolExecutor(4) as pool:
        results = list(pool.map(lambda case: _sourced(
            colcon_install, f"{_lib(colcon_install)}/{case[0]} --ros-args {case[1]}", domain),
            BAD_START))
    for (exe, _, reason), result in zip(BAD_START, results):
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2, (exe, result.returncode, result.stderr[-2000:])
        assert len(lines) == 1 and lines[0].startswith(f"{exe}: error: ") and reason in lines[0], \
            (exe, result.stderr)
        assert "Traceback" not in result.stdout + result.stderr


def test_no_command_needs_ament_prefix_path(colcon_install, ros_context, tmp_path):
    """``run --record`` from the venv (its message definitions from the venv's own prefix)
    and the installed ``vehicle-passenger`` from a sourced setup.bash, AMENT_PREFIX_PATH
    unset in both."""
    env = dict(os.environ, ROS_DOMAIN_ID=str(ros_context.get_domain_id()),
               ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    env.pop("AMENT_PREFIX_PATH", None)
    path = tmp_path / "run.mcap"
    result = subprocess.run([sys.executable, "-m", "vehicle_passenger", "run", "--duration",
                             "1", "--record", str(path)], env=env, capture_output=True,
                            text=True, timeout=180, cwd=tmp_path)
    assert result.returncode == 0, result.stderr[-3000:]
    from vehicle_passenger.recording import load

    rec = load(path, progress=False)
    assert rec.complete and len(rec.passenger) == 1001
    sourced = tmp_path / "sourced.mcap"
    result = _sourced(colcon_install, f"{_lib(colcon_install)}/vehicle-passenger run "
                      f"--duration 0.5 --record {sourced}", ros_context.get_domain_id())
    assert result.returncode == 0, result.stderr[-3000:]
    assert load(sourced, progress=False).complete


def test_installed_graph_follows_a_parameter_set_on_its_owner(colcon_install, ros_context):
    """terrain, vehicle, passenger and stability as separate installed processes; `ros2 param
    set /terrain_node amplitude 0.47` → the stability node's ERROR (the stable period-1
    motion is lost, seen in the identified pitch) within settle_time + a few seconds.  No
    orbit-tracking WARN before the change; after it, the impacts may leave the orbit predicted
    from the last identification before the next update sees the new road (a true WARN: the
    road changed), never once the ERROR is out."""
    env = installed_env(colcon_install, ros_context.get_domain_id())
    config = colcon_install / "share" / "vehicle_passenger" / "config"
    rtf, settle = 2.0, 10.0
    args = ["--ros-args", "--params-file", str(config / "paper.yaml"), "--params-file",
            str(config / "pipeline.yaml"), "-p", f"realtime_factor:={rtf}",
            "-p", "max_samples_ahead:=0", "-p", f"settle_time:={settle}",
            "-p", "speed:=10"]  # an integer for a double, as users type it
    procs = [subprocess.Popen([str(_lib(colcon_install) / exe), *args], env=env,
                              stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
             for exe in ("terrain_node", "vehicle_node", "passenger_node", "stability_node")]
    probe = Probe(context=ros_context)
    ex = EventsExecutor(context=ros_context)
    ex.add_node(probe)
    tracking, stability = "stability_node: orbit tracking", "stability_node: stability"
    try:
        assert spin_until(ex, lambda: probe.statuses.get(tracking, (None, ""))[1].startswith(
            "observed front-wall impacts follow"), 90.0), (probe.statuses, _output(procs))
        assert probe.statuses["stability_node: parameters"][1].startswith("following")
        assert probe.level(stability) == OK
        assert not [h for h in probe.history if h[0] == tracking and h[1] != OK]
        result = ros2_param_set(ex, probe, "/terrain_node", "amplitude", "0.47")
        assert result.successful, result.reason
        start = time.monotonic()
        assert spin_until(ex, lambda: probe.level(stability) == ERROR, settle / rtf + 10.0), \
            probe.statuses.get(stability)
        assert "no stable period-1" in probe.statuses[stability][1]
        assert time.monotonic() - start < settle / rtf + 10.0
        erred = len(probe.history)
        spin_until(ex, lambda: False, settle / rtf + 2.0)  # the new road's impacts come in
        assert not [h for h in probe.history[erred:] if h[0] == tracking and h[1] != OK], \
            [h for h in probe.history if h[0] == tracking][-5:]
        assert probe.statuses[tracking][1].startswith("no stable orbit predicted")
        assert all(p.poll() is None for p in procs), _output(procs)
    finally:
        for p in procs:
            if p.poll() is None:
                p.send_signal(signal.SIGINT)
        for p in procs:
            try:
                p.wait(timeout=20)
            except subprocess.TimeoutExpired:
                p.kill()
                p.wait(timeout=10)
        ex.shutdown()
        probe.destroy_node()


def _output(procs) -> str:
    out = []
    for p in procs:
        if p.poll() is not None:
            out.append(p.stdout.read()[-1500:])
    return "\n".join(out)

"""A real ROS 2 graph as a user starts it by hand: the installed executables (the suite's colcon
build), one process each, started in different orders with delays, a node restarted mid-run,
stopped with SIGINT / SIGTERM (also twice, as ``ros2 launch`` forwards Ctrl-C) while the data
flows.  Everything is seen from outside, through the topics and /diagnostics:

* whatever the order, the graph flows (passenger/state stamps advance) within a few seconds of
  the last start, and while it waits /diagnostics names what is missing;
* a node restarted mid-run: the graph flows again (no back-pressure stall);
* a recorder started before the graph records from the terrain's sample 0;
* every executable exits 0 on SIGINT or SIGTERM with no traceback.
"""

from __future__ import annotations

import re
import signal
import time

import pytest

from colcon_support import installed_env
from process_support import Graph
from ros_helpers import StampProbe, spin_until

pytestmark = [pytest.mark.ros, pytest.mark.slow, pytest.mark.timeout(240)]

NODES = ("terrain_node", "vehicle_node", "passenger_node", "stability_node")
#: Wall seconds between two starts (the lead saw the stall with 2-3 s).
DELAY = 2.0
#: Wall seconds the graph may take to flow after the last start ("a few seconds"; bounded for
#: 2 loaded cores: a process start alone takes 1-3 s here).
FLOW_TIMEOUT = 15.0
#: Simulation seconds passenger/state must advance by to count as flowing (at realtime_factor 1).
FLOWING = 1.0
#: Wall seconds a node's first /diagnostics may take to be seen (process start + discovery).
STATUS_TIMEOUT = 20.0

#: What /diagnostics says while a node waits for the one that is missing, by the node started
#: and the node not yet there: (status name, words in its message).
WAITING = {
    ("terrain_node", "vehicle_node"): ("terrain_node: pacing",
                                       "waiting to start: waiting for the parameters of "
                                       "/vehicle_node (half_wheelbase); terrain/road has 0 of 1 "
                                       "subscribers"),
    ("vehicle_node", "terrain_node"): ("vehicle_node: input",
                                       "no terrain/road samples yet: waiting for terrain_node "
                                       "(terrain/road has no publisher)"),
    ("passenger_node", "vehicle_node"): ("passenger_node: input",
                                         "no vehicle/state samples yet: waiting for vehicle_node "
                                         "(vehicle/state has no publisher)"),
}


@pytest.fixture
def graph(colcon_install, ros_context, tmp_path):
    """``(graph, probe, spin)``: the processes, a probe node in the test's domain, and
    ``spin(condition, timeout)``; every process is stopped (SIGKILL if need be) at the end."""
    from rclpy.experimental import EventsExecutor

    graph = Graph(colcon_install, installed_env(colcon_install, ros_context.get_domain_id()),
                  tmp_path)
    probe = StampProbe(context=ros_context)
    executor = EventsExecutor(context=ros_context)
    executor.add_node(probe)
    try:
        yield graph, probe, lambda condition, timeout: spin_until(executor, condition, timeout)
    finally:
        for process in graph.processes.values():
            if process.poll() is None:
                process.kill()
                process.wait(timeout=10)
        executor.shutdown()
        probe.destroy_node()


def _message(probe, name: str) -> str:
    return probe.statuses.get(name, (None, "", {}))[1]


def _flowing(probe, spin, timeout: float = FLOW_TIMEOUT) -> float:
    """Wait until passenger/state advances by :data:`FLOWING` s of simulation time from the
    first stamp seen from now on; the wall seconds it took (inf: it did not)."""
    start, seen = time.monotonic(), len(probe.passenger)

    def advanced() -> bool:
        new = probe.passenger[seen:]
        return bool(new) and new[-1] - new[0] >= FLOWING

    return time.monotonic() - start if spin(advanced, timeout) else float("inf")


#: A status each node publishes on /diagnostics once it is up.
UP = {"terrain_node": "terrain_node: pacing", "vehicle_node": "vehicle_node: input",
      "passenger_node": "passenger_node: input", "stability_node": "stability_node: stability"}


def _up(probe, spin, names) -> bool:
    """Every node of ``names`` is up (its /diagnostics seen): a signal then reaches a running
    node, not one still importing (a test of its own below)."""
    return spin(lambda: all(UP[n] in probe.statuses for n in names), STATUS_TIMEOUT)


def _stopped_cleanly(graph, names, *signals) -> None:
    """Send ``signals`` to each of ``names`` while the data flows: exit 0, no traceback."""
    for name in names:
        graph.signal(name, *signals)
    codes = graph.exit_codes(names)
    assert all(code == 0 for code in codes.values()), (codes, graph.dead())
    assert not graph.tracebacks(), graph.tracebacks()


ORDERS = {
    "the docs' order": (NODES, (signal.SIGINT,)),
    "reverse": (NODES[::-1], (signal.SIGTERM,)),
    "passenger first": (("passenger_node", "terrain_node", "stability_node", "vehicle_node"),
                        (signal.SIGINT, signal.SIGINT)),
    "vehicle last": (("stability_node", "passenger_node", "terrain_node", "vehicle_node"),
                     (signal.SIGTERM, signal.SIGINT)),
}


@pytest.mark.parametrize("order, signals", ORDERS.values(), ids=ORDERS.keys())
def test_any_start_order_ends_in_a_flowing_graph_and_stops_cleanly(graph, order, signals):
    graph, probe, spin = graph
    for k, name in enumerate(order):
        graph.start(name)
        missing = [m for m in order[k + 1:] if (name, m) in WAITING]
        if missing:  # while a node waits, /diagnostics says for what
            status, words = WAITING[name, missing[0]]
            assert spin(lambda: words in _message(probe, status), STATUS_TIMEOUT), (
                status, _message(probe, status), graph.dead())
        if k < len(order) - 1:
            spin(lambda: not graph.alive(), DELAY)
        assert graph.alive(), graph.dead()
    took = _flowing(probe, spin)
    assert took < FLOW_TIMEOUT, (
        f"passenger/state did not flow within {FLOW_TIMEOUT} s of the last start: "
        f"{len(probe.passenger)} samples, terrain: {_message(probe, 'terrain_node: pacing')}")
    # Stopped while the data flows, all at once.
    assert _up(probe, spin, order), sorted(probe.statuses)
    _stopped_cleanly(graph, order, *signals)


def test_a_node_restarted_mid_run_and_a_recorder_started_first(graph, tmp_path):
    from vehicle_passenger.analysis.recording_report import recording_start
    from vehicle_passenger.recording import load

    graph, probe, spin = graph
    recording = tmp_path / "graph.mcap"
    graph.start("recorder_node", f"path:={recording}")
    # The recorder is up before the graph: the terrain's start waits for its subscription.
    assert spin(lambda: "recording to" in _message(probe, "recorder: recording"),
                STATUS_TIMEOUT), graph.dead()
    for name in NODES:
        graph.start(name)
    assert _flowing(probe, spin) < FLOW_TIMEOUT, _message(probe, "terrain_node: pacing")
    assert _up(probe, spin, NODES), sorted(probe.statuses)
    for name, signum in (("passenger_node", signal.SIGTERM), ("vehicle_node", signal.SIGINT)):
        _stopped_cleanly(graph, [name], signum)
        graph.start(name)
        took = _flowing(probe, spin)
        assert took < FLOW_TIMEOUT, (name, _message(probe, "terrain_node: pacing"),
                                     _message(probe, "passenger_node: input"))
    # the window restarted at each restart, it did not stall (the pacing status is published
    # at 1 Hz: wait for the one after the second restart)
    resyncs = lambda: int(probe.statuses["terrain_node: pacing"][2]["resyncs"])  # noqa: E731
    assert spin(lambda: resyncs() >= 2, STATUS_TIMEOUT), probe.statuses["terrain_node: pacing"]
    _stopped_cleanly(graph, [*NODES, "recorder_node"], signal.SIGINT, signal.SIGINT)
    rec = load(recording, progress=False)
    assert rec.complete and rec.road["t"][0] == 0.0  # from sample 0
    assert recording_start(rec)["late"] is None


def test_the_pipeline_executable_says_what_it_runs_and_stops_on_sigterm(graph, ros_context):
    graph, probe, spin = graph
    graph.start("pipeline", "realtime_factor:=1.0")
    assert _flowing(probe, spin, FLOW_TIMEOUT + STATUS_TIMEOUT) < FLOW_TIMEOUT + STATUS_TIMEOUT
    _stopped_cleanly(graph, ["pipeline"], signal.SIGTERM)
    first = graph.log_files["pipeline"].read_text().splitlines()[0]
    assert re.fullmatch(
        r"pipeline: terrain_node -> vehicle_node -> passenger_node -> stability_node in one "
        rf"process, ROS domain {ros_context.get_domain_id()} \(ROS_DOMAIN_ID\); no end of "
        r"simulation time at realtime_factor 1; status: ros2 topic echo /diagnostics; "
        r"Ctrl-C stops", first), first


def test_the_recording_executables_and_commands_end_on_a_signal(graph, tmp_path):
    """recorder_node and replay_node, ``vehicle-passenger record`` and ``replay``, each sent a
    signal while the replay publishes into the recorder: exit 0, no traceback, a complete
    file."""
    from recording_support import write_synthetic_recording
    from vehicle_passenger.recording import load

    graph, probe, spin = graph
    source = tmp_path / "source.mcap"
    write_synthetic_recording(source, 2000)  # 2 s of samples: 40 s at rate 0.05

    def recording(path, messages_at_least: int) -> bool:
        values = probe.statuses.get("recorder: recording", (None, "", {}))[2]
        return (values.get("file") == str(path)
                and int(values.get("messages /passenger/state", 0)) >= messages_at_least)

    params = graph.install / "share" / "vehicle_passenger" / "config" / "paper.yaml"

    cases = (
        (("recorder_node", "recorder_node", "--ros-args", "-p", f"path:={tmp_path / 'a.mcap'}"),
         ("replay_node", "replay_node", "--ros-args", "-p", f"path:={source}", "-p",
          "rate:=0.05"), (signal.SIGINT, signal.SIGINT), tmp_path / "a.mcap"),
        (("record", "vehicle-passenger", "record", str(tmp_path / "b.mcap")),
         ("replay", "vehicle-passenger", "replay", str(source), "--rate", "0.05", "--params",
          str(params)),
         (signal.SIGTERM,), tmp_path / "b.mcap"),
    )
    for recorder, replay, signals, path in cases:
        graph.run(*recorder)
        graph.run(*replay)
        assert spin(lambda: recording(path, 20) or not graph.alive(recorder[0], replay[0]),
                    FLOW_TIMEOUT + STATUS_TIMEOUT), (
            probe.statuses.get("recorder: recording"), graph.dead())
        _stopped_cleanly(graph, [replay[0], recorder[0]], *signals)
        rec = load(path, progress=False)
        assert rec.complete and len(rec.passenger) >= 20, (path, rec.problems)


@pytest.mark.parametrize("signum", ["SIGINT", "SIGTERM"])
def test_a_signal_while_a_node_is_still_starting_ends_it_quietly(graph, signum):
    """A signal during the seconds of imports at start (``ros2 launch`` stopping a graph that
    is still coming up): exit 0, no traceback (the console script's flag is in first)."""
    graph, probe, spin = graph
    process = graph.start("stability_node")
    # As soon as the flag is in (the process catches SIGTERM: /proc's SigCgt), i.e. while
    # rclpy and scipy are still being imported.  (Python's own start-up before the console
    # script runs is the one moment no flag can cover.)
    assert spin(lambda: _catches_sigterm(process.pid) or process.poll() is not None,
                STATUS_TIMEOUT), graph.dead()
    graph.signal("stability_node", getattr(signal, signum))
    assert graph.exit_codes(["stability_node"]) == {"stability_node": 0}, graph.dead()
    assert not graph.tracebacks(), graph.tracebacks()
    assert "stability_node: stability" not in probe.statuses  # it never came up


def _catches_sigterm(pid: int) -> bool:
    """The process has a handler for SIGTERM (Python's default catches SIGINT only)."""
    try:
        status = open(f"/proc/{pid}/status").read()
    except OSError:
        return False
    caught = int(next(line.split()[1] for line in status.splitlines()
                      if line.startswith("SigCgt:")), 16)
    return bool(caught & (1 << (signal.SIGTERM - 1)))

"""What every node shares: model and node parameters declared from the tables with descriptors,
run-time validation with the model's reasons, ``/diagnostics`` reporting, publishers and
subscriptions made from :data:`vehicle_passenger.interfaces.TOPICS` (name, type and QoS of one
definition) and the ``main()`` of a node executable (:func:`run_node`)."""

from __future__ import annotations

import math
import sys
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Sequence

import rclpy
from diagnostic_msgs.msg import DiagnosticArray, DiagnosticStatus, KeyValue
from rcl_interfaces.msg import (FloatingPointRange, IntegerRange, ParameterDescriptor,
                                ParameterType, SetParametersResult)
from rclpy.clock import Clock, ClockType
from rclpy.exceptions import ParameterException
from rclpy.executors import ExternalShutdownException, SingleThreadedExecutor
from rclpy.node import Node
from rclpy.parameter import Parameter, parameter_value_to_python
from rclpy.parameter_client import AsyncParameterClient
from rclpy.parameter_event_handler import ParameterEventHandler
from rclpy.signals import SignalHandlerOptions

from vehicle_passenger.interfaces import DIAGNOSTICS_TOPIC, TOPICS_BY_NAME
from vehicle_passenger.model.parameters import (SPECS_BY_NAME, ParameterError, Parameters,
                                                make_parameters)
from vehicle_passenger.model.streaming import SampleError
from vehicle_passenger.monitoring import ModelHealth, SampleGate
from vehicle_passenger.monitoring.following import ParameterFollowing
from vehicle_passenger.nodes.parameters import (NODE_SPECS_BY_NAME, CheckedValues,
                                                NodeParameterSpec, check_values, owners_of)
from vehicle_passenger.nodes.signals import StopFlag
from vehicle_passenger.recording.cdr import JointStateCodec
from vehicle_passenger.recording.qos import to_rclpy
from vehicle_passenger.recording.schemas import message_class

#: One steady (wall) clock for every timer of the package's nodes: the EventsExecutor keeps one
#: clock manager per clock object, so timers share this one instead of a Clock each.
WALL_CLOCK = Clock(clock_type=ClockType.STEADY_TIME)

_TYPES = {"double": Parameter.Type.DOUBLE, "integer": Parameter.Type.INTEGER,
          "bool": Parameter.Type.BOOL, "string": Parameter.Type.STRING}


def topic_publisher(node: Node, name: str):
    """A publisher of the :data:`~vehicle_passenger.interfaces.TOPICS` entry ``name`` (its
    message type and QoS)."""
    topic = TOPICS_BY_NAME[name]
    return node.create_publisher(message_class(topic.type), name, to_rclpy(topic.qos))


def topic_subscription(node: Node, name: str, callback: Callable, *, raw: bool = False,
                       **kwargs: Any):
    """A subscription to the TOPICS entry ``name`` (``raw``: the callback gets the CDR bytes)."""
    topic = TOPICS_BY_NAME[name]
    return node.create_subscription(message_class(topic.type), name, callback,
                                    to_rclpy(topic.qos), raw=raw, **kwargs)


def waiting_for(subscription, topic: str) -> str:
    """What an input without samples waits for, in words: the node that publishes ``topic``
    (:data:`~vehicle_passenger.interfaces.TOPICS`), and whether the graph has its publisher."""
    source = TOPICS_BY_NAME[topic].publisher
    count = subscription.get_publisher_count()
    if count == 0:
        return f"waiting for {source} ({topic} has no publisher)"
    return f"waiting for {source}'s first sample ({topic} has {count} publisher" + (
        "s)" if count > 1 else ")")


class Session:
    """What :func:`ros_session` yields: ``status`` (the exit status), ``stop`` (the
    :class:`StopFlag`: a signal asked to stop), :meth:`running` and :meth:`on_exit`."""

    def __init__(self, stop: StopFlag) -> None:
        self.status = 0
        self.stop = stop
        self._cleanups: list[Callable[[], Any]] = []

    def running(self) -> bool:
        """Neither a signal nor an external shutdown asked to stop."""
        return not self.stop.set and rclpy.ok()

    def on_exit(self, cleanup: Callable[[], Any]) -> None:
        """Call ``cleanup`` (e.g. ``node.destroy_node``) when the session ends, last first."""
        self._cleanups.append(cleanup)


@contextmanager
def ros_session(args=None, *, errors: tuple = (), name: str = "") -> Iterator[Session]:
    """The frame of an executable's ``main()``: init rclpy without its signal handlers (a
    :class:`StopFlag` takes SIGINT and SIGTERM: the body's loop ends on it, see
    :meth:`Session.running`); an external shutdown ends the body quietly; a bad parameter
    (:class:`ParameterError`, or one rclpy refuses) or an exception of ``errors`` (a bad file)
    is one line ``<name>: error: ...`` on stderr and ``status`` 2 (``name``: default the
    executable's); then the cleanups run and rclpy shuts down.  From then on the process
    ignores SIGINT and SIGTERM (:meth:`StopFlag.ignore`): it is ending anyway."""
    stop = StopFlag.installed()  # (the console script's, if it installed one: entry.py)
    rclpy.init(args=args, signal_handler_options=SignalHandlerOptions.NO)
    session = Session(stop)
    try:
        yield session
    except (KeyboardInterrupt, ExternalShutdownException):
        pass
    except (ParameterError, ParameterException, *errors) as exc:
        print(f"{name or Path(sys.argv[0]).name}: error: {exc}", file=sys.stderr)
        session.status = 2
    finally:
        for cleanup in reversed(session._cleanups):
            cleanup()
        rclpy.try_shutdown()
        stop.ignore()


class StatePublisher:
    """The publisher of a node's JointState stream (``name`` = the stream's joints), published
    as CDR bytes (:class:`~vehicle_passenger.recording.cdr.JointStateCodec`: no message object
    per sample)."""

    def __init__(self, node: Node, topic: str, joints: tuple[str, ...]):
        self.publisher = topic_publisher(node, topic)
        self.codec = JointStateCodec(joints)

    def publish(self, sec: int, nanosec: int, position: Sequence[float],
                velocity: Sequence[float]) -> None:
        """One message stamped ``sec``, ``nanosec``."""
        self.publisher.publish(self.codec.encode(sec, nanosec, position, velocity))

    def get_subscription_count(self) -> int:
        return self.publisher.get_subscription_count()


def run_node(make_node: Callable[[], Node], args=None, *,
             done: Callable[[Any], bool] = lambda node: False, linger: float = 0.0,
             executor_class: type = SingleThreadedExecutor, errors: tuple = (),
             name: str = "") -> int:
    """The ``main()`` of a node executable (:func:`ros_session`): build the node, spin until
    SIGINT/SIGTERM, an external shutdown or ``done(node)``, then (not after a signal) ``linger``
    wall seconds more (the last messages reach the subscribers), destroy the node.  Returns the
    exit status (0 after a signal)."""
    with ros_session(args, errors=errors, name=name) as session:
        node = make_node()
        session.on_exit(node.destroy_node)
        executor = executor_class()
        # Shut down before the node is destroyed and rclpy shut down (cleanups run in reverse):
        # an executor left to the garbage collector at exit destroys its guard condition on an
        # invalid context ("Exception ignored in: Executor.__del__ ... InvalidHandle").
        session.on_exit(executor.shutdown)
        executor.add_node(node)
        # (EventsExecutor.spin() of rclpy 7.1 runs no callbacks here; spin_once does.)
        while session.running() and not done(node):
            executor.spin_once(timeout_sec=0.1)
        deadline = time.monotonic() + linger
        while session.running() and time.monotonic() < deadline:
            executor.spin_once(timeout_sec=0.05)
    return session.status


_OWN_TYPES = {bool: ParameterType.PARAMETER_BOOL, int: ParameterType.PARAMETER_INTEGER,
              float: ParameterType.PARAMETER_DOUBLE, str: ParameterType.PARAMETER_STRING}


def declare(node: Node, name: str, default: Any, description: str, *, read_only: bool = False,
            bounds: tuple[float, float] | None = None) -> None:
    """Declare a parameter of a node outside the tables (the recorder's, the replay's): its type
    is that of ``default``; ``bounds`` = ``(low, high)`` the allowed range."""
    descriptor = ParameterDescriptor(type=_OWN_TYPES[type(default)], read_only=read_only,
                                     description=description)
    if bounds is not None and isinstance(default, int):
        descriptor.integer_range = [IntegerRange(from_value=bounds[0], to_value=bounds[1],
                                                 step=1)]
    elif bounds is not None:
        descriptor.floating_point_range = [FloatingPointRange(from_value=bounds[0],
                                                              to_value=bounds[1])]
    node.declare_parameter(name, default, descriptor)


def model_descriptor(name: str) -> ParameterDescriptor:
    """The descriptor of model parameter ``name``.  Dynamically typed: an integer (``-p
    amplitude:=1``, ``ros2 param set ... amplitude 1``) is accepted for the double, and every
    value is checked by the node with the model's reason (:func:`check_values`), which is the
    one check: the range is stated in ``additional_constraints``, not as a
    ``floating_point_range``, which rclpy would enforce first with its own message (and which
    cannot express an exclusive bound)."""
    spec = SPECS_BY_NAME[name]
    low = ">" if spec.exclusive_minimum else ">="
    bounds = [f"{low} {spec.minimum:g}"] if math.isfinite(spec.minimum) else []
    if math.isfinite(spec.maximum):
        bounds.append(f"<= {spec.maximum:g}")
    descriptor = ParameterDescriptor(
        name=name, type=Parameter.Type.DOUBLE.value,
        description=f"{spec.description} ({spec.symbol}) [{spec.unit}]",
        additional_constraints=", ".join(bounds), dynamic_typing=True)
    return descriptor


def node_descriptor(name: str, spec: NodeParameterSpec | None = None) -> ParameterDescriptor:
    """The descriptor of a node parameter (``spec``: of another table than the nodes'):
    dynamically typed, its range stated in ``additional_constraints`` and checked by the node,
    as :func:`model_descriptor`."""
    spec = spec or NODE_SPECS_BY_NAME[name]
    unit = f" [{spec.unit}]" if spec.unit else ""
    return ParameterDescriptor(
        name=name, type=_TYPES[spec.type].value, description=spec.description + unit,
        additional_constraints=spec.range_text(), read_only=spec.read_only,
        dynamic_typing=True)


class Diagnostics:
    """The node's ``/diagnostics`` statuses: published at 1 Hz of wall time, at once whenever a
    check's level changes, and when only its message changes (e.g. a count in it) at most every
    ``min_interval`` seconds — a flood of bad input messages must not become a flood of
    /diagnostics, whose keep-last(100) subscribers would then drop other nodes' statuses.

    A check is a function returning a verdict ``(level, message, values)``
    (:mod:`vehicle_passenger.monitoring`); :meth:`refresh` re-evaluates one now.
    """

    def __init__(self, node: Node, period: float = 1.0, use_timer: bool = True,
                 min_interval: float = 0.1):
        self._node = node
        self._checks: dict[str, Any] = {}
        self._statuses: dict[str, DiagnosticStatus] = {}
        self._publisher = topic_publisher(node, DIAGNOSTICS_TOPIC)
        self._period = period
        self._min_interval = min(min_interval, period)
        self._last = -math.inf
        self._pending = False  # a message changed and is not published yet
        self.published = 0  # DiagnosticArray messages published
        self._timer = (node.create_timer(self._min_interval, self.tick, clock=WALL_CLOCK)
                       if use_timer else None)

    @property
    def period(self) -> float:
        """Seconds of wall time between the periodic publications of every status."""
        return self._period

    @period.setter
    def period(self, value: float) -> None:
        self._period = float(value)

    def tick(self) -> None:
        """Publish if the 1 Hz publication (or a held-back message change) is due; the timer
        runs this, loops that drive the node themselves call it."""
        elapsed = time.monotonic() - self._last
        if elapsed >= self._period:
            self.publish()
        elif self._pending and elapsed >= self._min_interval:
            self._send()

    def add(self, check: str, verdict) -> None:
        """Register ``verdict() -> (level, message, values)`` under ``check``."""
        self._checks[check] = verdict
        self.refresh(check)

    def refresh(self, check: str) -> None:
        """Re-evaluate ``check``; publish at once if its level changed, or if its message
        changed and the last publication is at least ``min_interval`` old (else soon, from
        :meth:`tick`)."""
        level, message, values = self._checks[check]()
        previous = self._statuses.get(check)
        status = self._status(check, level, message, values)
        self._statuses[check] = status
        if previous is None or previous.level != status.level:
            self._send()
        elif previous.message != message:
            if time.monotonic() - self._last >= self._min_interval:
                self._send()
            else:
                self._pending = True

    def _status(self, check, level, message, values) -> DiagnosticStatus:
        return DiagnosticStatus(
            level=bytes([level]), name=f"{self._node.get_name()}: {check}", message=message,
            hardware_id=self._node.get_fully_qualified_name(),
            values=[KeyValue(key=k, value=_text(v)) for k, v in (values or {}).items()])

    def level(self, check: str) -> int | None:
        status = self._statuses.get(check)
        return None if status is None else status.level[0]

    def message(self, check: str) -> str | None:
        status = self._statuses.get(check)
        return None if status is None else status.message

    def current(self) -> dict[str, tuple[int, str]]:
        """``{check: (level, message)}`` as last evaluated."""
        return {check: (s.level[0], s.message) for check, s in self._statuses.items()}

    def publish(self) -> None:
        """Re-evaluate every check and publish them all (the 1 Hz timer)."""
        for check, verdict in self._checks.items():
            self._statuses[check] = self._status(check, *verdict())
        self._send()

    def _send(self) -> None:
        if not self._statuses:
            return
        self._last = time.monotonic()
        self._pending = False
        self.published += 1
        msg = DiagnosticArray(status=list(self._statuses.values()))
        msg.header.stamp = self._node.get_clock().now().to_msg()
        self._publisher.publish(msg)


def _text(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.9g}"
    return str(value)


class ModelNode(Node):
    """A node with model parameters (the public names of ``PARAMETER_SPECS``) and node
    parameters, declared with descriptors and validated at run time with the model's reasons.

    Subclasses list ``MODEL_PARAMETERS`` (those the node owns) / ``NODE_PARAMETERS``,
    ``FOLLOWED_PARAMETERS`` (model parameters it needs from their owners,
    :class:`FollowedParameters`) and override :meth:`on_parameters_changed`.  ``self.params``
    is the current :class:`Parameters` (its own values and the followed ones; values the node
    neither owns nor follows keep the paper's defaults); ``self.settings`` the node parameters;
    ``self.parameters_known`` whether every owner it follows has answered.
    """

    MODEL_PARAMETERS: tuple[str, ...] = ()
    NODE_PARAMETERS: tuple[str, ...] = ()
    FOLLOWED_PARAMETERS: tuple[str, ...] = ()

    def __init__(self, node_name: str, *, use_timers: bool = True, **kwargs: Any):
        super().__init__(node_name, **kwargs)
        #: False: the node creates no timers and whoever spins it calls :meth:`tick` (the
        #: pipeline does: rclpy 7.1's EventsExecutor was seen to deadlock with timers under
        #: heavy subscription traffic)
        self.use_timers = use_timers
        for name in self.MODEL_PARAMETERS:
            self.declare_parameter(name, SPECS_BY_NAME[name].default, model_descriptor(name))
        for name in self.NODE_PARAMETERS:
            self.declare_parameter(name, NODE_SPECS_BY_NAME[name].default, node_descriptor(name))
        #: the values a set-parameters request was checked to give (:meth:`_validate`), kept
        #: for :meth:`_apply` so that each value is checked once
        self._accepted: tuple[tuple, CheckedValues] | None = None
        # Undeclared model values keep the paper's defaults.
        self.params: Parameters = Parameters()
        self.settings: dict[str, Any] = {}
        checked = self._candidate(self.get_parameters([*self.MODEL_PARAMETERS,
                                                       *self.NODE_PARAMETERS]))
        self.params, self.settings = checked.params, checked.settings
        self.diagnostics = Diagnostics(self, use_timer=use_timers)
        self.add_on_set_parameters_callback(self._validate)
        self.add_post_set_parameters_callback(self._apply)
        self.follower: FollowedParameters | None = None
        if self.FOLLOWED_PARAMETERS:
            self.follower = FollowedParameters(self, owners_of(self.FOLLOWED_PARAMETERS),
                                               self._on_followed)
            self.diagnostics.add("parameters", self.follower.following.verdict)
            if use_timers:
                self.create_timer(FOLLOW_PERIOD, self.follower.poll, clock=WALL_CLOCK)
            self.follower.poll()

    @property
    def parameters_known(self) -> bool:
        """Every owner the node follows has given its values."""
        return self.follower is None or self.follower.following.ready

    def _on_followed(self, changed: dict[str, Any], became_ready: bool) -> None:
        try:
            params = make_parameters(self.params, **changed)
        except ParameterError as exc:  # the owner checked them: not expected
            self.get_logger().error(f"followed parameters not taken: {exc}")
            return
        model_changed = params != self.params
        self.params = params
        self.diagnostics.refresh("parameters")
        if became_ready:
            self.on_parameters_known()
        if model_changed:
            self.on_parameters_changed(True, set())

    def on_parameters_known(self) -> None:
        """Called once, when every followed owner has first answered (override)."""

    def _validate(self, parameters: list[Parameter]) -> SetParametersResult:
        try:
            checked = self._candidate(parameters)
        except ParameterError as exc:
            return SetParametersResult(successful=False, reason=str(exc))
        self._accepted = (_request_key(parameters), checked)
        return SetParametersResult(successful=True)

    def _candidate(self, parameters: Iterable[Parameter]) -> CheckedValues:
        """The node's values with ``parameters`` applied, checked (names it does not declare
        are ignored: another callback owns them)."""
        mine = {*self.MODEL_PARAMETERS, *self.NODE_PARAMETERS}
        checked = check_values(self.params, {p.name: p.value for p in parameters
                                             if p.name in mine})
        self.check_settings(checked.params, {**self.settings, **checked.settings})
        return checked

    def check_settings(self, params: Parameters, settings: dict[str, Any]) -> None:
        """Raise :class:`ParameterError` if the combination is not acceptable (override)."""

    def _apply(self, parameters: list[Parameter]) -> None:
        accepted, self._accepted = self._accepted, None
        if accepted is not None and accepted[0] == _request_key(parameters):
            checked = accepted[1]
        else:  # rclpy runs _validate on the same request first; if not, check it here
            checked = self._candidate(parameters)
        model_changed = checked.params != self.params
        self.params = checked.params
        self.settings.update(checked.settings)
        if model_changed or checked.settings:
            self.on_parameters_changed(model_changed, set(checked.settings))

    def on_parameters_changed(self, model_changed: bool, settings_changed: set[str]) -> None:
        """Called after accepted changes (override)."""

    def tick(self) -> None:
        """Periodic duties, normally run by the node's timers; a loop that drives the
        executor itself (:meth:`Pipeline.spin_until`) calls this too (override, call super)."""
        self.diagnostics.tick()
        if self.follower is not None:
            self.follower.poll()

    def input_gate(self, names: tuple[str, ...], envelope=None) -> SampleGate:
        """The gate of a sample input (``names`` its joints, ``envelope`` its plausible values)
        with the node's input settings (:meth:`configure_gate`)."""
        gate = SampleGate(names, envelope=envelope)
        self.configure_gate(gate)
        return gate

    def configure_gate(self, gate: SampleGate) -> None:
        """Give ``gate`` the node's input settings ``gap_factor``, ``max_gap`` and
        ``resync_samples`` (at the start and after they changed)."""
        s = self.settings
        gate.gap_factor = s["gap_factor"]
        gate.max_gap = s["max_gap"]
        gate.resynchroniser.needed = s["resync_samples"]

    def take_sample(self, gate: SampleGate, health: ModelHealth, sample: tuple, what: str,
                    step: Callable[[float], Any], publish: Callable[[Any], None],
                    reset: Callable[[], None]) -> None:
        """One input sample ``(t, names, position, velocity)`` (``t`` its stamp in the node's
        time base, s): checked by ``gate``; if accepted ``step(t)`` runs the model and
        ``publish(result)`` the outputs.

        A sample that starts a new timeline (``Admission.resync``) first calls ``reset()``: the
        model starts afresh there.  A sample the model refuses (:class:`SampleError`,
        ``ValueError``, ``ArithmeticError`` — ``step`` raises ``FloatingPointError`` for a
        non-finite state) is counted as ``model_error``, logged as ``<what> sample`` and
        reported at ERROR on the ``model`` check: ``reset()`` drops the model and it restarts
        from its initial state at the next sample, or, when it failed within ``MIN_STEPS`` steps
        of its (re)start, it cannot proceed (``health.failed``) and every later sample is refused.
        The ``input`` status is refreshed whenever the gate's counts changed."""
        t = sample[0]
        admission = gate.check(*sample)
        if admission.accepted and health.failed:
            admission = gate.refuse()
        elif admission.accepted:
            if admission.resync:
                reset()
                self.get_logger().warning(
                    f"{what} samples resynchronised to a new timeline at t = {t!r} s: the "
                    f"model starts afresh there")
            try:
                result = step(t)
            except (SampleError, ValueError, ArithmeticError) as exc:
                admission = gate.refuse()
                restart = health.failure(t, str(exc))
                reset()
                self.get_logger().error(
                    f"{what} sample at t = {t!r} s: the model failed ({exc}); "
                    + ("restarting from the initial state at the next sample" if restart
                       else "it cannot proceed, no more samples are taken"))
                self.diagnostics.refresh("model")
            else:
                publish(result)
        if admission.changed:
            self.diagnostics.refresh("input")

#: Wall seconds between two looks at the followed owners' parameter services.
FOLLOW_PERIOD = 0.1
#: Wall seconds a get of an owner's parameters may take before it is sent again.
GET_TIMEOUT = 5.0


class FollowedParameters:
    """Model parameters a node follows from the nodes that own them (the rclpy glue of
    :class:`~vehicle_passenger.monitoring.following.ParameterFollowing`): an initial get per
    owner (an ``AsyncParameterClient``, sent once the owner's parameter services are up) and the
    owners' ``/parameter_events`` (rclpy's ``ParameterEventHandler``) after that; an owner whose
    services vanish is asked again when it is back.  ``owners`` = ``{node name: names}``, names
    relative to the follower's namespace.  ``on_change(changed, became_ready)`` gets the values
    that changed."""

    def __init__(self, node: Node, owners: dict[str, tuple[str, ...]],
                 on_change: Callable[[dict[str, Any], bool], None]):
        self._node = node
        namespace = node.get_namespace().rstrip("/")
        full = {f"{namespace}/{owner}": names for owner, names in owners.items()}
        self.following = ParameterFollowing(full)
        self._on_change = on_change
        self._clients = {owner: AsyncParameterClient(node, owner) for owner in full}
        self._asked_at: dict[str, float] = {}
        self._last_poll = -math.inf
        self._events = ParameterEventHandler(node)
        self._events.add_parameter_event_callback(self._on_event)

    def poll(self) -> None:
        """Look at the owners' services (at most every :data:`FOLLOW_PERIOD` s): ask those that
        came up, forget those that went away, ask again after :data:`GET_TIMEOUT`."""
        now = time.monotonic()
        if now - self._last_poll < FOLLOW_PERIOD:
            return
        self._last_poll = now
        up = [owner for owner, client in self._clients.items() if client.services_are_ready()]
        for owner in self._clients:
            if owner not in up and owner not in self.following.waiting_for():
                self.following.lost(owner)
                self._node.get_logger().warning(f"{owner} is gone: its last parameters stay "
                                                "in force until it is back")
                self._node.diagnostics.refresh("parameters")
            elif now - self._asked_at.get(owner, now) > GET_TIMEOUT:
                self._asked_at.pop(owner)
                self.following.failed(owner)
        for owner in self.following.to_ask(up):
            self._asked_at[owner] = now
            names = list(self.following.owners[owner])
            self._clients[owner].get_parameters(
                names, lambda future, owner=owner, names=names: self._answered(owner, names,
                                                                               future))

    def _answered(self, owner: str, names: list[str], future) -> None:
        if self._asked_at.pop(owner, None) is None:
            return  # timed out, asked again
        response = future.result() if future.exception() is None else None
        values = [] if response is None else [parameter_value_to_python(v)
                                              for v in response.values]
        if len(values) != len(names) or any(v is None for v in values):
            self._node.get_logger().warning(
                f"{owner} did not give {', '.join(names)}: asking again")
            self.following.failed(owner)
            return
        was_ready = self.following.ready
        changed = self.following.answered(owner, dict(zip(names, values)))
        self._on_change(changed, self.following.ready and not was_ready)

    def _on_event(self, event) -> None:
        values = {p.name: parameter_value_to_python(p.value)
                  for p in (*event.new_parameters, *event.changed_parameters)}
        changed = self.following.event(event.node, values)
        if changed:
            self._on_change(changed, False)


def _request_key(parameters: Iterable[Parameter]) -> tuple:
    """What identifies one set-parameters request: its names and values, in order."""
    return tuple((p.name, p.value) for p in parameters)

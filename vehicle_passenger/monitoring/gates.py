"""Input gates: checks of the messages a node takes in, counted by kind for ``/diagnostics``.

Each gate's ``check`` returns an :class:`Admission`: whether the input is accepted, why not, and
whether the gate's status changed (a count moved), so the node refreshes its ``input`` check
exactly then.  Pure Python (no rclpy).
"""

from __future__ import annotations

import math
from collections import Counter
from dataclasses import dataclass, field
from typing import Any, Sequence

from vehicle_passenger.model.streaming import all_finite
from vehicle_passenger.monitoring.gaps import DEFAULT_GAP_FACTOR, GapDetector
from vehicle_passenger.monitoring.levels import OK, WARN, Verdict
from vehicle_passenger.monitoring.plausibility import (DEFAULT_MAX_GAP, DEFAULT_RESYNC_SAMPLES,
                                                       Envelope, Resynchroniser,
                                                       impact_consistent)

#: Reasons a sample is rejected (the node keeps its last good state) ...
REJECTIONS = ("non_finite", "implausible_value", "wrong_names", "wrong_length",
              "repeated_stamp", "out_of_order_stamp", "stamp_jump", "model_error",
              "no_orientation")  # the last: an Imu input without orientation (REP-145)
#: ... and the one irregularity that is accepted but counted.
GAP = "gap"
#: A new timeline accepted after ``resync_samples`` samples rejected for their stamp only.
RESYNC = "resync"
#: The rejections that concern the stamp alone (candidates of a resynchronisation).
STAMP_PROBLEMS = frozenset({"repeated_stamp", "out_of_order_stamp", "stamp_jump"})


def _counted(counts: Counter, problem: str) -> Admission:
    """Count a rejection: the gate's status changed."""
    counts[problem] += 1
    return Admission(problem, changed=True)


def order_problem(stamp: float, last: float | None, max_gap: float = math.inf) -> str | None:
    """``repeated_stamp`` / ``out_of_order_stamp`` if ``stamp`` is not later than the last
    accepted one (``None``: none yet), ``stamp_jump`` if it is more than ``max_gap`` s later,
    else ``None``."""
    if last is None:
        return None
    if stamp > last:
        return "stamp_jump" if stamp - last > max_gap else None
    return "repeated_stamp" if stamp == last else "out_of_order_stamp"


@dataclass(frozen=True)
class Admission:
    """What a gate made of one input: ``problem`` is the rejection (``None``: accepted),
    ``changed`` whether a count moved (the gate's verdict may read differently now), ``index``
    the acknowledged sample of an :class:`AckGate`, ``resync`` that the input starts a new
    timeline (the node resets its model state before taking it)."""

    problem: str | None = None
    changed: bool = False
    index: int | None = None
    resync: bool = False

    @property
    def accepted(self) -> bool:
        return self.problem is None


# The two admissions of an accepted sample, shared (an Admission is immutable): the gates run
# once per sample of 1 kHz streams.
_ACCEPTED = Admission()
_ACCEPTED_CHANGED = Admission(changed=True)


class SampleGate:
    """Checks a stream of stamped samples ``(t, names, position, velocity)``.

    A sample is rejected (and counted) when a value is NaN/inf or outside ``envelope``
    (``implausible_value``), the names are not ``names``, the arrays are empty or of the wrong
    length, or its stamp is not later than the last accepted one (repeated or out of order) or
    more than ``max_gap`` s later (``stamp_jump``).  A sample after an interval longer than
    ``gap_factor`` times the nominal interval (the first one accepted) is accepted — the exact
    discretisations of the nodes are valid for any interval — but counted as a gap
    (:class:`GapDetector`).  ``resync_samples`` consecutive samples rejected for their stamp
    only but consistent with each other (:class:`Resynchroniser`) start a new timeline: the
    last of them is accepted with ``Admission.resync`` (counted as ``resync``).
    """

    def __init__(self, names: tuple[str, ...], gap_factor: float = DEFAULT_GAP_FACTOR, *,
                 envelope: Envelope | None = None, max_gap: float = DEFAULT_MAX_GAP,
                 resync_samples: int = DEFAULT_RESYNC_SAMPLES):
        self.names = tuple(names)
        self.counts: Counter = Counter()
        self.stamps = GapDetector(gap_factor=gap_factor)
        self.first_time: float | None = None  # s, the first accepted stamp
        self.accepted = 0
        self.envelope = envelope
        self.max_gap = max_gap  # s
        self.resynchroniser = Resynchroniser(resync_samples)
        self.resync_time: float | None = None  # s, the start of the last new timeline

    @property
    def gap_factor(self) -> float:
        return self.stamps.gap_factor

    @gap_factor.setter
    def gap_factor(self, value: float) -> None:
        self.stamps.gap_factor = value

    @property
    def last_time(self) -> float | None:
        """The last accepted stamp (s)."""
        return self.stamps.last_time

    @property
    def nominal_interval(self) -> float | None:
        return self.stamps.nominal_interval

    def check(self, t: float, names: Sequence[str], position: Sequence[float],
              velocity: Sequence[float]) -> Admission:
        """Accept (possibly counting a gap) or reject (counting why) one sample."""
        problem = self._problem(t, names, position, velocity)
        if problem is not None:
            if problem in STAMP_PROBLEMS and self.resynchroniser.offer(t, self.max_gap):
                return self._resync(t)
            return self.reject(problem)
        if self.resynchroniser.run:
            self.resynchroniser.clear()
        gap = self.stamps.step(t) is not None
        if gap:
            self.counts[GAP] += 1
        if self.first_time is None:
            self.first_time = t
        self.accepted += 1
        return _ACCEPTED_CHANGED if gap else _ACCEPTED

    def _resync(self, t: float) -> Admission:
        """Accept ``t`` as the first sample of a new timeline (the gap rule starts afresh)."""
        self.stamps = GapDetector(gap_factor=self.gap_factor, last_time=t)
        self.counts[RESYNC] += 1
        self.resync_time = t
        self.accepted += 1
        return Admission(changed=True, resync=True)

    def reject(self, problem: str) -> Admission:
        """Count a rejection of ``problem``."""
        return _counted(self.counts, problem)

    def refuse(self) -> Admission:
        """The model refused a sample :meth:`check` accepted: counted as ``model_error`` and
        no longer as accepted (``accepted`` stays the number of samples the node output)."""
        self.accepted -= 1
        return _counted(self.counts, "model_error")

    def _problem(self, t, names, position, velocity) -> str | None:
        n = len(self.names)
        if len(position) != n or len(velocity) != n:
            return "wrong_length"
        if tuple(names) != self.names:
            return "wrong_names"
        if not all_finite((t,), position, velocity):
            return "non_finite"
        if self.envelope is not None and not self.envelope.contains(position, velocity):
            return "implausible_value"
        return order_problem(t, self.last_time, self.max_gap)

    @property
    def rejected(self) -> int:
        return sum(self.counts[r] for r in REJECTIONS)

    def verdict(self, topic: str, waiting: str = "") -> Verdict:
        """The ``input`` check; ``waiting``: what a stream without samples waits for, in words
        (from the node: which publisher is missing)."""
        values: dict[str, Any] = {"accepted": self.accepted, "rejected": self.rejected,
                                  "gaps": self.counts[GAP], "resyncs": self.counts[RESYNC],
                                  "first_stamp": ("none" if self.first_time is None
                                                  else self.first_time)}
        values.update({r: self.counts[r] for r in REJECTIONS})
        resyncs = self.counts[RESYNC]
        resynced = (f"; resynchronised {resyncs} times to a new timeline (the last at t = "
                    f"{self.resync_time:.6f} s, model state reset)" if resyncs else "")
        if self.rejected:
            kinds = ", ".join(f"{self.counts[r]} {r}" for r in REJECTIONS if self.counts[r])
            gaps = f"; {self.counts[GAP]} gaps" if self.counts[GAP] else ""
            return (WARN, f"{self.rejected} bad {topic} samples ignored ({kinds}){gaps}; the "
                          f"state is kept from the last good sample{resynced}", values)
        if self.counts[GAP]:
            return (WARN, f"{self.counts[GAP]} gaps in the {topic} samples (integrated across "
                          f"exactly, but the input between the samples is interpolated)", values)
        if self.first_time is None:
            return (OK, f"no {topic} samples yet" + (f": {waiting}" if waiting else ""), values)
        return (OK, f"{topic} samples regular since t = {self.first_time:.6f} s", values)


def _rejections_verdict(topic: str, what: str, accepted: int, counts: Counter,
                        kinds: Sequence[str], kept: str) -> Verdict:
    """WARN naming the counts by kind once anything was rejected, else OK."""
    rejected = sum(counts[k] for k in kinds)
    values: dict[str, Any] = {"accepted": accepted, "rejected": rejected}
    values.update({k: counts[k] for k in kinds})
    if rejected:
        listed = ", ".join(f"{counts[k]} {k}" for k in kinds if counts[k])
        return WARN, f"{rejected} bad {topic} {what} ignored ({listed}); {kept}", values
    return OK, f"{topic} {what} regular", values


#: Reasons an observed impact message is rejected (statistics and tracking are not touched).
IMPACT_REJECTIONS = ("non_finite", "unknown_wall", "implausible_value", "repeated_stamp",
                     "out_of_order_stamp", "stamp_jump")


@dataclass
class ImpactGate:
    """Checks the stream of observed impacts ``(t, wall, Θ̇ before, Θ̇ after, energy)``.

    An impact is rejected (and counted) when a value is NaN/inf, its wall is not known
    (``wall`` is None: the frame named neither wall), or its time is not later than the last
    accepted impact's — impact times are strictly increasing, so a repeated or earlier stamp
    is a duplicate or a stale message —, or more than ``max_gap`` s later (``stamp_jump``);
    with ``inertia`` (mL², kg m²) set, an impact that breaks the impact law
    (:func:`impact_consistent`) is ``implausible_value``.  Long intervals within ``max_gap``
    are not irregular (the passenger may rest on a wall): the orbit tracking judges them.
    ``resync_samples`` consecutive impacts rejected for their stamp only but consistent with
    each other start a new timeline, as in :class:`SampleGate`.
    """

    counts: Counter = field(default_factory=Counter)
    last_time: float | None = None
    accepted: int = 0
    inertia: float | None = None  # kg m², mL² of the impact law
    max_gap: float = DEFAULT_MAX_GAP  # s
    resynchroniser: Resynchroniser = field(default_factory=Resynchroniser)
    resync_time: float | None = None  # s, the start of the last new timeline

    def check(self, t: float, wall: int | None, velocity_before: float,
              velocity_after: float, energy: float) -> Admission:
        """Accept or reject (counting why) one impact."""
        problem = None
        if not all(math.isfinite(v) for v in (t, velocity_before, velocity_after, energy)):
            problem = "non_finite"
        elif wall is None:
            problem = "unknown_wall"
        else:
            # the stamp first: a stale copy is a stale copy whatever it says
            problem = order_problem(t, self.last_time, self.max_gap)
            if self.inertia is not None and not impact_consistent(
                    self.inertia, velocity_before, velocity_after, energy):
                problem = problem or "implausible_value"
                if problem in STAMP_PROBLEMS:  # not a candidate of a new timeline
                    return _counted(self.counts, problem)
        resync = problem in STAMP_PROBLEMS and self.resynchroniser.offer(t, self.max_gap)
        if problem is not None and not resync:
            return _counted(self.counts, problem)
        if resync:
            self.counts[RESYNC] += 1
            self.resync_time = t
        else:
            self.resynchroniser.clear()
        self.last_time = t
        self.accepted += 1
        return Admission(changed=resync, resync=resync)

    @property
    def rejected(self) -> int:
        return sum(self.counts[r] for r in IMPACT_REJECTIONS)

    def verdict(self, topic: str) -> Verdict:
        level, message, values = _rejections_verdict(
            topic, "messages", self.accepted, self.counts, IMPACT_REJECTIONS,
            "the impact statistics and the orbit tracking use the good ones only")
        values["resyncs"] = self.counts[RESYNC]
        if self.counts[RESYNC]:
            level = WARN
            message += (f"; resynchronised {self.counts[RESYNC]} times to a new timeline (the "
                        f"last at t = {self.resync_time:.6f} s, orbit tracking restarted)")
        return level, message, values


#: Reasons an acknowledgement (a ``passenger/state`` stamp seen by the terrain) is ignored.
ACK_REJECTIONS = ("malformed", "off_grid", "unpublished_sample", "repeated_stamp",
                  "out_of_order_stamp")


@dataclass
class AckGate:
    """Checks the acknowledgements that pace the terrain: stamps of ``passenger/state``, each
    naming the road sample ``k`` (stamped ``k / rate``) that the passenger has processed.

    Ignored (and counted): a message without a readable stamp (``t`` None: ``malformed``), a
    stamp more than ``tolerance`` sample intervals from ``k / rate`` (``off_grid``), a sample
    that was never published — negative, or beyond the last one published
    (``unpublished_sample``; accepting it would open the back-pressure window over samples
    nobody has processed), and a stamp not later than the last accepted one (``repeated_stamp``,
    ``out_of_order_stamp``).  The values of the message do not matter here: it acknowledges a
    sample, the passenger and the recorder judge its contents.
    """

    rate: float
    tolerance: float = 0.01
    counts: Counter = field(default_factory=Counter)
    last_index: int | None = None
    accepted: int = 0

    def check(self, t: float | None, last_published: int) -> Admission:
        """Accept (``index`` = the acknowledged sample) or ignore (counting why) one stamp."""
        problem = None
        k = None
        if t is None or not math.isfinite(t):
            problem = "malformed"
        else:
            x = t * self.rate
            k = round(x)
            if abs(x - k) > self.tolerance:
                problem = "off_grid"
            elif k < 0 or k > last_published:
                problem = "unpublished_sample"
            else:
                problem = order_problem(k, self.last_index)
        if problem is not None:
            return _counted(self.counts, problem)
        self.last_index = k
        self.accepted += 1
        return Admission(index=k)

    @property
    def rejected(self) -> int:
        return sum(self.counts[r] for r in ACK_REJECTIONS)

    def verdict(self, topic: str) -> Verdict:
        return _rejections_verdict(topic, "acknowledgements", self.accepted, self.counts,
                                   ACK_REJECTIONS, "the pacing follows the good ones only")

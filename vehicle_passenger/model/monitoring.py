"""Online monitoring: input-sample checks, impact limits, orbit stability and the comparison of
observed impacts with the predicted period-1 orbit.

Pure numpy/math (no rclpy): the nodes feed these objects with numbers and publish the verdicts
on ``/diagnostics``.  A verdict is ``(level, message, values)`` with ``level`` one of
:data:`OK`, :data:`WARN`, :data:`ERROR` (the byte values of ``diagnostic_msgs/DiagnosticStatus``),
``message`` a sentence saying what it means for the passenger and ``values`` key/value details.
"""

from __future__ import annotations

import math
from collections import Counter, deque
from dataclasses import dataclass, field
from typing import Any, Iterable, Sequence

OK, WARN, ERROR = 0, 1, 2
LEVEL_NAMES = {OK: "OK", WARN: "WARN", ERROR: "ERROR"}

Verdict = tuple[int, str, dict[str, Any]]

# -- input samples ----------------------------------------------------------------------------

#: Reasons a sample is rejected (the node keeps its last good state) ...
REJECTIONS = ("non_finite", "wrong_names", "wrong_length", "repeated_stamp",
              "out_of_order_stamp", "model_error")
#: ... and the one irregularity that is accepted but counted.
GAP = "gap"


#: A step between two stamps of a sample stream longer than this many nominal sample intervals
#: is a gap (the default of every gap detector: the nodes' ``gap_factor``, the recorder's, the
#: reader's).
DEFAULT_GAP_FACTOR = 1.5


def missing_samples(step: float, interval: float) -> int:
    """Samples missing in a step of ``step`` s between two stamps of a stream sampled every
    ``interval`` s: ``round(step / interval) - 1``, at least 1 (the step is a gap)."""
    return max(1, int(round(step / interval)) - 1)


@dataclass(frozen=True)
class Gap:
    """Samples missing from a stream: its stamps jump from ``start`` to ``end`` (s)."""

    topic: str
    start: float  # s, the last stamp before the gap
    end: float  # s, the first stamp after it
    missing: int  # samples missing, estimated as round((end - start) / interval) - 1
    interval: float = math.nan  # s, the stream's nominal sample interval

    def describe(self) -> str:
        """The gap in words (``vehicle/state: no samples between 1.000000 s and ...``)."""
        return (f"{self.topic}: no samples between {self.start:.6f} s and {self.end:.6f} s "
                f"({self.missing} missing)")


@dataclass
class GapDetector:
    """Finds the gaps in the stamps (s) of one sample stream, as they arrive.

    The nominal interval is the stream's first interval; a later step longer than
    ``gap_factor`` times it is a :class:`Gap`.  A stamp not later than the last one is ignored
    (neither a gap nor the new last stamp: the nodes reject such samples).
    """

    topic: str = ""
    gap_factor: float = DEFAULT_GAP_FACTOR
    last_time: float | None = None  # s
    nominal_interval: float | None = None  # s
    gaps: int = 0
    missing: int = 0  # samples missing in all gaps
    last_gap: Gap | None = None

    def step(self, t: float) -> Gap | None:
        """Take the stamp ``t`` (s); the :class:`Gap` it ends, if it ends one."""
        if self.last_time is not None:
            interval = t - self.last_time
            if not interval > 0:
                return None
            if self.nominal_interval is None:
                self.nominal_interval = interval
            elif interval > self.gap_factor * self.nominal_interval:
                gap = Gap(self.topic, self.last_time, t,
                          missing_samples(interval, self.nominal_interval), self.nominal_interval)
                self.gaps += 1
                self.missing += gap.missing
                self.last_gap = gap
                self.last_time = t
                return gap
        self.last_time = t
        return None


class StreamGaps:
    """:class:`GapDetector` s for several sample streams (by topic) and their verdict."""

    def __init__(self, topics: Iterable[str], gap_factor: float = DEFAULT_GAP_FACTOR):
        self.detectors = {topic: GapDetector(topic, gap_factor) for topic in topics}

    @property
    def gap_factor(self) -> float:
        return next(iter(self.detectors.values())).gap_factor if self.detectors else math.nan

    @gap_factor.setter
    def gap_factor(self, value: float) -> None:
        for detector in self.detectors.values():
            detector.gap_factor = value

    def step(self, topic: str, t: float) -> Gap | None:
        """Take stamp ``t`` (s) of ``topic``; the :class:`Gap` it ends, if any."""
        return self.detectors[topic].step(t)

    def verdict(self) -> Verdict:
        """WARN naming each stream with gaps (its last gap: start, end, samples missing)."""
        with_gaps = [d for d in self.detectors.values() if d.gaps]
        values: dict[str, Any] = {"gaps": sum(d.gaps for d in with_gaps),
                                  "missing samples": sum(d.missing for d in with_gaps),
                                  "gap_factor": self.gap_factor}
        for d in self.detectors.values():
            values[f"gaps {d.topic}"] = d.gaps
            if d.last_gap is not None:
                values[f"last gap {d.topic}"] = (f"{d.last_gap.start:.9f} s to "
                                                 f"{d.last_gap.end:.9f} s, "
                                                 f"{d.last_gap.missing} missing")
        if not with_gaps:
            return (OK, "no gaps in the sample streams "
                        f"({', '.join(self.detectors)})", values)
        parts = [f"{d.gaps} gap{'s' if d.gaps > 1 else ''} in {d.topic} ({d.missing} samples "
                 f"missing), the last between {d.last_gap.start:.6f} s and "
                 f"{d.last_gap.end:.6f} s ({d.last_gap.missing} missing)" for d in with_gaps]
        return (WARN, "; ".join(parts) + ": the recording has no samples there", values)


class SampleGate:
    """Checks a stream of stamped samples ``(t, names, position, velocity)``.

    A sample is rejected (and counted) when a value is NaN/inf, the names are not ``names``,
    the arrays are empty or of the wrong length, or its stamp is not later than the last
    accepted one (repeated or out of order).  A sample after an interval longer than
    ``gap_factor`` times the nominal interval (the first one accepted) is accepted — the exact
    discretisations of the nodes are valid for any interval — but counted as a gap
    (:class:`GapDetector`).
    """

    def __init__(self, names: tuple[str, ...], gap_factor: float = DEFAULT_GAP_FACTOR):
        self.names = tuple(names)
        self.counts: Counter = Counter()
        self.stamps = GapDetector(gap_factor=gap_factor)
        self.first_time: float | None = None  # s, the first accepted stamp
        self.accepted = 0
        self.last_problem: str | None = None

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
              velocity: Sequence[float]) -> str | None:
        """``None`` if the sample is accepted (possibly counted as a gap), else the rejection."""
        problem = self._problem(t, names, position, velocity)
        if problem is not None:
            self.counts[problem] += 1
            self.last_problem = problem
            return problem
        if self.stamps.step(t) is not None:
            self.counts[GAP] += 1
            self.last_problem = GAP
        if self.first_time is None:
            self.first_time = t
        self.accepted += 1
        return None

    def _problem(self, t, names, position, velocity) -> str | None:
        n = len(self.names)
        if len(position) != n or len(velocity) != n:
            return "wrong_length"
        if tuple(names) != self.names:
            return "wrong_names"
        if not math.isfinite(t) or not all(math.isfinite(v) for v in (*position, *velocity)):
            return "non_finite"
        if self.last_time is not None:
            if t == self.last_time:
                return "repeated_stamp"
            if t < self.last_time:
                return "out_of_order_stamp"
        return None

    @property
    def rejected(self) -> int:
        return sum(self.counts[r] for r in REJECTIONS)

    def verdict(self, topic: str) -> Verdict:
        values: dict[str, Any] = {"accepted": self.accepted, "rejected": self.rejected,
                                  "gaps": self.counts[GAP],
                                  "first_stamp": ("none" if self.first_time is None
                                                  else self.first_time)}
        values.update({r: self.counts[r] for r in REJECTIONS})
        if self.rejected:
            kinds = ", ".join(f"{self.counts[r]} {r}" for r in REJECTIONS if self.counts[r])
            gaps = f"; {self.counts[GAP]} gaps" if self.counts[GAP] else ""
            return (WARN, f"{self.rejected} bad {topic} samples ignored ({kinds}){gaps}; the "
                          f"state is kept from the last good sample", values)
        if self.counts[GAP]:
            return (WARN, f"{self.counts[GAP]} gaps in the {topic} samples (integrated across "
                          f"exactly, but the input between the samples is interpolated)", values)
        if self.first_time is None:
            return (OK, f"no {topic} samples yet", values)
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
IMPACT_REJECTIONS = ("non_finite", "unknown_wall", "repeated_stamp", "out_of_order_stamp")


@dataclass
class ImpactGate:
    """Checks the stream of observed impacts ``(t, wall, Θ̇ before, Θ̇ after, energy)``.

    An impact is rejected (and counted) when a value is NaN/inf, its wall is not known
    (``wall`` is None: the frame named neither wall), or its time is not later than the last
    accepted impact's — impact times are strictly increasing, so a repeated or earlier stamp
    is a duplicate or a stale message.  Long intervals are not irregular (the passenger may
    rest on a wall): they are not counted here; the orbit tracking judges them.
    """

    counts: Counter = field(default_factory=Counter)
    last_time: float | None = None
    accepted: int = 0
    last_problem: str | None = None

    def check(self, t: float, wall: int | None, velocity_before: float,
              velocity_after: float, energy: float) -> str | None:
        """``None`` if the impact is accepted, else the rejection (counted)."""
        problem = None
        if not all(math.isfinite(v) for v in (t, velocity_before, velocity_after, energy)):
            problem = "non_finite"
        elif wall is None:
            problem = "unknown_wall"
        elif self.last_time is not None and t == self.last_time:
            problem = "repeated_stamp"
        elif self.last_time is not None and t < self.last_time:
            problem = "out_of_order_stamp"
        if problem is not None:
            self.counts[problem] += 1
            self.last_problem = problem
            return problem
        self.last_time = t
        self.accepted += 1
        return None

    @property
    def rejected(self) -> int:
        return sum(self.counts[r] for r in IMPACT_REJECTIONS)

    def verdict(self, topic: str) -> Verdict:
        return _rejections_verdict(topic, "messages", self.accepted, self.counts,
                                   IMPACT_REJECTIONS, "the impact statistics and the orbit "
                                   "tracking use the good ones only")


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
    last_problem: str | None = None

    def check(self, t: float | None, last_published: int) -> int | None:
        """The acknowledged sample index, or ``None`` if the message is ignored (counted)."""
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
            elif self.last_index is not None and k == self.last_index:
                problem = "repeated_stamp"
            elif self.last_index is not None and k < self.last_index:
                problem = "out_of_order_stamp"
        if problem is not None:
            self.counts[problem] += 1
            self.last_problem = problem
            return None
        self.last_index = k
        self.accepted += 1
        return k

    @property
    def rejected(self) -> int:
        return sum(self.counts[r] for r in ACK_REJECTIONS)

    def verdict(self, topic: str) -> Verdict:
        return _rejections_verdict(topic, "acknowledgements", self.accepted, self.counts,
                                   ACK_REJECTIONS, "the pacing follows the good ones only")


# -- impact limits ----------------------------------------------------------------------------

def impact_limit_verdict(impacts: Iterable[Any], velocity_limit: float, energy_limit: float
                         ) -> Verdict:
    """ERROR if any impact (objects with ``velocity_before``, ``energy``, ``time``, ``wall``)
    exceeds the velocity or the energy limit; the worst one is named."""
    worst_v = max(impacts, key=lambda i: abs(i.velocity_before), default=None)
    impacts = list(impacts) if not isinstance(impacts, list) else impacts
    worst_e = max(impacts, key=lambda i: i.energy, default=None)
    values: dict[str, Any] = {"velocity_limit": velocity_limit, "energy_limit": energy_limit,
                              "impacts": len(impacts)}
    if worst_v is None:
        return (OK, "no impacts yet", values)
    values.update({"max_velocity": abs(worst_v.velocity_before), "max_energy": worst_e.energy})
    problems = []
    if abs(worst_v.velocity_before) > velocity_limit:
        problems.append(f"hit the {_wall_name(worst_v.wall)} at {abs(worst_v.velocity_before):.3g} "
                        f"rad/s (t = {worst_v.time:.6g} s), above the limit {velocity_limit:g} rad/s")
    if worst_e.energy > energy_limit:
        problems.append(f"an impact on the {_wall_name(worst_e.wall)} dissipated "
                        f"{worst_e.energy:.4g} J (t = {worst_e.time:.6g} s), above the limit "
                        f"{energy_limit:g} J")
    if problems:
        return (ERROR, "the passenger " + " and ".join(problems) + ": risk of injury", values)
    return (OK, f"impacts within the limits (max {values['max_velocity']:.3g} rad/s, "
                f"{values['max_energy']:.4g} J)", values)


class ImpactPeaks:
    """Running maxima of impact velocity and energy (what :func:`impact_limit_verdict` needs)."""

    def __init__(self) -> None:
        self.count = 0
        self.fastest = None
        self.most_energetic = None

    def add(self, impact: Any) -> None:
        self.count += 1
        if self.fastest is None or abs(impact.velocity_before) > abs(self.fastest.velocity_before):
            self.fastest = impact
        if self.most_energetic is None or impact.energy > self.most_energetic.energy:
            self.most_energetic = impact

    def verdict(self, velocity_limit: float, energy_limit: float) -> Verdict:
        peaks = [i for i in (self.fastest, self.most_energetic) if i is not None]
        level, message, values = impact_limit_verdict(peaks, velocity_limit, energy_limit)
        values["impacts"] = self.count
        return level, message, values


def _wall_name(wall: int) -> str:
    return {1: "front wall", 2: "rear wall"}.get(wall, f"wall {wall}")


# -- orbit stability --------------------------------------------------------------------------

BIFURCATION_WORDS = {
    "period_doubling": ("a period-doubling bifurcation (an eigenvalue near -1)",
                        "a slightly rougher road makes the passenger's impacts alternate "
                        "between two different patterns (period-2 motion, then chaos)"),
    "saddle_node": ("a saddle-node bifurcation (an eigenvalue near +1)",
                    "the regular impact motion can vanish suddenly and the passenger jump to a "
                    "different, possibly more violent, impact motion"),
    "neimark_sacker": ("a Neimark-Sacker bifurcation (complex eigenvalues near the unit circle)",
                       "the impact timing can start to drift (quasi-periodic, irregular "
                       "impacts)"),
}


def stable_orbit(orbits: Sequence[Any]) -> Any | None:
    """The stable period-1 orbit the monitor follows: the stable one with the fewest forcing
    periods N (then the least impact energy), or ``None``."""
    stable = [o for o in orbits if o.is_stable]
    if not stable:
        return None
    return min(stable, key=lambda o: (o.periods, sum(o.impact_energy)))


def stability_verdict(orbits: Sequence[Any], margin: float, proximity=None) -> Verdict:
    """ERROR if no stable period-1 orbit exists; WARN if the stable orbit's eigenvalues are
    within ``margin`` of a bifurcation (naming which); else OK.

    ``proximity(eigenvalues) -> {"period_doubling": d, "saddle_node": d, "neimark_sacker": d}``
    (default :func:`vehicle_passenger.model.periodic.bifurcation_proximity`).
    """
    if proximity is None:
        from .periodic import bifurcation_proximity as proximity
    values: dict[str, Any] = {"orbits": len(orbits),
                              "unstable_orbits": sum(1 for o in orbits if not o.is_stable),
                              "margin": margin}
    orbit = stable_orbit(orbits)
    if orbit is None:
        if orbits:
            values["classifications"] = ", ".join(o.classification for o in orbits)
            return (ERROR, "no stable period-1 impact motion (the period-1 orbits are "
                           f"{values['classifications']}): the passenger's impacts will be "
                           "irregular (period-2 or chaotic)", values)
        return (ERROR, "no period-1 impact motion exists for these parameters: the passenger's "
                       "impacts will be irregular (period-2 or chaotic) or it does not reach "
                       "both walls", values)
    distances = proximity(orbit.eigenvalues)
    values.update({"classification": orbit.classification, "periods": orbit.periods,
                   "velocity_i": orbit.velocity_i, "phase_i": orbit.phase_i})
    for k, lam in enumerate(orbit.eigenvalues):
        values[f"eigenvalue_{k + 1}"] = f"{complex(lam).real:.6g}{complex(lam).imag:+.6g}i"
    values.update({f"distance_{name}": d for name, d in distances.items()})
    near = sorted((d, name) for name, d in distances.items() if d < margin)
    if near:
        d, name = near[0]
        what, meaning = BIFURCATION_WORDS[name]
        return (WARN, f"the stable period-1 impact motion ({orbit.classification}) is close to "
                      f"{what}, distance {d:.3g} < {margin:g}: {meaning}", values)
    return (OK, f"stable period-1 impact motion ({orbit.classification}): the passenger hits "
                f"the front and the rear wall once every {orbit.periods} road period(s), "
                f"regularly", values)


# -- observed impacts against the predicted orbit --------------------------------------------

def wrap_angle(angle: float) -> float:
    """``angle`` wrapped into (-π, π]."""
    wrapped = math.remainder(angle, 2.0 * math.pi)
    return math.pi if wrapped == -math.pi else wrapped


def impact_phase(time: float, omega: float) -> float:
    """The forcing phase ωt mod 2π of an impact at ``time`` (rad, in [0, 2π))."""
    return (omega * time) % (2.0 * math.pi)


#: Cap on the front-wall impacts an :class:`OrbitMonitor` keeps within its window.
MAX_RECENT = 4096


@dataclass
class OrbitMonitor:
    """Compares observed front-wall impacts with a predicted period-1 orbit.

    After ``settle_time`` of simulation time from ``t_start`` (the start or the last parameter
    change), the front-wall impacts of the last ``window`` orbit periods (``window × N × T``)
    must each have a phase ωt mod 2π within ``phase_tolerance`` of ``predicted_phase`` and a
    velocity (the same quantity as ``predicted_velocity``) within ``velocity_tolerance``, and
    there must be one per orbit period (± 1 over the window).

    Memory: only the front-wall impacts of the last ``window × N × T`` are kept (older ones are
    dropped as simulation time advances), at most :data:`MAX_RECENT` of them (a cap for
    chatter), so a monitor's size does not grow with the length of the run.
    """

    omega: float
    periods: int
    predicted_phase: float | None
    predicted_velocity: float | None
    t_start: float
    settle_time: float = 10.0
    window: int = 4
    phase_tolerance: float = 0.05
    velocity_tolerance: float = 0.05
    recent: deque = field(default_factory=lambda: deque(maxlen=MAX_RECENT))
    now: float = -math.inf

    @property
    def orbit_period(self) -> float:
        return self.periods * 2.0 * math.pi / self.omega

    def add(self, time: float, wall: int, velocity: float) -> None:
        """One observed impact (``velocity`` the same quantity as ``predicted_velocity``)."""
        self.now = max(self.now, time)
        if wall == 1:
            self.recent.append((time, velocity))
        self._forget()

    def advance(self, time: float) -> None:
        """Simulation time has reached ``time`` (e.g. from a rear-wall impact)."""
        self.now = max(self.now, time)
        self._forget()

    def _forget(self) -> None:
        """Drop the impacts older than the window (the verdict never looks at them)."""
        oldest = self.now - self.window * self.orbit_period
        recent = self.recent
        while recent and recent[0][0] < oldest:
            recent.popleft()

    def verdict(self) -> Verdict:
        values: dict[str, Any] = {"settle_time": self.settle_time, "window_periods": self.window,
                                  "phase_tolerance": self.phase_tolerance,
                                  "velocity_tolerance": self.velocity_tolerance}
        if self.predicted_phase is None:
            return (OK, "no stable orbit predicted: nothing to compare the impacts with", values)
        if self.now - self.t_start < self.settle_time:
            return (OK, "settling: observed impacts are compared with the predicted orbit after "
                        f"{self.settle_time:g} s of simulation time", values)
        span = self.window * self.orbit_period
        window = [(t, v) for t, v in self.recent
                  if t >= max(self.now - span, self.t_start + self.settle_time)]
        values.update({"front_impacts_in_window": len(window),
                       "predicted_phase": self.predicted_phase,
                       "predicted_velocity": self.predicted_velocity})
        elapsed = min(span, self.now - self.t_start - self.settle_time)
        expected = elapsed / self.orbit_period
        if not window:
            if expected < 1.0:
                return (OK, "settling: no front-wall impact since the settling time yet", values)
            return (WARN, f"no front-wall impact in the last {elapsed:.3g} s although the "
                          f"predicted orbit hits it every {self.orbit_period:.3g} s: the passenger "
                          "does not follow the predicted period-1 motion", values)
        phase_error = max(abs(wrap_angle(self.omega * t - self.predicted_phase))
                          for t, _ in window)
        velocity_error = max(abs(v - self.predicted_velocity) for _, v in window)
        values.update({"max_phase_error": phase_error, "max_velocity_error": velocity_error})
        problems = []
        if phase_error > self.phase_tolerance:
            problems.append(f"front-wall impact phase off by {phase_error:.3g} rad "
                            f"(tolerance {self.phase_tolerance:g})")
        if velocity_error > self.velocity_tolerance:
            problems.append(f"front-wall impact velocity off by {velocity_error:.3g} rad/s "
                            f"(tolerance {self.velocity_tolerance:g})")
        if abs(len(window) - expected) > 1.0:  # impacts missing (e.g. a gap) or extra ones
            problems.append(f"{len(window)} front-wall impacts where the orbit has "
                            f"{expected:.3g}")
        if problems:
            return (WARN, "observed impacts do not follow the predicted period-1 orbit ("
                          + "; ".join(problems) + "): the passenger's motion is not the "
                          "predicted regular one (still settling, another attractor, or "
                          "irregular impacts)", values)
        return (OK, f"observed front-wall impacts follow the predicted orbit (phase within "
                    f"{phase_error:.2g} rad, velocity within {velocity_error:.2g} rad/s)", values)

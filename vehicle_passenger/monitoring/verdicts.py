"""Verdicts on impacts: impact limits (ERROR above a velocity or energy limit), the peaks they
are judged by, and the words for each loss of stability (the vehicle monitor's stability
verdict, :mod:`.vehicle_monitor`, names the loss with them).  Pure Python (no rclpy)."""

from __future__ import annotations

from typing import Any, Iterable

from vehicle_passenger.interfaces import wall_text
from vehicle_passenger.monitoring.levels import ERROR, OK, Verdict

def impact_limit_verdict(impacts: Iterable[Any], velocity_limit: float, energy_limit: float
                         ) -> Verdict:
    """ERROR if any impact (objects with ``velocity_before``, ``energy``, ``time``, ``wall``)
    exceeds the velocity or the energy limit; the worst one is named."""
    impacts = list(impacts)  # before the first max(): an iterator is read only once
    worst_v = max(impacts, key=lambda i: abs(i.velocity_before), default=None)
    worst_e = max(impacts, key=lambda i: i.energy, default=None)
    values: dict[str, Any] = {"velocity_limit": velocity_limit, "energy_limit": energy_limit,
                              "impacts": len(impacts)}
    if worst_v is None:
        return (OK, "no impacts yet", values)
    values.update({"max_velocity": abs(worst_v.velocity_before), "max_energy": worst_e.energy})
    problems = []
    if abs(worst_v.velocity_before) > velocity_limit:
        problems.append(f"hit the {wall_text(worst_v.wall)} at "
                        f"{abs(worst_v.velocity_before):.3g} rad/s (t = {worst_v.time:.6g} s), "
                        f"above the limit {velocity_limit:g} rad/s")
    if worst_e.energy > energy_limit:
        problems.append(f"an impact on the {wall_text(worst_e.wall)} dissipated "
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

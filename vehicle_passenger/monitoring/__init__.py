"""Online monitoring, beside the model (not physics): input gates, gap rules, verdicts and the
tracking of the predicted orbit.

Pure Python (no rclpy): the nodes feed these objects with numbers and publish their verdicts on
``/diagnostics``; a verdict is ``(level, message, values)`` (:mod:`.levels`).

* :mod:`.levels` — OK/WARN/ERROR/STALE, :data:`LEVEL_NAMES`, the :data:`Verdict` type
* :mod:`.gaps` — :class:`Gap`, :class:`GapDetector`, :class:`StreamGaps`
* :mod:`.gates` — :class:`SampleGate`, :class:`ImpactGate`, :class:`AckGate`, :class:`Admission`
* :mod:`.plausibility` — the input envelopes, the impact law check, :class:`Resynchroniser`
* :mod:`.health` — :class:`ModelHealth` (restart or fail when a node's model fails)
* :mod:`.verdicts` — impact limits, :class:`ImpactPeaks`, the words for each loss of stability
* :mod:`.orbit` — :class:`OrbitMonitor`
* :mod:`.pacing` — :class:`Pacer` (the terrain's schedule and back-pressure window)
* :mod:`.vehicle_monitor` — :class:`VehicleMonitor` (a measured chassis pitch: the excitation
  identified, its period-1 orbits and stability margin, verdicts)
"""

from vehicle_passenger.monitoring.gaps import (DEFAULT_GAP_FACTOR, Gap, GapDetector, StreamGaps,
                                               missing_samples)
from vehicle_passenger.monitoring.gates import (ACK_REJECTIONS, GAP, IMPACT_REJECTIONS,
                                                REJECTIONS, RESYNC, AckGate, Admission,
                                                ImpactGate, SampleGate)
from vehicle_passenger.monitoring.health import ModelHealth
from vehicle_passenger.monitoring.levels import (ERROR, LEVEL_NAMES, OK, STALE, WARN, Verdict,
                                                 level_name)
from vehicle_passenger.monitoring.orbit import (MAX_RECENT, OrbitMonitor, impact_phase,
                                                wrap_angle)
from vehicle_passenger.monitoring.verdicts import (BIFURCATION_WORDS, ImpactPeaks,
                                                   impact_limit_verdict)

__all__ = [
    "ACK_REJECTIONS", "BIFURCATION_WORDS", "DEFAULT_GAP_FACTOR", "ERROR", "GAP",
    "IMPACT_REJECTIONS", "LEVEL_NAMES", "MAX_RECENT", "OK", "REJECTIONS", "RESYNC", "STALE",
    "WARN", "AckGate", "Admission", "Gap", "GapDetector", "ImpactGate", "ImpactPeaks",
    "ModelHealth", "OrbitMonitor",
    "SampleGate", "StreamGaps", "Verdict", "impact_limit_verdict", "impact_phase", "level_name",
    "missing_samples", "wrap_angle",
]

"""The ROS interface of the package, defined once: topics, message types, field layouts, QoS.

Pure data (no rclpy import): the nodes, the recorder, the replay tool, the analysis and the
README's topic table all read it from here.  Topic names are relative (they follow the node's
namespace) except ``/diagnostics`` and ``/clock``, as ROS conventions want.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Topic:
    name: str
    type: str  # "pkg/msg/Type"
    publisher: str
    fields: str  # what each field means, with units
    rate: str
    qos: str  # "reliable, keep_last(N)" / "reliable, transient_local, keep_last(1)" ...


#: Joint names of the JointState topics (the order of position/velocity entries).
ROAD_JOINTS = ("front_road", "rear_road")
CHASSIS_JOINTS = ("chassis_heave", "chassis_pitch")
PASSENGER_JOINTS = ("passenger_relative_pitch", "passenger_pitch")
#: ``header.frame_id`` of an impact message names the wall.
WALL_FRAMES = {1: "front_wall", 2: "rear_wall"}

#: Columns of a ``stability/orbits`` row (``layout.dim[1].label`` is them joined by ",").
ORBIT_COLUMNS = ("t_i", "phase_i", "velocity_i", "t_j", "velocity_j", "eig1_re", "eig1_im",
                 "eig2_re", "eig2_im", "stable", "energy_1", "energy_2")

SAMPLE_QOS = "reliable, volatile, keep_last(1000)"

#: The sample streams: one message per sample, stamped in simulation time, at a nominal rate
#: (the recorder and the reader look for gaps in these).
SAMPLE_TOPICS = ("terrain/road", "vehicle/state", "passenger/state")
#: Where the recorder marks a gap it saw in a sample stream (written into the recording and
#: published); its values are :data:`GAP_MARK_KEYS`.
GAPS_TOPIC = "recorder/gaps"
#: Keys of a gap mark's ``values``: the resolved topic name, start and end (s, the stamps on
#: either side of the gap, 9 decimals: exact ns), samples missing, nominal sample interval (s).
GAP_MARK_KEYS = ("topic", "start", "end", "missing", "interval")

TOPICS: tuple[Topic, ...] = (
    Topic("terrain/road", "sensor_msgs/msg/JointState", "terrain_node",
          "header.stamp = simulation time; name = [front_road, rear_road]; "
          "position = [y1, y2] road height under the front/rear axle (m, Eq. 2); "
          "velocity = [ẏ1, ẏ2] (m/s)",
          "sample_rate (default 1 kHz of simulation time)", SAMPLE_QOS),
    Topic("vehicle/state", "sensor_msgs/msg/JointState", "vehicle_node",
          "header.stamp = the road sample's stamp; name = [chassis_heave, chassis_pitch]; "
          "position = [x (m), ψ (rad)] absolute heave and pitch (Eqs. 11-12, static sag "
          "included); velocity = [ẋ (m/s), ψ̇ (rad/s)]",
          "one per road sample", SAMPLE_QOS),
    Topic("passenger/state", "sensor_msgs/msg/JointState", "passenger_node",
          "header.stamp = the chassis sample's stamp; "
          "name = [passenger_relative_pitch, passenger_pitch]; position = [Θ, θ] (rad, "
          "Θ = θ - ψ, Eq. 1); velocity = [Θ̇, θ̇] (rad/s)",
          "one per chassis sample", SAMPLE_QOS),
    Topic("passenger/impacts", "geometry_msgs/msg/Vector3Stamped", "passenger_node",
          "header.stamp = exact (sub-sample) impact time; header.frame_id = front_wall | "
          "rear_wall; vector.x = Θ̇ just before (rad/s); vector.y = Θ̇ just after (rad/s, "
          "Eq. 18); vector.z = energy dissipated ½ mL²(Θ̇-² - Θ̇+²) (J)",
          "one per impact", "reliable, volatile, keep_last(1000)"),
    Topic("stability/orbits", "std_msgs/msg/Float64MultiArray", "stability_node",
          "the predicted period-1 orbits (Eq. 32), one row each; layout.dim[0] = orbit, "
          "layout.dim[1].label lists the columns (comma-separated, ORBIT_COLUMNS): t_i (s, "
          "wall-1 impact time in [0, T)), phase_i = ωt_i (rad), velocity_i (rad/s, Θ̇ just "
          "after the wall-1 impact), "
          "t_j (s), velocity_j (rad/s, Θ̇ just after the wall-2 impact), eig1_re, eig1_im, "
          "eig2_re, eig2_im (eigenvalues of the Poincaré map, Eq. 35), stable (1/0), "
          "energy_1 (J), energy_2 (J)",
          "on every recomputation (parameter change)",
          "reliable, transient_local, keep_last(1)"),
    Topic(GAPS_TOPIC, "diagnostic_msgs/msg/DiagnosticStatus", "recorder_node",
          "one gap the recorder saw in a sample topic (a stamp step > gap_factor × the "
          "topic's first interval): level = WARN; name = '<recorder>: gap'; hardware_id = the "
          "recorder's full name; message in words; values: topic (the resolved name), start "
          "(s, the last stamp before the gap), end (s, the first stamp after it), missing "
          "(samples, round((end - start)/interval) - 1), interval (s, the nominal sample "
          "interval). Written into the recording by the recorder itself (log time = the "
          "simulation time the gap ended), not subscribed to",
          "one per gap", "reliable, volatile, keep_last(100)"),
    Topic("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray", "every node",
          "status name = '<node>: <check>', hardware_id = the node's full name, level "
          "OK/WARN/ERROR, message in words, values = key/value details",
          "1 Hz of wall time, at once on a level change, at most 10 Hz on message changes",
          "reliable, volatile, keep_last(100)"),
    Topic("/clock", "rosgraph_msgs/msg/Clock", "terrain_node (publish_clock), replay",
          "simulation time", "one per road sample", "best_effort, volatile, keep_last(1)"),
)
TOPICS_BY_NAME = {t.name: t for t in TOPICS}


def topic_table_markdown() -> str:
    """The README's topic table, generated from :data:`TOPICS`."""
    rows = ["| topic | type | publisher | fields (units) | rate | QoS |",
            "|---|---|---|---|---|---|"]
    for t in TOPICS:
        rows.append(f"| `{t.name}` | `{t.type}` | {t.publisher} | {t.fields} | {t.rate} | "
                    f"{t.qos} |")
    return "\n".join(rows)

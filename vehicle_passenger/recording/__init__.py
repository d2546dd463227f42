"""MCAP recordings: writing (rosbag2's Jazzy conventions), loading, recovery and replay.

Quick use::

    from vehicle_passenger.recording import load
    rec = load("drive.mcap")          # numpy structured arrays per stream
    rec.passenger["Theta"], rec.impacts["energy"], rec.counts, rec.gaps

See docs/RECORDING.md.
"""

from vehicle_passenger.recording.reader import Gap, OrbitSet, Recording, TopicSummary, load
from vehicle_passenger.recording.writer import RecordingError, RecordingWriter

__all__ = ["Gap", "OrbitSet", "Recording", "TopicSummary", "load", "RecordingError",
           "RecordingWriter"]

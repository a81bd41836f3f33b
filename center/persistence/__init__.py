"""Mission persistence: a store on disk, a recorder the service writes through, and resume from a store.

The mission core stays free of I/O: ``CenterService`` hands what it accepted to a ``MissionRecorder``,
and ``resume_mission`` rebuilds a core from a ``MissionStore`` by replaying its scans in order.
"""

from .recorder import MissionRecorder
from .records import robot_from_dict, robot_to_dict
from .resume import ResumeError, ResumeReport, resume_mission
from .store import MissionStore, StoredScan, StoreError

__all__ = [
    "MissionRecorder", "MissionStore", "ResumeError", "ResumeReport", "StoreError", "StoredScan",
    "resume_mission", "robot_from_dict", "robot_to_dict",
]

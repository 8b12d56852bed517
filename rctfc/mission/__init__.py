"""Trajectory missions: YAML schema v1 (docs/MISSIONS.md), QGroundControl importers, and the reference
`Mission.trajectory.sample(t_s) -> RefSample` (NED, SI, plain floats) that the controller follows."""

from __future__ import annotations

from rctfc.mission.schema import (
    SCHEMA_VERSION,
    SEGMENT_KEYS,
    Limits,
    Mission,
    check_mission,
    load_mission,
    mission_from_data,
)
from rctfc.mission.trajectory import Trajectory, tilt_rad

__all__ = [
    "SCHEMA_VERSION",
    "SEGMENT_KEYS",
    "Limits",
    "Mission",
    "Trajectory",
    "check_mission",
    "load_mission",
    "mission_from_data",
    "tilt_rad",
]

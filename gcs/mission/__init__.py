"""Mission configuration: TOML parsed once into frozen typed objects."""

from gcs.mission.loader import MissionConfigError, load_mission, resolve_mission_path
from gcs.mission.model import Mission

__all__ = ["Mission", "MissionConfigError", "load_mission", "resolve_mission_path"]

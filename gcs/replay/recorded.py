"""A recording's own mission and law: what a file alone needs to rebuild its agents."""

from __future__ import annotations

import dataclasses
import tempfile
from dataclasses import dataclass
from pathlib import Path

from gcs.mission import MissionConfigError, load_mission
from gcs.mission.model import Mission
from gcs.record.reader import read_attachments, read_metadata

MISSION_ATTACHMENT = "mission.toml"


class ReplayError(Exception):
    """The recording cannot be replayed (not a flight recording, bad override, ...)."""


@dataclass(frozen=True)
class RecordedFlight:
    path: Path
    mission: Mission
    law: str
    metadata: dict[str, str]


def open_recording(path: Path) -> RecordedFlight:
    if not path.is_file():
        raise ReplayError(f"{path}: no such file")
    metadata = read_metadata(path).get("flight", {})
    text = read_attachments(path).get(MISSION_ATTACHMENT)
    if text is None:
        raise ReplayError(f"{path}: no {MISSION_ATTACHMENT} attachment (not a gcs flight recording?)")
    with tempfile.TemporaryDirectory() as tmp:
        toml = Path(tmp) / f"{metadata.get('mission', 'recorded')}.toml"
        toml.write_bytes(text)
        try:
            mission = load_mission(str(toml))
        except MissionConfigError as exc:
            raise ReplayError(f"{path}: its {MISSION_ATTACHMENT} does not load: {exc}") from exc
    mission = dataclasses.replace(mission, source=f"{path}#{MISSION_ATTACHMENT}")
    return RecordedFlight(path, mission, metadata.get("law", mission.leader_law), metadata)


def with_gains(mission: Mission, gains: dict[str, float]) -> Mission:
    """The mission with leader (k1, k2, alpha1, alpha2) or follower gains replaced by name;
    `leader.k1` / `follower.upsilon` name the group explicitly."""
    leader, follower = {}, {}
    leader_fields = {f.name for f in dataclasses.fields(mission.leader_gains)}
    follower_fields = {f.name for f in dataclasses.fields(mission.follower_gains)} - {"mode"}
    for key, value in gains.items():
        group, _, name = key.rpartition(".")
        if group in ("", "leader") and name in leader_fields:
            leader[name] = value
        elif group in ("", "follower") and name in follower_fields:
            follower[name] = value
        else:
            known = ", ".join(sorted(leader_fields | follower_fields))
            raise ReplayError(f"unknown gain '{key}' (known: {known})")
    return dataclasses.replace(
        mission,
        leader_gains=dataclasses.replace(mission.leader_gains, **leader),
        follower_gains=dataclasses.replace(mission.follower_gains, **follower),
    )

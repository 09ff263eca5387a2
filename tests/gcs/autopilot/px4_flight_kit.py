"""A generated mission flown on PX4 SIH in real time and recorded, as the PX4 safety tests fly it."""

from __future__ import annotations

import asyncio
from pathlib import Path
from typing import Any

from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import flight_summary
from gcs.flight.result import ProgressFn
from gcs.flight.runner import FlightResult, FlyOptions, fly
from gcs.mission import load_mission
from gcs.mission.generate import generate_mission_toml
from gcs.mission.model import Mission
from gcs.record.recorder import FlightRecorder


def generated_mission(folder: Path, clusters: int, followers: int) -> tuple[Mission, str]:
    """`gcs generate-mission`'s mission, written to folder/m.toml and loaded; and its text."""
    text = generate_mission_toml(clusters=clusters, followers=followers)
    (folder / "m.toml").write_text(text)
    return load_mission(str(folder / "m.toml")), text


def fly_recorded_on_px4(
    mission: Mission, text: str, folder: Path, px4_sih_dir: Path, progress: ProgressFn | None = None,
    **options: Any,
) -> tuple[FlightResult, dict[str, Any], Path]:
    """One PX4 SIH instance per aircraft, free ports, no QGC link, recorded to folder/f.mcap;
    `options` are further FlyOptions, `progress` is called each period (as `gcs fly`'s display
    is). The result, its px4-sih summary and the record's path."""
    n, path = len(mission.agent_names), folder / "f.mcap"
    meta = {"mission": mission.name, "law": "finite-time", "clock": "realtime", "command_line": "tests"}
    recorder = FlightRecorder(path, meta, {"mission.toml": text})
    opts = FlyOptions(
        mission, lockstep=False, autopilot="px4-sih", px4_sih_dir=px4_sih_dir,
        autopilot_log_dir=folder / "px4", api_base_port=free_port_run(n),
        fleet_base_port=free_port_run(n), gcs_link=False, recorder=recorder, **options,
    )  # fmt: skip
    try:
        result = asyncio.run(fly(opts, progress))
    finally:
        recorder.close()
    return result, flight_summary(mission, result, None, "px4-sih"), path

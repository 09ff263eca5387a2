"""One short recorded lockstep flight, flown once per test session and shared by the record,
replay and report tests (each module asks for it through a module-scoped fixture)."""

from __future__ import annotations

import asyncio
import atexit
import functools
import shutil
import tempfile
from pathlib import Path

from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import failed_objectives, flight_summary
from gcs.flight.runner import FlightResult, FlyOptions, fly
from gcs.mission import load_mission
from gcs.record.flight_log import record_outcome
from gcs.record.recorder import FlightRecorder

MISSION = load_mission("triangle")
DURATION_S = 12.0


def fly_recorded(path: Path, duration_s: float = DURATION_S, law: str = "finite-time") -> FlightResult:
    """What `gcs fly` does around a flight, on free loopback ports and without the QGC link."""
    n = len(MISSION.agent_names)
    meta = {"mission": MISSION.name, "law": law, "clock": "lockstep", "command_line": "tests", "seed": "0"}
    recorder = FlightRecorder(path, meta, {"mission.toml": Path(MISSION.source).read_text()})
    opts = FlyOptions(
        MISSION, law=law, duration_s=duration_s, api_base_port=free_port_run(n),  # type: ignore[arg-type]
        fleet_base_port=free_port_run(n), gcs_link=False, recorder=recorder,
    )  # fmt: skip
    try:
        result = asyncio.run(fly(opts))
        summary = flight_summary(MISSION, result, str(path))
        record_outcome(recorder, result.end_clock_s, summary, failed_objectives(MISSION, summary))
    finally:
        recorder.close()
    return result


@functools.cache
def lockstep_recording() -> tuple[Path, FlightResult]:
    folder = Path(tempfile.mkdtemp(prefix="gcs-recording-"))
    atexit.register(shutil.rmtree, folder, True)
    path = folder / "triangle-finite-time.mcap"
    return path, fly_recorded(path)


if __name__ == "__main__":  # the SIGKILL test runs this, then kills it mid-flight
    import sys

    fly_recorded(Path(sys.argv[1]), duration_s=float(sys.argv[2]))

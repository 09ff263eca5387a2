"""What `gcs agent` does around one aircraft's flight: its recording, its summary, its exit status.

The objectives are the fleet's: the supervisor judges them on the merged recording
(`gcs.flight.supervisor`), so an agent's recording has no outcome; its summary goes to
`--summary-json`, for the supervisor. An agent's exit status says only whether its own aircraft flew and
landed: 0 all landed and disarmed, 1 one did not (failed, lost, never heard from), 2 it could
not start (a bad option, another agent already flies an aircraft of it).
"""

from __future__ import annotations

import asyncio
import logging
import signal
import sys
from pathlib import Path
from typing import Any

from gcs.flight.agent_files import group_name
from gcs.flight.agent_runner import AgentRefused, fly_agent
from gcs.flight.objectives import flight_summary
from gcs.flight.session import FlySettings, flight_metadata
from gcs.flight.summary_file import write_summary
from gcs.mission.model import Mission
from gcs.record.recorder import FlightRecorder

log = logging.getLogger(__name__)


def run_agent(mission: Mission, aircraft: tuple[str, ...], settings: FlySettings) -> int:
    """`aircraft`: the one this agent flies, or a group (one process, one recording)."""
    name = group_name(aircraft)
    try:
        summary = asyncio.run(_agent_flight(mission, aircraft, settings))
    except AgentRefused as exc:
        log.error("%s", exc)
        return 2
    except OSError as exc:
        log.error("%s: could not open its MAVLink or zenoh sockets: %s", name, exc.strerror or exc)
        return 2
    if settings.summary_json is not None:
        write_summary(settings.summary_json, summary)
    phases = {n: summary["phases"].get(n) for n in aircraft}
    log.info("%s", ", ".join(f"{n}: {p}" for n, p in phases.items()))
    return 0 if all(p == "done" for p in phases.values()) else 1


async def _agent_flight(mission: Mission, aircraft: tuple[str, ...], settings: FlySettings) -> dict[str, Any]:
    law = settings.laws[0]
    name = group_name(aircraft)
    path = settings.record or Path("logs") / f"{mission.name}-{name}.mcap"
    metadata = flight_metadata(mission, law, settings) | {"aircraft": name}
    recorder = FlightRecorder(path, metadata, {"mission.toml": Path(mission.source).read_text()})
    stop = asyncio.Event()  # SIGTERM or Ctrl-C: its aircraft land, then the agent ends
    loop = asyncio.get_running_loop()
    for sig in (signal.SIGINT, signal.SIGTERM):
        loop.add_signal_handler(sig, stop.set)
    try:
        opts = settings.options(mission, law, recorder, stop, path)
        result = await fly_agent(opts, aircraft)
        result.trace = None  # its aircraft's share of the formation: the supervisor judges the whole
        summary = flight_summary(mission, result, str(path), metadata["autopilot"], settings.positioning)
        summary |= {"aircraft": name, "group": list(aircraft), "interrupted": stop.is_set(),
                    "command_line": " ".join(sys.argv)}  # fmt: skip
        if opts.timing is not None:
            summary["timing"] = opts.timing.report().as_dict()
    finally:
        for sig in (signal.SIGINT, signal.SIGTERM):
            loop.remove_signal_handler(sig)
        recorder.close()
    return summary

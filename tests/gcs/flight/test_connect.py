"""--connect flies externally started vehicles through the same code path."""

import asyncio

from gcs.autopilot.mock import mission_fleet
from gcs.flight.free_ports import free_port_run
from gcs.flight.plan import flight_plan
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission

MISSION = load_mission("triangle")


def test_connect_to_an_external_fleet():
    api, local = free_port_run(11), free_port_run(11)

    async def scenario():
        fleet = mission_fleet(MISSION, flight_plan(MISSION), True, api, local, False, seed=1)
        async with fleet:
            urls = tuple(f"udpin://127.0.0.1:{api + i}" for i in range(11))
            result = await fly(FlyOptions(MISSION, duration_s=6.0, connect=urls))
            truth = [fleet.truth(i) for i in range(11)]
        return result, truth

    result, truth = asyncio.run(scenario())
    assert set(result.phases.values()) == {"done"}
    assert result.trace is not None and result.trace.t_s[-1] >= 5.9
    assert all(not t.armed and t.pos_ned_m[2] > -0.2 for t in truth)  # all back on the ground

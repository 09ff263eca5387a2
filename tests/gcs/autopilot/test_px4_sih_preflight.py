"""The pre-flight gate on real PX4 (every check is failed on the mock in lockstep,
tests/gcs/flight/test_preflight_gate.py): two PX4 SIH instances (l0, l1), l1 set at boot to fail
one check: its battery simulator off (SIM_BAT_ENABLE 0), so it reports no charge at all; or its
arming CPU limit at 1 % (COM_CPU_MAX), so PX4's own pre-arm checks fail. The gate names l1 and
the check, once, and nobody arms; l0's checks pass on PX4 as in every PX4 flight.

A failing position estimate: l1's GPS simulator loses its fix once PX4 has set its EKF origin
(SIM_GPS_USED 0, set at run time: with SENS_EN_GPSSIM 0 or EKF2_GPS_CTRL 4 at boot PX4 sets no
origin at all, so l1 never left CONFIGURE and the gate was not reached; 2026-12-17). PX4 SIH's
failure injection (`failure gps off`) is not answered in this build ("Timeout waiting for ack").
The ground station then meets the two instances as `gcs fly --connect` meets vehicles."""

from __future__ import annotations

import asyncio
import dataclasses
import struct
import time

import pytest
from px4_flight_kit import generated_mission
from pymavlink import mavutil
from pymavlink.dialects.v20 import common as mav

from gcs.autopilot import spawn_world
from gcs.autopilot.px4_sih import Px4SihFleet
from gcs.flight.free_ports import free_port_run
from gcs.flight.objectives import failed_objectives, flight_summary
from gcs.flight.runner import FlyOptions, fleet_plan, fly

pytestmark = pytest.mark.timeout(180)

GATE_S = 15.0  # [safety] preflight_timeout_s: PX4's own checks pass 4-6 s after boot


@pytest.mark.parametrize(
    ("params", "failure"),
    [
        ({"SIM_BAT_ENABLE": 0}, "l1: pre-flight check 'battery' failed: not reported, below 50%"),
        # PX4's text carries its load (8.0 % measured): the line up to it
        ({"COM_CPU_MAX": 1}, "l1: pre-flight check 'pre-arm' failed: PX4's pre-arm checks have not passed "
                             "(last: 'Preflight Fail: CPU load too high: "),
    ],
    ids=["battery", "pre-arm"],
)  # fmt: skip
def test_on_px4_a_failing_check_names_its_aircraft_and_nobody_arms(px4_sih_dir, tmp_path, params, failure):
    generated, _ = generated_mission(tmp_path, clusters=1, followers=0)
    mission = dataclasses.replace(
        generated, safety=dataclasses.replace(generated.safety, preflight_timeout_s=GATE_S)
    )
    opts = FlyOptions(
        mission, lockstep=False, autopilot="px4-sih", px4_sih_dir=px4_sih_dir,
        autopilot_log_dir=tmp_path / "px4", duration_s=10.0,
        api_base_port=free_port_run(2), fleet_base_port=free_port_run(2), gcs_link=False,
        autopilot_params={"l1": params},
    )  # fmt: skip
    result = asyncio.run(fly(opts))
    summary = flight_summary(mission, result, None, "px4-sih")
    failed = result.preflight_failures
    assert len(failed) == 1 and failed[0].startswith(failure), failed
    assert failed_objectives(mission, summary)[:1] == failed
    assert summary["sim_time_s"] == 0.0 and "steady_formation_error_m" not in summary  # never flew
    assert set(result.phases.values()) == {"done"}, result.phases


def test_on_px4_a_position_estimate_lost_after_the_origin_names_its_aircraft_and_nobody_arms(
    px4_sih_dir, tmp_path
):
    generated, _ = generated_mission(tmp_path, clusters=1, followers=0)
    mission = dataclasses.replace(
        generated, safety=dataclasses.replace(generated.safety, preflight_timeout_s=GATE_S)
    )
    plan = fleet_plan(FlyOptions(mission, lockstep=False, autopilot="px4-sih"))
    api = free_port_run(2)

    async def main():
        fleet = Px4SihFleet(
            px4_sih_dir, plan, spawn_world(mission), mission.vehicle, tmp_path / "px4", api,
            free_port_run(2), qgc_link=False,
        )  # fmt: skip
        async with fleet:
            lost = await asyncio.to_thread(_gps_fix_lost, api + 1, plan[1].sysid)
            opts = FlyOptions(mission, lockstep=False, connect=fleet.urls, duration_s=10.0, gcs_link=False)
            return lost, await fly(opts)

    flags, result = asyncio.run(main())
    assert not flags & mav.ESTIMATOR_POS_HORIZ_ABS, hex(flags)  # PX4 said so before the flight began
    failed = result.preflight_failures
    said = "l1: pre-flight check 'position estimate' failed: ESTIMATOR_STATUS flags"
    assert any(f.startswith(said) for f in failed), failed
    assert all(f.startswith("l1: ") for f in failed), failed  # l0's checks passed
    summary = flight_summary(mission, result, None, "connect")
    assert summary["sim_time_s"] == 0.0 and set(result.phases.values()) == {"done"}, result.phases


def _gps_fix_lost(port: int, sysid: int, within_s: float = 60.0) -> int:
    """Over l1's API link, once PX4 reports an absolute horizontal position: SIM_GPS_USED 0 (its
    GPS simulator then reports no fix), and wait until ESTIMATOR_STATUS no longer reports that
    position (5.9 s after the PARAM_SET, 2026-12-18). Its flags then."""
    link = mavutil.mavlink_connection(f"udpin:127.0.0.1:{port}", source_system=255)
    no_fix = struct.unpack("<f", struct.pack("<i", 0))[0]  # PX4: integer parameters bit-packed
    deadline, sent, flags = time.monotonic() + within_s, False, 0
    try:
        while time.monotonic() < deadline:
            m = link.recv_match(type=["ESTIMATOR_STATUS", "PARAM_VALUE"], blocking=True, timeout=1.0)
            if m is None:
                continue
            if m.get_type() == "PARAM_VALUE":
                sent = sent or (m.param_id == "SIM_GPS_USED" and m.param_value == no_fix)
                continue
            flags = m.flags
            if not sent and flags & mav.ESTIMATOR_POS_HORIZ_ABS:
                link.mav.param_set_send(sysid, 1, b"SIM_GPS_USED", no_fix, mav.MAV_PARAM_TYPE_INT32)
            elif sent and not flags & mav.ESTIMATOR_POS_HORIZ_ABS:
                return flags
    finally:
        link.close()
    raise AssertionError(f"l1 kept its position estimate (flags {flags:#x}, SIM_GPS_USED taken: {sent})")

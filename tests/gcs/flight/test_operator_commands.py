"""Operator commands (gcs.flight.operator), in lockstep from a script and live over zenoh with
`gcs ctl`: hold keeps the formation's shape and holds it still, resume goes on, land and abort
end the flight, each command answered and recorded, and the flight replays exactly."""

import asyncio
import threading
import time
from pathlib import Path

import numpy as np
import pytest
from typer.testing import CliRunner

from gcs.analysis.metrics import formation_error
from gcs.bus.operator_channel import send_command
from gcs.bus.zenoh_bus import BusConfig
from gcs.cli import app
from gcs.control.hierarchy import build_hierarchy
from gcs.flight.free_ports import free_port_run
from gcs.flight.runner import FlyOptions, fly
from gcs.mission import load_mission
from gcs.record.recorder import FlightRecorder
from gcs.replay.engine import replay

MISSION = load_mission("triangle")


def _options(duration_s, **kw):
    return FlyOptions(
        MISSION, duration_s=duration_s, api_base_port=free_port_run(11), fleet_base_port=free_port_run(11),
        gcs_link=False, ideal_mock=True, **kw,
    )  # fmt: skip


@pytest.fixture(scope="module")
def held(tmp_path_factory):
    path = tmp_path_factory.mktemp("operator") / "held.mcap"
    meta = {"mission": MISSION.name, "law": "finite-time", "clock": "lockstep", "command_line": "tests"}
    recorder = FlightRecorder(path, meta, {"mission.toml": Path(MISSION.source).read_text()})
    try:
        script = ((9.0, "hold"), (9.0, "hold"), (13.0, "resume"))
        result = asyncio.run(fly(_options(18.0, recorder=recorder, operator_at_s=script)))
    finally:
        recorder.close()
    return result, path


def test_hold_keeps_the_shape_and_holds_still_then_resume_goes_on(held):
    result, _ = held
    tr = result.trace
    holding = (tr.t_s > 11.0) & (tr.t_s < 13.0)  # after l0 has braked onto the held point
    moving = (tr.t_s > 5.0) & (tr.t_s < 8.0)
    speed = np.linalg.norm(tr.l0_vel_m_s, axis=1)
    assert speed[holding].max() < 0.05 < speed[moving].min()
    assert formation_error(tr, build_hierarchy(MISSION))[holding].max() < 0.05  # the shape is kept
    assert speed[tr.t_s > 16.0].min() > 0.1  # resumed
    assert set(result.phases.values()) == {"done"}


def test_every_command_is_recorded_and_the_held_flight_replays_exactly(held):
    _, path = held
    import json

    from gcs.record.reader import read_messages

    events = [json.loads(m.data) for m in read_messages(path) if m.topic == "/events"]
    ops = [(e["data"]["command"], e["detail"]) for e in events if e["kind"] == "operator"]
    assert ops == [("hold", "hold: reference held"), ("hold", "hold: already held"),
                   ("resume", "resume: reference resumed")]  # fmt: skip
    assert replay(path).largest == 0.0


def test_land_ends_the_mission_early_and_abort_disarms_at_once():
    landed = asyncio.run(fly(_options(30.0, operator_at_s=((4.0, "land"),))))
    assert set(landed.phases.values()) == {"done"} and landed.trace.t_s[-1] < 5.0
    aborted = asyncio.run(fly(_options(30.0, operator_at_s=((4.0, "abort"),))))
    assert set(aborted.phases.values()) == {"done"} and aborted.trace.t_s[-1] < 5.0
    assert aborted.sim_time_s < landed.sim_time_s  # no moving aside, no 3 s grace on the ground


def test_gcs_ctl_over_zenoh_against_a_live_flight():
    port = free_port_run(1)
    endpoint = f"tcp/127.0.0.1:{port}"
    opts = _options(30.0, bus=BusConfig(listen=(endpoint,)))
    done = threading.Thread(target=lambda: asyncio.run(fly(opts)))
    done.start()
    try:
        client = BusConfig(listen=(), connect=(endpoint,))
        ack = None
        for _ in range(100):  # before the mission starts, hold is refused ("no mission flying")
            ack = send_command(client, MISSION.name, "hold", timeout_s=5.0)
            if ack is not None and ack["accepted"]:
                break
            time.sleep(0.2)
        assert ack is not None and ack["accepted"] and ack["detail"] == "reference held", ack
        result = CliRunner().invoke(app, ["ctl", "land", "--zenoh-connect", endpoint])
        assert result.exit_code == 0 and "land: every aircraft lands where it is" in result.output
        wrong = CliRunner().invoke(app, ["ctl", "land", "--mission", "other", "--zenoh-connect", endpoint,
                                         "--timeout", "1"])  # fmt: skip
        assert wrong.exit_code == 3
    finally:
        done.join(timeout=120)
    bad = CliRunner().invoke(app, ["ctl", "sit"])
    assert bad.exit_code == 2 and "unknown command 'sit'" in bad.output

"""The supervisor's word between arming and the start (`gcs fly --distributed`): an aircraft
failed or landed by its agent (its battery, the fence) lands the fleet, as in one process
(`tests/gcs/flight/test_battery_flight.py`); waiting for it would keep the others hovering."""

from gcs.bus.supervision import AgentStatus
from gcs.flight.supervisor import why_no_start


def _board(**phases: str) -> dict[str, AgentStatus]:
    return {n: AgentStatus(n, 20.0, p, "open") for n, p in phases.items()}


def test_the_fleet_starts_only_while_everyone_may_still_reach_its_start_point():
    assert why_no_start(_board(l0="ready", l1="goto_start", f1_1="takeoff")) is None
    assert why_no_start(_board(l0="ready", l1="ready", f1_1="clearing")) == "f1_1 landed"
    assert why_no_start(_board(l0="ready", l1="landing", f1_1="done")) == "l1, f1_1 landed"
    assert why_no_start(_board(l0="lost", l1="ready", f1_1="landing")) == "l0 failed"

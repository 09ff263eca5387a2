"""Lockstep's agreed instants (gcs.flight.agreed_instants): the supervisor's word from the
agents' reported times, and when an agent must wait for it."""

from __future__ import annotations

import asyncio
import threading

from hypothesis import given
from hypothesis import strategies as st

from gcs.bus.supervision import AgentStatus
from gcs.flight.agreed_instants import LEAD_S, AgreedInstants, FleetWord, WordSchedule
from gcs.flight.fleet_orders import Supervised
from gcs.flight.operator import OperatorInbox


def _status(name: str, t_s: float, phase: str, gate: str, phase_since: float, gate_since: float):
    return AgentStatus(name, t_s, phase, gate, phase_since_s=phase_since, gate_since_s=gate_since)


def test_the_word_rests_on_reported_times_only():
    names = ("l0", "l1")
    open_both = {
        "l0": _status("l0", 5.2, "discovered", "open", 1.0, 3.0),
        "l1": _status("l1", 5.0, "discovered", "open", 1.0, 4.5),
    }
    word = FleetWord.from_statuses(open_both, names)
    assert word == FleetWord(as_of_s=5.0, arm_at_s=4.5 + LEAD_S, start_s=None)
    one_closed = {**open_both, "l1": _status("l1", 5.0, "discovered", "waiting", 1.0, 1.0)}
    assert FleetWord.from_statuses(one_closed, names) == FleetWord(5.0, None, None)
    ready = {
        "l0": _status("l0", 9.0, "ready", "open", 7.0, 3.0),
        "l1": _status("l1", 9.4, "ready", "open", 8.2, 4.5),
    }
    assert FleetWord.from_statuses(ready, names).start_s == 8.2 + LEAD_S
    assert FleetWord.from_statuses({"l0": ready["l0"]}, names) is None  # l1 not heard yet


@given(heard=st.floats(0.0, 50.0), gate_open=st.none() | st.floats(0.0, 50.0), t=st.floats(0.0, 60.0))
def test_an_agent_waits_only_where_the_arm_could_fall(heard: float, gate_open: float | None, t: float):
    agreed = AgreedInstants()
    agreed.hear({"order": "as_of", "as_of_s": heard})
    could_fall = gate_open is not None and t >= gate_open + LEAD_S and t > heard + LEAD_S
    assert agreed.may_go_on(t, gate_open, None) == (not could_fall)
    agreed.hear({"order": "arm", "at_s": 70.0})
    assert agreed.may_go_on(t, gate_open, None)  # decided: nothing to wait for


def test_bad_instants_are_refused_and_heard_through_never_runs_back():
    agreed = AgreedInstants()
    assert agreed.hear({"order": "as_of", "as_of_s": float("nan")}) is not None
    assert agreed.hear({"order": "arm"}) is not None
    assert agreed.hear({"order": "go", "start_s": "soon"}) is not None
    assert agreed.hear({"order": "as_of", "as_of_s": 3.0}) is None
    assert agreed.hear({"order": "as_of", "as_of_s": 2.0}) is None
    assert agreed.heard_through_s == 3.0


def test_nothing_yet_is_said_every_half_second_of_the_fleets_time():
    words = WordSchedule()
    said = [t for t in (0.0, 0.2, 0.4, 0.5, 0.9, 1.0, 1.6) if words.due(FleetWord(t, None, None))]
    assert said == [0.0, 0.5, 1.0, 1.6]


def test_an_agent_holds_its_period_until_the_word_comes():
    async def main() -> list[str]:
        agent = Supervised("l1", lockstep=True, operator=OperatorInbox())
        seen: list[str] = []
        agent.publish = lambda s: seen.append(s.gate)
        vehicles = {"l1": _Vehicle()}
        agent.report(1.0, vehicles, "open", [], None)  # its gate opened at 1.0
        agent.handle({"order": "as_of", "as_of_s": 0.8})
        await asyncio.wait_for(agent.settle(2.98), 1.0)  # the arm cannot come before 1.0 + LEAD_S
        events: list[str] = []
        waiting = asyncio.ensure_future(agent.settle(1.0 + LEAD_S))  # it could, and 3.0 > 0.8 + LEAD_S
        await asyncio.sleep(0.05)
        events.append("waiting" if not waiting.done() else "went on")
        threading.Thread(target=agent.handle, args=({"order": "arm", "at_s": 3.0, "as_of_s": 1.2},)).start()
        await asyncio.wait_for(waiting, 1.0)
        events.append("armed" if agent.cleared_to_arm(3.02) else "not armed")
        return events

    assert asyncio.run(main()) == ["waiting", "armed"]


class _Vehicle:
    phase = type("Phase", (), {"value": "discovered"})  # what Supervised.report reads of a Vehicle
    error = None
